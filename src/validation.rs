//! Validation during training (`validation:` in a config, [`ValidationConfig`]): every
//! `every_steps` env steps the current policy plays a fixed set of greedy validation-split
//! episodes per scenario, and `val/*` goes to `metrics.jsonl` and TensorBoard — the data of a
//! convergence figure (validation SR over training).
//!
//! The episodes run in envs of their own, seeded from `validation.seed`, with fresh agent
//! memory and greedy actions, so they are the same for every run and every validation, and
//! they draw nothing from the training envs' or the sampler's random streams: a run's training
//! metrics are the same with validation on or off.

use std::collections::BTreeMap;
use std::time::Instant;

use hwmrl_agents::Agent;
use hwmrl_envs::nav::{ObstaclePreset, Split};

use crate::config::{Curriculum, EnvConfig, ValidationConfig};
use crate::curriculum::stage_env;
use crate::env_factory::make_eval_vec_env;
use crate::eval::{play, EvalOptions, EvalReport};
use crate::trainer::TrainError;

/// Whether a validation falls due between `before` and `after` env steps.
pub fn due(cfg: &ValidationConfig, before: u64, after: u64) -> bool {
    cfg.enabled() && before / cfg.every_steps < after / cfg.every_steps
}

/// The env of one scenario: the current stage's, or the base env with an obstacle preset;
/// on the validation split either way.
pub fn scenario_env(
    name: &str,
    base: &EnvConfig,
    curriculum: &Curriculum,
    stage: usize,
) -> Result<EnvConfig, TrainError> {
    let mut env = if name == "stage" {
        stage_env(base, curriculum, stage)?
    } else {
        base.clone()
    };
    if let EnvConfig::Nav(nav) = &mut env {
        nav.nav.split = Split::Val;
        if name != "stage" {
            nav.nav.obstacles.preset = preset(name);
        }
    }
    Ok(env)
}

fn preset(name: &str) -> ObstaclePreset {
    match name {
        "static" => ObstaclePreset::Static,
        "mild" => ObstaclePreset::Mild,
        // `ValidationConfig::check` admits only the three presets and `stage`.
        _ => ObstaclePreset::Dense,
    }
}

/// Play every scenario's episodes with `agent` and return the `val/*` scalars, with the
/// time it took as `time/val_s`.
pub fn validate<A: Agent>(
    agent: &A,
    cfg: &ValidationConfig,
    base: &EnvConfig,
    curriculum: &Curriculum,
    stage: usize,
) -> Result<BTreeMap<String, f64>, TrainError> {
    let start = Instant::now();
    let mut scalars = BTreeMap::new();
    for (i, name) in cfg.scenarios.iter().enumerate() {
        let mut venv = make_eval_vec_env(&scenario_env(name, base, curriculum, stage)?)?;
        venv.reset(cfg.seed)?;
        let opts = EvalOptions::greedy(cfg.episodes, cfg.seed);
        let report = EvalReport::new(play(agent, &mut venv, opts)?, opts, String::new());
        for (metric, value) in headline(&report) {
            scalars.insert(format!("val/{name}/{metric}"), value);
            if i == 0 {
                scalars.insert(format!("val/{metric}"), value);
            }
        }
    }
    scalars.insert("time/val_s".into(), start.elapsed().as_secs_f64());
    Ok(scalars)
}

/// What a validation logs per scenario: SR, SPL, CR where the env reports them, and always
/// the mean return and episode length (a policy that quits early has a low CR too).
fn headline(r: &EvalReport) -> Vec<(&'static str, f64)> {
    let mut out = vec![("return", r.mean_return), ("length", r.mean_length)];
    for (name, value) in [("sr", r.sr), ("spl", r.spl), ("cr", r.cr)] {
        if let Some(v) = value {
            out.push((name, v));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn due_once_per_interval() {
        let cfg = ValidationConfig {
            every_steps: 100,
            ..ValidationConfig::default()
        };
        assert!(!due(&cfg, 0, 99));
        assert!(due(&cfg, 99, 100));
        assert!(due(&cfg, 64, 128));
        assert!(!due(&cfg, 128, 192));
        assert!(due(&cfg, 192, 256));
        assert!(!due(&ValidationConfig::default(), 0, 1_000_000));
    }
}
