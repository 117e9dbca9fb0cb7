//! The dynamic-obstacle state e_t of eq. 1: a permutation-invariant set encoder over the env's
//! obstacle tracks (`obstacles` `[k, 5]`: x, y, vx, vy in the robot frame and the track's age
//! in seconds; an empty slot is `[0, 0, 0, 0, −1]`).
//!
//! Deep Sets: every track through the same two-layer MLP, then a masked mean and a masked max
//! over the tracks, with the share of filled slots, through one more layer. The slots come
//! nearest first, but nothing here depends on their order, and an empty slot enters nothing.
//! The pools are masked by multiplying, not by a −∞ fill: the per-track features come out of a
//! ReLU (≥ 0), so a zeroed slot never wins the max over filled ones, and a set with no track
//! pools to zeros, which stay finite.

use burn::nn::Linear;
use burn::prelude::*;
use hwmrl_envs::check::{within, Invalid};
use serde::{Deserialize, Serialize};

use crate::activation::Nonlinearity;
use crate::dense::dense_layer;
use crate::init::{linear, HIDDEN_GAIN};
use crate::mlp::MAX_WIDTH;

/// Columns of a track row, and where its age sits (the mask reads it).
pub const TRACK_LEN: usize = 5;
const AGE: usize = 4;

/// `encoder.tracks`: whether the agent reads the obstacle tracks, and the set encoder's width.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TracksConfig {
    pub enabled: bool,
    /// Width of the per-track features and of e_t.
    pub hidden: usize,
}

impl Default for TracksConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            hidden: 32,
        }
    }
}

impl TracksConfig {
    /// Range checks; keys relative to the `tracks` section.
    pub fn validate(&self) -> Result<(), Invalid> {
        within("hidden", self.hidden, 1, MAX_WIDTH)
    }
}

/// e_t = ρ([mean_i φ(o_i), max_i φ(o_i), n/k]) over the filled slots i of the `k` tracks.
#[derive(Module, Debug)]
pub struct TrackEncoder {
    track1: Linear,
    track2: Linear,
    out: Linear,
    #[module(skip)]
    slots: usize,
}

impl TrackEncoder {
    /// For `slots` tracks per row (the env's `k_nearest`).
    pub fn new(slots: usize, hidden: usize, device: &Device) -> Self {
        Self {
            track1: linear(TRACK_LEN, hidden, HIDDEN_GAIN, device),
            track2: linear(hidden, hidden, HIDDEN_GAIN, device),
            out: linear(2 * hidden + 1, hidden, HIDDEN_GAIN, device),
            slots,
        }
    }

    /// Width of e_t.
    pub fn width(&self) -> usize {
        self.out.weight.dims()[1]
    }

    /// e_t `[rows, width]` (tanh) from the tracks `[rows, k * 5]`.
    pub fn forward(&self, tracks: Tensor<2>) -> Tensor<2> {
        let (rows, k) = (tracks.dims()[0], self.slots);
        let per_track = tracks.reshape([rows * k, TRACK_LEN]);
        // Filled slots have age ≥ 0; empty ones −1.
        let filled = per_track
            .clone()
            .narrow(1, AGE, 1)
            .greater_equal_elem(0.0)
            .float();
        let phi = dense_layer(&self.track1, per_track, Nonlinearity::Relu);
        let phi = dense_layer(&self.track2, phi, Nonlinearity::Relu) * filled.clone();
        let hidden = phi.dims()[1];
        let phi = phi.reshape([rows, k, hidden]);
        let count = filled.reshape([rows, k]).sum_dim(1);
        let mean = phi.clone().sum_dim(1).reshape([rows, hidden]) / count.clone().clamp_min(1.0);
        let max = phi.max_dim(1).reshape([rows, hidden]);
        let pooled = Tensor::cat(vec![mean, max, count / k as f32], 1);
        dense_layer(&self.out, pooled, Nonlinearity::Tanh)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::init::seeded;
    use crate::tensor::to_vec;

    const K: usize = 4;
    const EMPTY: [f32; TRACK_LEN] = [0.0, 0.0, 0.0, 0.0, -1.0];

    fn encoder() -> TrackEncoder {
        let device = Device::flex();
        seeded(&device, 3, || Ok::<_, ()>(TrackEncoder::new(K, 8, &device))).unwrap()
    }

    /// Rows of `K` tracks each, flattened.
    fn encode(enc: &TrackEncoder, rows: &[[[f32; TRACK_LEN]; K]]) -> Vec<Vec<f32>> {
        let flat: Vec<f32> = rows.iter().flatten().flatten().copied().collect();
        let x = Tensor::<2>::from_data(
            TensorData::new(flat, [rows.len(), K * TRACK_LEN]),
            &Device::flex(),
        );
        let w = enc.width();
        to_vec(enc.forward(x))
            .chunks(w)
            .map(<[f32]>::to_vec)
            .collect()
    }

    fn assert_close(a: &[f32], b: &[f32]) {
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() < 1e-5, "{a:?} vs {b:?}");
        }
    }

    const A: [f32; TRACK_LEN] = [1.2, -0.4, 0.3, 0.9, 0.0];
    const B: [f32; TRACK_LEN] = [-0.5, 2.0, -1.1, 0.2, 0.25];
    const C: [f32; TRACK_LEN] = [2.5, 0.7, 0.0, -0.8, 0.5];

    #[test]
    fn the_order_of_the_tracks_does_not_matter() {
        let enc = encoder();
        let out = encode(
            &enc,
            &[
                [A, B, C, EMPTY],
                [C, A, EMPTY, B],
                [EMPTY, C, B, A],
                [A, C, B, EMPTY],
            ],
        );
        for row in &out[1..] {
            assert_close(&out[0], row);
        }
        // ... while the tracks themselves do: one track changed changes e_t.
        let other = encode(&enc, &[[A, B, [2.5, 0.7, 0.0, -0.8, 1.5], EMPTY]]);
        assert!(out[0]
            .iter()
            .zip(&other[0])
            .any(|(x, y)| (x - y).abs() > 1e-4));
    }

    #[test]
    fn empty_slots_are_ignored_and_no_track_is_finite() {
        let enc = encoder();
        // Whatever an empty slot holds besides its age −1, it enters nothing.
        let junk = [7.0, -3.0, 5.0, 9.0, -1.0];
        let out = encode(
            &enc,
            &[
                [A, B, EMPTY, EMPTY],
                [A, junk, B, junk],
                [EMPTY; K],
                [junk; K],
            ],
        );
        assert_close(&out[0], &out[1]);
        assert_close(&out[2], &out[3]);
        assert!(out[2].iter().all(|v| v.is_finite()));
        // No track differs from one track, and the count is read: two copies of A are not A.
        let one = encode(&enc, &[[A, EMPTY, EMPTY, EMPTY], [A, A, EMPTY, EMPTY]]);
        assert!(out[2]
            .iter()
            .zip(&one[0])
            .any(|(x, y)| (x - y).abs() > 1e-4));
        assert!(one[0]
            .iter()
            .zip(&one[1])
            .any(|(x, y)| (x - y).abs() > 1e-4));
    }

    #[test]
    fn gradients_reach_only_filled_slots() {
        let device = Device::flex().autodiff();
        let enc = seeded(&device, 3, || Ok::<_, ()>(TrackEncoder::new(K, 8, &device))).unwrap();
        let flat: Vec<f32> = [A, EMPTY, B, C].iter().flatten().copied().collect();
        let x = Tensor::<2>::from_data(TensorData::new(flat, [1, K * TRACK_LEN]), &device)
            .require_grad();
        let grads = enc.forward(x.clone()).sum().backward();
        let g = to_vec(x.grad(&grads).unwrap());
        assert!(
            g[TRACK_LEN..2 * TRACK_LEN].iter().all(|&v| v == 0.0),
            "{g:?}"
        );
        assert!(g[..TRACK_LEN].iter().any(|&v| v != 0.0), "{g:?}");
    }
}
