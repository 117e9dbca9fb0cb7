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
//! With `validation.background` (the default) a validation runs on a thread of its own, on a
//! copy of the policy, while training goes on ([`Background`]): an update leaves part of the
//! second core idle, and a blocking validation stopped training for its whole length. Its
//! `val/*` row is logged at the update it validated, whenever it finishes.

use std::collections::BTreeMap;
use std::thread::JoinHandle;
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

/// A finished validation: the `val/*` scalars of the policy after `update` (`env_steps`).
#[derive(Debug)]
pub struct Validated {
    pub update: usize,
    pub env_steps: u64,
    pub scalars: BTreeMap<String, f64>,
}

/// At most one validation in flight on its own thread.
#[derive(Default)]
pub struct Background {
    running: Option<(usize, u64, JoinHandle<Result<BTreeMap<String, f64>, TrainError>>)>,
}

/// What a validation needs, owned, for its thread.
pub struct Job<A> {
    pub agent: A,
    pub cfg: ValidationConfig,
    pub base: EnvConfig,
    pub curriculum: Curriculum,
    pub stage: usize,
}

impl<A: Agent> Job<A> {
    pub fn run(self) -> Result<BTreeMap<String, f64>, TrainError> {
        validate(&self.agent, &self.cfg, &self.base, &self.curriculum, self.stage)
    }
}

impl Background {
    /// Start validating the policy after `update`; the validation still running, if any, is
    /// waited for first and returned (validations finish in order, one at a time).
    pub fn start<A: Agent>(
        &mut self,
        job: Job<A>,
        update: usize,
        env_steps: u64,
    ) -> Result<Option<Validated>, TrainError> {
        let previous = self.wait()?;
        let handle = std::thread::Builder::new()
            .name("validation".into())
            .spawn(move || job.run())
            .map_err(|e| TrainError::Io(format!("validation thread: {e}")))?;
        self.running = Some((update, env_steps, handle));
        Ok(previous)
    }

    /// The validation in flight, if it has finished.
    pub fn poll(&mut self) -> Result<Option<Validated>, TrainError> {
        match &self.running {
            Some((_, _, handle)) if handle.is_finished() => self.wait(),
            _ => Ok(None),
        }
    }

    /// Wait for the validation in flight, if any.
    pub fn wait(&mut self) -> Result<Option<Validated>, TrainError> {
        let Some((update, env_steps, handle)) = self.running.take() else {
            return Ok(None);
        };
        let scalars = handle
            .join()
            .map_err(|_| TrainError::Io("the validation thread panicked".into()))??;
        Ok(Some(Validated {
            update,
            env_steps,
            scalars,
        }))
    }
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
