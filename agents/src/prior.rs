//! The initial action probabilities of a policy head (`action_prior` in an agent's config).
//!
//! A policy's output layer starts with weights of gain 0.01, so an untrained policy draws its
//! actions with the probabilities its bias sets: uniform by default. In the navigation world a
//! uniform policy calls STOP on a quarter of its steps, so its episodes last four steps, end
//! far from the goal and never earn the success bonus; STOP then looks like the best action
//! (it saves the per-step slack that a random walk pays without progress) and PPO can collapse
//! onto it before the goal direction is learnt. A small prior on STOP lets early episodes
//! explore.

use burn::module::Param;
use burn::nn::Linear;
use burn::prelude::*;
use hwmrl_envs::check::{check, Invalid};
use serde::{Deserialize, Serialize};

/// One probability per action, in the env's action order; each in (0, 1), summing to 1.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct ActionPrior(pub Vec<f32>);

impl ActionPrior {
    /// Range checks; `key` is the config key the prior sits at.
    pub fn validate(&self, key: &str) -> Result<(), Invalid> {
        check(!self.0.is_empty(), key, || "must not be empty".into())?;
        for (i, &p) in self.0.iter().enumerate() {
            check(p > 0.0 && p < 1.0, &format!("{key}.{i}"), || {
                format!("must be in (0, 1), got {p}")
            })?;
        }
        let sum: f32 = self.0.iter().sum();
        check((sum - 1.0).abs() <= 1e-3, key, || {
            format!("must sum to 1, sums to {sum}")
        })
    }

    /// `layer` with its bias set to the prior's log-probabilities (a softmax of them gives the
    /// prior back); the weights are untouched, so a seeded build draws the same numbers. The
    /// registry checks the length against the env's actions before any agent is built.
    pub fn apply(&self, mut layer: Linear) -> Linear {
        let [_, d_out] = layer.weight.dims();
        assert_eq!(d_out, self.0.len(), "action_prior checked against the env");
        let device = layer.weight.val().device();
        let logits: Vec<f32> = self.0.iter().map(|p| p.ln()).collect();
        layer.bias = Some(Param::from_tensor(Tensor::from_data(
            TensorData::new(logits, [d_out]),
            &device,
        )));
        layer
    }
}

/// Apply `prior`, if any, to a policy output layer.
pub fn with_prior(layer: Linear, prior: Option<&ActionPrior>) -> Linear {
    match prior {
        Some(p) => p.apply(layer),
        None => layer,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::init::{linear, POLICY_GAIN};

    #[test]
    fn an_untrained_policy_draws_with_the_prior() {
        let _rng = crate::init::unseeded_draws();
        let device = Device::flex();
        let prior = ActionPrior(vec![0.02, 0.5, 0.24, 0.24]);
        let layer = prior.apply(linear(8, 4, POLICY_GAIN, &device));
        let x = Tensor::<2>::ones([1, 8], &device);
        let probs = crate::tensor::to_vec(burn::tensor::activation::softmax(layer.forward(x), 1));
        for (p, want) in probs.iter().zip(&prior.0) {
            // The weights' 0.01 gain moves the logits by a few hundredths at most.
            assert!((p / want - 1.0).abs() < 0.1, "{probs:?} vs {:?}", prior.0);
        }
    }

    #[test]
    fn bad_priors_name_their_key() {
        let err = |v: Vec<f32>| ActionPrior(v).validate("action_prior").unwrap_err();
        assert_eq!(err(vec![0.5, 0.6]).key, "action_prior");
        assert_eq!(err(vec![1.0, 0.0]).key, "action_prior.0");
        assert_eq!(err(vec![]).key, "action_prior");
    }
}
