//! Labels that need the rollout's time order, for one env's column of steps.
//!
//! `info[t]` is what the env returned after the action of step `t`, so "the next K steps" of
//! step `t` are the outcomes of steps t … t+K−1; a step `j > t` that begins an episode ends the
//! window (nothing after it belongs to this episode).

use hwmrl_envs::{Buffer, DType, FieldSpec, ObsBatch, ObsSpace};

use crate::agent::RolloutView;

/// Eq. 4: y_t = 1 if a danger (contact with a moving obstacle, or d_obs < τ_d) occurs within
/// the next `horizon` steps of the episode. `None` (unlabelled) when the window runs past the
/// rollout's end before either a danger or the episode's end is seen.
pub fn risk_label(danger: &[bool], starts: &[bool], t: usize, horizon: usize) -> Option<bool> {
    for j in t..t + horizon {
        if j >= danger.len() {
            return None;
        }
        if j > t && starts[j] {
            return Some(false);
        }
        if danger[j] {
            return Some(true);
        }
    }
    Some(false)
}

/// Whether step t+k (k = 1..=horizon) is in the same episode and inside the rollout: the mask
/// of the latent-prediction targets z_{t+1:t+K}.
pub fn future_mask(starts: &[bool], t: usize, horizon: usize) -> Vec<bool> {
    let mut open = true;
    (1..=horizon)
        .map(|k| {
            let j = t + k;
            open = open && j < starts.len() && !starts[j];
            open
        })
        .collect()
}

/// One step's labels for every env, flat rows in env order.
#[derive(Clone, Debug, PartialEq)]
pub struct StepLabels {
    pub risk: Vec<f32>,
    pub risk_mask: Vec<f32>,
    /// z_{t+1:t+K}: `[envs * K * d]`, and its mask `[envs * K]`.
    pub latent_target: Vec<f32>,
    pub latent_mask: Vec<f32>,
}

/// Risk and latent-prediction labels of a rollout from `[steps][envs]` episode starts and
/// dangers, and the stored latents `[steps][envs * d]`.
pub fn rollout_labels(
    starts: &[Vec<bool>],
    danger: &[Vec<bool>],
    latents: &[Vec<f32>],
    d: usize,
    horizon: usize,
) -> Vec<StepLabels> {
    let (steps, envs, k) = (starts.len(), starts.first().map_or(0, Vec::len), horizon);
    let column = |grid: &[Vec<bool>], e: usize| grid.iter().map(|row| row[e]).collect::<Vec<_>>();
    let mut out: Vec<StepLabels> = (0..steps)
        .map(|_| StepLabels {
            risk: vec![0.0; envs],
            risk_mask: vec![0.0; envs],
            latent_target: vec![0.0; envs * k * d],
            latent_mask: vec![0.0; envs * k],
        })
        .collect();
    for e in 0..envs {
        let (s, dg) = (column(starts, e), column(danger, e));
        for (t, l) in out.iter_mut().enumerate() {
            if let Some(y) = risk_label(&dg, &s, t, k) {
                l.risk[e] = y as u8 as f32;
                l.risk_mask[e] = 1.0;
            }
            for (i, ok) in future_mask(&s, t, k).into_iter().enumerate() {
                if ok {
                    let src = &latents[t + i + 1][e * d..(e + 1) * d];
                    l.latent_target[(e * k + i) * d..(e * k + i + 1) * d].copy_from_slice(src);
                    l.latent_mask[e * k + i] = 1.0;
                }
            }
        }
    }
    out
}

/// The label fields [`rollout_label_batches`] fills, for latents of width `d`; eq. 4's risk
/// along the path taken with `risk`.
pub fn label_fields(horizon: usize, d: usize, risk: bool) -> Vec<FieldSpec> {
    let f = |name: &str, len: usize| FieldSpec::new(name, &[len], DType::F32);
    let mut fields = vec![f("latent_target", horizon * d), f("latent_mask", horizon)];
    if risk {
        fields.extend([f("risk", 1), f("risk_mask", 1)]);
    }
    fields
}

/// What the risk and latent labels are built from: the info fields of eq. 4's danger, its
/// distance τ_d, the extras field holding each step's latent z_t (width `d`), and K.
pub struct LabelSources {
    pub contact_moving: usize,
    pub d_obs: usize,
    pub tau_d: f32,
    pub z: usize,
    pub d: usize,
    pub horizon: usize,
}

/// [`rollout_labels`] of a rollout, one batch of `space` (which holds [`label_fields`]) per step.
pub fn rollout_label_batches(
    r: &RolloutView,
    src: &LabelSources,
    space: &ObsSpace,
) -> Vec<ObsBatch> {
    let danger: Vec<Vec<bool>> = r
        .info
        .iter()
        .map(|b| {
            let (c, d) = (
                b.fields[src.contact_moving].to_f32(),
                b.fields[src.d_obs].to_f32(),
            );
            c.iter()
                .zip(&d)
                .map(|(&c, &d)| c > 0.5 || d < src.tau_d)
                .collect()
        })
        .collect();
    let zs: Vec<Vec<f32>> = r.extras.iter().map(|b| b.fields[src.z].to_f32()).collect();
    let labels = rollout_labels(r.episode_start, &danger, &zs, src.d, src.horizon);
    labels
        .into_iter()
        .map(|l| {
            let mut b = ObsBatch::zeros(space, r.envs);
            for (name, values) in [
                ("latent_target", l.latent_target),
                ("latent_mask", l.latent_mask),
                ("risk", l.risk),
                ("risk_mask", l.risk_mask),
            ] {
                if let Some(i) = space.index_of(name) {
                    b.fields[i] = Buffer::F32(values);
                }
            }
            b
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn danger_within_the_horizon() {
        let d = [false, false, false, true, false, false];
        let s = [false; 6];
        assert_eq!(risk_label(&d, &s, 0, 3), Some(false));
        assert_eq!(risk_label(&d, &s, 1, 3), Some(true));
        assert_eq!(risk_label(&d, &s, 3, 3), Some(true));
        assert_eq!(risk_label(&d, &s, 4, 3), None);
    }

    #[test]
    fn episode_end_closes_the_window() {
        let d = [false, false, true, false];
        let s = [false, false, true, false];
        assert_eq!(risk_label(&d, &s, 0, 4), Some(false));
        assert_eq!(future_mask(&s, 0, 3), vec![true, false, false]);
        assert_eq!(future_mask(&s, 1, 3), vec![false, false, false]);
        assert_eq!(future_mask(&[false; 3], 1, 2), vec![true, false]);
    }

    #[test]
    fn rollout_labels_copy_future_latents() {
        // Two envs, three steps, latents of width 1 equal to 10·t + env.
        let starts = vec![vec![true, true], vec![false, true], vec![false, false]];
        let danger = vec![vec![false; 2], vec![false; 2], vec![true, false]];
        let z: Vec<Vec<f32>> = (0..3)
            .map(|t| vec![10.0 * t as f32, 10.0 * t as f32 + 1.0])
            .collect();
        let l = rollout_labels(&starts, &danger, &z, 1, 2);
        assert_eq!(l[0].latent_target, [10.0, 20.0, 0.0, 0.0]);
        assert_eq!(l[0].latent_mask, [1.0, 1.0, 0.0, 0.0]);
        assert_eq!(l[0].risk, [0.0, 0.0]);
        assert_eq!(l[1].risk, [1.0, 0.0]);
        assert_eq!(l[1].risk_mask, [1.0, 1.0]);
        // Step 2: env 0 sees its danger; env 1 runs off the rollout unlabelled.
        assert_eq!(l[2].risk_mask, [1.0, 0.0]);
    }
}
