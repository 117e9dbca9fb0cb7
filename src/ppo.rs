//! The PPO update, top to bottom: clipped surrogate, (optionally clipped) value loss, entropy
//! bonus and weighted auxiliary losses; one global gradient norm; optional target-KL stop.
//! Conventions follow Stable-Baselines3 (value loss = MSE, approx_kl = E[(r − 1) − log r]).
//! Over several ranks ([`crate::distributed`]) each minibatch's gradients are averaged before
//! the clip (one all-reduce per minibatch), advantages are normalised with every rank's
//! minibatch (two sums per epoch) and the target-KL stop uses the ranks' mean KL; with one
//! process those steps leave every value as it was.

use std::collections::BTreeMap;

use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use hwmrl_agents::tensor::{float_tensor, int_tensor, to_vec};
use hwmrl_agents::{Agent, HeadEval};
use rand::Rng;

use crate::config::TrainerConfig;
use crate::distributed::{self, Collective};
use crate::grad::clip_global_norm;
use crate::rollout::{HeadBatch, Rollout};

/// Scalars of one update, averaged over the minibatches that ran.
#[derive(Clone, Debug, Default)]
pub struct UpdateStats {
    pub scalars: BTreeMap<String, f64>,
    pub epochs_run: usize,
}

#[derive(Debug, thiserror::Error)]
#[error("non-finite {what} at epoch {epoch}, minibatch {minibatch}")]
pub struct NonFinite {
    pub what: String,
    pub epoch: usize,
    pub minibatch: usize,
}

/// Scheduled values for this update.
pub struct Schedules {
    pub learning_rate: f64,
    pub clip_range: f64,
    /// The factor on every entropy coefficient.
    pub ent_scale: f64,
}

#[allow(clippy::too_many_arguments)]
pub fn update<A: Agent>(
    mut model: A,
    optim: &mut ModuleOptimizer,
    rollout: &Rollout,
    cfg: &TrainerConfig,
    sched: &Schedules,
    loss_weights: &BTreeMap<String, f64>,
    rng: &mut impl Rng,
    ranks: &dyn Collective,
) -> Result<(A, UpdateStats), NonFinite> {
    let device = hwmrl_agents::tensor::device_of(&model);
    let heads = model.heads();
    let mut sums: BTreeMap<String, (f64, usize)> = BTreeMap::new();
    let mut add = |k: &str, v: f64| {
        let e = sums.entry(k.to_string()).or_insert((0.0, 0));
        e.0 += v;
        e.1 += 1;
    };
    let clip = sched.clip_range;
    let mut epochs_run = 0;

    'epochs: for epoch in 0..cfg.n_epochs {
        epochs_run = epoch + 1;
        let minibatches = if model.recurrent() {
            rollout.minibatches(cfg.batch_size, cfg.seq_len, rng)
        } else {
            rollout.sample_minibatches(cfg.batch_size, rng)
        };
        let head_batches: Vec<Vec<HeadBatch>> = minibatches
            .iter()
            .map(|mb| {
                (0..heads.len())
                    .map(|h| rollout.head_batch(mb, h))
                    .collect()
            })
            .collect();
        let norms = cfg
            .normalize_advantage
            .then(|| advantage_norms(&head_batches, ranks));
        for (m, mb) in minibatches.iter().enumerate() {
            let eval = model.evaluate(&rollout.train_batch(mb));
            let mut loss = Tensor::<1>::zeros([1], &device);
            let mut approx_kls = vec![None; heads.len()];

            // A planner's heads (`trains_policy` false) have no policy or value to learn.
            let trained = if model.trains_policy() {
                eval.heads
            } else {
                Vec::new()
            };
            for (h, (spec, out)) in heads.iter().zip(trained).enumerate() {
                let norm = norms.as_ref().map(|norms| norms[m][h]);
                let Some(t) = head_terms(out, &head_batches[m][h], norm, cfg, clip, &device) else {
                    continue;
                };
                let p = prefix(spec.name, heads.len());
                add(
                    &format!("train/{p}policy_gradient_loss"),
                    scalar(&t.pg_loss),
                );
                add(&format!("train/{p}value_loss"), scalar(&t.v_loss));
                add(&format!("train/{p}entropy_loss"), -scalar(&t.entropy));
                add(&format!("train/{p}approx_kl"), t.approx_kl);
                add(&format!("train/{p}clip_fraction"), t.clip_fraction);
                approx_kls[h] = Some(t.approx_kl);

                // A head's terms are means over the steps where it acted; weighting them by
                // the share of the minibatch those steps are makes every decision count the
                // same in the shared layers, whichever head made it (1 for a head acting
                // every step).
                let ent_coef = ent_coef(cfg, sched, spec.name);
                loss = loss + (t.pg_loss + t.v_loss * cfg.vf_coef - t.entropy * ent_coef) * t.share;
            }

            for (name, aux) in eval.aux_losses {
                let v = finite(
                    scalar(&aux),
                    || format!("auxiliary loss `{name}`"),
                    epoch,
                    m,
                )?;
                add(&format!("train/{name}_loss"), v);
                let w = loss_weights.get(name).copied().unwrap_or(1.0);
                if w != 0.0 {
                    loss = loss + aux * w;
                }
            }
            for (name, v) in eval.aux_metrics {
                add(&format!("train/{name}"), v);
            }

            let total = finite(scalar(&loss), || "loss".into(), epoch, m)?;
            add("train/loss", total);

            // SB3 stops before stepping on the minibatch that overshoots the KL target.
            if let Some(target) = cfg.target_kl {
                if mean_over_ranks(&approx_kls, ranks).any(|kl| kl > 1.5 * target) {
                    break 'epochs;
                }
            }

            let grads = GradientsParams::from_grads(loss.backward(), &model);
            let grads = distributed::average_gradients(ranks, &model, grads);
            let (grads, norm) = clip_global_norm(&model, grads, cfg.max_grad_norm);
            add(
                "train/grad_norm",
                finite(norm, || "gradient norm".into(), epoch, m)?,
            );
            model = optim.step(sched.learning_rate, model, grads);
        }
    }

    let mut scalars: BTreeMap<String, f64> = sums
        .into_iter()
        .map(|(k, (s, n))| (k, s / n as f64))
        .collect();
    for (h, spec) in heads.iter().enumerate() {
        let data = &rollout.heads[h];
        let p = prefix(spec.name, heads.len());
        scalars.insert(
            format!("train/{p}explained_variance"),
            explained_variance(&data.values, &data.returns, &data.acted),
        );
        scalars.insert(
            format!("train/{p}ent_coef"),
            ent_coef(cfg, sched, spec.name),
        );
    }
    scalars.insert("train/learning_rate".into(), sched.learning_rate);
    scalars.insert("train/clip_range".into(), clip);
    scalars.insert("train/n_epochs_run".into(), epochs_run as f64);
    Ok((
        model,
        UpdateStats {
            scalars,
            epochs_run,
        },
    ))
}

/// One head's PPO terms, means over the minibatch's steps where it acted.
struct HeadTerms {
    /// The clipped surrogate objective, negated.
    pg_loss: Tensor<1>,
    v_loss: Tensor<1>,
    entropy: Tensor<1>,
    approx_kl: f64,
    clip_fraction: f64,
    /// The share of the minibatch's steps those are.
    share: f64,
}

/// The head's terms; `None` where it acted on none of the minibatch's steps. `norm`: the
/// advantages' `[mean, std]` where they are normalised.
fn head_terms(
    out: HeadEval,
    all: &HeadBatch,
    norm: Option<[f64; 2]>,
    cfg: &TrainerConfig,
    clip: f64,
    device: &Device,
) -> Option<HeadTerms> {
    // Only the steps where the head acted enter its loss, so an agent may leave the others
    // uncomputed (any finite value).
    let rows: Vec<usize> = (0..all.acted.len()).filter(|&i| all.acted[i]).collect();
    if rows.is_empty() {
        return None;
    }
    let keep = |x: Tensor<1>| match rows.len() == all.acted.len() {
        true => x,
        false => x.select(0, int_tensor(&rows, device)),
    };
    let HeadBatch {
        old_log_prob,
        old_value,
        advantage,
        ret,
        ..
    } = all.only(&rows);
    let adv = match norm {
        Some(norm) => normalized(&advantage, norm),
        None => advantage,
    };
    let adv = float_tensor(adv, device);

    // Clipped surrogate objective.
    let log_ratio = keep(out.log_prob) - float_tensor(old_log_prob, device);
    let ratio = log_ratio.clone().exp();
    let pg1 = adv.clone() * ratio.clone();
    let pg2 = adv * ratio.clamp(1.0 - clip, 1.0 + clip);
    let pg_loss = pg1.min_pair(pg2).neg().mean();

    // Value loss, optionally on values clipped around the rollout's.
    let old_v = float_tensor(old_value, device);
    let value = match cfg.clip_range_vf {
        Some(c) => old_v.clone() + (keep(out.value) - old_v).clamp(-c, c),
        None => keep(out.value),
    };
    let v_loss = (value - float_tensor(ret, device)).powf_scalar(2.0).mean();

    let (approx_kl, clip_fraction) = ratio_stats(&to_vec(log_ratio.detach()), clip);
    Some(HeadTerms {
        pg_loss,
        v_loss,
        entropy: keep(out.entropy).mean(),
        approx_kl,
        clip_fraction,
        share: rows.len() as f64 / all.acted.len() as f64,
    })
}

/// `value` where it is finite, else the error naming `what` and where.
fn finite(
    value: f64,
    what: impl FnOnce() -> String,
    epoch: usize,
    minibatch: usize,
) -> Result<f64, NonFinite> {
    match value.is_finite() {
        true => Ok(value),
        false => Err(NonFinite {
            what: what(),
            epoch,
            minibatch,
        }),
    }
}

/// A head's entropy coefficient this update: its own or the shared one, scheduled.
fn ent_coef(cfg: &TrainerConfig, sched: &Schedules, head: &str) -> f64 {
    let own = cfg.head_ent_coef.get(head).copied();
    own.unwrap_or(cfg.ent_coef) * sched.ent_scale
}

/// Per-head tag prefix: none for a single head (SB3's names), `head/` for several.
fn prefix(name: &str, heads: usize) -> String {
    if heads == 1 {
        String::new()
    } else {
        format!("{name}/")
    }
}

fn scalar(t: &Tensor<1>) -> f64 {
    t.clone().into_scalar::<f32>() as f64
}

/// SB3's approx_kl = E[(r − 1) − log r] and the share of ratios outside [1 − clip, 1 + clip],
/// over the given (acted) steps, computed on the CPU: they need no gradient.
fn ratio_stats(log_ratio: &[f32], clip: f64) -> (f64, f64) {
    let (mut kl, mut clipped) = (0.0, 0.0);
    for &lr in log_ratio {
        let r = (lr as f64).exp();
        kl += (r - 1.0) - lr as f64;
        clipped += ((r - 1.0).abs() > clip) as u8 as f64;
    }
    let n = log_ratio.len() as f64;
    (kl / n, clipped / n)
}

/// Each head's value averaged over the ranks where it is present (where the head acted).
fn mean_over_ranks(values: &[Option<f64>], ranks: &dyn Collective) -> impl Iterator<Item = f64> {
    let mut sums: Vec<f64> = values
        .iter()
        .flat_map(|v| [v.unwrap_or(0.0), f64::from(u8::from(v.is_some()))])
        .collect();
    ranks.sum_f64(&mut sums);
    let pairs: Vec<(f64, f64)> = sums.chunks_exact(2).map(|p| (p[0], p[1])).collect();
    pairs.into_iter().filter(|p| p.1 > 0.0).map(|(s, n)| s / n)
}

/// SB3's advantage normalisation (torch's unbiased std over the steps where the head acted)
/// of every minibatch and head of an epoch: their mean and std, each over the minibatches of
/// every rank (two sums over ranks for the whole epoch).
fn advantage_norms(head_batches: &[Vec<HeadBatch>], ranks: &dyn Collective) -> Vec<Vec<[f64; 2]>> {
    let acted: Vec<Vec<f32>> = head_batches
        .iter()
        .flatten()
        .map(|b| {
            let pairs = b.advantage.iter().zip(&b.acted);
            pairs.filter(|p| *p.1).map(|p| *p.0).collect()
        })
        .collect();
    let mut sums: Vec<f64> = acted
        .iter()
        .flat_map(|a| [a.len() as f64, a.iter().map(|&x| x as f64).sum::<f64>()])
        .collect();
    ranks.sum_f64(&mut sums);
    let means: Vec<f64> = sums.chunks_exact(2).map(|p| p[1] / p[0]).collect();
    let mut squares: Vec<f64> = acted
        .iter()
        .zip(&means)
        .map(|(a, &mean)| a.iter().map(|&x| (x as f64 - mean).powi(2)).sum::<f64>())
        .collect();
    ranks.sum_f64(&mut squares);
    let norms: Vec<[f64; 2]> = sums
        .chunks_exact(2)
        .zip(means.iter().zip(&squares))
        .map(|(p, (&mean, &squares))| {
            let var = if p[0] > 1.0 {
                squares / (p[0] - 1.0)
            } else {
                0.0
            };
            [mean, var.sqrt()]
        })
        .collect();
    let heads = head_batches.first().map_or(1, Vec::len).max(1);
    norms.chunks(heads).map(<[_]>::to_vec).collect()
}

/// Advantages normalised by `[mean, std]`.
fn normalized(advantage: &[f32], [mean, std]: [f64; 2]) -> Vec<f32> {
    advantage
        .iter()
        .map(|&x| ((x as f64 - mean) / (std + 1e-8)) as f32)
        .collect()
}

/// 1 − Var[returns − values] / Var[returns], over the steps where the head acted.
pub fn explained_variance(values: &[f32], returns: &[f32], acted: &[bool]) -> f64 {
    let pairs: Vec<(f64, f64)> = values
        .iter()
        .zip(returns)
        .zip(acted)
        .filter(|(_, &a)| a)
        .map(|((&v, &r), _)| (v as f64, r as f64))
        .collect();
    let var = |xs: &mut dyn Iterator<Item = f64>| {
        let v: Vec<f64> = xs.collect();
        let m = v.iter().sum::<f64>() / v.len() as f64;
        v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64
    };
    let var_r = var(&mut pairs.iter().map(|p| p.1));
    if var_r == 0.0 {
        return f64::NAN;
    }
    1.0 - var(&mut pairs.iter().map(|p| p.1 - p.0)) / var_r
}
