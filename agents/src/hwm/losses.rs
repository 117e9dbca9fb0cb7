//! Masked losses and metrics of the auxiliary heads, and the world-model losses `reach`, `risk`
//! and `latent` that `hwm` and `single_wm` share.

use burn::prelude::*;
use burn::tensor::activation::log_sigmoid;

use crate::activation::sigmoid;
use crate::tensor::to_vec;

/// Named metrics of the auxiliary heads, as `Evaluation::aux_metrics` holds them.
pub type Metrics = Vec<(&'static str, f64)>;

/// L_reach: the BCE of feasibility logits `[rows, 8]` against the env's `reach` label (row-major,
/// as the info batch holds it); adds `reach_auc` and `reach_base_loss` to `metrics`.
pub fn reach_loss(logits: Tensor<2>, reach: &[f32], metrics: &mut Metrics) -> Tensor<1> {
    let q = to_vec(sigmoid(logits.clone().detach()));
    let all = vec![1.0; reach.len()];
    metrics.push(("reach_auc", accuracy_auc(&q, reach, &all).1));
    metrics.push(("reach_base_loss", base_rate_bce(reach)));
    let target = Tensor::from_data(
        TensorData::new(reach.to_vec(), logits.dims()),
        &logits.device(),
    );
    bce_with_logits(logits, target).mean()
}

/// L_risk: the BCE of risk logits `[rows]` against eq. 4's label `y`, over the rows that have
/// one (`mask`); adds `risk_acc` and `risk_auc` to `metrics`.
pub fn risk_loss(
    logit: Tensor<1>,
    y: Tensor<1>,
    mask: Tensor<1>,
    metrics: &mut Metrics,
) -> Tensor<1> {
    let (p, yv, m) = (
        to_vec(sigmoid(logit.clone().detach())),
        to_vec(y.clone()),
        to_vec(mask.clone()),
    );
    let (acc, auc) = accuracy_auc(&p, &yv, &m);
    metrics.push(("risk_acc", acc));
    metrics.push(("risk_auc", auc));
    masked_mean(bce_with_logits(logit, y), mask)
}

/// L_latent: the squared error of the predicted latents ĥ_{t+1:t+K} `[rows, K·d]` against the
/// stored ones `[rows, K·d]`, averaged over d and over the steps that have a target (`mask`
/// `[rows, K]`).
pub fn latent_loss(pred: Tensor<2>, target: Tensor<2>, mask: Tensor<2>) -> Tensor<1> {
    let [rows, k] = mask.dims();
    let d = pred.dims()[1] / k;
    let se = (pred.reshape([rows, k, d]) - target.reshape([rows, k, d]))
        .powi_scalar(2)
        .mean_dim(2)
        .squeeze_dim::<2>(2);
    masked_mean(se, mask)
}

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
/// when one class is missing. The AUC is the Mann–Whitney statistic from mid-ranks, so a
/// minibatch of per-direction labels (thousands of rows) costs a sort, not all pairs.
pub fn accuracy_auc(p: &[f32], y: &[f32], mask: &[f32]) -> (f64, f64) {
    let mut rows: Vec<(f32, bool)> = (0..p.len())
        .filter(|&i| mask[i] > 0.5)
        .map(|i| (p[i], y[i] > 0.5))
        .collect();
    if rows.is_empty() {
        return (0.0, 0.5);
    }
    let correct = rows.iter().filter(|&&(p, y)| (p > 0.5) == y).count();
    let acc = correct as f64 / rows.len() as f64;
    let pos = rows.iter().filter(|r| r.1).count();
    let neg = rows.len() - pos;
    if pos == 0 || neg == 0 {
        return (acc, 0.5);
    }
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Sum of the positives' 1-based ranks, each tie group sharing its mean rank.
    let mut rank_sum = 0.0;
    let mut i = 0;
    while i < rows.len() {
        let j = i + rows[i..].iter().take_while(|r| r.0 == rows[i].0).count();
        let mid = (i + 1 + j) as f64 / 2.0;
        rank_sum += mid * rows[i..j].iter().filter(|r| r.1).count() as f64;
        i = j;
    }
    let u = rank_sum - (pos * (pos + 1)) as f64 / 2.0;
    (acc, u / (pos * neg) as f64)
}

/// The binary cross-entropy of always predicting the labels' mean: what a head that learned
/// nothing but the base rate scores, to read its loss against.
pub fn base_rate_bce(y: &[f32]) -> f64 {
    if y.is_empty() {
        return 0.0;
    }
    let m = (y.iter().map(|&v| v as f64).sum::<f64>() / y.len() as f64).clamp(1e-7, 1.0 - 1e-7);
    -(m * m.ln() + (1.0 - m) * (1.0 - m).ln())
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

    /// The rank form against the definition: the share of (positive, negative) pairs ordered
    /// right, ties ½, on scores with many ties and a mask.
    #[test]
    fn auc_from_ranks_matches_the_pairwise_count() {
        let n = 300;
        let p: Vec<f32> = (0..n).map(|i| ((i * 37) % 11) as f32 / 10.0).collect();
        let y: Vec<f32> = (0..n)
            .map(|i| ((i * 13 + i / 7) % 3 == 0) as u8 as f32)
            .collect();
        let m: Vec<f32> = (0..n).map(|i| (i % 5 != 0) as u8 as f32).collect();
        let (mut wins, mut pairs) = (0.0, 0.0);
        for a in (0..n).filter(|&i| m[i] > 0.5 && y[i] > 0.5) {
            for b in (0..n).filter(|&i| m[i] > 0.5 && y[i] < 0.5) {
                pairs += 1.0;
                wins += if p[a] > p[b] {
                    1.0
                } else if p[a] == p[b] {
                    0.5
                } else {
                    0.0
                };
            }
        }
        let auc = accuracy_auc(&p, &y, &m).1;
        assert!(
            (auc - wins / pairs).abs() < 1e-12,
            "{auc} vs {}",
            wins / pairs
        );
        assert!(auc != 0.5);
    }

    #[test]
    fn base_rate_bce_is_the_entropy_of_the_label_mean() {
        assert!((base_rate_bce(&[1.0, 0.0]) - 2f64.ln()).abs() < 1e-12);
        let h = -(0.75f64 * 0.75f64.ln() + 0.25 * 0.25f64.ln());
        assert!((base_rate_bce(&[1.0, 1.0, 1.0, 0.0]) - h).abs() < 1e-12);
        assert!(base_rate_bce(&[1.0, 1.0]) < 1e-5);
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
