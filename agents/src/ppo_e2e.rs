//! The end-to-end PPO baseline: the visual-spatial encoder with a flat actor-critic head and no
//! world models.

use burn::nn::Linear;
use burn::prelude::*;
use hwmrl_envs::{Buffer, DType, FieldSpec, InfoRead, ObsBatch, ObsSpace};
use serde::{Deserialize, Serialize};

use crate::agent::{Act, ActMode, Agent, Evaluation, HeadSpec, Memory, Phase, TrainBatch};
use crate::distribution::log_prob_entropy;
use crate::encoder::{Encoder, EncoderConfig, EncoderError};
use crate::gru::Hidden;
use crate::init::{linear, POLICY_GAIN, VALUE_GAIN};
use crate::prior::{with_prior, ActionPrior};
use crate::spaces::Spaces;
use crate::stop_gate::{gate_stop, goal_distances};
use crate::tensor::{device_of, field_tensor, to_vec};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoE2eConfig {
    pub encoder: EncoderConfig,
    /// Initial action probabilities (uniform when absent); see [`crate::prior`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub action_prior: Option<ActionPrior>,
    /// No STOP beyond the env's success distance ([`crate::stop_gate`]).
    pub stop_gate: bool,
    /// The env's success distance (m), from its config (`AgentConfig::adopt_env`).
    #[serde(skip)]
    pub success_distance: f32,
}

impl Default for PpoE2eConfig {
    fn default() -> Self {
        Self {
            encoder: EncoderConfig::default(),
            action_prior: None,
            stop_gate: false,
            success_distance: hwmrl_envs::nav::NavConfig::default().success_distance,
        }
    }
}

impl PpoE2eConfig {
    /// Range checks; keys relative to the `agent` section.
    pub fn validate(&self) -> Result<(), hwmrl_envs::check::Invalid> {
        self.encoder.validate().map_err(|e| e.under("encoder"))?;
        self.action_prior
            .as_ref()
            .map_or(Ok(()), |p| p.validate("action_prior"))
    }
}

#[derive(Module, Debug)]
pub struct PpoE2eAgent {
    pub encoder: Encoder,
    pub policy: Linear,
    pub value: Linear,
    #[module(skip)]
    num_actions: usize,
    /// The STOP gate's radius, when on.
    #[module(skip)]
    stop_radius: Option<f32>,
}

impl PpoE2eAgent {
    pub fn new(cfg: &PpoE2eConfig, spaces: &Spaces, device: &Device) -> Result<Self, EncoderError> {
        let encoder = Encoder::new(&cfg.encoder, &spaces.obs, device)?;
        let (d, n) = (encoder.hidden(), spaces.num_actions());
        Ok(Self {
            encoder,
            policy: with_prior(linear(d, n, POLICY_GAIN, device), cfg.action_prior.as_ref()),
            value: linear(d, 1, VALUE_GAIN, device),
            num_actions: n,
            stop_radius: cfg.stop_gate.then_some(cfg.success_distance),
        })
    }

    fn step(&self, obs: &ObsBatch, h: Tensor<2>) -> Tensor<2> {
        let device = device_of(self);
        let v = self.encoder.visual(obs, &device);
        let x = self.encoder.step_input(v, obs, &device);
        self.encoder.cell.forward(x, h)
    }

    /// The GRU states of a minibatch of sequences, with gradients: `[rows, hidden]`.
    pub fn states(&self, batch: &TrainBatch) -> Tensor<2> {
        let device = device_of(self);
        let h0 = field_tensor(&batch.extras, 0, 1.0, &device).narrow(0, 0, batch.batch);
        let v = self.encoder.visual(&batch.obs, &device);
        let x = self.encoder.step_input(v, &batch.obs, &device);
        self.encoder
            .cell
            .sequence(x, h0, &batch.episode_start, batch.seq_len, batch.batch)
    }

    /// `logits` of observations `obs` with the STOP gate, when on.
    pub fn gated(&self, logits: Tensor<2>, obs: &ObsBatch) -> Tensor<2> {
        match self.stop_radius {
            Some(r) => gate_stop(logits, &goal_distances(obs, self.encoder.fields().goal), r),
            None => logits,
        }
    }

    /// Policy logits and value of states `h`.
    pub fn heads_of(&self, h: Tensor<2>) -> (Tensor<2>, Tensor<1>) {
        (
            self.policy.forward(h.clone()),
            self.value.forward(h).squeeze_dim::<1>(1),
        )
    }
}

impl Agent for PpoE2eAgent {
    type Memory = Hidden;

    fn heads(&self) -> Vec<HeadSpec> {
        HeadSpec::single(self.num_actions)
    }

    fn recurrent(&self) -> bool {
        true
    }

    /// No auxiliary loss: no label.
    fn info_read(&self, _: Phase) -> InfoRead {
        InfoRead::Only(vec![])
    }

    fn extras_space(&self) -> ObsSpace {
        ObsSpace::new(vec![FieldSpec::new(
            "h0",
            &[self.encoder.hidden()],
            DType::F32,
        )])
    }

    fn new_memory(&self, num_envs: usize) -> Hidden {
        Hidden::zeros(num_envs, self.encoder.hidden())
    }

    fn act(&self, obs: &ObsBatch, starts: &[bool], memory: &mut Hidden, mode: ActMode) -> Act {
        for (env, _) in starts.iter().enumerate().filter(|(_, &s)| s) {
            memory.reset(env);
        }
        let mut extras = ObsBatch::zeros(&self.extras_space(), obs.batch);
        extras.fields[0] = Buffer::F32(memory.values.clone());
        let all: Vec<usize> = (0..obs.batch).collect();
        let h = self.step(obs, memory.rows(&all, &device_of(self)));
        let (logits, value) = self.heads_of(h.clone());
        let logits = self.gated(logits, obs);
        memory.values = to_vec(h);
        Act::single_head(logits, value, mode, extras)
    }

    fn values(&self, obs: &ObsBatch, envs: &[usize], memory: &Hidden) -> Vec<Vec<f32>> {
        let h = self.step(&obs.select_rows(envs), memory.rows(envs, &device_of(self)));
        vec![to_vec(self.heads_of(h).1)]
    }

    fn evaluate(&self, batch: &TrainBatch) -> Evaluation {
        let (logits, value) = self.heads_of(self.states(batch));
        let logits = self.gated(logits, &batch.obs);
        let (log_prob, entropy) = log_prob_entropy(logits, &batch.actions[0]);
        Evaluation::single_head(log_prob, entropy, value)
    }
}
