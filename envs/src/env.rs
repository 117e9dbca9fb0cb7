//! The single-environment API, modelled on gymnasium's `reset` / `step`.

use crate::nav::NavError;
use crate::space::{ActionSpace, ObsMut, ObsSpace};

/// Why an env could not start an episode.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    #[error("navigation env: {0}")]
    Nav(#[from] NavError),
}

/// Why an env could not restore a snapshot.
#[derive(Debug, thiserror::Error)]
pub enum SnapshotError {
    #[error("this env cannot restore snapshots")]
    Unsupported,
    #[error("not a snapshot of this env: {0}")]
    Decode(#[from] serde_json::Error),
}

/// An action for one env.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Action<'a> {
    Discrete(usize),
    Continuous(&'a [f32]),
}

/// What one `step` returns besides the observation and info it writes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Step {
    pub reward: f32,
    /// The episode ended in a terminal state (do not bootstrap).
    pub terminated: bool,
    /// The episode was cut short, e.g. by a time limit (bootstrap from the final observation).
    pub truncated: bool,
}

impl Step {
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// A named scalar describing a finished episode (`success`, `spl`, `collision`, …).
pub type Metric = (&'static str, f64);

/// The info fields a consumer reads. An env may leave the others at zero to save what their
/// labels cost (the navigation world's reachability searches); the info space stays the same.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum InfoRead {
    #[default]
    All,
    Only(Vec<&'static str>),
}

impl InfoRead {
    pub fn reads(&self, field: &str) -> bool {
        match self {
            InfoRead::All => true,
            InfoRead::Only(fields) => fields.contains(&field),
        }
    }
}

/// A reinforcement-learning environment.
///
/// Observations and per-step info are written into caller-owned rows (see [`ObsMut`]) so that a
/// [`crate::VecEnv`] can batch them without copies. `info_space` describes per-step labels
/// (contact, distance to obstacles, semantic image, …) that training may store beside the
/// observation; it is empty for envs without labels.
pub trait Env: Send {
    fn observation_space(&self) -> &ObsSpace;
    fn action_space(&self) -> &ActionSpace;
    fn info_space(&self) -> &ObsSpace;

    /// Start a new episode. `Some(seed)` re-seeds the env's generator (as gymnasium's
    /// `reset(seed=…)`); `None` continues the current stream. After an error the env has no
    /// episode: reset it again before stepping.
    fn reset(&mut self, seed: Option<u64>, obs: &mut ObsMut) -> Result<(), EnvError>;

    /// Advance one step. `info` is a row of `info_space`.
    fn step(&mut self, action: Action, obs: &mut ObsMut, info: &mut ObsMut) -> Step;

    /// Which info fields are read from now on (all, until this is called).
    fn select_info(&mut self, _read: &InfoRead) {}

    /// Metrics of the episode that has just ended; called before the automatic reset.
    fn episode_metrics(&self) -> Vec<Metric> {
        Vec::new()
    }

    /// The env's complete state (including its generator), for exact resumption of training;
    /// `None` when the env does not support it (a resumed run then starts fresh episodes).
    fn snapshot(&self) -> Option<serde_json::Value> {
        None
    }

    /// Restore a state returned by `snapshot`.
    fn restore(&mut self, _state: &serde_json::Value) -> Result<(), SnapshotError> {
        Err(SnapshotError::Unsupported)
    }
}
