//! Agents for hwmrl, on burn.
//!
//! [`Agent`] is what the trainer asks of a policy: sample actions for a batch of envs (`act`),
//! re-evaluate stored actions with gradients (`evaluate`), and name its auxiliary losses. Agents
//! are picked by name from YAML through [`AgentConfig`].

pub mod activation;
pub mod agent;
pub mod conv;
pub mod dense;
pub mod distribution;
pub mod encoder;
pub mod gru;
pub mod gru_gates;
pub mod hwm;
pub mod init;
pub mod mapping;
pub mod mlp;
pub mod neural_slam;
pub mod oracle;
pub mod ppo_e2e;
pub mod prior;
pub mod registry;
pub mod semantic_map;
pub mod single_wm;
pub mod spaces;
pub mod stop_gate;
pub mod tensor;
pub mod tracks;

pub use agent::{
    Act, ActMode, Agent, Evaluation, HeadAct, HeadEval, HeadSpec, Memory, Phase, RolloutView,
    TrainBatch,
};
pub use registry::{AgentConfig, BuildError, WithAgent};
pub use spaces::Spaces;
