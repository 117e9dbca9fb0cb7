//! The categorical distribution of a discrete policy head.

use burn::prelude::*;
use burn::tensor::activation::{log_softmax, softmax};
use rand::Rng;

use crate::tensor::{int_tensor, tensor2};

/// The logit of an action a policy may not take here (a padded or non-candidate node, a gated
/// STOP): its probability underflows to 0 and its entropy term is 0, not NaN.
pub const MASKED: f32 = -1e9;

/// `logits` [rows, n] with `action` masked in the rows where `masked(row)` holds.
pub fn mask_action(logits: Tensor<2>, action: usize, masked: impl Fn(usize) -> bool) -> Tensor<2> {
    let [rows, actions] = logits.dims();
    let mut mask = vec![0.0; rows * actions];
    for row in (0..rows).filter(|&row| masked(row)) {
        mask[row * actions + action] = MASKED;
    }
    let device = logits.device();
    logits + tensor2(mask, rows, actions, &device)
}

/// Log-probabilities of `actions` and the entropy, for `logits` [rows, n].
pub fn log_prob_entropy(logits: Tensor<2>, actions: &[usize]) -> (Tensor<1>, Tensor<1>) {
    let device = logits.device();
    let log_p = log_softmax(logits, 1);
    let idx = int_tensor(actions, &device).unsqueeze_dim::<2>(1);
    let chosen = log_p.clone().gather(1, idx).squeeze_dim::<1>(1);
    let entropy = (log_p.clone().exp() * log_p)
        .sum_dim(1)
        .squeeze_dim::<1>(1)
        .neg();
    (chosen, entropy)
}

/// A shorter-lived handle on the sampling RNG, so an agent's `act` can sample twice (two
/// heads).
pub fn reborrow<'a>(
    rng: &'a mut Option<&mut dyn rand::RngCore>,
) -> Option<&'a mut dyn rand::RngCore> {
    match rng {
        Some(r) => Some(&mut **r),
        None => None,
    }
}

/// Per row: an action (sampled with `rng`, or the arg-max when `rng` is `None`) and its
/// log-probability. `logits` is [rows, n] row-major on the CPU.
pub fn choose(
    logits: &[f32],
    n: usize,
    mut rng: Option<&mut dyn rand::RngCore>,
) -> (Vec<usize>, Vec<f32>) {
    let rows = logits.len() / n;
    let mut actions = Vec::with_capacity(rows);
    let mut log_probs = Vec::with_capacity(rows);
    for row in logits.chunks(n) {
        let log_z = log_normaliser(row);
        let a = match rng.as_deref_mut() {
            Some(rng) => {
                let u: f32 = rng.random();
                let mut acc = 0.0;
                let mut pick = n - 1;
                for (i, &l) in row.iter().enumerate() {
                    acc += (l - log_z).exp();
                    if u < acc {
                        pick = i;
                        break;
                    }
                }
                pick
            }
            None => {
                row.iter()
                    .enumerate()
                    .fold((0, f32::NEG_INFINITY), |best, (i, &l)| {
                        if l > best.1 {
                            (i, l)
                        } else {
                            best
                        }
                    })
                    .0
            }
        };
        actions.push(a);
        log_probs.push(row[a] - log_z);
    }
    (actions, log_probs)
}

/// log Σ exp(row), computed stably; `row[i] - log_normaliser(row)` is the log-probability of `i`.
pub fn log_normaliser(row: &[f32]) -> f32 {
    let max = row.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
    max + row.iter().map(|&l| (l - max).exp()).sum::<f32>().ln()
}

/// Softmax probabilities, for diagnostics.
pub fn probs(logits: Tensor<2>) -> Tensor<2> {
    softmax(logits, 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn greedy_picks_argmax_with_its_log_prob() {
        let (a, lp) = choose(&[0.0, 2.0, 1.0, 5.0, 0.0, 0.0], 3, None);
        assert_eq!(a, vec![1, 0]);
        let z = (0f32.exp() + 2f32.exp() + 1f32.exp()).ln();
        assert!((lp[0] - (2.0 - z)).abs() < 1e-6);
    }

    #[test]
    fn sampling_follows_the_probabilities() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let logits = [0.0f32, (3.0f32).ln()]; // p = 0.25, 0.75
        let n = 20_000;
        let ones = (0..n)
            .filter(|_| choose(&logits, 2, Some(&mut rng)).0[0] == 1)
            .count();
        let p = ones as f64 / n as f64;
        assert!((p - 0.75).abs() < 0.01, "p = {p}");
    }

    #[test]
    fn log_prob_and_entropy_match_closed_form() {
        let device = Device::flex();
        let logits = Tensor::<2>::from_floats([[0.0, (3.0f32).ln()]], &device);
        let (lp, ent) = log_prob_entropy(logits, &[1]);
        let lp = crate::tensor::to_vec(lp)[0];
        let ent = crate::tensor::to_vec(ent)[0];
        assert!((lp - 0.75f32.ln()).abs() < 1e-6);
        let h = -(0.25f32 * 0.25f32.ln() + 0.75 * 0.75f32.ln());
        assert!((ent - h).abs() < 1e-6);
    }
}
