//! Validation during training (`validation:` in a config, [`ValidationConfig`]): every
//! `every_steps` env steps the current policy plays a fixed set of greedy validation-split
//! episodes per scenario, and `val/*` goes to `metrics.jsonl` and TensorBoard — the data of a
//! convergence figure (validation SR over training).
//!
//! The episodes run in envs of their own, seeded from `validation.seed`, with fresh agent
//! memory and greedy actions, so they are the same for every run and every validation, and
//! they draw nothing from the training envs' or the sampler's random streams: a run's training
//! metrics are the same with validation on or off.
//!
//! Training waits while a validation runs. A validation on a thread of its own, beside
//! training, saved almost nothing on a 2-core machine (training slows as soon as the other core
//! works; docs/measurements-2026-12.md, "What validation costs"), so its cost is its episodes:
//! `every_steps` and `episodes` are the levers.

use std::collections::BTreeMap;
use std::time::Instant;

use hwmrl_agents::Agent;
use hwmrl_envs::nav::{ObstaclePreset, Split};

use crate::config::{Curriculum, EnvConfig, ValidationConfig};
use crate::curriculum::stage_env;
use crate::env_factory::make_vec_env;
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
/// time it took as `time/val_s`. A scenario whose env is an earlier one's (the `stage` of the
/// dense stage and `dense`) has its episodes and scores, and is played once.
pub fn validate<A: Agent>(
    agent: &A,
    cfg: &ValidationConfig,
    base: &EnvConfig,
    curriculum: &Curriculum,
    stage: usize,
) -> Result<BTreeMap<String, f64>, TrainError> {
    let start = Instant::now();
    let mut scalars = BTreeMap::new();
    let mut played: Vec<(EnvConfig, Vec<(&str, f64)>)> = Vec::new();
    for (i, name) in cfg.scenarios.iter().enumerate() {
        let env = scenario_env(name, base, curriculum, stage)?;
        let scores = match played.iter().find(|(e, _)| *e == env) {
            Some((_, scores)) => scores.clone(),
            None => {
                let scores = headline(&play_scenario(agent, &env, cfg)?);
                played.push((env, scores.clone()));
                scores
            }
        };
        for (metric, value) in scores {
            scalars.insert(format!("val/{name}/{metric}"), value);
            if i == 0 {
                scalars.insert(format!("val/{metric}"), value);
            }
        }
    }
    scalars.insert("time/val_s".into(), start.elapsed().as_secs_f64());
    Ok(scalars)
}

/// `cfg.episodes` greedy episodes of `env` from `cfg.seed`.
fn play_scenario<A: Agent>(
    agent: &A,
    env: &EnvConfig,
    cfg: &ValidationConfig,
) -> Result<EvalReport, TrainError> {
    let mut venv = make_vec_env(env)?;
    let opts = EvalOptions::greedy(cfg.episodes, cfg.seed);
    Ok(EvalReport::new(
        play(agent, &mut venv, opts)?,
        opts,
        String::new(),
    ))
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

    /// What lets a validation in the dense stage play `stage` and `dense` once.
    #[test]
    fn the_dense_stage_is_the_dense_scenario() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/hwm_nav.yaml");
        let exp = crate::config::load::<crate::config::Experiment>(&path, &[])
            .unwrap()
            .config;
        let env = |name, stage| scenario_env(name, &exp.env, &exp.curriculum, stage).unwrap();
        assert_eq!(exp.curriculum.stages.len(), 3);
        assert_eq!(env("stage", 2), env("dense", 2));
        assert_ne!(env("stage", 1), env("dense", 1));
        assert_eq!(env("stage", 1), env("mild", 1));
        assert_ne!(env("stage", 0), env("dense", 0));
    }
}
