//! Agents by name, so a YAML file swaps one for another with one line (`agent.name`).

use burn::prelude::*;
use hwmrl_envs::check::{tagged, Invalid};
use serde::{Deserialize, Serialize};

use crate::agent::Agent;
use crate::encoder::EncoderError;
use crate::gru::{GruAgent, GruConfig};
use crate::hwm::{HwmAgent, HwmConfig, HwmError};
use crate::init::seeded;
use crate::mlp::{MlpAgent, MlpConfig};
use crate::neural_slam::{NeuralSlamAgent, NeuralSlamConfig, NeuralSlamError};
use crate::oracle::{OracleAgent, OracleConfig, OracleError};
use crate::ppo_e2e::{PpoE2eAgent, PpoE2eConfig};
use crate::prior::ActionPrior;
use crate::semantic_map::{SemanticMapAgent, SemanticMapConfig};
use crate::single_wm::{SingleWmAgent, SingleWmConfig, SingleWmError};
use crate::spaces::Spaces;

/// The `agent:` section of a config: `name` picks the agent, the other keys configure it.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "name", rename_all = "snake_case")]
pub enum AgentConfig {
    Mlp(MlpConfig),
    Gru(GruConfig),
    Hwm(HwmConfig),
    PpoE2e(PpoE2eConfig),
    SingleWm(SingleWmConfig),
    SemanticMapAstar(SemanticMapConfig),
    NeuralSlam(NeuralSlamConfig),
    Oracle(OracleConfig),
}

/// The names `agent.name` takes, in `AgentConfig`'s order.
const NAMES: &[&str] = &[
    "mlp",
    "gru",
    "hwm",
    "ppo_e2e",
    "single_wm",
    "semantic_map_astar",
    "neural_slam",
    "oracle",
];

impl<'de> Deserialize<'de> for AgentConfig {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let (name, rest) = tagged::split(deserializer, "name", NAMES)?;
        match name.as_str() {
            "mlp" => tagged::variant(rest).map(AgentConfig::Mlp),
            "gru" => tagged::variant(rest).map(AgentConfig::Gru),
            "hwm" => tagged::variant(rest).map(AgentConfig::Hwm),
            "single_wm" => tagged::variant(rest).map(AgentConfig::SingleWm),
            "semantic_map_astar" => tagged::variant(rest).map(AgentConfig::SemanticMapAstar),
            "neural_slam" => tagged::variant(rest).map(AgentConfig::NeuralSlam),
            "oracle" => tagged::variant(rest).map(AgentConfig::Oracle),
            _ => tagged::variant(rest).map(AgentConfig::PpoE2e),
        }
    }
}

impl Default for AgentConfig {
    fn default() -> Self {
        AgentConfig::Mlp(MlpConfig::default())
    }
}

/// Why an agent cannot be built for an env.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    #[error("agent `{agent}` needs a discrete action space")]
    NotDiscrete { agent: &'static str },
    #[error(
        "agent `{agent}`: action_prior has {got} probabilities, the env has {expected} actions"
    )]
    ActionPrior {
        agent: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("agent `hwm` does not fit this env: {0}")]
    Hwm(#[source] HwmError),
    #[error("agent `ppo_e2e` does not fit this env: {0}")]
    PpoE2e(#[source] EncoderError),
    #[error("agent `single_wm` does not fit this env: {0}")]
    SingleWm(#[source] SingleWmError),
    #[error("agent `semantic_map_astar` does not fit this env: {0}")]
    SemanticMapAstar(#[source] EncoderError),
    #[error("agent `neural_slam` does not fit this env: {0}")]
    NeuralSlam(#[source] NeuralSlamError),
    #[error("agent `oracle` does not fit this env: {0}")]
    Oracle(#[source] OracleError),
}

impl BuildError {
    /// The config key to blame: the agent's own key when one of its optional inputs is missing
    /// from the env, otherwise `agent.name` (the agent does not fit the env).
    pub fn key(&self) -> String {
        if let BuildError::ActionPrior { .. } = self {
            return "agent.action_prior".into();
        }
        let encoder = match self {
            BuildError::Hwm(HwmError::Encoder(e))
            | BuildError::PpoE2e(e)
            | BuildError::SingleWm(SingleWmError::Encoder(e))
            | BuildError::NeuralSlam(NeuralSlamError::Encoder(e)) => e.key(),
            _ => None,
        };
        match encoder {
            Some(key) => format!("agent.encoder.{key}"),
            None => "agent.name".into(),
        }
    }
}

/// Something to do with a freshly built agent, whatever its type (the trainer, evaluation …).
pub trait WithAgent {
    type Output;
    fn run<A: Agent>(self, agent: A) -> Self::Output;
}

impl AgentConfig {
    pub fn name(&self) -> &'static str {
        match self {
            AgentConfig::Mlp(_) => "mlp",
            AgentConfig::Gru(_) => "gru",
            AgentConfig::Hwm(_) => "hwm",
            AgentConfig::PpoE2e(_) => "ppo_e2e",
            AgentConfig::SingleWm(_) => "single_wm",
            AgentConfig::SemanticMapAstar(_) => "semantic_map_astar",
            AgentConfig::NeuralSlam(_) => "neural_slam",
            AgentConfig::Oracle(_) => "oracle",
        }
    }

    /// Whether training has anything to move: false for the `oracle`, which has no parameters
    /// and is evaluated as it is (`hwmrl eval --config`).
    pub fn trainable(&self) -> bool {
        !matches!(self, AgentConfig::Oracle(_))
    }

    /// Take what the agent must know of the robot and camera from the env's config (the map
    /// agents project depth and size steps with it; the STOP gate of `hwm`, `ppo_e2e` and
    /// `single_wm` reads the success distance); the other agents need nothing.
    pub fn adopt_env(&mut self, nav: &hwmrl_envs::nav::NavConfig) {
        match self {
            AgentConfig::SemanticMapAstar(c) => c.body = nav.into(),
            AgentConfig::Oracle(c) => c.body = nav.into(),
            AgentConfig::Hwm(c) => c.success_distance = nav.success_distance,
            AgentConfig::PpoE2e(c) => c.success_distance = nav.success_distance,
            AgentConfig::SingleWm(c) => c.success_distance = nav.success_distance,
            AgentConfig::NeuralSlam(c) => {
                c.body = nav.into();
                c.patch = nav.local_map.clone();
            }
            _ => {}
        }
    }

    /// The auxiliary losses the agent computes (each takes a weight from `loss_weights`).
    pub fn aux_loss_names(&self) -> Vec<&'static str> {
        match self {
            AgentConfig::Mlp(_)
            | AgentConfig::Gru(_)
            | AgentConfig::PpoE2e(_)
            | AgentConfig::Oracle(_) => Vec::new(),
            AgentConfig::Hwm(c) => c.aux_loss_names(),
            AgentConfig::SingleWm(c) => c.aux_loss_names(),
            AgentConfig::SemanticMapAstar(_) => vec!["sem"],
            AgentConfig::NeuralSlam(_) => vec!["map"],
        }
    }

    /// The initial action probabilities of the agent's (low-level) policy, if set.
    pub fn action_prior(&self) -> Option<&ActionPrior> {
        match self {
            AgentConfig::Mlp(_)
            | AgentConfig::Gru(_)
            | AgentConfig::SemanticMapAstar(_)
            | AgentConfig::Oracle(_) => None,
            AgentConfig::Hwm(c) => c.action_prior.as_ref(),
            AgentConfig::PpoE2e(c) => c.action_prior.as_ref(),
            AgentConfig::SingleWm(c) => c.action_prior.as_ref(),
            AgentConfig::NeuralSlam(c) => c.action_prior.as_ref(),
        }
    }

    /// Range checks of the agent's keys; the error's key is relative to the `agent` section.
    pub fn validate(&self) -> Result<(), Invalid> {
        match self {
            AgentConfig::Mlp(c) => c.validate(),
            AgentConfig::Gru(c) => c.validate(),
            AgentConfig::Hwm(c) => c.validate(),
            AgentConfig::PpoE2e(c) => c.validate(),
            AgentConfig::SingleWm(c) => c.validate(),
            AgentConfig::SemanticMapAstar(c) => c.validate(),
            AgentConfig::NeuralSlam(c) => c.validate(),
            AgentConfig::Oracle(c) => c.validate(),
        }
    }

    /// Build the agent on `device` and hand it to `f`. With `seed`, its parameters are drawn at
    /// once from that seed alone ([`seeded`]); without, they stay lazy (burn draws each on first
    /// use), which is what an agent about to load a checkpoint, or only being checked, needs.
    pub fn build<F: WithAgent>(
        &self,
        spaces: &Spaces,
        device: &Device,
        seed: Option<u64>,
        f: F,
    ) -> Result<F::Output, BuildError> {
        let hwmrl_envs::ActionSpace::Discrete(actions) = spaces.action else {
            return Err(BuildError::NotDiscrete { agent: self.name() });
        };
        if let Some(prior) = self.action_prior().filter(|p| p.0.len() != actions) {
            return Err(BuildError::ActionPrior {
                agent: self.name(),
                expected: actions,
                got: prior.0.len(),
            });
        }
        Ok(match self {
            AgentConfig::Mlp(c) => {
                f.run(init(device, seed, || Ok(MlpAgent::new(c, spaces, device)))?)
            }
            AgentConfig::Gru(c) => {
                f.run(init(device, seed, || Ok(GruAgent::new(c, spaces, device)))?)
            }
            AgentConfig::Hwm(c) => f.run(init(device, seed, || {
                HwmAgent::new(c, spaces, device).map_err(BuildError::Hwm)
            })?),
            AgentConfig::PpoE2e(c) => f.run(init(device, seed, || {
                PpoE2eAgent::new(c, spaces, device).map_err(BuildError::PpoE2e)
            })?),
            AgentConfig::SingleWm(c) => f.run(init(device, seed, || {
                SingleWmAgent::new(c, spaces, device).map_err(BuildError::SingleWm)
            })?),
            AgentConfig::SemanticMapAstar(c) => f.run(init(device, seed, || {
                SemanticMapAgent::new(c, spaces, device).map_err(BuildError::SemanticMapAstar)
            })?),
            AgentConfig::NeuralSlam(c) => f.run(init(device, seed, || {
                NeuralSlamAgent::new(c, spaces, device).map_err(BuildError::NeuralSlam)
            })?),
            AgentConfig::Oracle(c) => f.run(init(device, seed, || {
                OracleAgent::new(c, spaces).map_err(BuildError::Oracle)
            })?),
        })
    }
}

/// Run `build`, seeded ([`seeded`]) when a seed is given.
fn init<M: Module>(
    device: &Device,
    seed: Option<u64>,
    build: impl FnOnce() -> Result<M, BuildError>,
) -> Result<M, BuildError> {
    match seed {
        Some(seed) => seeded(device, seed, build),
        None => build(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gated_agents_take_the_success_distance_from_the_env() {
        let nav = hwmrl_envs::nav::NavConfig {
            success_distance: 0.5,
            ..Default::default()
        };
        for mut agent in [
            AgentConfig::Hwm(Default::default()),
            AgentConfig::PpoE2e(Default::default()),
            AgentConfig::SingleWm(Default::default()),
        ] {
            agent.adopt_env(&nav);
            let got = match agent {
                AgentConfig::Hwm(c) => c.success_distance,
                AgentConfig::PpoE2e(c) => c.success_distance,
                AgentConfig::SingleWm(c) => c.success_distance,
                _ => unreachable!(),
            };
            assert_eq!(got, 0.5);
        }
    }
}
