//! Build the vectorised env an experiment's `env` section describes.

use hwmrl_envs::cartpole::CartPole;
use hwmrl_envs::nav::{NavEnv, NavError};
use hwmrl_envs::{Env, VecEnv, VecEnvError};

use crate::config::EnvConfig;

#[derive(Debug, thiserror::Error)]
pub enum EnvBuildError {
    #[error("env.id: unknown env `{0}`")]
    Unknown(String),
    #[error("env.nav: {0}")]
    Nav(#[from] NavError),
    #[error("env: {0}")]
    VecEnv(#[from] VecEnvError),
}

/// One env as configured.
pub fn make_env(cfg: &EnvConfig) -> Result<Box<dyn Env>, EnvBuildError> {
    match cfg.id.as_str() {
        "CartPole-v1" => Ok(Box::new(CartPole::new(
            cfg.cartpole.clone().unwrap_or_default().mask_velocity,
        ))),
        "nav" => {
            let nav = NavEnv::new(&cfg.nav.clone().unwrap_or_default())?;
            Ok(Box::new(nav))
        }
        other => Err(EnvBuildError::Unknown(other.to_string())),
    }
}

/// `num_envs` copies on `threads` worker threads (not yet reset).
pub fn make_vec_env(cfg: &EnvConfig) -> Result<VecEnv, EnvBuildError> {
    let envs = (0..cfg.num_envs)
        .map(|_| make_env(cfg))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(VecEnv::new(envs, cfg.threads)?)
}
