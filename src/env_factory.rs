//! Build the vectorised env an experiment's `env` section describes.

use hwmrl_envs::cartpole::CartPole;
use hwmrl_envs::nav::{NavEnv, NavError};
use hwmrl_envs::{Env, EnvError, VecEnv, VecEnvError};

use crate::config::{EnvConfig, Invalid};

#[derive(Debug, thiserror::Error)]
pub enum EnvBuildError {
    #[error("env.nav: {0}")]
    Nav(#[from] NavError),
    #[error("env: {0}")]
    VecEnv(#[from] VecEnvError),
}

impl From<EnvError> for EnvBuildError {
    fn from(e: EnvError) -> Self {
        match e {
            EnvError::Nav(e) => EnvBuildError::Nav(e),
        }
    }
}

impl EnvBuildError {
    /// The problem as a config error: the key of the env section to blame (relative to
    /// `env`) and what is wrong, without this error's own `env.nav:` prefix.
    pub fn invalid(&self) -> Invalid {
        match self {
            EnvBuildError::Nav(e) => Invalid::new(nav_key(e), e.to_string()).under("nav"),
            EnvBuildError::VecEnv(e) => Invalid::new("", e.to_string()),
        }
    }
}

/// The `env.nav` key a navigation error is about.
fn nav_key(e: &NavError) -> String {
    match e {
        NavError::Config { key, .. } => key.clone(),
        NavError::ObstacleCountImpossible { .. } => "obstacles.count".into(),
        NavError::NoValidEpisode { .. } => "geodesic_max".into(),
        NavError::Io { .. }
        | NavError::Json { .. }
        | NavError::OverlappingWalls { .. }
        | NavError::InsideGeometry { .. }
        | NavError::UnreachableGoal { .. }
        | NavError::UnknownCategory { .. }
        | NavError::InvalidScene(_) => "scene_file".into(),
        NavError::Image { .. } => String::new(),
    }
}

/// One env as configured.
pub fn make_env(cfg: &EnvConfig) -> Result<Box<dyn Env>, EnvBuildError> {
    match cfg {
        EnvConfig::CartPole(c) => Ok(Box::new(CartPole::new(c.cartpole.mask_velocity))),
        EnvConfig::Nav(c) => Ok(Box::new(NavEnv::new(&c.nav)?)),
    }
}

/// `num_envs` copies on `threads` worker threads (not yet reset).
pub fn make_vec_env(cfg: &EnvConfig) -> Result<VecEnv, EnvBuildError> {
    let envs = (0..cfg.num_envs())
        .map(|_| make_env(cfg))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(VecEnv::new(envs, cfg.threads())?)
}
