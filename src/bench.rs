//! `bench-train`: train a config on several seeds, timing each run and evaluating it, so that
//! speed and final performance are measured together and reported as medians.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Instant;

use serde::Serialize;

use crate::config::Experiment;
use crate::eval::{evaluate, EvalOptions};
use crate::progress::ProgressReporter;
use crate::stats::{summarize, Summary};
use crate::trainer::{train, TrainError, TrainOptions};

#[derive(Clone, Debug, Serialize)]
pub struct SeedRun {
    pub seed: u64,
    pub wall_s: f64,
    pub env_steps: u64,
    pub env_steps_per_s: f64,
    pub eval_mean_return: f64,
    pub eval_metrics: std::collections::BTreeMap<String, f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct TrainBench {
    pub runs: Vec<SeedRun>,
    pub median_wall_s: f64,
    pub median_env_steps_per_s: f64,
    pub min_eval_return: f64,
    pub eval_return: Summary,
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    let n = xs.len();
    if n % 2 == 1 {
        xs[n / 2]
    } else {
        0.5 * (xs[n / 2 - 1] + xs[n / 2])
    }
}

/// Train `exp` once per seed in a temporary run directory, then evaluate `episodes` episodes.
pub fn bench_train(
    exp: &Experiment,
    seeds: &[u64],
    episodes: usize,
) -> Result<TrainBench, TrainError> {
    let mut runs = Vec::new();
    for &seed in seeds {
        let dir = tempfile::tempdir().map_err(|e| TrainError::Io(e.to_string()))?;
        let exp = Experiment {
            seed,
            ..exp.clone()
        };
        let opts = TrainOptions {
            run_dir: dir.path().to_path_buf(),
            resume: false,
            max_updates: None,
            stop: Arc::new(AtomicBool::new(false)),
            progress: ProgressReporter::Silent,
        };
        let start = Instant::now();
        let summary = train(&exp, &opts)?;
        let wall_s = start.elapsed().as_secs_f64();
        let report = evaluate(
            &exp,
            &exp.env,
            dir.path(),
            EvalOptions::greedy(episodes, 1_000 + seed),
        )?;
        runs.push(SeedRun {
            seed,
            wall_s,
            env_steps: summary.env_steps,
            env_steps_per_s: summary.env_steps as f64 / wall_s,
            eval_mean_return: report.mean_return,
            eval_metrics: report.metrics,
        });
    }
    let returns: Vec<f64> = runs.iter().map(|r| r.eval_mean_return).collect();
    Ok(TrainBench {
        median_wall_s: median(runs.iter().map(|r| r.wall_s).collect()),
        median_env_steps_per_s: median(runs.iter().map(|r| r.env_steps_per_s).collect()),
        min_eval_return: returns.iter().copied().fold(f64::INFINITY, f64::min),
        eval_return: summarize(&returns),
        runs,
    })
}
