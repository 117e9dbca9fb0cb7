//! Safety aggregation (eq. 7) and the adaptive weights of eq. 8.
//!
//! S(v_i) = Q_h(v_i | H_t, g) − α_t r̂_t(d_i) + β_t q̂_t(d_i), with d_i the direction nearest to
//! node i, is the high-level head's logit. r̂ and q̂ enter as probabilities and are detached:
//! the high-level PPO loss trains Q_h, the local model is trained by its own losses.
//!
//! Eq. 8 as implemented: the error signal is the local model's one-step surprise
//! e_t = ‖ĥ_{t|t−1} − z_t‖² / d (its previous prediction of this latent vs the encoder's latent,
//! observable at act time, unlike the risk labels). With a slow baseline
//! ē_{t+1} = (1 − ρ) ē_t + ρ e_t:
//!   α_{t+1} = clamp(α_t + η (e_t − ē_t), α_min, α_max)   (surprised → weigh risk more),
//!   β_{t+1} = clamp(β_t − η (e_t − ē_t), β_min, β_max)   (surprised → trust q̂ less).
//! α, β, ē are per env and reset at episode start.

use crate::activation::sigmoid;
use burn::prelude::*;
use serde::{Deserialize, Serialize};

use super::config::HwmConfig;

/// Eq. 7 over candidates: `q_h` [rows, N]; `risk`, `feasibility` [rows, N] probabilities at each
/// node's direction; `alpha`, `beta` [rows]. Returns S and its two safety terms.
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

/// Probabilities of per-direction logits gathered at each node's direction: `[rows, N]`.
pub fn at_directions(logits: Tensor<2>, direction: Tensor<2, Int>) -> Tensor<2> {
    sigmoid(logits).gather(1, direction)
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

    /// One step of eq. 8 with the surprise `error`.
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
}
