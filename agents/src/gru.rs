//! A recurrent actor-critic: observation embedding → GRU → policy and value heads.
//!
//! The GRU is stepped by hand (not `burn::nn::Gru`) because the hidden state must be reset
//! inside a sequence wherever an episode starts, exactly as it was during the rollout.

use crate::activation::{sigmoid, tanh};
use burn::nn::Linear;
use burn::prelude::*;
use hwmrl_envs::{Actions, DType, FieldSpec, ObsBatch, ObsSpace};
use serde::{Deserialize, Serialize};

use crate::agent::{
    Act, ActMode, Agent, Evaluation, HeadAct, HeadEval, HeadSpec, Memory, TrainBatch,
};
use crate::distribution::{choose, log_prob_entropy};
use crate::init::{linear, HIDDEN_GAIN, POLICY_GAIN, VALUE_GAIN};
use crate::spaces::Spaces;
use crate::tensor::{concat_f32_fields, device_of, field_tensor, mask_tensor, to_vec, to_vec2};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GruConfig {
    pub embed: usize,
    pub hidden: usize,
}

impl Default for GruConfig {
    fn default() -> Self {
        Self {
            embed: 64,
            hidden: 64,
        }
    }
}

/// One GRU step with PyTorch's gate equations.
#[derive(Module, Debug)]
pub struct GruCell {
    input: Linear,
    hidden: Linear,
    #[module(skip)]
    size: usize,
}

impl GruCell {
    pub fn new(d_in: usize, size: usize, device: &Device) -> Self {
        Self {
            input: linear(d_in, 3 * size, 1.0, device),
            hidden: linear(size, 3 * size, 1.0, device),
            size,
        }
    }

    pub fn size(&self) -> usize {
        self.size
    }

    pub fn forward(&self, x: Tensor<2>, h: Tensor<2>) -> Tensor<2> {
        let s = self.size;
        let gi = self.input.forward(x);
        let gh = self.hidden.forward(h.clone());
        let r = sigmoid(gi.clone().narrow(1, 0, s) + gh.clone().narrow(1, 0, s));
        let z = sigmoid(gi.clone().narrow(1, s, s) + gh.clone().narrow(1, s, s));
        let n = tanh(gi.narrow(1, 2 * s, s) + r * gh.narrow(1, 2 * s, s));
        (z.clone().neg() + 1.0) * n + z * h
    }

    /// Run over a time-major sequence `x` [seq_len * batch, d_in] from `h0` [batch, size],
    /// zeroing the state before every step that starts an episode (except the first, whose
    /// stored `h0` is already the state the rollout used). Returns [seq_len * batch, size].
    pub fn sequence(
        &self,
        x: Tensor<2>,
        h0: Tensor<2>,
        starts: &[bool],
        seq_len: usize,
        batch: usize,
    ) -> Tensor<2> {
        let device = x.device();
        let mut h = h0;
        let mut outs = Vec::with_capacity(seq_len);
        for t in 0..seq_len {
            if t > 0 {
                let keep = mask_tensor(&starts[t * batch..(t + 1) * batch], &device).neg() + 1.0;
                h = h * keep.unsqueeze_dim::<2>(1);
            }
            h = self.forward(x.clone().narrow(0, t * batch, batch), h);
            outs.push(h.clone());
        }
        Tensor::cat(outs, 0)
    }
}

#[derive(Module, Debug)]
pub struct GruAgent {
    embed: Linear,
    cell: GruCell,
    policy: Linear,
    value: Linear,
    #[module(skip)]
    num_actions: usize,
}

/// The hidden state of every env, on the CPU between steps.
pub struct GruMemory {
    pub hidden: Vec<f32>,
    size: usize,
}

impl Memory for GruMemory {
    fn reset(&mut self, env: usize) {
        self.hidden[env * self.size..(env + 1) * self.size].fill(0.0);
    }
    fn snapshot(&self) -> serde_json::Value {
        serde_json::json!(self.hidden)
    }
    fn restore(&mut self, state: &serde_json::Value) -> Result<(), String> {
        let hidden: Vec<f32> = serde_json::from_value(state.clone()).map_err(|e| e.to_string())?;
        if hidden.len() != self.hidden.len() {
            return Err(format!(
                "hidden state of {} values, expected {}",
                hidden.len(),
                self.hidden.len()
            ));
        }
        self.hidden = hidden;
        Ok(())
    }
}

impl GruAgent {
    pub fn new(cfg: &GruConfig, spaces: &Spaces, device: &Device) -> Self {
        let n = spaces.num_actions();
        Self {
            embed: linear(spaces.f32_obs_len(), cfg.embed, HIDDEN_GAIN, device),
            cell: GruCell::new(cfg.embed, cfg.hidden, device),
            policy: linear(cfg.hidden, n, POLICY_GAIN, device),
            value: linear(cfg.hidden, 1, VALUE_GAIN, device),
            num_actions: n,
        }
    }

    fn embed(&self, obs: &ObsBatch) -> Tensor<2> {
        tanh(self.embed.forward(concat_f32_fields(obs, &device_of(self))))
    }

    fn heads_of(&self, h: Tensor<2>) -> (Tensor<2>, Tensor<1>) {
        (
            self.policy.forward(h.clone()),
            self.value.forward(h).squeeze_dim::<1>(1),
        )
    }

    fn hidden_rows(&self, memory: &GruMemory, envs: &[usize]) -> Tensor<2> {
        let s = memory.size;
        let rows: Vec<f32> = envs
            .iter()
            .flat_map(|&e| memory.hidden[e * s..(e + 1) * s].iter().copied())
            .collect();
        Tensor::from_data(TensorData::new(rows, [envs.len(), s]), &device_of(self))
    }
}

impl Agent for GruAgent {
    type Memory = GruMemory;

    fn heads(&self) -> Vec<HeadSpec> {
        vec![HeadSpec {
            name: "policy",
            num_actions: self.num_actions,
        }]
    }

    fn recurrent(&self) -> bool {
        true
    }

    fn extras_space(&self) -> ObsSpace {
        ObsSpace::new(vec![FieldSpec::new("h0", &[self.cell.size()], DType::F32)])
    }

    fn new_memory(&self, num_envs: usize) -> GruMemory {
        GruMemory {
            hidden: vec![0.0; num_envs * self.cell.size()],
            size: self.cell.size(),
        }
    }

    fn act(&self, obs: &ObsBatch, starts: &[bool], memory: &mut GruMemory, mode: ActMode) -> Act {
        for (env, _) in starts.iter().enumerate().filter(|(_, &s)| s) {
            memory.reset(env);
        }
        let mut extras = ObsBatch::zeros(&self.extras_space(), obs.batch);
        extras.fields[0] = hwmrl_envs::Buffer::F32(memory.hidden.clone());
        let all: Vec<usize> = (0..obs.batch).collect();
        let h = self
            .cell
            .forward(self.embed(obs), self.hidden_rows(memory, &all));
        let (logits, value) = self.heads_of(h.clone());
        memory.hidden = to_vec2(h);
        let rng = match mode {
            ActMode::Sample(rng) => Some(rng),
            ActMode::Greedy => None,
        };
        let (action, log_prob) = choose(&to_vec2(logits), self.num_actions, rng);
        Act {
            env_actions: Actions::Discrete(action.clone()),
            heads: vec![HeadAct {
                acted: vec![true; action.len()],
                action,
                log_prob,
                value: to_vec(value),
            }],
            extras,
            diagnostics: Vec::new(),
        }
    }

    fn values(&self, obs: &ObsBatch, envs: &[usize], memory: &GruMemory) -> Vec<Vec<f32>> {
        let h = self.cell.forward(
            self.embed(&obs.select_rows(envs)),
            self.hidden_rows(memory, envs),
        );
        vec![to_vec(self.heads_of(h).1)]
    }

    fn evaluate(&self, batch: &TrainBatch) -> Evaluation {
        let device = device_of(self);
        let h0 = field_tensor(&batch.extras, 0, 1.0, &device).narrow(0, 0, batch.batch);
        let h = self.cell.sequence(
            self.embed(&batch.obs),
            h0,
            &batch.episode_start,
            batch.seq_len,
            batch.batch,
        );
        let (logits, value) = self.heads_of(h);
        let (log_prob, entropy) = log_prob_entropy(logits, &batch.actions[0]);
        Evaluation {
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
