//! Environments for hwmrl.
//!
//! - [`Env`]: gymnasium-style `reset` / `step` for one environment, writing observations into
//!   caller-owned rows.
//! - [`VecEnv`]: many envs stepped in parallel with automatic reset, batched
//!   structure-of-arrays buffers, and the final observation kept for truncation bootstrapping.
//! - [`cartpole::CartPole`]: CartPole-v1, identical to gymnasium 1.4.
//!
//! ```
//! use hwmrl_envs::{cartpole::CartPole, Actions, Env, VecEnv};
//! let envs: Vec<Box<dyn Env>> = (0..4).map(|_| Box::new(CartPole::default()) as Box<dyn Env>).collect();
//! let mut venv = VecEnv::new(envs, 2)?;
//! venv.reset(42)?;
//! venv.step(&Actions::Discrete(vec![0, 1, 0, 1]))?;
//! assert_eq!(venv.rewards(), &[1.0; 4]);
//! # Ok::<(), hwmrl_envs::VecEnvError>(())
//! ```

/// What the envs do for a given config. Bumped by every change that alters the episodes of some
/// config, so that results of two versions are never mixed: an experiment's result folder
/// records it, and a result or killed run of another version is redone, not counted.
/// - 1: up to 2026-12-20.
/// - 2: a yielding pedestrian (`obstacles.yield_gap` > 0) whose step would touch the robot
///   waits instead (in 1 it stepped up to contact, so most dense-scene contacts were the
///   pedestrians' and not the robot's).
pub const WORLD_VERSION: u32 = 2;

pub mod cartpole;
pub mod check;
mod env;
pub mod nav;
mod seeding;
mod space;
mod vec_env;

pub use env::{Action, Env, EnvError, InfoRead, Metric, SnapshotError, Step};
pub use seeding::{env_seed, splitmix64};
pub use space::{
    gather_rows, ActionSpace, Buffer, DType, FieldMut, FieldSpec, ObsBatch, ObsMut, ObsSpace,
};
pub use vec_env::{Actions, EpisodeRecord, VecEnv, VecEnvError, VecEnvSnapshot};
