//! The Agent API: what the trainer asks of any policy.
//!
//! An agent has one or more policy *heads*. Each head has its own action distribution and value
//! estimate, and may act only on some steps (a high-level head that picks a sub-goal every M
//! steps); steps where a head did not act are masked out of its loss, which is weighted by the
//! share of steps where it did, so every decision counts once. At rollout time the agent
//! samples (`act`); in the PPO update it re-evaluates stored actions (`evaluate`) and returns any
//! named auxiliary losses, which the trainer weights from the config.

use burn::prelude::*;
use hwmrl_envs::{Actions, InfoRead, ObsBatch, ObsSpace};
use rand::RngCore;

/// When an agent reads env info: while training (`observe`, `build_labels`, `evaluate`), or
/// while only acting (`observe`), as evaluation does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    Training,
    Acting,
}

/// A policy head: its name (for logging) and number of discrete choices.
#[derive(Clone, Debug, PartialEq)]
pub struct HeadSpec {
    pub name: &'static str,
    pub num_actions: usize,
}

impl HeadSpec {
    /// The heads of a flat agent: one `policy` head.
    pub fn single(num_actions: usize) -> Vec<HeadSpec> {
        vec![HeadSpec {
            name: "policy",
            num_actions,
        }]
    }
}

/// How `act` chooses actions.
pub enum ActMode<'a> {
    Sample(&'a mut dyn RngCore),
    /// The most likely action (evaluation).
    Greedy,
}

/// One head's decisions for a batch of envs at one step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HeadAct {
    pub action: Vec<usize>,
    pub log_prob: Vec<f32>,
    pub value: Vec<f32>,
    /// Whether the head chose an action at this step (false: its loss ignores the step).
    pub acted: Vec<bool>,
}

/// The result of one `act` call.
pub struct Act {
    /// What the envs receive.
    pub env_actions: Actions,
    /// One entry per head, in `heads()` order.
    pub heads: Vec<HeadAct>,
    /// Per-env data the agent needs again in `evaluate` (recurrent state before this step,
    /// graph snapshots, …); a batch of `extras_space()`.
    pub extras: ObsBatch,
    /// Per-env named scalars worth logging or tracing (e.g. α, β, predicted risk).
    pub diagnostics: Vec<(String, Vec<f32>)>,
}

impl Act {
    /// The act of a flat agent: one head that acts every step, choosing from `logits`
    /// [envs, n] and valued by `value` [envs].
    pub fn single_head(
        logits: Tensor<2>,
        value: Tensor<1>,
        mode: ActMode,
        extras: ObsBatch,
    ) -> Act {
        let n = logits.dims()[1];
        let rng = match mode {
            ActMode::Sample(rng) => Some(rng),
            ActMode::Greedy => None,
        };
        let (action, log_prob) =
            crate::distribution::choose(&crate::tensor::to_vec(logits), n, rng);
        Act {
            env_actions: Actions::Discrete(action.clone()),
            heads: vec![HeadAct {
                acted: vec![true; action.len()],
                action,
                log_prob,
                value: crate::tensor::to_vec(value),
            }],
            extras,
            diagnostics: Vec::new(),
        }
    }
}

/// A minibatch for the PPO update, time-major: row `t * batch + b` is step `t` of sequence `b`.
/// Feed-forward agents get `seq_len == 1`.
pub struct TrainBatch {
    pub seq_len: usize,
    pub batch: usize,
    pub obs: ObsBatch,
    /// Env info fields (labels) of each step.
    pub info: ObsBatch,
    /// `extras_space()` rows stored at rollout time.
    pub extras: ObsBatch,
    /// `label_space()` rows built by `build_labels` after the rollout.
    pub labels: ObsBatch,
    /// Whether each step began a new episode (recurrent state resets there).
    pub episode_start: Vec<bool>,
    /// Stored actions per head.
    pub actions: Vec<Vec<usize>>,
    /// Per head, whether it acted at each row. The other rows stay out of the head's loss, so
    /// `evaluate` may skip them (any finite value will do).
    pub acted: Vec<Vec<bool>>,
}

impl TrainBatch {
    pub fn len(&self) -> usize {
        self.seq_len * self.batch
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// One head's re-evaluation of stored actions: `[rows]` tensors with gradients.
pub struct HeadEval {
    pub log_prob: Tensor<1>,
    pub entropy: Tensor<1>,
    pub value: Tensor<1>,
}

/// What `evaluate` returns.
pub struct Evaluation {
    pub heads: Vec<HeadEval>,
    /// Named auxiliary losses (scalars, shape [1]), weighted by the trainer.
    pub aux_losses: Vec<(&'static str, Tensor<1>)>,
    /// Named metrics of the auxiliary heads (accuracy, AUC, …), logged as they are.
    pub aux_metrics: Vec<(&'static str, f64)>,
}

impl Evaluation {
    /// The evaluation of an agent with one head and no auxiliary losses.
    pub fn single_head(log_prob: Tensor<1>, entropy: Tensor<1>, value: Tensor<1>) -> Self {
        Self {
            heads: vec![HeadEval {
                log_prob,
                entropy,
                value,
            }],
            aux_losses: Vec::new(),
            aux_metrics: Vec::new(),
        }
    }
}

/// Time-ordered rollout data an agent may turn into labels (e.g. "a contact within the next K
/// steps"): `[steps][envs]` rows, as the envs produced them.
pub struct RolloutView<'a> {
    pub steps: usize,
    pub envs: usize,
    pub info: &'a [ObsBatch],
    pub extras: &'a [ObsBatch],
    pub episode_start: &'a [Vec<bool>],
}

/// Per-env state kept across `act` calls (recurrent state, online graphs …).
pub trait Memory: Send {
    /// Forget env `i`'s state (a new episode begins).
    fn reset(&mut self, env: usize);
    /// The whole memory, for checkpoints (exact resumption).
    fn snapshot(&self) -> serde_json::Value;
    fn restore(&mut self, state: &serde_json::Value) -> Result<(), String>;
    /// Record a trace from now on (it costs time, so agents build it only when asked).
    fn set_tracing(&mut self, _on: bool) {}
    /// Per env, an interpretable record of the last `act` when tracing (the evaluation
    /// trace); none by default.
    fn trace(&self) -> Vec<serde_json::Value> {
        Vec::new()
    }
    /// Env `env`'s current state as the agent would draw it on the top-down map (replays):
    /// for the map agents their map, planned path and targets; nothing by default.
    fn picture(&self, _env: usize) -> serde_json::Value {
        serde_json::Value::Null
    }
}

/// An agent: a burn module plus the rollout-time logic around it.
pub trait Agent: Module + Clone + Send + Sync + core::fmt::Debug + 'static {
    type Memory: Memory;

    fn heads(&self) -> Vec<HeadSpec>;
    /// Whether PPO trains the heads (their policy, value and entropy terms). An agent whose
    /// actions come from a planner (`semantic_map_astar`) says no: its heads' steps are still
    /// stored and valued (zeros), but only its auxiliary losses train.
    fn trains_policy(&self) -> bool {
        true
    }
    /// True when `evaluate` needs whole sequences (minibatches of env sequences, BPTT).
    fn recurrent(&self) -> bool;
    /// Names of the auxiliary losses `evaluate` returns (each needs a weight in the config).
    fn aux_loss_names(&self) -> Vec<&'static str> {
        Vec::new()
    }
    fn extras_space(&self) -> ObsSpace {
        ObsSpace::default()
    }
    fn label_space(&self) -> ObsSpace {
        ObsSpace::default()
    }
    /// The env info fields the agent reads while `phase` lasts, so that the env can skip the
    /// labels nobody reads (their searches are a tenth of a navigation rollout). All of them
    /// by default.
    fn info_read(&self, _phase: Phase) -> InfoRead {
        InfoRead::All
    }

    fn new_memory(&self, num_envs: usize) -> Self::Memory;

    /// Choose actions for every env. `episode_start[i]`: env i's observation begins an episode.
    /// Runs without gradients (the trainer passes `self.valid()`).
    fn act(
        &self,
        obs: &ObsBatch,
        episode_start: &[bool],
        memory: &mut Self::Memory,
        mode: ActMode,
    ) -> Act;

    /// Values of each head for observations of the given envs, with their current memory and
    /// without advancing it (bootstrapping at the rollout's end and after truncation).
    fn values(&self, obs: &ObsBatch, envs: &[usize], memory: &Self::Memory) -> Vec<Vec<f32>>;

    /// After each env step, the env's info for the step just taken (the labels of the
    /// observation acted on), for agents that judge their own past predictions online (hwm's
    /// eq. 8). The labels may only grade predictions already made, never enter the policy's
    /// input. Nothing by default.
    fn observe(&self, _info: &ObsBatch, _memory: &mut Self::Memory) {}

    /// Labels that need the time order of the rollout; one `label_space()` batch per step.
    fn build_labels(&self, rollout: &RolloutView) -> Vec<ObsBatch> {
        let space = self.label_space();
        (0..rollout.steps)
            .map(|_| ObsBatch::zeros(&space, rollout.envs))
            .collect()
    }

    /// Re-evaluate stored actions with gradients, and compute the auxiliary losses.
    fn evaluate(&self, batch: &TrainBatch) -> Evaluation;
}
