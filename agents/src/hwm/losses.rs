//! Masked losses and metrics of the auxiliary heads.

use burn::prelude::*;
use burn::tensor::activation::log_sigmoid;

/// Σ(loss · mask) / max(Σ mask, 1): a mean over the rows that have a label, `[1]`.
pub fn masked_mean<const D: usize>(loss: Tensor<D>, mask: Tensor<D>) -> Tensor<1> {
    let count = mask.clone().sum().clamp_min(1.0);
    (loss * mask).sum() / count
}

/// Binary cross-entropy of `logits` against targets in [0, 1], elementwise.
pub fn bce_with_logits<const D: usize>(logits: Tensor<D>, target: Tensor<D>) -> Tensor<D> {
    let pos = log_sigmoid(logits.clone()) * target.clone();
    let neg = log_sigmoid(logits.neg()) * (target.neg() + 1.0);
    (pos + neg).neg()
}

/// Accuracy of `p > ½` and the ROC AUC (ties count ½) over the labelled rows; the AUC is ½
/// when one class is missing.
pub fn accuracy_auc(p: &[f32], y: &[f32], mask: &[f32]) -> (f64, f64) {
    let rows: Vec<(f32, bool)> = (0..p.len())
        .filter(|&i| mask[i] > 0.5)
        .map(|i| (p[i], y[i] > 0.5))
        .collect();
    if rows.is_empty() {
        return (0.0, 0.5);
    }
    let correct = rows.iter().filter(|&&(p, y)| (p > 0.5) == y).count();
    let acc = correct as f64 / rows.len() as f64;
    let (pos, neg): (Vec<&(f32, bool)>, Vec<_>) = rows.iter().partition(|r| r.1);
    if pos.is_empty() || neg.is_empty() {
        return (acc, 0.5);
    }
    let mut wins = 0.0;
    for a in &pos {
        for b in &neg {
            wins += if a.0 > b.0 {
                1.0
            } else if a.0 == b.0 {
                0.5
            } else {
                0.0
            };
        }
    }
    (acc, wins / (pos.len() * neg.len()) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auc_of_a_perfect_and_a_reversed_ranking() {
        let y = [0.0, 0.0, 1.0, 1.0];
        let m = [1.0; 4];
        assert_eq!(accuracy_auc(&[0.1, 0.2, 0.8, 0.9], &y, &m), (1.0, 1.0));
        assert_eq!(accuracy_auc(&[0.9, 0.8, 0.2, 0.1], &y, &m).1, 0.0);
    }

    #[test]
    fn bce_matches_closed_form() {
        let d = Device::flex();
        let l = bce_with_logits(
            Tensor::<1>::from_floats([0.0, 2.0], &d),
            Tensor::from_floats([1.0, 0.0], &d),
        );
        let v = crate::tensor::to_vec(l);
        assert!((v[0] - 2f32.ln()).abs() < 1e-5);
        assert!((v[1] - (1.0 + 2f32.exp()).ln()).abs() < 1e-4);
    }
}
