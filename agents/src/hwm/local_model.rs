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

impl LocalPrediction {
    /// The predictions of the rows `idx`.
    pub fn rows(&self, idx: Tensor<1, Int>) -> LocalPrediction {
        LocalPrediction {
            latents: self.latents.clone().select(0, idx.clone()),
            feasibility: self.feasibility.clone().select(0, idx.clone()),
            risk: self.risk.clone().select(0, idx),
        }
    }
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
        // The hidden layer of every (row, direction) pair, W [h ‖ d] + b = W_h h + (W_d d + b):
        // the state part once per row, broadcast over the 8 directions.
        let (size, w) = (self.cell.size(), self.dir_hidden.weight.val());
        let hid = w.dims()[1];
        let per_row = h.clone().matmul(w.clone().narrow(0, 0, size));
        let mut per_dir = dirs.matmul(w.narrow(0, size, 2));
        if let Some(b) = &self.dir_hidden.bias {
            per_dir = per_dir + b.val().unsqueeze::<2>();
        }
        let pair = per_row.unsqueeze_dim::<3>(1) + per_dir.unsqueeze::<3>();
        let out = self
            .dir_out
            .forward(relu(pair).reshape([rows * NUM_DIRECTIONS, hid]))
            .reshape([rows, NUM_DIRECTIONS, 2]);
        LocalPrediction {
            latents: self.latent.forward(h),
            feasibility: out.clone().narrow(2, 0, 1).reshape([rows, NUM_DIRECTIONS]),
            risk: out.narrow(2, 1, 1).reshape([rows, NUM_DIRECTIONS]),
        }
    }
}
