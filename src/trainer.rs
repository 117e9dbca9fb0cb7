//! The training loop: collect a rollout from the vectorised env with the current policy, compute
//! advantages, run the PPO update, log, advance the curriculum, checkpoint.
//!
//! [`train_with`] runs it as one rank of several ([`crate::distributed`]): every rank steps its
//! own envs, the update averages gradients over ranks, and rank 0 alone writes the run
//! directory. [`train`] is one process.

use std::collections::{BTreeMap, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use burn::optim::ModuleOptimizer;
use hwmrl_agents::{ActMode, Agent, Memory, Phase, Spaces, WithAgent};
use hwmrl_envs::{Actions, EpisodeRecord, VecEnv, VecEnvSnapshot};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::checkpoint::{self, CheckpointError};
use crate::collapse::{Change, CollapseDetector, RolloutShape};
use crate::config::Experiment;
use crate::curriculum::{stage_env, CurriculumState};
use crate::distributed::{self, Collective, DistError, Local};
use crate::env_factory::{make_vec_env, EnvBuildError};
use crate::logging::{LogError, Logger};
use crate::ppo::{self, Schedules};
use crate::progress::ProgressReporter;
use crate::rollout::Rollout;

#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error(transparent)]
    Env(#[from] EnvBuildError),
    #[error(transparent)]
    VecEnv(#[from] hwmrl_envs::VecEnvError),
    #[error(transparent)]
    Agent(#[from] hwmrl_agents::BuildError),
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    #[error(transparent)]
    Log(#[from] LogError),
    /// A curriculum stage's env (checked when the config loaded, so not expected here).
    #[error("{0}")]
    Stage(#[from] hwmrl_envs::check::Invalid),
    #[error("{path}: the run directory does not take writes: {source}")]
    RunDir {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{0}")]
    Io(String),
    #[error("training stopped at update {update}: {source}; the last good checkpoint is {last_checkpoint}")]
    NonFinite {
        update: usize,
        source: ppo::NonFinite,
        last_checkpoint: String,
    },
    #[error("resume: {0}")]
    Resume(String),
    #[error(transparent)]
    Distributed(#[from] DistError),
    #[error(transparent)]
    Device(#[from] crate::device::DeviceError),
}

impl TrainError {
    /// A file-system error on `path`.
    pub fn io(path: &Path, e: impl std::fmt::Display) -> Self {
        TrainError::Io(format!("{}: {e}", path.display()))
    }
}

/// How to run a training job (beyond the experiment itself).
#[derive(Clone, Debug)]
pub struct TrainOptions {
    pub run_dir: PathBuf,
    /// Continue from the run directory's latest checkpoint.
    pub resume: bool,
    /// Stop after this many updates in this invocation (the schedules still span the whole run).
    pub max_updates: Option<usize>,
    /// Set by Ctrl-C: finish the current update, checkpoint, stop.
    pub stop: Arc<AtomicBool>,
    pub progress: ProgressReporter,
}

#[derive(Clone, Debug, PartialEq)]
pub struct TrainSummary {
    pub updates: usize,
    pub env_steps: u64,
    pub interrupted: bool,
    pub last_scalars: BTreeMap<String, f64>,
}

/// What a checkpoint holds besides model and optimiser.
#[derive(Serialize, Deserialize)]
struct TrainerState {
    update: usize,
    env_steps: u64,
    rng: ChaCha8Rng,
    curriculum: CurriculumState,
    episodes: VecDeque<EpisodeRecordState>,
    env: Option<VecEnvSnapshot>,
    memory: serde_json::Value,
    episode_start: Vec<bool>,
    /// The own state of ranks 1, 2, … of a data-parallel run (rank 0's is the fields above);
    /// empty for one process.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    ranks: Vec<RankState>,
}

/// What differs between the ranks of a data-parallel run.
#[derive(Serialize, Deserialize)]
struct RankState {
    rng: ChaCha8Rng,
    episodes: VecDeque<EpisodeRecordState>,
    env: Option<VecEnvSnapshot>,
    memory: serde_json::Value,
    episode_start: Vec<bool>,
}

impl TrainerState {
    /// A new run's state, with its envs reset from `seed`.
    fn fresh(seed: u64, venv: &mut VecEnv, ranks: &dyn Collective) -> Result<Self, TrainError> {
        distributed::reset_envs(ranks, venv, seed)?;
        Ok(TrainerState {
            update: 0,
            env_steps: 0,
            rng: distributed::rank_rng(hwmrl_envs::splitmix64(seed ^ 0x5eed), ranks.rank()),
            curriculum: CurriculumState::default(),
            episodes: VecDeque::new(),
            env: None,
            memory: serde_json::Value::Null,
            episode_start: vec![true; venv.num_envs()],
            ranks: Vec::new(),
        })
    }

    /// This rank's state in checkpoint `ckpt`; the envs and the agent's memory resume from it.
    fn resume(
        ckpt: &Path,
        venv: &mut VecEnv,
        memory: &mut impl Memory,
        ranks: &dyn Collective,
    ) -> Result<Self, TrainError> {
        let mut state: TrainerState = checkpoint::load_state(ckpt)?;
        let written_by = state.ranks.len() + 1;
        if written_by != ranks.size() {
            return Err(TrainError::Resume(format!(
                "{}: written by {written_by} rank(s), resumed with {}; resume with the same number of ranks (`mpirun -np {written_by}`{})",
                ckpt.display(),
                ranks.size(),
                if written_by == 1 { ", or without mpirun" } else { "" },
            )));
        }
        if ranks.rank() > 0 {
            let own = state.ranks.swap_remove(ranks.rank() - 1);
            state.set_rank_state(own);
        }
        state.ranks.clear();
        match &state.env {
            Some(snap) => venv.restore(snap)?,
            // Envs without snapshots start fresh episodes.
            None => {
                let seed = rand::RngCore::next_u64(&mut state.rng);
                distributed::reset_envs(ranks, venv, seed)?;
                state.episode_start = vec![true; venv.num_envs()];
            }
        }
        memory.restore(&state.memory).map_err(TrainError::Resume)?;
        Ok(state)
    }

    fn rank_state(&self) -> RankState {
        RankState {
            rng: self.rng.clone(),
            episodes: self.episodes.clone(),
            env: self.env.clone(),
            memory: self.memory.clone(),
            episode_start: self.episode_start.clone(),
        }
    }

    fn set_rank_state(&mut self, r: RankState) {
        self.rng = r.rng;
        self.episodes = r.episodes;
        self.env = r.env;
        self.memory = r.memory;
        self.episode_start = r.episode_start;
    }
}

#[derive(Clone, Serialize, Deserialize)]
struct EpisodeRecordState {
    ret: f64,
    len: usize,
    metrics: Vec<(String, f64)>,
}

impl EpisodeRecordState {
    fn metric(&self, name: &str) -> Option<f64> {
        self.metrics
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| *v)
    }
}

impl From<&EpisodeRecord> for EpisodeRecordState {
    fn from(r: &EpisodeRecord) -> Self {
        Self {
            ret: r.ret,
            len: r.len,
            metrics: r.metrics.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
        }
    }
}

/// Train the experiment's agent on its env.
pub fn train(exp: &Experiment, opts: &TrainOptions) -> Result<TrainSummary, TrainError> {
    train_with(exp, opts, &Local)
}

/// Train as one of `ranks`' processes: `env.num_envs` envs on each rank, `trainer.total_steps`
/// env steps over all of them; rank 0 writes the run directory and reports progress.
pub fn train_with(
    exp: &Experiment,
    opts: &TrainOptions,
    ranks: &dyn Collective,
) -> Result<TrainSummary, TrainError> {
    let mut opts = opts.clone();
    if ranks.rank() == 0 {
        prepare_run_dir(&opts.run_dir, exp.trainer.keep_checkpoints)?;
    } else {
        opts.progress = ProgressReporter::Silent;
    }
    let stage = if opts.resume {
        resume_stage(&opts.run_dir)?
    } else {
        0
    };
    let venv = make_vec_env(&stage_env(&exp.env, &exp.curriculum, stage)?)?;
    let spaces = Spaces {
        obs: venv.observation_space().clone(),
        action: venv.action_space().clone(),
        info: venv.info_space().clone(),
    };
    let device = exp.device.open()?.autodiff();
    let job = Job {
        exp,
        opts: &opts,
        venv,
        ranks,
    };
    exp.agent.build(&spaces, &device, Some(exp.seed), job)?
}

fn resume_stage(run_dir: &Path) -> Result<usize, TrainError> {
    let state: TrainerState = checkpoint::load_state(&checkpoint::latest(run_dir)?)?;
    Ok(state.curriculum.stage)
}

/// Create the run directory and write to it once, so that an unwritable directory or a full
/// disk fails here rather than at the first checkpoint; tidy what a killed run left.
fn prepare_run_dir(run_dir: &Path, keep: usize) -> Result<(), TrainError> {
    let failed = |source| TrainError::RunDir {
        path: run_dir.to_path_buf(),
        source,
    };
    std::fs::create_dir_all(run_dir).map_err(failed)?;
    let probe = run_dir.join(".write-probe.tmp");
    let written = checkpoint::write_synced(&probe, &[0; 4096]);
    let removed = std::fs::remove_file(&probe);
    written.and(removed).map_err(failed)?;
    Ok(checkpoint::tidy(run_dir, keep)?)
}

struct Job<'a> {
    exp: &'a Experiment,
    opts: &'a TrainOptions,
    venv: VecEnv,
    ranks: &'a dyn Collective,
}

impl WithAgent for Job<'_> {
    type Output = Result<TrainSummary, TrainError>;
    fn run<A: Agent>(self, agent: A) -> Self::Output {
        Trainer::new(self.exp, self.opts, self.venv, agent, self.ranks)?.run()
    }
}

/// One rollout and what was counted while collecting it.
struct Collected {
    rollout: Rollout,
    /// Agent diagnostics averaged over the rollout, curriculum changes, the envs' time.
    scalars: BTreeMap<String, f64>,
    /// How often each env action was taken.
    action_counts: Vec<u64>,
}

struct Trainer<'a, A: Agent> {
    exp: &'a Experiment,
    opts: &'a TrainOptions,
    venv: VecEnv,
    model: A,
    optim: ModuleOptimizer,
    memory: A::Memory,
    state: TrainerState,
    /// Rank 0's (the others write nothing).
    logger: Option<Logger>,
    last_checkpoint: Option<PathBuf>,
    /// A curriculum stage reached during the last rollout, applied before the next.
    pending_stage: Option<usize>,
    /// Not checkpointed: a resumed run that is still collapsed says so again.
    collapse: CollapseDetector,
    ranks: &'a dyn Collective,
}

impl<'a, A: Agent> Trainer<'a, A> {
    fn new(
        exp: &'a Experiment,
        opts: &'a TrainOptions,
        mut venv: VecEnv,
        model: A,
        ranks: &'a dyn Collective,
    ) -> Result<Self, TrainError> {
        let mut optim = crate::adam::Adam::new(exp.trainer.adam_eps as f32).init();
        let mut memory = model.new_memory(venv.num_envs());
        venv.select_info(&model.info_read(Phase::Training));
        let (model, state, last_checkpoint) = if opts.resume {
            let ckpt = checkpoint::latest(&opts.run_dir)?;
            let model = checkpoint::load_model(&ckpt, model)?;
            optim = checkpoint::load_optim(&ckpt, optim)?;
            let state = TrainerState::resume(&ckpt, &mut venv, &mut memory, ranks)?;
            (model, state, Some(ckpt))
        } else {
            (
                model,
                TrainerState::fresh(exp.seed, &mut venv, ranks)?,
                None,
            )
        };
        let model = distributed::broadcast_module(ranks, model)?;
        let logger = match ranks.rank() {
            0 => Some(Logger::open(
                &opts.run_dir,
                exp.logging.tensorboard,
                state.update,
            )?),
            _ => None,
        };
        Ok(Self {
            exp,
            opts,
            venv,
            model,
            optim,
            memory,
            state,
            logger,
            last_checkpoint,
            pending_stage: None,
            collapse: CollapseDetector::default(),
            ranks,
        })
    }

    /// Env steps of one step of every rank's envs.
    fn steps_per_step(&self) -> u64 {
        (self.venv.num_envs() * self.ranks.size()) as u64
    }

    fn total_updates(&self) -> usize {
        let per_update = self.exp.trainer.n_steps as u64 * self.steps_per_step();
        self.exp.trainer.total_steps.div_ceil(per_update) as usize
    }

    fn run(mut self) -> Result<TrainSummary, TrainError> {
        let checkpoint_every = self.exp.trainer.checkpoint_every;
        let total = self.total_updates();
        let first = self.state.update;
        let last = self
            .opts
            .max_updates
            .map_or(total, |m| (first + m).min(total));
        let start = Instant::now();
        let start_steps = self.state.env_steps;
        let mut progress = self
            .opts
            .progress
            .start(self.exp.trainer.total_steps, self.state.env_steps);
        let mut scalars = BTreeMap::new();
        let mut interrupted = false;

        while self.state.update < last {
            self.apply_pending_stage()?;
            let rollout_steps_before = self.state.env_steps;
            let rollout_start = Instant::now();
            let Collected {
                rollout,
                scalars: mut rollout_scalars,
                action_counts,
            } = self.collect_rollout()?;
            let rollout_s = rollout_start.elapsed().as_secs_f64();
            let update_start = Instant::now();
            let stats = self.update(&rollout)?;
            let update_s = update_start.elapsed().as_secs_f64();
            let mut val_scalars = self.validate_if_due(rollout_steps_before)?;

            let validated = !val_scalars.is_empty();
            scalars = stats.scalars;
            scalars.append(&mut rollout_scalars);
            scalars.append(&mut self.episode_scalars());
            self.watch_collapse(&action_counts, &mut scalars);
            scalars.append(&mut val_scalars);
            let elapsed = start.elapsed().as_secs_f64().max(1e-9);
            let fps = (self.state.env_steps - start_steps) as f64 / elapsed;
            // Where the wall time goes: acting + stepping vs the PPO update.
            scalars.extend([
                ("time/fps".into(), fps),
                ("time/rollout_s".into(), rollout_s),
                ("time/update_s".into(), update_s),
                (
                    "curriculum/stage".into(),
                    self.state.curriculum.stage as f64,
                ),
            ]);
            scalars = distributed::mean_scalars(self.ranks, scalars)?;
            if let Some(logger) = self.logger.as_mut().filter(|_| {
                self.state.update.is_multiple_of(self.exp.logging.log_every)
                    || self.state.update == last
                    || validated
            }) {
                logger.log(self.state.env_steps, self.state.update, &scalars)?;
            }
            progress.update(self.state.env_steps, &scalars);

            // All ranks stop after the same update.
            interrupted = distributed::any(self.ranks, self.opts.stop.load(Ordering::SeqCst));
            if self.state.update.is_multiple_of(checkpoint_every)
                || self.state.update == last
                || interrupted
            {
                self.checkpoint()?;
            }
            if interrupted {
                break;
            }
        }
        progress.finish();
        Ok(TrainSummary {
            updates: self.state.update,
            env_steps: self.state.env_steps,
            interrupted,
            last_scalars: scalars,
        })
    }

    /// One PPO update on `rollout` at this point's schedules; every rank checks in after it.
    fn update(&mut self, rollout: &Rollout) -> Result<ppo::UpdateStats, TrainError> {
        let cfg = &self.exp.trainer;
        let done = (self.state.env_steps as f64 / cfg.total_steps as f64).min(1.0);
        let sched = Schedules {
            learning_rate: cfg.lr_schedule.at(cfg.learning_rate, done),
            clip_range: cfg.clip_schedule.at(cfg.clip_range, done),
            ent_scale: cfg.ent_schedule.at(1.0, done),
        };
        let (model, stats) = ppo::update(
            self.model.clone(),
            &mut self.optim,
            rollout,
            cfg,
            &sched,
            &self.exp.loss_weights,
            &mut self.state.rng,
            self.ranks,
        )
        .map_err(|source| TrainError::NonFinite {
            update: self.state.update + 1,
            source,
            last_checkpoint: self
                .last_checkpoint
                .as_ref()
                .map_or("none (no checkpoint was written yet)".into(), |p| {
                    p.display().to_string()
                }),
        })?;
        self.model = model;
        self.state.update += 1;
        let curriculum = &self.state.curriculum;
        distributed::check_in_step(
            self.ranks,
            &self.model,
            self.state.update,
            &[
                self.state.update as u64,
                self.state.env_steps,
                curriculum.stage as u64,
                curriculum.stage_steps,
            ],
        )?;
        Ok(stats)
    }

    /// Run the policy for `n_steps` in every env.
    fn collect_rollout(&mut self) -> Result<Collected, TrainError> {
        let cfg = &self.exp.trainer;
        let gamma = cfg.gamma as f32;
        let policy = self.model.valid();
        let n = self.venv.num_envs();
        let mut rollout = Rollout::new(n, policy.heads().len());
        let mut diagnostics: BTreeMap<String, (f64, usize)> = BTreeMap::new();
        let mut scalars = BTreeMap::new();
        let mut action_counts = Vec::new();
        let mut env_time = std::time::Duration::ZERO;
        let steps_before = self.state.env_steps;
        let mut finished = Vec::with_capacity(cfg.n_steps);
        for _ in 0..cfg.n_steps {
            let starts = std::mem::take(&mut self.state.episode_start);
            let act = policy.act(
                self.venv.obs(),
                &starts,
                &mut self.memory,
                ActMode::Sample(&mut self.state.rng),
            );
            for (name, values) in &act.diagnostics {
                let e = diagnostics.entry(name.clone()).or_insert((0.0, 0));
                e.0 += values.iter().map(|&v| v as f64).sum::<f64>();
                e.1 += values.len();
            }
            if let Actions::Discrete(actions) = &act.env_actions {
                for &a in actions {
                    if a >= action_counts.len() {
                        action_counts.resize(a + 1, 0);
                    }
                    action_counts[a] += 1;
                }
            }
            // The envs overwrite their observation buffer: keep the one acted on.
            let obs = self.venv.obs().clone();
            let env_start = Instant::now();
            self.venv.step(&act.env_actions)?;
            env_time += env_start.elapsed();
            policy.observe(self.venv.info(), &mut self.memory);
            rollout.push(obs, starts, act, self.venv.info(), self.venv.rewards());

            let truncated: Vec<usize> = (0..n)
                .filter(|&i| self.venv.truncated()[i] && !self.venv.terminated()[i])
                .collect();
            if !truncated.is_empty() {
                let values = policy.values(self.venv.final_obs(), &truncated, &self.memory);
                rollout.bootstrap_truncated(&truncated, &values, gamma);
            }
            self.state.episode_start = (0..n)
                .map(|i| self.venv.terminated()[i] || self.venv.truncated()[i])
                .collect();
            self.state.env_steps += self.steps_per_step();
            finished.push(self.venv.finished().iter().map(Into::into).collect());
        }
        self.observe_episodes(finished, steps_before, &mut scalars)?;
        let all: Vec<usize> = (0..n).collect();
        let last_values = policy.values(self.venv.obs(), &all, &self.memory);
        rollout.labels = policy.build_labels(&rollout.view());
        rollout.compute_advantages(
            &last_values,
            &self.state.episode_start,
            gamma,
            cfg.gae_lambda as f32,
        );
        for (k, (sum, count)) in diagnostics {
            scalars.insert(format!("rollout/{k}"), sum / count.max(1) as f64);
        }
        // Of the rollout's wall time, the envs' share (the rest is mostly the agent's act).
        scalars.insert("time/env_s".into(), env_time.as_secs_f64());
        Ok(Collected {
            rollout,
            scalars,
            action_counts,
        })
    }

    /// Validate the updated policy when `validation.every_steps` passed during the last
    /// rollout ([`crate::validation`]), with the current curriculum stage.
    /// Rank 0 alone validates (the ranks hold the same policy).
    fn validate_if_due(&self, before: u64) -> Result<BTreeMap<String, f64>, TrainError> {
        let cfg = &self.exp.validation;
        if self.ranks.rank() > 0 || !crate::validation::due(cfg, before, self.state.env_steps) {
            return Ok(BTreeMap::new());
        }
        crate::validation::validate(
            &self.model.valid(),
            cfg,
            &self.exp.env,
            &self.exp.curriculum,
            self.state.curriculum.stage,
        )
    }

    /// Log `train/top_action_share` and `train/collapsed`, and say when the policy collapses
    /// onto one action or recovers ([`crate::collapse`]).
    fn watch_collapse(&mut self, action_counts: &[u64], scalars: &mut BTreeMap<String, f64>) {
        let full = self.state.episodes.len() >= self.exp.trainer.stats_window;
        let ep_len = scalars.get("rollout/ep_len_mean").copied().filter(|_| full);
        let shape = RolloutShape::new(action_counts, ep_len);
        let change = self.collapse.observe(&shape);
        scalars.insert("train/top_action_share".into(), shape.top_action_share);
        scalars.insert(
            "train/collapsed".into(),
            f64::from(u8::from(self.collapse.is_collapsed())),
        );
        let at = format!(
            "update {}, {} env steps: top action share {:.3}, mean episode length {}",
            self.state.update,
            self.state.env_steps,
            shape.top_action_share,
            ep_len.map_or("n/a".into(), |l| format!("{l:.1}")),
        );
        match change {
            Some(Change::Collapsed) => self.opts.progress.message(&format!(
                "warning: the policy has collapsed onto one action ({at})"
            )),
            Some(Change::Recovered) => self.opts.progress.message(&format!(
                "the policy has recovered from its collapse ({at})"
            )),
            None => {}
        }
    }

    /// After a rollout, the episodes that finished at each of its steps (from `start` env
    /// steps on): this rank's enter the statistics, every rank's the curriculum, step by step
    /// as they finished, so that all ranks advance together. (Nothing reads either during the
    /// rollout: a stage takes effect at the next one.)
    fn observe_episodes(
        &mut self,
        finished: Vec<Vec<EpisodeRecordState>>,
        start: u64,
        scalars: &mut BTreeMap<String, f64>,
    ) -> Result<(), TrainError> {
        let window = self.exp.trainer.stats_window;
        for ep in finished.iter().flatten() {
            self.state.episodes.push_back(ep.clone());
            if self.state.episodes.len() > window {
                self.state.episodes.pop_front();
            }
        }
        let mut results: Vec<Vec<(f64, f64)>> = finished
            .iter()
            .map(|step| {
                step.iter()
                    .map(|e| (e.ret, e.metric("success").unwrap_or(0.0)))
                    .collect()
            })
            .collect();
        // Without stages there is nothing to advance (and no need to wait for the others).
        if !self.exp.curriculum.stages.is_empty() {
            results = distributed::gather_steps(self.ranks, results)?;
        }
        let steps = self.steps_per_step();
        for (t, results) in results.iter().enumerate() {
            let Some(stage) = self
                .state
                .curriculum
                .observe(&self.exp.curriculum, steps, results)
            else {
                continue;
            };
            let name = &self.exp.curriculum.stages[stage].name;
            self.opts.progress.message(&format!(
                "curriculum: stage {stage} ({name}) at {} env steps",
                start + (t as u64 + 1) * steps
            ));
            scalars.insert("curriculum/stage_change".into(), stage as f64);
            self.pending_stage = Some(stage);
        }
        Ok(())
    }

    /// Between rollouts, rebuild the envs with a new stage's settings (fresh episodes).
    fn apply_pending_stage(&mut self) -> Result<(), TrainError> {
        let Some(stage) = self.pending_stage.take() else {
            return Ok(());
        };
        let env_cfg = stage_env(&self.exp.env, &self.exp.curriculum, stage)?;
        self.venv = make_vec_env(&env_cfg)?;
        self.venv
            .select_info(&self.model.info_read(Phase::Training));
        let seed = hwmrl_envs::splitmix64(self.exp.seed ^ stage as u64);
        distributed::reset_envs(self.ranks, &mut self.venv, seed)?;
        self.state.episode_start = vec![true; self.venv.num_envs()];
        Ok(())
    }

    /// SB3's rollout/ep_rew_mean and ep_len_mean, plus the mean of every episode metric.
    fn episode_scalars(&self) -> BTreeMap<String, f64> {
        let eps = &self.state.episodes;
        let mut out = BTreeMap::new();
        if eps.is_empty() {
            return out;
        }
        let n = eps.len() as f64;
        out.insert(
            "rollout/ep_rew_mean".into(),
            eps.iter().map(|e| e.ret).sum::<f64>() / n,
        );
        out.insert(
            "rollout/ep_len_mean".into(),
            eps.iter().map(|e| e.len as f64).sum::<f64>() / n,
        );
        let mut sums: BTreeMap<&str, (f64, usize)> = BTreeMap::new();
        for (k, v) in eps.iter().flat_map(|e| e.metrics.iter()) {
            let s = sums.entry(k).or_insert((0.0, 0));
            s.0 += v;
            s.1 += 1;
        }
        for (k, (s, c)) in sums {
            out.insert(format!("rollout/ep_{k}_mean"), s / c as f64);
        }
        out
    }

    /// Rank 0 writes the checkpoint, with the other ranks' own states.
    fn checkpoint(&mut self) -> Result<(), TrainError> {
        self.state.env = self.venv.snapshot();
        self.state.memory = self.memory.snapshot();
        let name = format!("update-{:06}", self.state.update);
        if self.ranks.size() > 1 {
            let mine = serde_json::to_vec(&self.state.rank_state())
                .map_err(|e| TrainError::Io(format!("rank {}: {e}", self.ranks.rank())))?;
            let all = self.ranks.all_gather(&mine);
            if self.ranks.rank() > 0 {
                self.state.env = None;
                self.last_checkpoint =
                    Some(checkpoint::checkpoints_dir(&self.opts.run_dir).join(name));
                return Ok(());
            }
            self.state.ranks = all[1..]
                .iter()
                .enumerate()
                .map(|(r, bytes)| {
                    serde_json::from_slice(bytes).map_err(|_| DistError::Malformed {
                        rank: 0,
                        from: r + 1,
                    })
                })
                .collect::<Result<_, _>>()?;
        }
        let Some(logger) = self.logger.as_mut() else {
            return Ok(());
        };
        // Synced first, so that after a power loss the log still reaches this checkpoint.
        logger.sync()?;
        let path = checkpoint::save(
            &self.opts.run_dir,
            &name,
            &self.model,
            &self.optim,
            &self.state,
            self.exp.trainer.keep_checkpoints,
        )?;
        self.state.env = None;
        self.state.ranks.clear();
        self.last_checkpoint = Some(path);
        Ok(())
    }
}
