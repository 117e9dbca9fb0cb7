//! `single_wm`, the single-level world model the paper compares against (§4.1): one recurrent
//! latent state, the encoder's GRU over all of eq. 1's X_t (image, depth, pose, previous action,
//! goal, c_t, e_t), carries both the long- and the short-term information; from that one state
//! come the auxiliary predictions `hwm` splits between its two world models (future latents
//! over K, feasibility, risk, semantics, with `hwm`'s labels and losses) and one flat
//! actor-critic over the four actions. No graph, no separate local model, no hierarchy, no eq. 7.
//!
//! It is `ppo_e2e` (the same encoder and heads, drawn identically from the same seed) plus the
//! prediction heads, so a comparison of the two isolates what the world-model losses add.

pub mod agent;
pub mod config;
pub mod predictions;

pub use agent::{SingleWmAgent, SingleWmError};
pub use config::SingleWmConfig;
pub use predictions::Predictions;
