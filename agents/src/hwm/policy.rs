//! The hierarchical policy (section 3.7). High level (`high`): Q_h(v_i | H_t, g) per candidate
//! node from its GAT embedding and the goal; its value reads the encoder state and the pooled
//! graph. Low level (`low`): four actions from the encoder state, the sub-goal's relative
//! position and the local model's (detached) predictions.

use burn::prelude::*;
use hwmrl_envs::ObsBatch;

use super::agent::{f32s, HwmAgent, Step, Subgoal};
use super::config::HwmConfig;
use super::consistency::FORWARD;
use super::local_model::{LocalPrediction, LocalStep};
use super::memory::HwmMemory;
use crate::activation::sigmoid;
use crate::agent::HeadAct;
use crate::distribution::{choose, mask_action};
use crate::init::{POLICY_GAIN, VALUE_GAIN};
use crate::mlp::{Activation, Mlp};
use crate::prior::ActionPrior;
use crate::stop_gate::{gate_stop, goal_distances};
use crate::tensor::{device_of, tensor2, to_vec};

/// Distances enter the networks divided by this.
pub const DIST_SCALE: f32 = 10.0;

#[derive(Module, Debug)]
pub struct HighHead {
    q: Mlp,
    value: Mlp,
}

impl HighHead {
    pub fn new(
        d_state: usize,
        d_node: usize,
        d_goal: usize,
        hidden: usize,
        device: &Device,
    ) -> Self {
        Self {
            q: Mlp::new(
                d_node + d_goal,
                &[hidden],
                1,
                POLICY_GAIN,
                Activation::Tanh,
                device,
            ),
            value: Mlp::new(
                d_state + d_node,
                &[hidden],
                1,
                VALUE_GAIN,
                Activation::Tanh,
                device,
            ),
        }
    }

    /// Q_h `[B, N]` for node embeddings `[B, N, D]` and the goal `[B, G]`.
    pub fn q_values(&self, nodes: Tensor<3>, goal: Tensor<2>) -> Tensor<2> {
        let [b, n, d] = nodes.dims();
        let g = goal.dims()[1];
        let goal = goal.unsqueeze_dim::<3>(1).repeat_dim(1, n);
        let x = Tensor::cat(vec![nodes, goal], 2).reshape([b * n, d + g]);
        self.q.forward(x).reshape([b, n])
    }

    /// The high-level value from the state `[B, S]` and the mask-pooled nodes.
    pub fn value(&self, state: Tensor<2>, nodes: Tensor<3>, mask: Tensor<2>) -> Tensor<1> {
        let m = mask.clone().unsqueeze_dim::<3>(2);
        let count = mask.sum_dim(1).clamp_min(1.0);
        let pooled = (nodes * m).sum_dim(1).squeeze_dim::<2>(1) / count;
        self.value
            .forward(Tensor::cat(vec![state, pooled], 1))
            .squeeze_dim::<1>(1)
    }
}

#[derive(Module, Debug)]
pub struct LowHead {
    policy: Mlp,
    value: Mlp,
}

impl LowHead {
    pub fn new(
        d_in: usize,
        hidden: usize,
        actions: usize,
        prior: Option<&ActionPrior>,
        device: &Device,
    ) -> Self {
        Self {
            policy: Mlp::new(
                d_in,
                &[hidden],
                actions,
                POLICY_GAIN,
                Activation::Tanh,
                device,
            )
            .with_prior(prior),
            value: Mlp::new(d_in, &[hidden], 1, VALUE_GAIN, Activation::Tanh, device),
        }
    }

    pub fn forward(&self, x: Tensor<2>) -> (Tensor<2>, Tensor<1>) {
        (
            self.policy.forward(x.clone()),
            self.value.forward(x).squeeze_dim::<1>(1),
        )
    }
}

/// Whether the high level picks a new sub-goal: every `high_period` steps, or when the current
/// one is no longer a candidate, is reached, or is blocked (its direction's predicted
/// feasibility, when there is a local model, is below `blocked_below`).
pub fn needs_decision(
    cfg: &HwmConfig,
    since: usize,
    candidate: bool,
    dist: f32,
    feasibility: Option<f32>,
) -> bool {
    since >= cfg.high_period
        || !candidate
        || dist < cfg.reach_radius
        || feasibility.is_some_and(|f| f < cfg.blocked_below)
}

/// `logits` `[rows, 4]` with `weight` · σ(r̂ ahead) taken from FORWARD's (`relative`: less the
/// safest probe's σ(r̂)); `risk` are the probes' logits `[rows, 8]` (direction 0 straight
/// ahead), detached: the shield steers the policy, it does not train the risk head.
pub fn shield(logits: Tensor<2>, risk: Tensor<2>, weight: f32, relative: bool) -> Tensor<2> {
    let [rows, actions] = logits.dims();
    let risk = sigmoid(risk.detach());
    let mut ahead = risk.clone().narrow(1, 0, 1);
    if relative {
        ahead = ahead - risk.min_dim(1);
    }
    let device = logits.device();
    let zeros = |n: usize| Tensor::zeros([rows, n], &device);
    let penalty = Tensor::cat(
        vec![zeros(FORWARD), ahead * weight, zeros(actions - FORWARD - 1)],
        1,
    );
    logits - penalty
}

/// Per row, 1 where σ(r̂) of the probe straight ahead (`risk`: the probes' logits `[rows, 8]`)
/// exceeds `tau`, else 0: the rows whose FORWARD the risk block masks.
pub fn forward_blocked(risk: &Tensor<2>, tau: f32) -> Vec<f32> {
    let ahead = to_vec(risk.clone().detach().narrow(1, 0, 1));
    // σ(x) > τ ⇔ x > logit(τ).
    let at = (tau / (1.0 - tau)).ln();
    ahead.iter().map(|&x| f32::from(u8::from(x > at))).collect()
}

/// The risk block's mask under `patience`: `risky` (per env, 1 where σ(r̂) ahead exceeds the
/// block's threshold) with each env's count of risky steps in a row moved on, and 0 wherever
/// that count has passed `patience` (`None`: never).
pub fn patient_block<'a>(
    risky: &[f32],
    blocked_for: impl IntoIterator<Item = &'a mut usize>,
    patience: Option<usize>,
) -> Vec<f32> {
    risky
        .iter()
        .zip(blocked_for)
        .map(|(&r, count)| {
            let risky = r > 0.5;
            *count = if risky { *count + 1 } else { 0 };
            let waits = risky && patience.is_none_or(|p| *count <= p);
            f32::from(u8::from(waits))
        })
        .collect()
}

/// `logits` `[rows, 4]` with FORWARD masked in the rows where `blocked` is 1.
pub fn block_forward(logits: Tensor<2>, blocked: &[f32]) -> Tensor<2> {
    mask_action(logits, FORWARD, |row| blocked[row] > 0.5)
}

/// The low level at act time and in the update.
impl HwmAgent {
    /// The low level's input: state, sub-goal (dist, cos, sin; raw), the detached local outputs
    /// and, with `low_reads_local_state`, the local model's state.
    fn low_input(
        &self,
        state: Tensor<2>,
        subgoal: Tensor<2>,
        local: Option<&LocalPrediction>,
    ) -> Tensor<2> {
        let dist = subgoal.clone().narrow(1, 0, 1) / DIST_SCALE;
        let mut parts = vec![state, dist, subgoal.narrow(1, 1, 2)];
        if let Some(p) = local {
            parts.push(sigmoid(p.feasibility.clone().detach()));
            parts.push(sigmoid(p.risk.clone().detach()));
            if self.cfg.low_reads_local_state {
                parts.push(p.state.clone());
            }
        }
        Tensor::cat(parts, 1)
    }

    /// The low level's logits (with the risk shield, the risk block's FORWARD mask `blocked`
    /// (empty without it) and the STOP gate, which reads the goal distance of each row of
    /// `obs`) and value.
    pub(super) fn low_forward(
        &self,
        state: Tensor<2>,
        subgoal: Tensor<2>,
        local: Option<&LocalPrediction>,
        obs: &ObsBatch,
        blocked: &[f32],
    ) -> (Tensor<2>, Tensor<1>) {
        let cfg = &self.cfg;
        let (mut logits, value) = self.low.forward(self.low_input(state, subgoal, local));
        if let Some(p) = local.filter(|_| cfg.risk_shield > 0.0) {
            logits = shield(
                logits,
                p.risk.clone(),
                cfg.risk_shield,
                cfg.risk_shield_relative,
            );
        }
        if !blocked.is_empty() {
            logits = block_forward(logits, blocked);
        }
        if cfg.stop_gate {
            let goal_dist = goal_distances(obs, self.encoder.fields().goal);
            logits = gate_stop(logits, &goal_dist, cfg.success_distance);
        }
        (logits, value)
    }

    /// The goal observation per env: (distance, bearing).
    pub(super) fn goal_of(&self, obs: &ObsBatch) -> Vec<(f32, f32)> {
        let (goal, dg) = (f32s(obs, self.encoder.fields().goal), self.layout.d_goal);
        (0..obs.batch)
            .map(|e| {
                let (d, c, s) = (goal[e * dg], goal[e * dg + 1], goal[e * dg + 2]);
                (d, s.atan2(c))
            })
            .collect()
    }

    /// The risk block's FORWARD mask per env under `risk_patience`, moving on each env's
    /// count of blocked steps; stored in `extras` for the low level and the update.
    pub(super) fn forward_mask(
        &self,
        local: Option<&LocalStep>,
        memory: &mut HwmMemory,
        extras: &mut ObsBatch,
    ) {
        let (Some(tau), Some(l)) = (self.cfg.risk_block, local) else {
            return;
        };
        let risky = forward_blocked(&l.prediction.risk, tau);
        let counts = memory.envs.iter_mut().map(|e| &mut e.blocked_for);
        let blocked = patient_block(&risky, counts, self.cfg.risk_patience);
        self.put(extras, "forward_blocked", blocked);
    }

    /// The risk block's mask as [`Self::forward_mask`] stored it (empty without the block).
    pub(super) fn stored_block(&self, extras: &ObsBatch) -> Vec<f32> {
        match self.cfg.risk_block {
            Some(_) => f32s(extras, self.extra("forward_blocked")),
            None => Vec::new(),
        }
    }

    /// The low level: its action toward each env's sub-goal, from the state, the local
    /// model's outputs and the risk block's mask ([`Self::forward_mask`], in `extras`); stores
    /// the sub-goal for the update.
    pub(super) fn low_step(
        &self,
        step: &Step,
        subgoals: &[Subgoal],
        obs: &ObsBatch,
        local: Option<&LocalStep>,
        extras: &mut ObsBatch,
        rng: Option<&mut dyn rand::RngCore>,
    ) -> HeadAct {
        let rows = subgoals.len();
        let sub: Vec<f32> = subgoals
            .iter()
            .flat_map(|s| [s.dist, s.bearing.cos(), s.bearing.sin()])
            .collect();
        self.put(extras, "subgoal", sub.clone());
        let prediction = local.map(|l| &l.prediction);
        let blocked = self.stored_block(extras);
        let (logits, value) = self.low_forward(
            step.h.clone(),
            tensor2(sub, rows, 3, &device_of(self)),
            prediction,
            obs,
            &blocked,
        );
        let (action, log_prob) = choose(&to_vec(logits), self.layout.num_actions, rng);
        HeadAct {
            acted: vec![true; rows],
            action,
            log_prob,
            value: to_vec(value),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::distribution::MASKED;

    #[test]
    fn the_shield_lowers_only_forward_by_the_weighted_risk_ahead() {
        let device = Device::flex();
        let logits = tensor2(vec![0.5, 1.0, -1.0, 2.0, 0.0, 0.0, 0.0, 0.0], 2, 4, &device);
        let mut risk = vec![-3.0; 16];
        risk[0] = 0.0; // σ = 0.5 ahead in row 0
        risk[8] = 2.0; // row 1
        risk[9] = 10.0; // a side probe: ignored
        let out = to_vec(shield(logits, tensor2(risk, 2, 8, &device), 4.0, false));
        let s2 = 1.0 / (1.0 + (-2.0f32).exp());
        let want = [0.5, -1.0, -1.0, 2.0, 0.0, -4.0 * s2, 0.0, 0.0];
        for (o, w) in out.iter().zip(want) {
            assert!((o - w).abs() < 1e-5, "{out:?}");
        }
    }

    #[test]
    fn the_relative_shield_weighs_the_risk_ahead_against_the_safest_probe() {
        let device = Device::flex();
        let logits = Tensor::zeros([2, 4], &device);
        // Row 0: riskier ahead (σ = 0.5) than to the side (σ(−2)); row 1: as risky everywhere.
        let mut risk = vec![-2.0; 8];
        risk[0] = 0.0;
        risk.extend([3.0; 8]);
        let out = to_vec(shield(logits, tensor2(risk, 2, 8, &device), 2.0, true));
        let s = |x: f32| 1.0 / (1.0 + (-x).exp());
        let want = [0.0, -2.0 * (0.5 - s(-2.0)), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        for (o, w) in out.iter().zip(want) {
            assert!((o - w).abs() < 1e-5, "{out:?}");
        }
    }

    #[test]
    fn the_risk_block_masks_forward_where_the_risk_ahead_exceeds_its_threshold() {
        let device = Device::flex();
        // σ ahead: 0.5 (row 0), σ(2) ≈ 0.88 (row 1), σ(3) ≈ 0.95 (row 2); side probes ignored.
        let mut risk = vec![10.0; 24];
        for (row, x) in [0.0, 2.0, 3.0].into_iter().enumerate() {
            risk[row * 8] = x;
        }
        let blocked = forward_blocked(&tensor2(risk, 3, 8, &device), 0.9);
        assert_eq!(blocked, [0.0, 0.0, 1.0]);
        let logits = Tensor::zeros([3, 4], &device);
        let out = to_vec(block_forward(logits, &blocked));
        let mut want = [0.0; 12];
        want[2 * 4 + FORWARD] = MASKED;
        assert_eq!(out, want);
    }

    #[test]
    fn patience_lifts_the_block_until_the_risk_ahead_falls() {
        // One env, risky for 5 steps, then clear, then risky again; patience 2.
        let risky = [1.0, 1.0, 1.0, 1.0, 1.0, 0.0, 1.0];
        let mut count = [0];
        let masks: Vec<f32> = risky
            .iter()
            .flat_map(|&r| patient_block(&[r], &mut count, Some(2)))
            .collect();
        assert_eq!(masks, [1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        // Without patience the block holds as long as the risk.
        let mut count = [0, 7];
        assert_eq!(patient_block(&[1.0, 0.0], &mut count, None), [1.0, 0.0]);
        assert_eq!(count, [1, 0]);
    }

    #[test]
    fn decides_on_period_reach_block_or_loss() {
        let cfg = HwmConfig::default();
        assert!(!needs_decision(&cfg, 1, true, 3.0, Some(0.9)));
        assert!(!needs_decision(&cfg, 1, true, 3.0, None));
        assert!(needs_decision(&cfg, cfg.high_period, true, 3.0, None));
        assert!(needs_decision(&cfg, 1, false, 3.0, None));
        assert!(needs_decision(&cfg, 1, true, 0.1, None));
        assert!(needs_decision(&cfg, 1, true, 3.0, Some(0.05)));
    }
}
