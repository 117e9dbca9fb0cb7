//! Agents by name, so a YAML file swaps one for another with one line (`agent.name`).

use burn::prelude::*;
use serde::{Deserialize, Serialize};

use crate::agent::Agent;
use crate::gru::{GruAgent, GruConfig};
use crate::hwm::{HwmAgent, HwmConfig};
use crate::mlp::{MlpAgent, MlpConfig};
use crate::ppo_e2e::{PpoE2eAgent, PpoE2eConfig};
use crate::spaces::Spaces;

/// The `agent:` section of a config: `name` picks the agent, the other keys configure it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "name", rename_all = "snake_case", deny_unknown_fields)]
pub enum AgentConfig {
    Mlp(MlpConfig),
    Gru(GruConfig),
    Hwm(HwmConfig),
    PpoE2e(PpoE2eConfig),
}

impl Default for AgentConfig {
    fn default() -> Self {
        AgentConfig::Mlp(MlpConfig::default())
    }
}

#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    #[error("agent `{agent}` does not fit this env: {reason}")]
    Incompatible { agent: &'static str, reason: String },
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
        }
    }

    /// The auxiliary losses the agent computes (each takes a weight from `loss_weights`).
    pub fn aux_loss_names(&self) -> Vec<&'static str> {
        match self {
            AgentConfig::Mlp(_) | AgentConfig::Gru(_) | AgentConfig::PpoE2e(_) => Vec::new(),
            AgentConfig::Hwm(c) => c.aux_loss_names(),
        }
    }

    /// Build the agent on `device` and hand it to `f`.
    pub fn build<F: WithAgent>(
        &self,
        spaces: &Spaces,
        device: &Device,
        f: F,
    ) -> Result<F::Output, BuildError> {
        if !matches!(spaces.action, hwmrl_envs::ActionSpace::Discrete(_)) {
            return Err(BuildError::Incompatible {
                agent: self.name(),
                reason: "it needs a discrete action space".into(),
            });
        }
        Ok(match self {
            AgentConfig::Mlp(c) => f.run(MlpAgent::new(c, spaces, device)),
            AgentConfig::Gru(c) => f.run(GruAgent::new(c, spaces, device)),
            AgentConfig::Hwm(c) => {
                f.run(
                    HwmAgent::new(c, spaces, device).map_err(|e| BuildError::Incompatible {
                        agent: "hwm",
                        reason: e.to_string(),
                    })?,
                )
            }
            AgentConfig::PpoE2e(c) => f.run(PpoE2eAgent::new(c, spaces, device).map_err(|e| {
                BuildError::Incompatible {
                    agent: "ppo_e2e",
                    reason: e.to_string(),
                }
            })?),
        })
    }
}
