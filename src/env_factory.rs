//! Build the vectorised env an experiment's `env` section describes.

use hwmrl_envs::cartpole::CartPole;
use hwmrl_envs::nav::NavEnv;
use hwmrl_envs::{Env, VecEnv};

use crate::config::EnvConfig;

#[derive(Debug, thiserror::Error)]
pub enum EnvBuildError {
    #[error("env.nav: {0}")]
    Nav(String),
}

impl EnvBuildError {
    /// The key of the env section to blame.
    pub fn key(&self) -> &'static str {
        match self {
            EnvBuildError::Nav(_) => "nav",
        }
    }
}

/// One env as configured.
pub fn make_env(cfg: &EnvConfig) -> Result<Box<dyn Env>, EnvBuildError> {
    match cfg {
        EnvConfig::CartPole(c) => Ok(Box::new(CartPole::new(c.cartpole.mask_velocity))),
        EnvConfig::Nav(c) => {
            let nav = NavEnv::new(&c.nav).map_err(|e| EnvBuildError::Nav(e.to_string()))?;
            Ok(Box::new(nav))
        }
    }
}

/// `num_envs` copies on `threads` worker threads (not yet reset).
pub fn make_vec_env(cfg: &EnvConfig) -> Result<VecEnv, EnvBuildError> {
    let envs = (0..cfg.num_envs())
        .map(|_| make_env(cfg))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(VecEnv::new(envs, cfg.threads()))
}
