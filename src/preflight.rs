//! Before anything runs: load and validate an experiment, then build what it describes — an env
//! for every curriculum stage, reset once, and the agent on the env's spaces — so that what only
//! construction finds (an obstacle count a scene cannot hold, an agent that does not fit the
//! env, a stage that changes the observations the agent was built for) is a located config
//! error like the loader's, and no command has written anything yet. `train`, `eval`, `replay`
//! and `config` all load through [`load`].

use std::path::Path;

use burn::prelude::*;
use hwmrl_agents::{Agent, Spaces, WithAgent};
use hwmrl_envs::check::Invalid;
use hwmrl_envs::ObsBatch;

use crate::config::{self, ConfigError, EnvConfig, Experiment, Loaded};
use crate::curriculum::stage_env;
use crate::env_factory::{make_env, EnvBuildError};

/// Load `path` with `sets`, validate it, and build its envs and agent once.
pub fn load(path: &Path, sets: &[String]) -> Result<Loaded<Experiment>, ConfigError> {
    let mut loaded: Loaded<Experiment> = config::load(path, sets)?;
    if let Some(nav) = loaded.config.env.nav().cloned() {
        loaded.config.agent.adopt_env(&nav);
    }
    check(&loaded.config).map_err(|e| loaded.locate(e))?;
    Ok(loaded)
}

/// Build one env of every stage and the agent; an error's key is the config key to blame.
pub fn check(exp: &Experiment) -> Result<(), Invalid> {
    let base = spaces_of(&exp.env, exp.seed).map_err(|e| e.under("env"))?;
    for i in 0..exp.curriculum.stages.len() {
        let env = stage_env(&exp.env, &exp.curriculum, i)?;
        let key = format!("curriculum.stages.{i}.env");
        let spaces = spaces_of(&env, exp.seed).map_err(|e| e.under(&key))?;
        if spaces != base {
            return Err(Invalid::new(
                key,
                "changes the observation, action or info spaces, which the agent is built for \
                 once (a stage may not change e.g. the resolution or the observation toggles)",
            ));
        }
    }
    let (params, heads) = exp
        .agent
        .build(&base, &Device::flex(), None, Inspect)
        .map_err(|e| Invalid::new(e.key(), e.to_string()))?;
    for name in exp.trainer.head_ent_coef.keys() {
        if !heads.contains(&name.as_str()) {
            return Err(Invalid::new(
                format!("trainer.head_ent_coef.{name}"),
                format!(
                    "agent `{}` has no head `{name}` (it has: {})",
                    exp.agent.name(),
                    heads.join(", ")
                ),
            ));
        }
    }
    if params > MAX_PARAMS {
        return Err(Invalid::new(
            "agent",
            format!(
                "has {:.1}M parameters, more than the {}M this CPU framework trains (with \
                 Adam's moments and the gradients, 16 bytes each): make its layers narrower \
                 or the images smaller",
                params as f64 / 1e6,
                MAX_PARAMS / 1_000_000
            ),
        ));
    }
    Ok(())
}

/// Most parameters an agent may have: 800 MB of weights, gradients and Adam moments (the
/// paper's setting, `resnet18_trunc` at 128², has a few million).
pub const MAX_PARAMS: usize = 50_000_000;

/// The spaces of one env built from `cfg` and reset once (which samples a scene and an
/// episode); the error's key is relative to the env section.
pub fn spaces_of(cfg: &EnvConfig, seed: u64) -> Result<Spaces, Invalid> {
    let mut env = make_env(cfg).map_err(|e| e.invalid())?;
    let mut obs = ObsBatch::zeros(env.observation_space(), 1);
    env.reset(Some(seed), &mut obs.row_mut(0))
        .map_err(|e| EnvBuildError::from(e).invalid())?;
    Ok(Spaces {
        obs: env.observation_space().clone(),
        action: env.action_space().clone(),
        info: env.info_space().clone(),
    })
}

/// Builds the agent (its parameters stay lazy: nothing is drawn or allocated), counts its
/// parameters and names its heads.
struct Inspect;

impl WithAgent for Inspect {
    type Output = (usize, Vec<&'static str>);
    fn run<A: Agent>(self, agent: A) -> Self::Output {
        let heads = agent.heads().iter().map(|h| h.name).collect();
        (agent.num_params(), heads)
    }
}
