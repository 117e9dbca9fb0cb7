//! HWM, the hierarchical world-model navigation agent, in modules that mirror the paper's
//! Figure 1: encoder (crate::encoder) → global semantic world model (graph + GAT) and local
//! dynamic world model → safety aggregation → hierarchical policy, with the consistency loss.

pub mod agent;
pub mod config;
pub mod consistency;
pub mod directions;
pub mod gat;
pub mod global_model;
pub mod graph;
mod high_level;
pub mod labels;
pub mod layout;
pub mod local_model;
pub mod losses;
pub mod memory;
pub mod policy;
pub mod safety;
pub mod trace;

pub use agent::{HwmAgent, HwmError};
pub use config::HwmConfig;
pub use memory::HwmMemory;
pub use trace::{read_jsonl, write_jsonl, TraceStep};
