//! Layer construction with PPO's usual initialisation: orthogonal weights with a gain chosen by
//! the layer's role (√2 hidden, 0.01 policy head, 1.0 value head) and zero biases.

use burn::module::Param;
use burn::nn::{Initializer, Linear};
use burn::prelude::*;

pub const HIDDEN_GAIN: f64 = std::f64::consts::SQRT_2;
pub const POLICY_GAIN: f64 = 0.01;
pub const VALUE_GAIN: f64 = 1.0;

pub fn linear(d_in: usize, d_out: usize, gain: f64, device: &Device) -> Linear {
    let weight = Initializer::Orthogonal { gain }.init([d_in, d_out], device);
    Linear {
        weight,
        bias: Some(Param::from_tensor(Tensor::zeros([d_out], device))),
    }
}
