//! The `hwmrl` command line.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use clap::{Args, Parser, Subcommand};

use hwmrl::config::{self, Experiment, Loaded};
use hwmrl::distributed::Collective;
use hwmrl::preflight;
use hwmrl::progress::ProgressReporter;
use hwmrl::trainer::{train_with, TrainOptions};

// Training allocates many short-lived tensors; mimalloc makes that markedly cheaper than glibc.
#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// mimalloc v3's `mi_option_purge_delay` (the sys crate names no constant for it).
const MI_OPTION_PURGE_DELAY: libmimalloc_sys::mi_option_t = 15;

#[derive(Parser)]
#[command(
    name = "hwmrl",
    version,
    about = "Reinforcement learning for visual navigation among moving obstacles"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Train an agent as a config describes.
    Train(TrainArgs),
    /// Print the fully resolved config.
    Config(ConfigArgs),
    /// Train a config on several seeds; report wall time, env steps/s and eval return (JSON).
    BenchTrain(BenchTrainArgs),
    /// Write PNGs of RGB, depth, semantics and the top-down map of a navigation episode.
    Render(RenderArgs),
    /// Measure rendering and full env steps of the navigation world.
    BenchEnv(BenchEnvArgs),
    /// Evaluate a run's latest checkpoint (or with `--config` instead of `--run-dir`, the
    /// config's agent untrained, as built from its seed: the planners `oracle` and
    /// `semantic_map_astar`): greedy actions, or with `--sample` actions sampled from the policy
    /// (reproducible for a seed).
    Eval(EvalArgs),
    /// Compare two groups of evaluations over seeds (one `eval --json` output per seed): per
    /// metric, each group's mean and 95% confidence half-width, and Welch's t-test.
    Compare(CompareArgs),
    /// Experiments as code: train, evaluate and report every (method, family, seed) cell of an
    /// experiment file (`configs/experiments/`).
    #[command(subcommand)]
    Experiment(ExperimentCommand),
    /// Navigation: replay one greedy episode of a run as a trace (JSONL) and a top-down PNG
    /// with the path, graph nodes, sub-goals and predicted risk.
    Replay(ReplayArgs),
}

#[derive(Subcommand)]
enum ExperimentCommand {
    /// Train and evaluate every cell without a result, or with one of another config or
    /// protocol than the file's today (a killed cell's run resumes), writing one result folder
    /// per cell.
    Run(ExperimentRunArgs),
    /// Write OUT/EXPERIMENT.md and its figures from the result folders alone.
    Report(ExperimentReportArgs),
}

#[derive(Args)]
struct TrainArgs {
    #[arg(long)]
    config: Option<PathBuf>,
    /// Override a config key, e.g. `--set trainer.total_steps=20000` (value parsed as YAML).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// The run directory (default: runs/<config name>-<seed>).
    #[arg(long)]
    run_dir: Option<PathBuf>,
    #[arg(long)]
    seed: Option<u64>,
    /// Continue the run in this directory from its latest checkpoint.
    #[arg(long, value_name = "RUN_DIR")]
    resume: Option<PathBuf>,
    /// Stop after this many updates (the schedules still span the whole run).
    #[arg(long)]
    updates: Option<usize>,
    /// Envs of each MPI rank (under `mpirun`; the same as `--set env.num_envs=N`, which
    /// is per rank there).
    #[arg(long, value_name = "N")]
    envs_per_rank: Option<usize>,
    /// Where the networks run: flex (default) or wgpu (the same as `--set device=NAME`).
    #[arg(long, value_name = "NAME")]
    device: Option<String>,
}

#[derive(Args)]
struct ConfigArgs {
    #[arg(long)]
    config: PathBuf,
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
}

#[derive(Args)]
struct BenchTrainArgs {
    #[arg(long)]
    config: PathBuf,
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Comma-separated seeds.
    #[arg(long, value_delimiter = ',', default_value = "0,1,2,3,4")]
    seeds: Vec<u64>,
    #[arg(long, default_value_t = 20)]
    episodes: usize,
}

#[derive(Args)]
struct RenderArgs {
    #[arg(long)]
    config: PathBuf,
    #[arg(long)]
    out: PathBuf,
    #[arg(long, default_value_t = 60)]
    steps: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
}

#[derive(Args)]
struct BenchEnvArgs {
    #[arg(long)]
    config: PathBuf,
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Measuring time in seconds.
    #[arg(long, default_value_t = 6.0)]
    seconds: f64,
    #[arg(long)]
    json: bool,
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
}

#[derive(Args)]
struct EvalArgs {
    #[arg(long, required_unless_present = "config", conflicts_with = "config")]
    run_dir: Option<PathBuf>,
    /// Evaluate this config's agent untrained (no run directory).
    #[arg(long)]
    config: Option<PathBuf>,
    #[arg(long, default_value_t = 20)]
    episodes: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print one JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Navigation: the scene split to evaluate on (train, val, test).
    #[arg(long)]
    split: Option<String>,
    /// Navigation: the obstacle preset to evaluate in (static, mild, dense).
    #[arg(long)]
    scenario: Option<String>,
    /// Override keys of the run's env for evaluation, e.g. `--set env.num_envs=4`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Write a JSONL line per step: the action, the step's events and the agent's record (sub-goal,
    /// parts of S, r̂, q̂, … for `hwm`; agents without one log only the action and events).
    #[arg(long)]
    trace: Option<PathBuf>,
    /// Sample actions from the policy instead of taking the most probable ones.
    #[arg(long)]
    sample: bool,
    /// Where the networks run: flex or wgpu (default: the run's `device`).
    #[arg(long, value_name = "NAME")]
    device: Option<String>,
}

#[derive(Args)]
struct CompareArgs {
    /// Group A's files.
    #[arg(long, num_args = 1.., required = true, value_name = "EVAL_JSON")]
    a: Vec<PathBuf>,
    /// Group B's files.
    #[arg(long, num_args = 1.., required = true, value_name = "EVAL_JSON")]
    b: Vec<PathBuf>,
    /// Comma-separated keys of the evaluation (top level, or under `metrics`).
    #[arg(long, value_delimiter = ',', default_value = "sr,spl,cr")]
    metrics: Vec<String>,
    /// Print one JSON array on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct ReplayArgs {
    #[arg(long, required_unless_present = "config", conflicts_with = "config")]
    run_dir: Option<PathBuf>,
    /// Replay this config's agent untrained (no run directory).
    #[arg(long)]
    config: Option<PathBuf>,
    /// The episode: the seed the env is reset with.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long)]
    split: Option<String>,
    #[arg(long)]
    scenario: Option<String>,
    #[arg(long)]
    out: PathBuf,
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
}

#[derive(Args)]
struct ExperimentRunArgs {
    file: PathBuf,
    /// Only the cells whose `METHOD/FAMILY/seed-S` matches this glob, e.g. `hwm/*` or
    /// `*/hm3d/*`.
    #[arg(long, value_name = "PATTERN")]
    only: Option<String>,
    /// Cells run side by side.
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Where result folders go.
    #[arg(long, default_value = "results")]
    results: PathBuf,
    /// Where run directories (checkpoints) go.
    #[arg(long, default_value = "runs")]
    runs: PathBuf,
    /// List the cells that would run and why (no result, or a result of another config
    /// or protocol), and run none.
    #[arg(long)]
    dry_run: bool,
}

#[derive(Args)]
struct ExperimentReportArgs {
    file: PathBuf,
    #[arg(long, default_value = "results")]
    results: PathBuf,
    #[arg(long, default_value = "docs/results")]
    out: PathBuf,
}

/// A failure, with the exit code it maps to: 2 for bad input, 1 for anything else.
struct Failure {
    code: u8,
    message: String,
}

impl From<config::ConfigError> for Failure {
    fn from(e: config::ConfigError) -> Self {
        Failure {
            code: 2,
            message: e.to_string(),
        }
    }
}

fn fail(code: u8, message: impl ToString) -> Failure {
    Failure {
        code,
        message: message.to_string(),
    }
}

fn main() -> ExitCode {
    // Keep freed memory mapped rather than hand it back to the OS: each update frees and
    // reallocates the same tensors, and the kernel zeroed every re-faulted page (79k-85k page
    // faults and 4-11% more CPU time over 10 hwm updates, `perf stat`).
    // SAFETY: sets a plain option before any other thread exists.
    unsafe { libmimalloc_sys::mi_option_set(MI_OPTION_PURGE_DELAY, -1) };
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}

fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Command::Train(args) => train(args),
        Command::Config(args) => print_config(args),
        Command::BenchTrain(args) => bench_train(args),
        Command::Render(args) => render(args),
        Command::BenchEnv(args) => bench_env(args),
        Command::Eval(args) => eval(args),
        Command::Compare(args) => compare(args),
        Command::Experiment(ExperimentCommand::Run(args)) => experiment_run(args),
        Command::Experiment(ExperimentCommand::Report(args)) => experiment_report(args),
        Command::Replay(args) => replay(args),
    }
}

/// `hwmrl train`, under `mpirun` as one of several ranks.
fn train(args: TrainArgs) -> Result<(), Failure> {
    // One rank's failure must stop the others, which may be waiting for it in a
    // collective operation (a rank that returned would wait for them in MPI's finalise).
    let ranks = hwmrl::distributed::init().map_err(|e| fail(2, e))?;
    let trained = train_command(args, &*ranks);
    if let (Err(f), true) = (&trained, ranks.size() > 1) {
        eprintln!(
            "error: rank {} of {}: {}",
            ranks.rank(),
            ranks.size(),
            f.message
        );
        ranks.abort(f.code.into());
    }
    trained
}

fn print_config(args: ConfigArgs) -> Result<(), Failure> {
    let loaded: Loaded<Experiment> = preflight::load(&args.config, &args.sets)?;
    print!("{}", config::to_yaml(&loaded.config));
    Ok(())
}

fn bench_train(args: BenchTrainArgs) -> Result<(), Failure> {
    let loaded: Loaded<Experiment> = preflight::load(&args.config, &args.sets)?;
    if args.seeds.is_empty() || args.episodes == 0 {
        return Err(fail(2, "--seeds and --episodes must not be empty or zero"));
    }
    let report = hwmrl::bench::bench_train(&loaded.config, &args.seeds, args.episodes)
        .map_err(|e| fail(1, e))?;
    println!("{}", to_json(&report, true));
    Ok(())
}

fn render(args: RenderArgs) -> Result<(), Failure> {
    let nav = nav_config(&args.config, &args.sets)?;
    let files = hwmrl::envs::nav::render_to_dir(&nav, args.seed, args.steps, &args.out)
        .map_err(|e| fail(1, e))?;
    println!("wrote {} images to {}", files.len(), args.out.display());
    Ok(())
}

fn bench_env(args: BenchEnvArgs) -> Result<(), Failure> {
    let nav = nav_config(&args.config, &args.sets)?;
    if args.threads == 0 || args.seconds <= 0.0 {
        return Err(fail(2, "--threads and --seconds must be > 0"));
    }
    let report =
        hwmrl::envs::nav::bench_env(&nav, args.threads, args.seconds).map_err(|e| fail(1, e))?;
    println!("{}", to_json(&report, !args.json));
    Ok(())
}

fn eval(args: EvalArgs) -> Result<(), Failure> {
    let source = Source::new(args.run_dir, args.config);
    let loaded = run_config(
        source.config(),
        args.split,
        args.scenario,
        args.device,
        args.sets,
    )?;
    if args.episodes == 0 {
        return Err(fail(2, "--episodes: must be >= 1"));
    }
    let opts = hwmrl::eval::EvalOptions {
        episodes: args.episodes,
        seed: args.seed,
        policy: if args.sample {
            hwmrl::eval::EvalPolicy::Sample
        } else {
            hwmrl::eval::EvalPolicy::Greedy
        },
        trace: args.trace.as_deref(),
    };
    let (exp, env) = (&loaded.config, &loaded.config.env);
    let report = match &source {
        Source::Run(dir) => hwmrl::eval::evaluate(exp, env, dir, opts),
        Source::Config(_) => hwmrl::eval::evaluate_untrained(exp, env, opts),
    }
    .map_err(|e| fail(1, e))?;
    if args.json {
        println!("{}", to_json(&report, false));
    } else {
        println!(
            "{} episodes: return {:.2} ± {:.2}, length {:.1}",
            report.episodes, report.mean_return, report.std_return, report.mean_length
        );
        for (k, v) in &report.metrics {
            println!("  {k}: {v:.3}");
        }
    }
    Ok(())
}

fn compare(args: CompareArgs) -> Result<(), Failure> {
    let rows = hwmrl::compare::compare(&args.a, &args.b, &args.metrics).map_err(|e| fail(2, e))?;
    if args.json {
        println!("{}", to_json(&rows, false));
    } else {
        print!("{}", hwmrl::compare::table(&rows));
    }
    Ok(())
}

fn replay(args: ReplayArgs) -> Result<(), Failure> {
    let source = Source::new(args.run_dir, args.config);
    let loaded = run_config(source.config(), args.split, args.scenario, None, args.sets)?;
    let exp = &loaded.config;
    let Some(nav) = exp.env.nav() else {
        return Err(fail(
            2,
            format!(
                "{}: env.id: replay needs the navigation env (`nav`), got `{}`",
                source.config().display(),
                exp.env.id()
            ),
        ));
    };
    let report = match &source {
        Source::Run(dir) => hwmrl::replay::replay(exp, nav, dir, args.seed, &args.out),
        Source::Config(_) => hwmrl::replay::replay_untrained(exp, nav, args.seed, &args.out),
    }
    .map_err(|e| fail(1, e))?;
    println!(
        "{} steps ({}): {} and {}",
        report.steps,
        if report.success { "success" } else { "failure" },
        report.trace.display(),
        report.image.display()
    );
    Ok(())
}

/// A report as JSON, indented or on one line.
fn to_json(value: &impl serde::Serialize, pretty: bool) -> String {
    let text = if pretty {
        serde_json::to_string_pretty(value)
    } else {
        serde_json::to_string(value)
    };
    text.expect("reports serialise")
}

/// `hwmrl train`, as one of `ranks` (rank 0 writes the run directory and reports).
fn train_command(args: TrainArgs, ranks: &dyn Collective) -> Result<(), Failure> {
    let TrainArgs {
        config,
        mut sets,
        run_dir,
        seed,
        resume,
        updates,
        envs_per_rank,
        device,
    } = args;
    // The shorthands are `--set`s.
    let shorthands = [
        seed.map(|s| format!("seed={s}")),
        envs_per_rank.map(|n| format!("env.num_envs={n}")),
        device.map(|d| format!("device={d}")),
    ];
    sets.extend(shorthands.into_iter().flatten());
    let run_dir_given = run_dir.is_some();
    let (config_path, run_dir, resuming) = match (resume, config, run_dir) {
        (Some(dir), _, None) => (dir.join("config.yaml"), dir, true),
        (Some(_), _, Some(_)) => {
            return Err(fail(
                2,
                "--resume names the run directory; do not also give --run-dir",
            ))
        }
        (None, Some(config), run_dir) => {
            // Rank 0's: the default name holds the time.
            let dir = run_dir.unwrap_or_else(|| default_run_dir(&config, seed));
            (
                config,
                hwmrl::distributed::broadcast_path(ranks, dir),
                false,
            )
        }
        (None, None, _) => return Err(fail(2, "train needs --config FILE (or --resume RUN_DIR)")),
    };
    let loaded: Loaded<Experiment> = preflight::load(&config_path, &sets)?;
    if !loaded.config.agent.trainable() {
        let why = format!(
            "agent `{}` has nothing to train; evaluate it with `hwmrl eval --config FILE`",
            loaded.config.agent.name()
        );
        let err = hwmrl::envs::check::Invalid::new("agent.name", why);
        return Err(loaded.locate(err).into());
    }
    if !resuming && ranks.rank() == 0 {
        // Without a checkpoint a run directory holds nothing to resume: start over.
        if hwmrl::checkpoint::exists(&run_dir) {
            return Err(fail(
                2,
                format!(
                    "--run-dir {}: already holds a run; use --resume {0} to continue it",
                    run_dir.display()
                ),
            ));
        }
        write_config(&run_dir, run_dir_given, &loaded.config)?;
    }
    let stop = stop_on_ctrl_c()?;
    let opts = TrainOptions {
        run_dir: run_dir.clone(),
        resume: resuming,
        max_updates: updates,
        stop,
        progress: ProgressReporter::from_config(loaded.config.logging.progress),
    };
    let summary = train_with(&loaded.config, &opts, ranks).map_err(|e| fail(1, e))?;
    if ranks.rank() > 0 {
        return Ok(());
    }
    println!(
        "{} after {} updates, {} env steps; run directory: {}",
        if summary.interrupted {
            "stopped"
        } else {
            "finished"
        },
        summary.updates,
        summary.env_steps,
        run_dir.display()
    );
    Ok(())
}

fn experiment_run(args: ExperimentRunArgs) -> Result<(), Failure> {
    use hwmrl::experiment::{self, cell, run};
    let only = args
        .only
        .map(|p| glob::Pattern::new(&p).map_err(|e| fail(2, format!("--only {p}: {e}"))))
        .transpose()?;
    if args.jobs == 0 {
        return Err(fail(2, "--jobs: must be >= 1"));
    }
    let spec = experiment::load(&args.file)?;
    let cells = cell::resolve(&spec)?;
    run::check_shared(&spec, &cells, &args.results)?;
    let stop = stop_on_ctrl_c()?;
    let opts = run::RunOptions {
        runs: args.runs,
        results: args.results,
        only,
        jobs: args.jobs,
        dry_run: args.dry_run,
        stop,
    };
    let summary = run::run(&spec, &cells, &opts);
    if args.dry_run {
        return Ok(());
    }
    println!(
        "{} cells finished, {} already had a result, {} interrupted, {} failed",
        summary.finished.len(),
        summary.skipped,
        summary.interrupted.len(),
        summary.failed.len()
    );
    match summary.failed.first() {
        Some((id, e)) => Err(fail(1, format!("{id}: {e}"))),
        None => Ok(()),
    }
}

fn experiment_report(args: ExperimentReportArgs) -> Result<(), Failure> {
    use hwmrl::experiment::{self, cell, report};
    let spec = experiment::load(&args.file)?;
    let cells = cell::resolve(&spec)?;
    let written = report::write(&spec, &cells, &args.results, &args.out).map_err(|e| fail(1, e))?;
    println!(
        "wrote {} and {} figures",
        written.report.display(),
        written.figures.len()
    );
    Ok(())
}

/// What `eval` and `replay` run: a run directory's latest checkpoint, or a config's agent
/// untrained (clap makes exactly one of the two present).
enum Source {
    Run(PathBuf),
    Config(PathBuf),
}

impl Source {
    fn new(run_dir: Option<PathBuf>, config: Option<PathBuf>) -> Self {
        match (run_dir, config) {
            (Some(dir), _) => Source::Run(dir),
            (None, Some(config)) => Source::Config(config),
            (None, None) => unreachable!("clap requires --run-dir or --config"),
        }
    }

    /// The config file: the run's stored one, or the one given.
    fn config(&self) -> PathBuf {
        match self {
            Source::Run(dir) => dir.join("config.yaml"),
            Source::Config(path) => path.clone(),
        }
    }
}

/// A flag Ctrl-C sets: training finishes its update, checkpoints and stops.
fn stop_on_ctrl_c() -> Result<Arc<AtomicBool>, Failure> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || {
        eprintln!("interrupted: finishing this update and saving a checkpoint");
        flag.store(true, Ordering::SeqCst);
    })
    .map_err(|e| fail(1, e))?;
    Ok(stop)
}

/// A run's stored config with evaluation overrides: `--split`, `--scenario` and `--device` are
/// shorthands for `--set env.nav.split=…`, `--set env.nav.obstacles.preset=…` and
/// `--set device=…`.
fn run_config(
    config: PathBuf,
    split: Option<String>,
    scenario: Option<String>,
    device: Option<String>,
    mut sets: Vec<String>,
) -> Result<Loaded<Experiment>, Failure> {
    for (key, value) in [
        ("env.nav.split", split),
        ("env.nav.obstacles.preset", scenario),
        ("device", device),
    ] {
        if let Some(v) = value {
            sets.push(format!("{key}={v}"));
        }
    }
    Ok(preflight::load(&config, &sets)?)
}

/// The `env.nav` section of a config whose env is the navigation world.
fn nav_config(
    path: &std::path::Path,
    sets: &[String],
) -> Result<hwmrl::envs::nav::NavConfig, Failure> {
    let loaded: Loaded<Experiment> = preflight::load(path, sets)?;
    match loaded.config.env.nav() {
        Some(nav) => Ok(nav.clone()),
        None => Err(fail(
            2,
            format!(
                "{}: env.id: this command needs the navigation env (`nav`), got `{}`",
                path.display(),
                loaded.config.env.id()
            ),
        )),
    }
}

fn default_run_dir(config: &std::path::Path, seed: Option<u64>) -> PathBuf {
    let stem = config
        .file_stem()
        .map_or("run".into(), |s| s.to_string_lossy().into_owned());
    let stamp = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    PathBuf::from("runs").join(match seed {
        Some(s) => format!("{stem}-seed{s}-{stamp}"),
        None => format!("{stem}-{stamp}"),
    })
}

/// The resolved config, stored in the run directory (atomically). A run directory named by
/// `--run-dir` that cannot be created is bad input (exit 2); other failures exit 1.
fn write_config(run_dir: &std::path::Path, given: bool, exp: &Experiment) -> Result<(), Failure> {
    std::fs::create_dir_all(run_dir).map_err(|e| {
        let (code, arg) = if given { (2, "--run-dir ") } else { (1, "") };
        fail(
            code,
            format!(
                "{arg}{}: cannot create the run directory: {e}",
                run_dir.display()
            ),
        )
    })?;
    let path = run_dir.join("config.yaml");
    hwmrl::checkpoint::write_atomic(&path, config::to_yaml(exp).as_bytes())
        .map_err(|e| fail(1, format!("{}: {e}", path.display())))
}
