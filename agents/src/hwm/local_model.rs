//! The local dynamic world model (eq. 6): a GRU over the last L+1 latents z_{t−L:t}, each with
//! the action that led to it (the `prev_action` observation), predicting
//! - ĥ_{t+1:t+K}: the encoder's next K latents (targets are stop-gradient, built in
//!   `build_labels` from the stored latents);
//! - q̂_t(d), r̂_t(d): feasibility and risk *per direction*. The heads are conditioned on the
//!   direction through its (cos, sin) in the robot frame, for the 8 fixed directions of the
//!   `reach` label (index 0 straight ahead, counter-clockwise); a candidate node is scored with
//!   its nearest direction. q̂(d) is supervised by `reach[d]` for all 8; r̂(d) by the eq. 4 risk
//!   label at the direction of the active sub-goal, the way the robot then actually headed.

use burn::nn::Linear;
use burn::prelude::*;
use burn::tensor::activation::relu;

use super::directions::{self, NUM_DIRECTIONS};
use crate::gru::GruCell;
use crate::init::{linear, HIDDEN_GAIN};

#[derive(Module, Debug)]
pub struct LocalModel {
    cell: GruCell,
    latent: Linear,
    dir_hidden: Linear,
    /// Two logits per direction: feasibility, risk.
    dir_out: Linear,
    #[module(skip)]
    horizon: usize,
}

/// The local model's outputs for `rows` steps.
pub struct LocalPrediction {
    /// ĥ_{t+1:t+K}: `[rows, K * d_latent]`.
    pub latents: Tensor<2>,
    /// Logits of q̂ and r̂: `[rows, 8]` each.
    pub feasibility: Tensor<2>,
    pub risk: Tensor<2>,
}

impl LocalModel {
    /// `d_in`: width of one history step (latent + one-hot action).
    pub fn new(
        d_in: usize,
        d_latent: usize,
        hidden: usize,
        horizon: usize,
        device: &Device,
    ) -> Self {
        Self {
            cell: GruCell::new(d_in, hidden, device),
            latent: linear(hidden, horizon * d_latent, 1.0, device),
            dir_hidden: linear(hidden + 2, hidden, HIDDEN_GAIN, device),
            dir_out: linear(hidden, 2, 1.0, device),
            horizon,
        }
    }

    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// `steps`: the history, oldest first, each `[rows, d_in]` (the current step last).
    pub fn forward(&self, steps: Vec<Tensor<2>>) -> LocalPrediction {
        let rows = steps[0].dims()[0];
        let device = steps[0].device();
        let mut h = Tensor::zeros([rows, self.cell.size()], &device);
        for x in steps {
            h = self.cell.forward(x, h);
        }
        let dirs: Vec<f32> = (0..NUM_DIRECTIONS)
            .flat_map(|k| [directions::angle(k).cos(), directions::angle(k).sin()])
            .collect();
        let dirs = Tensor::<2>::from_data(TensorData::new(dirs, [NUM_DIRECTIONS, 2]), &device);
        // Every (row, direction) pair: [rows * 8, hidden + 2].
        let hs = h
            .clone()
            .unsqueeze_dim::<3>(1)
            .repeat_dim(1, NUM_DIRECTIONS);
        let ds = dirs.unsqueeze::<3>().repeat_dim(0, rows);
        let pair =
            Tensor::cat(vec![hs, ds], 2).reshape([rows * NUM_DIRECTIONS, self.cell.size() + 2]);
        let out = self
            .dir_out
            .forward(relu(self.dir_hidden.forward(pair)))
            .reshape([rows, NUM_DIRECTIONS, 2]);
        LocalPrediction {
            latents: self.latent.forward(h),
            feasibility: out.clone().narrow(2, 0, 1).reshape([rows, NUM_DIRECTIONS]),
            risk: out.narrow(2, 1, 1).reshape([rows, NUM_DIRECTIONS]),
        }
    }
}
