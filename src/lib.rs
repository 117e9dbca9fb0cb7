//! hwmrl: reinforcement learning for visual navigation among moving obstacles.
//!
//! This crate holds the trainer (PPO over the [`hwmrl_agents::Agent`] API), rollout storage,
//! the config DSL, curricula, run directories, logging and the CLI. Environments live in
//! `hwmrl-envs`, agents in `hwmrl-agents`.

pub mod adam;
pub mod bench;
pub mod checkpoint;
pub mod collapse;
pub mod compare;
pub mod config;
pub mod curriculum;
pub mod device;
pub mod distributed;
pub mod env_factory;
pub mod eval;
pub mod experiment;
pub mod gae;
pub mod grad;
pub mod logging;
pub mod ppo;
pub mod preflight;
pub mod progress;
pub mod replay;
pub mod rollout;
pub mod stats;
pub mod trainer;
pub mod validation;

pub use hwmrl_agents as agents;
pub use hwmrl_envs as envs;
