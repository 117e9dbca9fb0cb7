//! Safety aggregation (eq. 7) and the adaptive weights of eq. 8.
//!
//! S(v_i) = Q_h(v_i | H_t, g) − α_t r̂_t(v_i) + β_t q̂_t(v_i), with the local model's heads read
//! at node i's own place ([`super::local_model::LocalModel::score`]), is the high-level head's
//! logit. r̂ and q̂ enter as probabilities and are detached: the high-level PPO loss trains
//! Q_h, the local model is trained by its own losses.
//!
//! Eq. 8 has two variants (`adapt` in the config); α, β are per env, clamped to their ranges
//! and reset at episode start.
//!
//! `errors`, the paper's equation: α from the risk prediction's error and β from the
//! feasibility prediction's error, each with its own rate,
//!   α_{t+1} = clamp(α_t + η_α |r̂_{t−K} − y^r_{t−K}|),   β_{t+1} = clamp(β_t + η_β |q̂_t − y^f_t|).
//! The labels come from the env after each step ([`crate::agent::Agent::observe`]): y^f_t (the
//! reach labels of the observation acted on) is known at once and compared with the mean
//! error over the 8 probes; y^r_s needs the K steps after s, so the risk prediction at the
//! probe nearest the sub-goal waits in [`RiskErrors`] until its window has passed. The labels judge
//! past predictions only; they never enter the policy's input.
//!
//! `surprise`, which needs no labels: the error signal is the local model's one-step surprise
//! e_t = ‖ĥ_{t|t−1} − z_t‖² / d (its previous prediction of this latent vs the encoder's
//! latent). With a slow baseline ē_{t+1} = (1 − ρ) ē_t + ρ e_t:
//!   α_{t+1} = clamp(α_t + η (e_t − ē_t))   (surprised → weigh risk more),
//!   β_{t+1} = clamp(β_t − η (e_t − ē_t))   (surprised → trust q̂ less).

use std::collections::VecDeque;

use burn::prelude::*;
use hwmrl_envs::ObsBatch;
use serde::{Deserialize, Serialize};

use super::agent::{HwmAgent, Subgoal};
use super::config::HwmConfig;
use super::directions::{self, NUM_DIRECTIONS};
use super::local_model::LocalStep;
use super::memory::HwmMemory;

/// Where eq. 8's error signal comes from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Adapt {
    /// The local model's latent surprise (no labels needed).
    #[default]
    Surprise,
    /// The paper's eq. 8: the risk and feasibility predictions' errors against their labels.
    Errors,
}

/// Eq. 7 over candidates: `q_h` [rows, N]; `risk`, `feasibility` [rows, N] probabilities at each
/// node; `alpha`, `beta` [rows]. Returns S.
pub fn aggregate(
    q_h: Tensor<2>,
    risk: Tensor<2>,
    feasibility: Tensor<2>,
    alpha: Tensor<1>,
    beta: Tensor<1>,
) -> Tensor<2> {
    let a = alpha.unsqueeze_dim::<2>(1);
    let b = beta.unsqueeze_dim::<2>(1);
    q_h - risk.detach() * a + feasibility.detach() * b
}

/// The per-env state of eq. 8.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdaptiveWeights {
    pub alpha: f32,
    pub beta: f32,
    pub baseline: f32,
    /// Whether `baseline` has seen an error yet (the first error initialises it).
    pub primed: bool,
}

impl AdaptiveWeights {
    pub fn new(cfg: &HwmConfig) -> Self {
        Self {
            alpha: cfg.alpha0,
            beta: cfg.beta0,
            baseline: 0.0,
            primed: false,
        }
    }

    /// The paper's eq. 8 with the errors that became known at this step (a risk error only
    /// once a prediction's window has passed).
    pub fn update_errors(
        &mut self,
        risk_error: Option<f32>,
        feasibility_error: f32,
        cfg: &HwmConfig,
    ) {
        if let Some(e) = risk_error {
            self.alpha =
                (self.alpha + cfg.eta_alpha * e).clamp(cfg.alpha_range[0], cfg.alpha_range[1]);
        }
        self.beta = (self.beta + cfg.eta_beta * feasibility_error)
            .clamp(cfg.beta_range[0], cfg.beta_range[1]);
    }

    /// One step of the surprise variant with the surprise `error`.
    pub fn update(&mut self, error: f32, cfg: &HwmConfig) {
        if !self.primed {
            self.baseline = error;
            self.primed = true;
        }
        let delta = cfg.eta * (error - self.baseline);
        self.alpha = (self.alpha + delta).clamp(cfg.alpha_range[0], cfg.alpha_range[1]);
        self.beta = (self.beta - delta).clamp(cfg.beta_range[0], cfg.beta_range[1]);
        self.baseline += cfg.error_rate * (error - self.baseline);
    }
}

/// Risk predictions waiting for their label: y^r_s is 1 when a risky step (a contact, or a
/// pedestrian within τ_d) follows s within K steps, so it is known K steps after s.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RiskErrors {
    /// (r̂_s, whether a risky step has followed s yet), oldest first.
    pending: VecDeque<(f32, bool)>,
}

impl RiskErrors {
    /// The risk predicted at act time for the step being taken.
    pub fn predict(&mut self, risk: f32) {
        self.pending.push_back((risk, false));
    }

    /// The label of the step just taken (`risky`): marks the earlier predictions whose window
    /// holds it, and returns the error of the one whose window it closes.
    pub fn observe(&mut self, risky: bool, horizon: usize) -> Option<f32> {
        let newest = self.pending.len().saturating_sub(1);
        for (_, seen) in self.pending.iter_mut().take(newest) {
            *seen |= risky;
        }
        if self.pending.len() <= horizon {
            return None;
        }
        let (risk, seen) = self.pending.pop_front()?;
        Some((risk - f32::from(u8::from(seen))).abs())
    }
}

/// The mean of |q̂_k − y^f_k| over the directions.
pub fn feasibility_error(predicted: &[f32], labels: &[f32]) -> f32 {
    let n = predicted.len().max(1) as f32;
    predicted
        .iter()
        .zip(labels)
        .map(|(q, y)| (q - y).abs())
        .sum::<f32>()
        / n
}

/// Eq. 8's bookkeeping in the agent.
impl HwmAgent {
    /// α and β of every env, stored for the update (eq. 7 is recomputed there).
    pub(super) fn store_weights(
        &self,
        memory: &HwmMemory,
        extras: &mut ObsBatch,
    ) -> (Vec<f32>, Vec<f32>) {
        let alpha: Vec<f32> = memory.envs.iter().map(|s| s.weights.alpha).collect();
        let beta: Vec<f32> = memory.envs.iter().map(|s| s.weights.beta).collect();
        self.put(extras, "alpha", alpha.clone());
        self.put(extras, "beta", beta.clone());
        (alpha, beta)
    }

    /// r̂ and q̂ at the probe nearest each env's sub-goal (its diagnostics); with `adapt:
    /// errors` each env keeps them, and q̂ at every probe, for [`Agent::observe`] to grade.
    ///
    /// [`Agent::observe`]: crate::agent::Agent::observe
    pub(super) fn toward_subgoals(
        &self,
        subgoals: &[Subgoal],
        local: Option<&LocalStep>,
        memory: &mut HwmMemory,
    ) -> (Vec<f32>, Vec<f32>) {
        let probe = |v: Option<&Vec<f32>>, e: usize, s: &Subgoal| {
            v.map_or(0.0, |v| {
                v[e * NUM_DIRECTIONS + directions::nearest(s.bearing)]
            })
        };
        let (risk, feasibility): (Vec<f32>, Vec<f32>) = subgoals
            .iter()
            .enumerate()
            .map(|(e, s)| {
                (
                    probe(local.map(|l| &l.risk), e, s),
                    probe(local.map(|l| &l.feasibility), e, s),
                )
            })
            .unzip();
        if let (Adapt::Errors, Some(l)) = (self.cfg.adapt, local) {
            for (e, st) in memory.envs.iter_mut().enumerate() {
                st.risk_errors.predict(risk[e]);
                st.feasibility =
                    l.feasibility[e * NUM_DIRECTIONS..(e + 1) * NUM_DIRECTIONS].to_vec();
            }
        }
        (risk, feasibility)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq_7_on_numbers() {
        let d = Device::flex();
        let t = |v: [f32; 2]| Tensor::<2>::from_floats([v], &d);
        let s = aggregate(
            t([1.0, 2.0]),
            t([0.5, 0.0]),
            t([0.0, 1.0]),
            Tensor::from_floats([2.0], &d),
            Tensor::from_floats([3.0], &d),
        );
        assert_eq!(crate::tensor::to_vec(s), vec![0.0, 5.0]);
    }

    #[test]
    fn surprise_raises_alpha_lowers_beta_within_range() {
        let cfg = HwmConfig::default();
        let mut w = AdaptiveWeights::new(&cfg);
        w.update(0.1, &cfg);
        assert_eq!((w.alpha, w.beta), (cfg.alpha0, cfg.beta0));
        w.update(1.1, &cfg);
        assert!(w.alpha > cfg.alpha0 && w.beta < cfg.beta0);
        for _ in 0..100 {
            w.update(100.0, &cfg);
        }
        assert!(w.alpha <= cfg.alpha_range[1] && w.beta >= cfg.beta_range[0]);
    }

    /// Eq. 8 by hand with K = 2: predictions r̂ = 0.9, 0.2, 0.7, 0.1 at t = 0..3, a risky
    /// step at t = 2 only. y_0 = 1 (risky 2 ∈ {1, 2}), y_1 = 1 (2 ∈ {2, 3}), y_2 = 0
    /// ({3, 4} holds none). Errors become known at t = 2, 3, 4: 0.1, 0.8, 0.7.
    #[test]
    fn eq_8_on_a_hand_worked_sequence() {
        let cfg = HwmConfig {
            eta_alpha: 0.5,
            eta_beta: 0.25,
            alpha0: 1.0,
            beta0: 1.0,
            alpha_range: [0.0, 1.6],
            ..HwmConfig::default()
        };
        let (k, mut w, mut pending) = (2, AdaptiveWeights::new(&cfg), RiskErrors::default());
        let risky = [false, false, true, false, false];
        let predicted = [0.9, 0.2, 0.7, 0.1, 0.5];
        let mut alphas = Vec::new();
        for t in 0..5 {
            pending.predict(predicted[t]);
            let e = pending.observe(risky[t], k);
            w.update_errors(e, feasibility_error(&[0.5, 1.0], &[1.0, 1.0]), &cfg);
            alphas.push((e, w.alpha));
        }
        let close = |a: f32, b: f32| (a - b).abs() < 1e-6;
        assert_eq!(alphas[0], (None, 1.0));
        assert_eq!(alphas[1], (None, 1.0));
        let want = [(0.1, 1.05), (0.8, 1.45), (0.7, 1.6)];
        for ((e, a), (we, wa)) in alphas[2..].iter().zip(want) {
            assert!(close(e.unwrap(), we) && close(*a, wa), "{alphas:?}");
        }
        // β: + 0.25 · mean(|0.5 − 1|, |1 − 1|) = 0.0625 per step, five steps.
        assert!(close(w.beta, 1.0 + 5.0 * 0.0625), "{}", w.beta);
    }
}
