//! Data-parallel training over MPI ranks (`--features mpi`; needs OpenMPI's `mpirun`):
//!
//!     cargo test --release --features mpi --test mpi
//!
//! This binary has no libtest harness: it launches itself under `mpirun -np 2` for the checks
//! that look inside one update (`HWMRL_MPI_WORKER` set: it is one of the ranks), and runs
//! `hwmrl train` under `mpirun` for the command-line checks. A name given as argument runs only
//! the checks whose names contain it.
//!
//! - `update_matches_one_process`: the averaged gradient is the mean of the two ranks'
//!   gradients computed separately, bit for bit; a 2-rank update over 4 envs each gives the
//!   first-update loss (and its parts and the gradient norm) of a 1-process update over the
//!   same 8 env streams; after every update of a 2-rank run the parameters and Adam's state are
//!   the same bits on both ranks.
//! - `train_resume_and_rank_count`: `hwmrl train` on 2 ranks writes one run directory (one
//!   event file, the other rank's state in the checkpoint); 3 + 2 resumed updates log what 5
//!   updates log; resuming with 3 ranks or with 1 is a clear error.
//! - `curriculum_advances_together`: a curriculum on mean return advances on both ranks at the
//!   same step (the trainer compares the ranks' progress after every update).
//! - `dead_rank_stops_the_job`: `kill -9` of one rank ends the job with an error, not a hang.
//!
//! Not a test, run only when named (`… --test mpi -- bench_allreduce`): the size of
//! `configs/hwm_nav.yaml`'s agent and the time of averaging its gradients over 2 ranks
//! (docs/measurements-2026-12.md, "Data-parallel training").

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Output, Stdio};
use std::time::{Duration, Instant};

use burn::optim::GradientsParams;
use burn::prelude::*;
use hwmrl::agents::{ActMode, Agent, Spaces, WithAgent};
use hwmrl::config::Experiment;
use hwmrl::distributed::{self, Collective, Local};
use hwmrl::env_factory::make_vec_env;
use hwmrl::envs::{gather_rows, ObsBatch};
use hwmrl::ppo::{self, Schedules};
use hwmrl::rollout::{HeadData, Minibatch, Rollout};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

type Check = fn() -> Result<(), String>;

const BENCH: &str = "bench_allreduce";

fn main() -> ExitCode {
    if let Ok(which) = std::env::var("HWMRL_MPI_WORKER") {
        return match worker(&which) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("worker {which}: {e}");
                ExitCode::FAILURE
            }
        };
    }
    let checks: [(&str, Check); 5] = [
        ("update_matches_one_process", || launch_self("update")),
        ("train_resume_and_rank_count", train_resume_and_rank_count),
        ("curriculum_advances_together", curriculum_advances_together),
        ("dead_rank_stops_the_job", dead_rank_stops_the_job),
        (BENCH, || launch_self("bench")),
    ];
    let filters: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let mut failed = 0;
    for (name, check) in checks {
        let wanted = match name {
            BENCH => filters.iter().any(|f| f == BENCH),
            _ => filters.is_empty() || filters.iter().any(|f| name.contains(f.as_str())),
        };
        if !wanted {
            continue;
        }
        let start = Instant::now();
        match check() {
            Ok(()) => println!(
                "test {name} ... ok ({:.1} s)",
                start.elapsed().as_secs_f64()
            ),
            Err(e) => {
                println!("test {name} ... FAILED\n{e}");
                failed += 1;
            }
        }
    }
    if failed > 0 {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// `mpirun -np N` on this machine, whoever runs it (CI runs as root).
fn mpirun(np: usize) -> Command {
    let mut c = Command::new("mpirun");
    c.args([
        "-np",
        &np.to_string(),
        "--oversubscribe",
        "--allow-run-as-root",
    ])
    .current_dir(root());
    c
}

fn hwmrl() -> &'static str {
    env!("CARGO_BIN_EXE_hwmrl")
}

fn run(mut c: Command) -> Result<Output, String> {
    c.output().map_err(|e| format!("{c:?}: {e}"))
}

fn ok(c: Command) -> Result<Output, String> {
    let described = format!("{c:?}");
    let out = run(c)?;
    if !out.status.success() {
        return Err(format!(
            "{described}: {}\n{}{}",
            out.status,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    Ok(out)
}

fn launch_self(which: &str) -> Result<(), String> {
    let mut c = mpirun(2);
    c.env("HWMRL_MPI_WORKER", which)
        .arg(std::env::current_exe().map_err(|e| e.to_string())?);
    print!("{}", String::from_utf8_lossy(&ok(c)?.stdout));
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Inside one update (each of 2 ranks runs this).

fn worker(which: &str) -> Result<(), String> {
    let ranks = distributed::init().map_err(|e| e.to_string())?;
    if ranks.size() != 2 {
        return Err(format!("expected 2 ranks, got {}", ranks.size()));
    }
    let (config, sets) = match which {
        "bench" => ("configs/hwm_nav.yaml", vec![]),
        _ => (
            "configs/cartpole_ppo.yaml",
            ["trainer.n_steps=16", "env.num_envs=8"]
                .map(String::from)
                .to_vec(),
        ),
    };
    let loaded = hwmrl::preflight::load(&root().join(config), &sets).map_err(|e| e.to_string())?;
    let exp = loaded.config;
    let venv = make_vec_env(&exp.env).map_err(|e| e.to_string())?;
    let spaces = Spaces {
        obs: venv.observation_space().clone(),
        action: venv.action_space().clone(),
        info: venv.info_space().clone(),
    };
    let device = Device::flex().autodiff();
    let agent = &exp.agent;
    let built = match which {
        "update" => {
            let job = UpdateChecks {
                exp: &exp,
                ranks: &*ranks,
            };
            agent.build(&spaces, &device, Some(exp.seed), job)
        }
        "bench" => agent.build(&spaces, &device, Some(exp.seed), BenchAllReduce(&*ranks)),
        _ => return Err(format!("unknown worker `{which}`")),
    };
    built.map_err(|e| e.to_string())?
}

struct BenchAllReduce<'a>(&'a dyn Collective);

impl WithAgent for BenchAllReduce<'_> {
    type Output = Result<(), String>;
    fn run<A: Agent>(self, model: A) -> Self::Output {
        let ranks = self.0;
        // Gradients for every parameter: of the sum of their squares.
        struct Squares(Option<Tensor<1>>);
        impl burn::module::ModuleVisitor for Squares {
            fn visit_float<const D: usize>(&mut self, p: &burn::module::Param<Tensor<D>>) {
                let s = p.val().powf_scalar(2.0).sum();
                self.0 = Some(match self.0.take() {
                    Some(acc) => acc + s,
                    None => s,
                });
            }
        }
        let grads = || {
            let mut sq = Squares(None);
            model.visit(&mut sq);
            let loss = sq.0.expect("the agent has parameters");
            GradientsParams::from_grads(loss.backward(), &model)
        };
        let layout = distributed::flatten_gradients(&model, &grads()).len();
        let params = distributed::flatten_parameters(&model).len();
        let median = |mut t: Vec<f64>| {
            t.sort_by(f64::total_cmp);
            t[t.len() / 2]
        };
        let (reps, mut small, mut raw, mut full) = (30, Vec::new(), Vec::new(), Vec::new());
        for i in 0..reps + 3 {
            let start = Instant::now();
            ranks.sum_f64(&mut [1.0]);
            let t_small = start.elapsed().as_secs_f64();
            let mut v = vec![1.0f32; layout];
            let start = Instant::now();
            ranks.sum_f32(&mut v);
            let t_raw = start.elapsed().as_secs_f64();
            let g = grads();
            let start = Instant::now();
            let _ = distributed::average_gradients(ranks, &model, g);
            let t_full = start.elapsed().as_secs_f64();
            if i >= 3 {
                small.push(t_small);
                raw.push(t_raw);
                full.push(t_full);
            }
        }
        if ranks.rank() == 0 {
            println!(
                "  hwm_nav agent: {params} parameters, {} values per all-reduce ({} bytes); median of {reps} on 2 ranks: MPI_Allreduce of 8 bytes {:.3} ms, of the gradients {:.2} ms, average_gradients (flatten + all-reduce + write back) {:.2} ms",
                layout,
                layout * 4,
                median(small) * 1e3,
                median(raw) * 1e3,
                median(full) * 1e3
            );
        }
        Ok(())
    }
}

struct UpdateChecks<'a> {
    exp: &'a Experiment,
    ranks: &'a dyn Collective,
}

impl WithAgent for UpdateChecks<'_> {
    type Output = Result<(), String>;
    fn run<A: Agent>(self, model: A) -> Self::Output {
        let (exp, ranks) = (self.exp, self.ranks);
        let full = collect(&model, exp)?;
        let rank = ranks.rank();
        let halves = [split(&full, 0..4), split(&full, 4..8)];
        let mine = &halves[rank];

        // 1. The averaged gradient is the mean of the ranks' gradients, computed separately.
        let grads = |r: &Rollout| some_gradients(&model, r);
        let separate: Vec<Vec<f32>> = halves
            .iter()
            .map(|h| distributed::flatten_gradients(&model, &grads(h)))
            .collect();
        let averaged = distributed::average_gradients(ranks, &model, grads(mine));
        let averaged = distributed::flatten_gradients(&model, &averaged);
        let mean: Vec<f32> = separate[0]
            .iter()
            .zip(&separate[1])
            .map(|(a, b)| (a + b) / 2.0)
            .collect();
        if averaged != mean {
            return Err("the averaged gradient is not the mean of the ranks' gradients".into());
        }
        if separate[0] == separate[1] {
            return Err("the two halves gave the same gradient: the check proves nothing".into());
        }

        // 2. One minibatch of all samples, one epoch: the 2-rank update's loss over 4 envs
        // each is the 1-process update's over all 8.
        let one_pass = |envs: usize| {
            let mut cfg = exp.trainer.clone();
            cfg.n_epochs = 1;
            cfg.batch_size = cfg.n_steps * envs;
            cfg
        };
        let sched = Schedules {
            learning_rate: exp.trainer.learning_rate,
            clip_range: exp.trainer.clip_range,
            ent_scale: 1.0,
        };
        let update = |r: &Rollout, cfg, c: &dyn Collective| {
            let mut optim = hwmrl::adam::Adam::new(exp.trainer.adam_eps as f32).init();
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            let (m, stats) = ppo::update(
                model.clone(),
                &mut optim,
                r,
                &cfg,
                &sched,
                &exp.loss_weights,
                &mut rng,
                c,
            )
            .map_err(|e| e.to_string())?;
            Ok::<_, String>((m, stats.scalars, optim))
        };
        let (_, reference, _) = update(&full, one_pass(8), &Local)?;
        let (_, split_stats, _) = update(mine, one_pass(4), ranks)?;
        let split_stats =
            distributed::mean_scalars(ranks, split_stats).map_err(|e| e.to_string())?;
        for key in [
            "train/loss",
            "train/policy_gradient_loss",
            "train/value_loss",
            "train/entropy_loss",
            "train/grad_norm",
        ] {
            let (a, b) = (split_stats[key], reference[key]);
            if (a - b).abs() > 1e-5 * b.abs().max(1.0) {
                return Err(format!(
                    "{key}: 2 ranks × 4 envs {a}, 1 process × 8 envs {b}"
                ));
            }
            if rank == 0 {
                println!("  {key}: 2 ranks × 4 envs {a:.9}, 1 process × 8 envs {b:.9}");
            }
        }

        // 3. Several minibatches and epochs on each rank's own data: after every update the
        // parameters and Adam's moments are the same bits on both ranks.
        let mut cfg = exp.trainer.clone();
        cfg.n_epochs = 2;
        cfg.batch_size = 16;
        let mut model = model.clone();
        let mut optim = hwmrl::adam::Adam::new(exp.trainer.adam_eps as f32).init();
        let mut rng = distributed::rank_rng(1, rank);
        for u in 1..=3 {
            let (m, _) = ppo::update(
                model,
                &mut optim,
                mine,
                &cfg,
                &sched,
                &exp.loss_weights,
                &mut rng,
                ranks,
            )
            .map_err(|e| e.to_string())?;
            model = m;
            // Adam's moments show in one more step with the same gradients on both ranks
            // (its record lists them in hash-map order, which differs between processes).
            let probe = optim
                .clone()
                .step(1e-3, model.clone(), some_gradients(&model, &full));
            for (what, m) in [("parameters", &model), ("Adam's state", &probe)] {
                let bytes: Vec<u8> = distributed::flatten_parameters(m)
                    .iter()
                    .flat_map(|x| x.to_le_bytes())
                    .collect();
                let all = ranks.all_gather(&bytes);
                if all[0] != all[1] {
                    return Err(format!("update {u}: the ranks' {what} differ"));
                }
            }
        }
        Ok(())
    }
}

/// The gradients of a loss over every sample of `r` (no PPO: any function of the parameters).
fn some_gradients<A: Agent>(model: &A, r: &Rollout) -> GradientsParams {
    let eval = model.evaluate(&r.train_batch(&whole(r)));
    let head = &eval.heads[0];
    let loss = head.log_prob.clone().mean() + head.value.clone().powf_scalar(2.0).mean();
    GradientsParams::from_grads(loss.backward(), model)
}

/// An 8-env CartPole rollout of the untrained policy, the same on every rank: the envs seeded
/// as one process seeds them, actions sampled from one generator.
fn collect<A: Agent>(model: &A, exp: &Experiment) -> Result<Rollout, String> {
    let mut venv = make_vec_env(&exp.env).map_err(|e| e.to_string())?;
    distributed::reset_envs(&Local, &mut venv, exp.seed).map_err(|e| e.to_string())?;
    let policy = model.valid();
    let n = venv.num_envs();
    let mut memory = model.new_memory(n);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut rollout = Rollout::new(n, policy.heads().len());
    let mut starts = vec![true; n];
    for _ in 0..exp.trainer.n_steps {
        let act = policy.act(venv.obs(), &starts, &mut memory, ActMode::Sample(&mut rng));
        let obs = venv.obs().clone();
        venv.step(&act.env_actions).map_err(|e| e.to_string())?;
        policy.observe(venv.info(), &mut memory);
        rollout.push(obs, starts, act, venv.info(), venv.rewards());
        starts = (0..n)
            .map(|i| venv.terminated()[i] || venv.truncated()[i])
            .collect();
    }
    let all: Vec<usize> = (0..n).collect();
    let last = policy.values(venv.obs(), &all, &memory);
    rollout.labels = policy.build_labels(&rollout.view());
    let (gamma, lambda) = (exp.trainer.gamma as f32, exp.trainer.gae_lambda as f32);
    rollout.compute_advantages(&last, &starts, gamma, lambda);
    Ok(rollout)
}

/// The envs `envs` of a rollout (advantages included), as a rank running only them stores it.
fn split(r: &Rollout, envs: Range<usize>) -> Rollout {
    let steps = r.steps();
    let per_step = |v: &[ObsBatch]| -> Vec<ObsBatch> {
        (0..steps)
            .map(|t| gather_rows(v, envs.clone().map(|e| (t, e))))
            .collect()
    };
    let pick = |v: &[f32]| -> Vec<f32> {
        (0..steps)
            .flat_map(|t| envs.clone().map(move |e| v[t * r.envs + e]))
            .collect()
    };
    let heads = r
        .heads
        .iter()
        .map(|h| HeadData {
            actions: (0..steps)
                .flat_map(|t| envs.clone().map(move |e| h.actions[t * r.envs + e]))
                .collect(),
            log_probs: pick(&h.log_probs),
            values: pick(&h.values),
            acted: (0..steps)
                .flat_map(|t| envs.clone().map(move |e| h.acted[t * r.envs + e]))
                .collect(),
            rewards: pick(&h.rewards),
            advantages: pick(&h.advantages),
            returns: pick(&h.returns),
        })
        .collect();
    Rollout {
        envs: envs.len(),
        obs: per_step(&r.obs),
        info: per_step(&r.info),
        extras: per_step(&r.extras),
        labels: per_step(&r.labels),
        episode_start: r
            .episode_start
            .iter()
            .map(|s| s[envs.clone()].to_vec())
            .collect(),
        heads,
    }
}

/// Every sample of a rollout as one minibatch.
fn whole(r: &Rollout) -> Minibatch {
    Minibatch {
        seq_len: 1,
        rows: (0..r.steps())
            .flat_map(|t| (0..r.envs).map(move |e| (t, e)))
            .collect(),
    }
}

// ---------------------------------------------------------------------------------------------
// The command line.

fn tempdir() -> Result<tempfile::TempDir, String> {
    tempfile::tempdir().map_err(|e| e.to_string())
}

/// `hwmrl train` on CartPole with 4 envs per rank and 32 steps per rollout.
fn train(np: Option<usize>, args: &[&str]) -> Command {
    let mut c = match np {
        Some(np) => {
            let mut c = mpirun(np);
            c.arg(hwmrl());
            c
        }
        None => {
            let mut c = Command::new(hwmrl());
            c.current_dir(root());
            c
        }
    };
    c.arg("train").args(args);
    c
}

fn cartpole(dir: &Path, updates: &str) -> Vec<String> {
    [
        "--config",
        "configs/cartpole_ppo.yaml",
        "--envs-per-rank",
        "4",
        "--set",
        "trainer.n_steps=32",
        "--run-dir",
        &dir.display().to_string(),
        "--updates",
        updates,
    ]
    .map(String::from)
    .to_vec()
}

fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

/// metrics.jsonl without the wall-clock scalars.
fn metrics(dir: &Path) -> Result<Vec<BTreeMap<String, serde_json::Value>>, String> {
    let text = std::fs::read_to_string(dir.join("metrics.jsonl")).map_err(|e| e.to_string())?;
    text.lines()
        .map(|l| {
            let mut row: BTreeMap<String, serde_json::Value> =
                serde_json::from_str(l).map_err(|e| e.to_string())?;
            row.retain(|k, _| !k.starts_with("time/"));
            Ok(row)
        })
        .collect()
}

fn train_resume_and_rank_count() -> Result<(), String> {
    let tmp = tempdir()?;
    let (whole, parts) = (tmp.path().join("whole"), tmp.path().join("parts"));
    ok(train(Some(2), &strs(&cartpole(&whole, "5"))))?;
    ok(train(Some(2), &strs(&cartpole(&parts, "3"))))?;
    let resume = |np| {
        train(
            np,
            &["--resume", &parts.display().to_string(), "--updates", "2"],
        )
    };
    ok(resume(Some(2)))?;

    let rows = metrics(&whole)?;
    if rows.len() != 5 || rows[0]["env_steps"] != 256 {
        return Err(format!(
            "expected 5 updates of 2 × 4 × 32 env steps: {rows:?}"
        ));
    }
    if rows != metrics(&parts)? {
        return Err("3 + 2 resumed updates logged other values than 5 updates".into());
    }
    let events = std::fs::read_dir(whole.join("tensorboard"))
        .map_err(|e| e.to_string())?
        .count();
    if events != 1 {
        return Err(format!(
            "{events} event files: only rank 0 should write one"
        ));
    }
    let state = whole.join("checkpoints/update-000005/trainer.json");
    let state: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&state).map_err(|e| e.to_string())?)
            .map_err(|e| e.to_string())?;
    if state["ranks"].as_array().map(Vec::len) != Some(1) {
        return Err("the checkpoint should hold rank 1's own state".into());
    }

    for np in [Some(3), None] {
        let out = run(resume(np))?;
        let stderr = String::from_utf8_lossy(&out.stderr);
        if out.status.success() || !stderr.contains("written by 2 rank(s)") {
            return Err(format!(
                "resume with {np:?} ranks: {}\n{stderr}",
                out.status
            ));
        }
    }
    Ok(())
}

fn curriculum_advances_together() -> Result<(), String> {
    let tmp = tempdir()?;
    let dir = tmp.path().join("run");
    let mut args = cartpole(&dir, "6");
    args.extend(
        [
            "--set",
            "curriculum={stages: [{name: short, until: {mean_return: 15, window: 8}}, {name: rest}]}",
        ]
        .map(String::from),
    );
    ok(train(Some(2), &strs(&args)))?;
    let rows = metrics(&dir)?;
    let last = rows.last().ok_or("no metrics")?;
    if last["curriculum/stage"] != 1.0 {
        return Err(format!("the curriculum did not advance: {last:?}"));
    }
    Ok(())
}

fn dead_rank_stops_the_job() -> Result<(), String> {
    let tmp = tempdir()?;
    let dir = tmp.path().join("run");
    let log = |name: &str| std::fs::File::create(tmp.path().join(name)).map_err(|e| e.to_string());
    let mut c = train(Some(2), &strs(&cartpole(&dir, "100000")));
    c.stdout(Stdio::from(log("stdout")?))
        .stderr(Stdio::from(log("stderr")?));
    let mut job = c.spawn().map_err(|e| e.to_string())?;
    let result = kill_rank_and_wait(&mut job, &dir);
    if job.try_wait().ok().flatten().is_none() {
        let _ = job.kill();
        let _ = job.wait();
    }
    let stderr = std::fs::read_to_string(tmp.path().join("stderr")).unwrap_or_default();
    result.map_err(|e| format!("{e}\n{stderr}"))
}

/// Once training runs, `kill -9` rank 1 (a child of our `mpirun`); the job must end within a
/// minute, unsuccessfully.
fn kill_rank_and_wait(job: &mut std::process::Child, dir: &Path) -> Result<(), String> {
    let started = Instant::now();
    while std::fs::read_to_string(dir.join("metrics.jsonl")).map_or(true, |m| m.is_empty()) {
        if started.elapsed() > Duration::from_secs(120) {
            return Err("training did not start".into());
        }
        if let Some(status) = job.try_wait().map_err(|e| e.to_string())? {
            return Err(format!("the job ended before it was killed: {status}"));
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let rank1 = rank_pid(job.id(), 1).ok_or("rank 1's process not found")?;
    ok({
        let mut c = Command::new("kill");
        c.args(["-9", &rank1.to_string()]);
        c
    })?;
    let killed = Instant::now();
    loop {
        if let Some(status) = job.try_wait().map_err(|e| e.to_string())? {
            if status.success() {
                return Err("the job succeeded although a rank died".into());
            }
            return Ok(());
        }
        if killed.elapsed() > Duration::from_secs(60) {
            return Err("the job still runs a minute after a rank died".into());
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// The child of `parent` that MPI made rank `rank`.
fn rank_pid(parent: u32, rank: usize) -> Option<u32> {
    let want = format!("OMPI_COMM_WORLD_RANK={rank}");
    std::fs::read_dir("/proc").ok()?.find_map(|e| {
        let pid: u32 = e.ok()?.file_name().to_str()?.parse().ok()?;
        let proc = PathBuf::from(format!("/proc/{pid}"));
        let stat = std::fs::read_to_string(proc.join("stat")).ok()?;
        // pid (comm) state ppid …: comm may hold spaces, so split after its ')'.
        let ppid: u32 = stat
            .rsplit_once(')')?
            .1
            .split_whitespace()
            .nth(1)?
            .parse()
            .ok()?;
        let environ = std::fs::read(proc.join("environ")).ok()?;
        let is_rank = environ.split(|&b| b == 0).any(|v| v == want.as_bytes());
        (ppid == parent && is_rank).then_some(pid)
    })
}
