//! A recurrent actor-critic: observation embedding → GRU → policy and value heads.
//!
//! The GRU is stepped by hand (not `burn::nn::Gru`) because the hidden state must be reset
//! inside a sequence wherever an episode starts, exactly as it was during the rollout.

use crate::activation::Nonlinearity;
use crate::dense::dense_layer;
use crate::gru_gates::gru_gates;
use burn::nn::Linear;
use burn::prelude::*;
use hwmrl_envs::{DType, FieldSpec, ObsBatch, ObsSpace};
use serde::{Deserialize, Serialize};

use crate::agent::{Act, ActMode, Agent, Evaluation, HeadSpec, Memory, TrainBatch};
use crate::distribution::log_prob_entropy;
use crate::init::{linear, HIDDEN_GAIN, POLICY_GAIN, VALUE_GAIN};
use crate::mlp::{check_layers, Activation, Mlp, MAX_WIDTH};
use crate::spaces::Spaces;
use crate::tensor::{concat_f32_fields, device_of, field_tensor, mask_tensor, to_vec};
use hwmrl_envs::check::{within, Invalid};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GruConfig {
    /// Width of a linear embedding of the observation before the GRU (0: none, as SB3).
    pub embed: usize,
    pub hidden: usize,
    /// Hidden layers of the policy and value MLPs after the GRU.
    pub head_hidden: Vec<usize>,
    pub activation: Activation,
    /// Give the critic its own GRU (SB3's `enable_critic_lstm`).
    pub critic_gru: bool,
}

impl Default for GruConfig {
    fn default() -> Self {
        Self {
            embed: 0,
            hidden: 64,
            head_hidden: vec![64],
            activation: Activation::Relu,
            critic_gru: true,
        }
    }
}

impl GruConfig {
    /// Range checks; keys relative to the `agent` section.
    pub fn validate(&self) -> Result<(), Invalid> {
        within("embed", self.embed, 0, MAX_WIDTH)?;
        within("hidden", self.hidden, 1, MAX_WIDTH)?;
        check_layers("head_hidden", &self.head_hidden)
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
        self.step(self.project(x), h)
    }

    /// The input's share of the gates, x·W_i + b_i: for a whole sequence at once.
    fn project(&self, x: Tensor<2>) -> Tensor<2> {
        dense_layer(&self.input, x, Nonlinearity::Identity)
    }

    /// One step from the input's projection `gi`.
    fn step(&self, gi: Tensor<2>, h: Tensor<2>) -> Tensor<2> {
        let gh = dense_layer(&self.hidden, h.clone(), Nonlinearity::Identity);
        gru_gates(gi, gh, h)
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
        let gi = self.project(x);
        let mut h = h0;
        let mut outs = Vec::with_capacity(seq_len);
        for t in 0..seq_len {
            let step_starts = &starts[t * batch..(t + 1) * batch];
            // Zeroing by a mask of ones would change nothing: only steps with a start pay for it.
            if t > 0 && step_starts.contains(&true) {
                let keep = mask_tensor(step_starts, &device).neg() + 1.0;
                h = h * keep.unsqueeze_dim::<2>(1);
            }
            h = self.step(gi.clone().narrow(0, t * batch, batch), h);
            outs.push(h.clone());
        }
        Tensor::cat(outs, 0)
    }
}

/// Observation → (embedding) → GRU → MLP head.
#[derive(Module, Debug)]
pub struct GruTower {
    embed: Option<Linear>,
    cell: GruCell,
    head: Mlp,
    #[module(skip)]
    activation: Activation,
}

impl GruTower {
    fn new(cfg: &GruConfig, d_in: usize, d_out: usize, out_gain: f64, device: &Device) -> Self {
        let embed = (cfg.embed > 0).then(|| linear(d_in, cfg.embed, HIDDEN_GAIN, device));
        let d = if cfg.embed > 0 { cfg.embed } else { d_in };
        Self {
            embed,
            cell: GruCell::new(d, cfg.hidden, device),
            head: Mlp::new(
                cfg.hidden,
                &cfg.head_hidden,
                d_out,
                out_gain,
                cfg.activation,
                device,
            ),
            activation: cfg.activation,
        }
    }

    fn features(&self, x: Tensor<2>) -> Tensor<2> {
        match &self.embed {
            Some(e) => dense_layer(e, x, self.activation.into()),
            None => x,
        }
    }
}

#[derive(Module, Debug)]
pub struct GruAgent {
    actor: GruTower,
    critic: Option<GruTower>,
    value_head: Option<Linear>,
    #[module(skip)]
    num_actions: usize,
    #[module(skip)]
    hidden: usize,
}

/// Per-env GRU states on the CPU, `[envs, size]` row-major: the memory of the recurrent agents
/// (`gru`: actor, then critic when it has its own GRU; `ppo_e2e`: the encoder's GRU).
#[derive(Clone, Debug, PartialEq)]
pub struct Hidden {
    pub values: Vec<f32>,
    pub size: usize,
}

impl Hidden {
    pub fn zeros(envs: usize, size: usize) -> Self {
        Self {
            values: vec![0.0; envs * size],
            size,
        }
    }

    /// The rows of the given envs as a `[envs.len(), size]` tensor.
    pub fn rows(&self, envs: &[usize], device: &Device) -> Tensor<2> {
        let s = self.size;
        let rows: Vec<f32> = envs
            .iter()
            .flat_map(|&e| self.values[e * s..(e + 1) * s].iter().copied())
            .collect();
        Tensor::from_data(TensorData::new(rows, [envs.len(), s]), device)
    }
}

impl Memory for Hidden {
    fn reset(&mut self, env: usize) {
        self.values[env * self.size..(env + 1) * self.size].fill(0.0);
    }
    fn snapshot(&self) -> serde_json::Value {
        serde_json::json!(self.values)
    }
    fn restore(&mut self, state: &serde_json::Value) -> Result<(), String> {
        let values: Vec<f32> = serde_json::from_value(state.clone()).map_err(|e| e.to_string())?;
        if values.len() != self.values.len() {
            return Err(format!(
                "hidden state of {} values, expected {}",
                values.len(),
                self.values.len()
            ));
        }
        self.values = values;
        Ok(())
    }
}

impl GruAgent {
    pub fn new(cfg: &GruConfig, spaces: &Spaces, device: &Device) -> Self {
        let n = spaces.num_actions();
        let d_in = spaces.f32_obs_len();
        let (actor, critic, value_head) = if cfg.critic_gru {
            (
                GruTower::new(cfg, d_in, n, POLICY_GAIN, device),
                Some(GruTower::new(cfg, d_in, 1, VALUE_GAIN, device)),
                None,
            )
        } else {
            (
                GruTower::new(cfg, d_in, n, POLICY_GAIN, device),
                None,
                Some(linear(cfg.hidden, 1, VALUE_GAIN, device)),
            )
        };
        Self {
            actor,
            critic,
            value_head,
            num_actions: n,
            hidden: cfg.hidden,
        }
    }

    /// Floats of recurrent state per env.
    fn state_size(&self) -> usize {
        self.hidden * if self.critic.is_some() { 2 } else { 1 }
    }

    /// One step (or a sequence, via `step`) of both towers from state `h` [rows, state_size].
    /// Returns logits, values and the new state.
    fn run(
        &self,
        obs: &ObsBatch,
        h: Tensor<2>,
        step: impl Fn(&GruCell, Tensor<2>, Tensor<2>) -> Tensor<2>,
    ) -> (Tensor<2>, Tensor<1>, Tensor<2>) {
        let x = concat_f32_fields(obs, &device_of(self));
        let ha = step(
            &self.actor.cell,
            self.actor.features(x.clone()),
            h.clone().narrow(1, 0, self.hidden),
        );
        let logits = self.actor.head.forward(ha.clone());
        match (&self.critic, &self.value_head) {
            (Some(c), _) => {
                let hc = step(
                    &c.cell,
                    c.features(x),
                    h.narrow(1, self.hidden, self.hidden),
                );
                let value = c.head.forward(hc.clone()).squeeze_dim::<1>(1);
                (logits, value, Tensor::cat(vec![ha, hc], 1))
            }
            (None, Some(v)) => {
                let value = v.forward(ha.clone()).squeeze_dim::<1>(1);
                (logits, value, ha)
            }
            (None, None) => unreachable!("a critic GRU or a value head"),
        }
    }
}

impl Agent for GruAgent {
    type Memory = Hidden;

    fn heads(&self) -> Vec<HeadSpec> {
        HeadSpec::single(self.num_actions)
    }

    fn recurrent(&self) -> bool {
        true
    }

    fn extras_space(&self) -> ObsSpace {
        ObsSpace::new(vec![FieldSpec::new("h0", &[self.state_size()], DType::F32)])
    }

    fn new_memory(&self, num_envs: usize) -> Hidden {
        Hidden::zeros(num_envs, self.state_size())
    }

    fn act(&self, obs: &ObsBatch, starts: &[bool], memory: &mut Hidden, mode: ActMode) -> Act {
        for (env, _) in starts.iter().enumerate().filter(|(_, &s)| s) {
            memory.reset(env);
        }
        let mut extras = ObsBatch::zeros(&self.extras_space(), obs.batch);
        extras.fields[0] = hwmrl_envs::Buffer::F32(memory.values.clone());
        let all: Vec<usize> = (0..obs.batch).collect();
        let (logits, value, h) = self.run(obs, memory.rows(&all, &device_of(self)), |c, x, h| {
            c.forward(x, h)
        });
        memory.values = to_vec(h);
        Act::single_head(logits, value, mode, extras)
    }

    fn values(&self, obs: &ObsBatch, envs: &[usize], memory: &Hidden) -> Vec<Vec<f32>> {
        let (_, value, _) = self.run(
            &obs.select_rows(envs),
            memory.rows(envs, &device_of(self)),
            |c, x, h| c.forward(x, h),
        );
        vec![to_vec(value)]
    }

    fn evaluate(&self, batch: &TrainBatch) -> Evaluation {
        let device = device_of(self);
        let h0 = field_tensor(&batch.extras, 0, 1.0, &device).narrow(0, 0, batch.batch);
        let (starts, t, b) = (&batch.episode_start, batch.seq_len, batch.batch);
        let (logits, value, _) = self.run(&batch.obs, h0, |c, x, h| c.sequence(x, h, starts, t, b));
        let (log_prob, entropy) = log_prob_entropy(logits, &batch.actions[0]);
        Evaluation::single_head(log_prob, entropy, value)
    }
}
