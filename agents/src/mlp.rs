//! The feed-forward actor-critic of SB3's `MlpPolicy`: separate policy and value MLPs over the
//! concatenated f32 observation fields.

use burn::nn::Linear;
use burn::prelude::*;

use crate::activation::Nonlinearity;
use crate::dense::dense_layer;
use hwmrl_envs::check::{check, within, Invalid};
use hwmrl_envs::ObsBatch;
use serde::{Deserialize, Serialize};

use crate::agent::{Act, ActMode, Agent, Evaluation, HeadSpec, Memory, TrainBatch};
use crate::distribution::log_prob_entropy;
use crate::init::{linear, HIDDEN_GAIN, POLICY_GAIN, VALUE_GAIN};
use crate::spaces::Spaces;
use crate::tensor::{concat_f32_fields, device_of, to_vec};

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    #[default]
    Tanh,
    Relu,
}

impl From<Activation> for Nonlinearity {
    fn from(a: Activation) -> Self {
        match a {
            Activation::Tanh => Nonlinearity::Tanh,
            Activation::Relu => Nonlinearity::Relu,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MlpConfig {
    /// Hidden layer sizes, the same for the policy and the value network.
    pub hidden: Vec<usize>,
    pub activation: Activation,
}

impl Default for MlpConfig {
    fn default() -> Self {
        Self {
            hidden: vec![64, 64],
            activation: Activation::Tanh,
        }
    }
}

/// Widest layer a config may ask for: wider ones would only exhaust memory.
pub const MAX_WIDTH: usize = 8192;
/// Most hidden layers in one MLP.
pub const MAX_LAYERS: usize = 16;

/// Hidden layer sizes: at most [`MAX_LAYERS`], each in `1..=MAX_WIDTH`.
pub fn check_layers(key: &str, hidden: &[usize]) -> Result<(), Invalid> {
    check(hidden.len() <= MAX_LAYERS, key, || {
        format!("at most {MAX_LAYERS} layers, got {}", hidden.len())
    })?;
    for (i, &w) in hidden.iter().enumerate() {
        within(&format!("{key}.{i}"), w, 1, MAX_WIDTH)?;
    }
    Ok(())
}

impl MlpConfig {
    /// Range checks; keys relative to the `agent` section.
    pub fn validate(&self) -> Result<(), Invalid> {
        check_layers("hidden", &self.hidden)
    }
}

/// A stack of hidden layers followed by an output layer.
#[derive(Module, Debug)]
pub struct Mlp {
    hidden: Vec<Linear>,
    out: Linear,
    #[module(skip)]
    activation: Activation,
}

impl Mlp {
    pub fn new(
        d_in: usize,
        hidden: &[usize],
        d_out: usize,
        out_gain: f64,
        activation: Activation,
        device: &Device,
    ) -> Self {
        let mut layers = Vec::new();
        let mut d = d_in;
        for &h in hidden {
            layers.push(linear(d, h, HIDDEN_GAIN, device));
            d = h;
        }
        Self {
            hidden: layers,
            out: linear(d, d_out, out_gain, device),
            activation,
        }
    }

    /// The same MLP with its output bias set from `prior` (a policy's initial action
    /// probabilities).
    pub fn with_prior(mut self, prior: Option<&crate::prior::ActionPrior>) -> Self {
        self.out = crate::prior::with_prior(self.out, prior);
        self
    }

    pub fn forward(&self, mut x: Tensor<2>) -> Tensor<2> {
        for l in &self.hidden {
            x = dense_layer(l, x, self.activation.into());
        }
        dense_layer(&self.out, x, Nonlinearity::Identity)
    }
}

#[derive(Module, Debug)]
pub struct MlpAgent {
    policy: Mlp,
    value: Mlp,
    #[module(skip)]
    num_actions: usize,
}

/// Feed-forward agents keep nothing between steps.
pub struct NoMemory;

impl Memory for NoMemory {
    fn reset(&mut self, _env: usize) {}
    fn snapshot(&self) -> serde_json::Value {
        serde_json::Value::Null
    }
    fn restore(&mut self, _state: &serde_json::Value) -> Result<(), String> {
        Ok(())
    }
}

impl MlpAgent {
    pub fn new(cfg: &MlpConfig, spaces: &Spaces, device: &Device) -> Self {
        let d_in = spaces.f32_obs_len();
        let n = spaces.num_actions();
        Self {
            policy: Mlp::new(d_in, &cfg.hidden, n, POLICY_GAIN, cfg.activation, device),
            value: Mlp::new(d_in, &cfg.hidden, 1, VALUE_GAIN, cfg.activation, device),
            num_actions: n,
        }
    }

    fn forward(&self, obs: &ObsBatch) -> (Tensor<2>, Tensor<1>) {
        let x = concat_f32_fields(obs, &device_of(self));
        (
            self.policy.forward(x.clone()),
            self.value.forward(x).squeeze_dim::<1>(1),
        )
    }
}

impl Agent for MlpAgent {
    type Memory = NoMemory;

    fn heads(&self) -> Vec<HeadSpec> {
        HeadSpec::single(self.num_actions)
    }

    fn recurrent(&self) -> bool {
        false
    }

    fn new_memory(&self, _num_envs: usize) -> NoMemory {
        NoMemory
    }

    fn act(&self, obs: &ObsBatch, _starts: &[bool], _memory: &mut NoMemory, mode: ActMode) -> Act {
        let (logits, value) = self.forward(obs);
        Act::single_head(
            logits,
            value,
            mode,
            ObsBatch::zeros(&self.extras_space(), obs.batch),
        )
    }

    fn values(&self, obs: &ObsBatch, envs: &[usize], _memory: &NoMemory) -> Vec<Vec<f32>> {
        vec![to_vec(self.forward(&obs.select_rows(envs)).1)]
    }

    fn evaluate(&self, batch: &TrainBatch) -> Evaluation {
        let (logits, value) = self.forward(&batch.obs);
        let (log_prob, entropy) = log_prob_entropy(logits, &batch.actions[0]);
        Evaluation::single_head(log_prob, entropy, value)
    }
}
