//! The local dynamic world model (eq. 6): a GRU over the last L+1 latents z_{t−L:t}, each with
//! the action that led to it (the `prev_action` observation), predicting
//! - ĥ_{t+1:t+K}: the encoder's next K latents (targets are stop-gradient, built in
//!   `build_labels` from the stored latents);
//! - q̂_t(p), r̂_t(p): feasibility and risk of heading for a point p in the robot frame. The
//!   heads read the GRU state with p's (distance, cos, sin of the bearing), the distance capped
//!   at `range`, so eq. 7 scores each candidate node at its own place. They are trained on the
//!   env's target rings (`target_reach`, `target_risk`: every target, every step), and read at
//!   the nodes, and at 8 probes 1 m away at 45° steps for what needs fixed inputs (the low
//!   level, the graph's frontier filter, the blocked trigger, eq. 8's β, traces).

use burn::nn::Linear;
use burn::prelude::*;
use burn::tensor::activation::relu;
use hwmrl_envs::ObsBatch;

use super::agent::{f32s, HwmAgent, Step};
use super::directions::{self, NUM_DIRECTIONS};
use super::losses::{latent_loss, reach_loss, risk_loss, Metrics};
use crate::activation::sigmoid;
use crate::agent::TrainBatch;
use crate::gru::GruCell;
use crate::init::{linear, HIDDEN_GAIN};
use crate::tensor::{device_of, field_tensor, to_vec};

/// The probes' distance (m): the env's `reach` label's (`reach_distance`, 1 m by default), so
/// eq. 8's β compares like with like.
pub const PROBE_DISTANCE: f32 = 1.0;

#[derive(Module, Debug)]
pub struct LocalModel {
    cell: GruCell,
    latent: Linear,
    target_hidden: Linear,
    /// Two logits per target: feasibility, risk.
    target_out: Linear,
    #[module(skip)]
    horizon: usize,
    #[module(skip)]
    range: f32,
}

/// The local model's outputs for `rows` steps.
pub struct LocalPrediction {
    /// The GRU's state after the current step, which the target heads read: `[rows, hidden]`.
    pub state: Tensor<2>,
    /// ĥ_{t+1:t+K}: `[rows, K * d_latent]`.
    pub latents: Tensor<2>,
    /// Logits of q̂ and r̂ at the 8 probes: `[rows, 8]` each.
    pub feasibility: Tensor<2>,
    pub risk: Tensor<2>,
}

impl LocalPrediction {
    /// The predictions of the rows `idx`.
    pub fn rows(&self, idx: Tensor<1, Int>) -> LocalPrediction {
        let pick = |x: &Tensor<2>| x.clone().select(0, idx.clone());
        LocalPrediction {
            state: pick(&self.state),
            latents: pick(&self.latents),
            feasibility: pick(&self.feasibility),
            risk: pick(&self.risk),
        }
    }
}

/// Logits of q̂ and r̂ at some targets: `[rows, T]` each.
pub struct TargetScores {
    pub feasibility: Tensor<2>,
    pub risk: Tensor<2>,
}

impl LocalModel {
    /// `d_in`: width of one history step (latent + one-hot action); `range`: the distance (m)
    /// beyond which targets are scored as if at it.
    pub fn new(
        d_in: usize,
        d_latent: usize,
        hidden: usize,
        horizon: usize,
        range: f32,
        device: &Device,
    ) -> Self {
        Self {
            cell: GruCell::new(d_in, hidden, device),
            latent: linear(hidden, horizon * d_latent, 1.0, device),
            target_hidden: linear(hidden + 3, hidden, HIDDEN_GAIN, device),
            target_out: linear(hidden, 2, 1.0, device),
            horizon,
            range,
        }
    }

    pub fn horizon(&self) -> usize {
        self.horizon
    }

    pub fn range(&self) -> f32 {
        self.range
    }

    /// `steps`: the history, oldest first, each `[rows, d_in]` (the current step last).
    pub fn forward(&self, steps: Vec<Tensor<2>>) -> LocalPrediction {
        let rows = steps[0].dims()[0];
        let device = steps[0].device();
        let mut h = Tensor::zeros([rows, self.cell.size()], &device);
        for x in steps {
            h = self.cell.forward(x, h);
        }
        let probes = (0..NUM_DIRECTIONS).map(|k| (PROBE_DISTANCE, directions::angle(k)));
        let at_probes = self.score(h.clone(), self.places(probes, 1, &device));
        LocalPrediction {
            latents: self.latent.forward(h.clone()),
            state: h,
            feasibility: at_probes.feasibility,
            risk: at_probes.risk,
        }
    }

    /// What the heads read of points given as (distance m, bearing rad) in the robot frame,
    /// `rows` rows of them: `[rows, T, 3]`, the distance capped at `range` and scaled by it,
    /// the bearing as its cosine and sine.
    pub fn places(
        &self,
        points: impl IntoIterator<Item = (f32, f32)>,
        rows: usize,
        device: &Device,
    ) -> Tensor<3> {
        let r = self.range;
        let v: Vec<f32> = points
            .into_iter()
            .flat_map(|(d, b)| [d.min(r) / r, b.cos(), b.sin()])
            .collect();
        let t = v.len() / 3 / rows.max(1);
        Tensor::from_data(TensorData::new(v, [rows, t, 3]), device)
    }

    /// q̂ and r̂ of `state` `[rows, hidden]` at `targets` `[rows or 1, T, 3]` ([`Self::places`]).
    pub fn score(&self, state: Tensor<2>, targets: Tensor<3>) -> TargetScores {
        let [rows, size] = state.dims();
        let t = targets.dims()[1];
        // The hidden layer of every (row, target) pair, W [h ‖ p] + b = W_h h + (W_p p + b):
        // the state part once per row, broadcast over the targets.
        let w = self.target_hidden.weight.val();
        let hid = w.dims()[1];
        let per_row = state.matmul(w.clone().narrow(0, 0, size));
        let mut per_target = targets.matmul(w.narrow(0, size, 3).unsqueeze::<3>());
        if let Some(b) = &self.target_hidden.bias {
            per_target = per_target + b.val().unsqueeze::<3>();
        }
        let pair = per_row.unsqueeze_dim::<3>(1) + per_target;
        let out = self
            .target_out
            .forward(relu(pair).reshape([rows * t, hid]))
            .reshape([rows, t, 2]);
        TargetScores {
            feasibility: out.clone().narrow(2, 0, 1).reshape([rows, t]),
            risk: out.narrow(2, 1, 1).reshape([rows, t]),
        }
    }
}

/// The local model's outputs of one step; r̂, q̂ as probabilities per env and direction.
pub(super) struct LocalStep {
    pub prediction: LocalPrediction,
    pub risk: Vec<f32>,
    pub feasibility: Vec<f32>,
    pub latents: Vec<f32>,
}

/// The agent's use of its local model at act time and in the update.
impl HwmAgent {
    /// The local model over the stored window `[rows, L * d_step]` and the current step.
    pub(super) fn predict_local(
        &self,
        lm: &LocalModel,
        window: Tensor<2>,
        z: Tensor<2>,
        prev_action: Tensor<2>,
    ) -> LocalPrediction {
        let w = self.d_step();
        let mut steps: Vec<Tensor<2>> = (0..self.cfg.history)
            .map(|i| window.clone().narrow(1, i * w, w))
            .collect();
        steps.push(Tensor::cat(vec![z, prev_action], 1));
        lm.forward(steps)
    }

    /// The local model's q̂ and r̂ at the targets of the env's rings (`target_xy` of `info`).
    fn at_targets(&self, lm: &LocalModel, p: &LocalPrediction, info: &ObsBatch) -> TargetScores {
        let xy = f32s(info, self.layout.target_xy);
        let points = xy.chunks(2).map(|p| (p[0].hypot(p[1]), p[1].atan2(p[0])));
        lm.score(
            p.state.clone(),
            lm.places(points, info.batch, &device_of(self)),
        )
    }

    /// The local model's losses on a training batch: q̂ and r̂ at every target of the env's
    /// rings against their labels, and the predicted latents against the encoder's K steps on.
    pub(super) fn local_losses(
        &self,
        lm: &LocalModel,
        p: &LocalPrediction,
        batch: &TrainBatch,
        metrics: &mut Metrics,
    ) -> [(&'static str, Tensor<1>); 3] {
        let device = device_of(self);
        let (rows, dz) = (batch.len(), self.dz());
        let at = self.at_targets(lm, p, &batch.info);
        let target_reach = f32s(&batch.info, self.layout.target_reach);
        let reach = reach_loss(at.feasibility, &target_reach, metrics);
        let n = at.risk.dims()[0] * at.risk.dims()[1];
        let y = field_tensor(&batch.info, self.layout.target_risk, 1.0, &device).reshape([n]);
        let risk = risk_loss(at.risk.reshape([n]), y, Tensor::ones([n], &device), metrics);
        let lab = |name: &str, cols: usize| {
            field_tensor(&batch.labels, self.label(name), 1.0, &device).reshape([rows, cols])
        };
        let k = self.cfg.horizon;
        let latent = latent_loss(
            p.latents.clone(),
            lab("latent_target", k * dz),
            lab("latent_mask", k),
        );
        [("reach", reach), ("risk", risk), ("latent", latent)]
    }

    /// Eq. 6 on the stored windows and this step, with r̂ and q̂ per direction on the host.
    pub(super) fn local_step(&self, step: &Step, extras: &ObsBatch) -> Option<LocalStep> {
        let lm = self.local.as_ref()?;
        let device = device_of(self);
        let rows = step.z.len() / self.dz();
        let window = field_tensor(extras, self.extra("window"), 1.0, &device)
            .reshape([rows, self.cfg.history * self.d_step()]);
        let prediction = self.predict_local(lm, window, step.h.clone(), step.prev_action.clone());
        Some(LocalStep {
            risk: to_vec(sigmoid(prediction.risk.clone())),
            feasibility: to_vec(sigmoid(prediction.feasibility.clone())),
            latents: to_vec(prediction.latents.clone()),
            prediction,
        })
    }
}
