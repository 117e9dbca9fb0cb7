//! `experiment run`: every cell without a result is trained (or its killed run resumed from
//! the latest checkpoint), evaluated at once on each scenario and the density sweep, and
//! written as one result folder. Cells run one after another, or `jobs` at a time on threads
//! of this process (each cell's training is single-process already; a thread pool keeps the
//! cells' order and the Ctrl-C handling in one place). A cell whose result is of another config
//! or protocol than the file's today (its method changed since) runs again. The cells of a
//! method that evaluates another's runs (`runs_from`) run after all others and train nothing:
//! a run that is missing, not trained to the end, or not the one that method's result came from
//! fails the cell.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use hwmrl_envs::WORLD_VERSION;

use super::cell::{eval_cases, eval_env, Cell, EvalCase};
use super::provenance::{self, Commit};
use super::report::preset_name;
use super::results::{self, seed_folder, CellInfo, Files, SweepPoint};
use super::spec::LoadedSpec;
use crate::checkpoint;
use crate::config::{to_yaml, ConfigError, Experiment};
use crate::eval::{evaluate, EvalOptions, EvalReport};
use crate::progress::ProgressReporter;
use crate::trainer::{train, TrainError, TrainOptions};

/// Where things go and how many cells run at once.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Run directories: `runs/EXPERIMENT/METHOD/FAMILY/seed-S`.
    pub runs: PathBuf,
    /// Result folders: `results/EXPERIMENT/METHOD/FAMILY/seed-S`.
    pub results: PathBuf,
    /// Only cells whose `METHOD/FAMILY/seed-S` matches this glob.
    pub only: Option<glob::Pattern>,
    pub jobs: usize,
    /// Say which cells would run and why, and run none.
    pub dry_run: bool,
    /// Set by Ctrl-C: running cells checkpoint and stop, no new cell starts.
    pub stop: Arc<AtomicBool>,
}

/// What a run did.
#[derive(Debug, Default)]
pub struct RunSummary {
    /// Cells that already had a result.
    pub skipped: usize,
    pub finished: Vec<String>,
    /// Cells stopped by Ctrl-C (their runs resume next time).
    pub interrupted: Vec<String>,
    /// Cells that failed, with the error.
    pub failed: Vec<(String, String)>,
}

#[derive(Debug, thiserror::Error)]
pub enum CellError {
    #[error(transparent)]
    Train(#[from] TrainError),
    #[error("{0}")]
    Io(String),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> CellError + '_ {
    move |e| CellError::Io(format!("{}: {e}", path.display()))
}

enum Outcome {
    Finished,
    Interrupted,
}

/// Run every selected cell of `cells` that has no result.
pub fn run(spec: &LoadedSpec, cells: &[Cell], opts: &RunOptions) -> RunSummary {
    let mut summary = RunSummary::default();
    let selected: Vec<&Cell> = cells
        .iter()
        .filter(|c| opts.only.as_ref().is_none_or(|p| p.matches(&c.id())))
        .collect();
    let pending: Vec<&Cell> = selected
        .iter()
        .copied()
        .filter(|c| {
            if !results::is_done(&c.parent(&opts.results), c.seed) {
                if opts.dry_run {
                    eprintln!("{}: no result", c.id());
                }
                return true;
            }
            let stale = c.stale_result(&opts.results, &spec.spec().eval);
            if let Some(why) = &stale {
                eprintln!("{}: its result {why}; running it again", c.id());
            }
            stale.is_some()
        })
        .collect();
    summary.skipped = selected.len() - pending.len();
    eprintln!(
        "experiment {}: {} cells selected, {} with a result, {} to run",
        spec.name,
        selected.len(),
        summary.skipped,
        pending.len()
    );
    if opts.dry_run {
        return summary;
    }
    let commit = provenance::current();
    let done = Mutex::new(summary);
    // Cells that evaluate another method's runs wait until every run is trained: two cells
    // never train one run directory at once.
    let (shared, own): (Vec<&Cell>, Vec<&Cell>) = pending.iter().partition(|c| c.shares_run());
    let total = pending.len();
    run_pool(spec, &own, 0, total, opts, &commit, &done);
    run_pool(spec, &shared, own.len(), total, opts, &commit, &done);
    done.into_inner().unwrap_or_else(|p| p.into_inner())
}

/// Run `cells`, `opts.jobs` at a time; `offset` and `total` number them in the log.
fn run_pool(
    spec: &LoadedSpec,
    cells: &[&Cell],
    offset: usize,
    total: usize,
    opts: &RunOptions,
    commit: &Commit,
    done: &Mutex<RunSummary>,
) {
    let next = AtomicUsize::new(0);
    let worker = || loop {
        let i = next.fetch_add(1, Ordering::SeqCst);
        if i >= cells.len() || opts.stop.load(Ordering::SeqCst) {
            break;
        }
        let (cell, n) = (cells[i], offset + i + 1);
        let id = cell.id();
        eprintln!("[{n}/{total}] {id}: start");
        let outcome = run_cell(spec, cell, opts, commit);
        let mut s = done.lock().unwrap_or_else(|p| p.into_inner());
        match outcome {
            Ok(Outcome::Finished) => {
                eprintln!("[{n}/{total}] {id}: done");
                s.finished.push(id);
            }
            Ok(Outcome::Interrupted) => s.interrupted.push(id),
            Err(e) => {
                eprintln!("[{n}/{total}] {id}: failed: {e}");
                s.failed.push((id, e.to_string()));
            }
        }
    };
    std::thread::scope(|scope| {
        for _ in 0..opts.jobs.max(1) {
            scope.spawn(worker);
        }
    });
}

/// Every result a method shares with another experiment's row (`results_from`) must be of
/// this cell's config and protocol; otherwise the two rows are not the same and sharing them
/// would mix two experiments in one table.
pub fn check_shared(spec: &LoadedSpec, cells: &[Cell], results: &Path) -> Result<(), ConfigError> {
    for (i, m) in spec.spec().methods.iter().enumerate() {
        let Some(from) = &m.results_from else {
            continue;
        };
        // A result of another world is only stale: `run` redoes it for both rows.
        let this_world = |c: &&Cell| results::world_of(&c.dir(results)) == WORLD_VERSION;
        for cell in cells
            .iter()
            .filter(|c| c.method == m.name)
            .filter(this_world)
        {
            if let Some(why) = cell.stale_result(results, &spec.spec().eval) {
                let dir = cell.dir(results);
                return Err(spec.error(
                    &format!("methods.{i}.results_from"),
                    format!(
                        "`{from}`: {} {why} than `{}` here; give the method its own results",
                        dir.display(),
                        m.name
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Train (or resume), evaluate and write one cell.
fn run_cell(
    spec: &LoadedSpec,
    cell: &Cell,
    opts: &RunOptions,
    commit: &Commit,
) -> Result<Outcome, CellError> {
    let run_dir = cell.run_dir(&opts.runs);
    if cell.shares_run() {
        check_trained(cell, &run_dir)?;
        check_same_run(cell, &run_dir, &opts.results)?;
    }
    let config_yaml = to_yaml(&cell.config);
    let resume = prepare_run(&run_dir, &cell.config, &config_yaml)?;
    let steps_before = if resume {
        resumed_env_steps(&run_dir)?
    } else {
        0
    };
    let progress = if opts.jobs > 1 {
        ProgressReporter::Silent
    } else {
        ProgressReporter::from_config(cell.config.logging.progress)
    };
    let train_opts = TrainOptions {
        run_dir: run_dir.clone(),
        resume,
        max_updates: None,
        stop: opts.stop.clone(),
        progress,
    };
    let start = Instant::now();
    let trained = train(&cell.config, &train_opts)?;
    let train_wall_s = start.elapsed().as_secs_f64();
    if trained.interrupted {
        return Ok(Outcome::Interrupted);
    }
    let start = Instant::now();
    let mut files = evaluations(spec, cell, &run_dir)?;
    let eval_wall_s = start.elapsed().as_secs_f64();
    let env_steps_trained = trained.env_steps - steps_before;
    let info = CellInfo {
        experiment: spec.name.clone(),
        method: cell.method.clone(),
        family: cell.family.clone(),
        seed: cell.seed,
        world: WORLD_VERSION,
        commit: commit.clone(),
        train_wall_s,
        eval_wall_s,
        env_steps: trained.env_steps,
        env_steps_trained,
        env_steps_per_s: env_steps_trained as f64 / train_wall_s.max(1e-9),
        resumed: resume,
    };
    files.insert("cell.json".into(), pretty(&info));
    let eval_yaml = to_yaml(&cell.eval_config);
    if eval_yaml != config_yaml {
        files.insert(results::EVAL_CONFIG.into(), eval_yaml.into_bytes());
    }
    files.insert("config.yaml".into(), config_yaml.into_bytes());
    let curve = results::validation_rows(&run_dir.join("metrics.jsonl"));
    files.insert("curve.json".into(), pretty(&curve));
    let parent = cell.parent(&opts.results);
    results::write_cell(&parent, cell.seed, &files).map_err(io(&parent))?;
    Ok(Outcome::Finished)
}

/// Make the run directory ready; `true` when its checkpoint is resumed. A run of another
/// config (the method or the overrides changed since) or of another world version is started
/// over.
fn prepare_run(run_dir: &Path, config: &Experiment, config_yaml: &str) -> Result<bool, CellError> {
    let (same_config, same_world) = same_run(run_dir, config);
    if checkpoint::exists(run_dir) && same_config && same_world {
        return Ok(true);
    }
    if run_dir.exists() {
        if !(same_config && same_world) {
            let of = if same_config { "world" } else { "config" };
            eprintln!(
                "{}: holds a run of another {of}; starting it over",
                run_dir.display()
            );
        }
        std::fs::remove_dir_all(run_dir).map_err(io(run_dir))?;
    }
    std::fs::create_dir_all(run_dir).map_err(io(run_dir))?;
    let (config_path, world_path) = (run_dir.join("config.yaml"), run_dir.join("world"));
    checkpoint::write_atomic(&config_path, config_yaml.as_bytes()).map_err(io(&config_path))?;
    checkpoint::write_atomic(&world_path, WORLD_VERSION.to_string().as_bytes())
        .map_err(io(&world_path))?;
    Ok(false)
}

/// Whether the run directory's run is of `config`, and of this world version.
fn same_run(run_dir: &Path, config: &Experiment) -> (bool, bool) {
    let same_config = std::fs::read_to_string(run_dir.join("config.yaml"))
        .is_ok_and(|stored| results::same_config(&stored, config));
    let same_world = std::fs::read_to_string(run_dir.join("world"))
        .is_ok_and(|w| w.trim() == WORLD_VERSION.to_string());
    (same_config, same_world)
}

/// A cell that evaluates another method's run (`runs_from`) trains none: the run must be on
/// disk, of the cell's config and world, and trained to the end. (Training it here would make
/// a run other than the one the method's own result came from.)
fn check_trained(cell: &Cell, run_dir: &Path) -> Result<(), CellError> {
    let untrained = |why: String| {
        CellError::Io(format!(
            "{}: {why}; a method with `runs_from` evaluates a trained run and trains none",
            run_dir.display()
        ))
    };
    let (same_config, same_world) = same_run(run_dir, &cell.config);
    if !(checkpoint::exists(run_dir) && same_config && same_world) {
        return Err(untrained("holds no run of this config and world".into()));
    }
    let (steps, total) = (resumed_env_steps(run_dir)?, cell.config.trainer.total_steps);
    if steps < total {
        return Err(untrained(format!(
            "its run stopped at {steps} of {total} env steps"
        )));
    }
    Ok(())
}

/// The run a `runs_from` cell evaluates is the one its method's result came from, where that
/// method has a result: their validation curves (`curve.json` against the run's log) are the
/// same. (A run trained again after that result, or copied from elsewhere, has another curve;
/// runs without validation cannot be told apart this way.)
fn check_same_run(cell: &Cell, run_dir: &Path, results: &Path) -> Result<(), CellError> {
    let source = results.join(&cell.run_folder).join(seed_folder(cell.seed));
    let Ok(text) = std::fs::read_to_string(source.join("curve.json")) else {
        return Ok(());
    };
    let recorded: Vec<serde_json::Value> = serde_json::from_str(&text).unwrap_or_default();
    if recorded == results::validation_rows(&run_dir.join("metrics.jsonl")) {
        return Ok(());
    }
    Err(CellError::Io(format!(
        "{}: not the run {} came from (their validation curves differ); train that cell again \
         or give this method its own runs",
        run_dir.display(),
        source.display()
    )))
}

/// The env steps of the checkpoint a run resumes from.
fn resumed_env_steps(run_dir: &Path) -> Result<u64, CellError> {
    let ckpt = checkpoint::latest(run_dir).map_err(TrainError::from)?;
    let state: serde_json::Value = checkpoint::load_state(&ckpt).map_err(TrainError::from)?;
    Ok(state["env_steps"].as_u64().unwrap_or(0))
}

/// Every evaluation of the protocol on the cell's latest checkpoint: `eval/P.json` per
/// scenario and `sweep.json`.
fn evaluations(spec: &LoadedSpec, cell: &Cell, run_dir: &Path) -> Result<Files, CellError> {
    let eval = &spec.spec().eval;
    let mut files = Files::new();
    let mut sweep = Vec::new();
    for case in eval_cases(eval) {
        let env = eval_env(&cell.eval_config.env, eval, case);
        let episodes = match case {
            EvalCase::Scenario(_) => eval.episodes,
            EvalCase::Pedestrians(_) => eval.sweep.episodes,
        };
        let opts = EvalOptions {
            episodes,
            seed: eval.seed,
            policy: eval.policy,
            trace: None,
        };
        let report: EvalReport = evaluate(&cell.eval_config, &env, run_dir, opts)?;
        match case {
            EvalCase::Scenario(p) => {
                let name = preset_name(&p);
                files.insert(format!("eval/{name}.json").into(), pretty(&report));
            }
            EvalCase::Pedestrians(n) => sweep.push(SweepPoint {
                pedestrians: n,
                eval: report,
            }),
        }
    }
    files.insert("sweep.json".into(), pretty(&sweep));
    Ok(files)
}

fn pretty<T: serde::Serialize>(value: &T) -> Vec<u8> {
    let mut text = serde_json::to_string_pretty(value).expect("results serialise");
    text.push('\n');
    text.into_bytes()
}
