//! The training loop: collect a rollout from the vectorised env with the current policy, compute
//! advantages, run the PPO update, log, advance the curriculum, checkpoint.

use std::collections::{BTreeMap, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use burn::optim::ModuleOptimizer;
use burn::prelude::*;
use hwmrl_agents::{ActMode, Agent, Memory, Spaces, WithAgent};
use hwmrl_envs::{Actions, EpisodeRecord, VecEnv, VecEnvSnapshot};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::checkpoint::{self, CheckpointError};
use crate::collapse::{Change, CollapseDetector, RolloutShape};
use crate::config::Experiment;
use crate::curriculum::{stage_env, CurriculumState};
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
    prepare_run_dir(&opts.run_dir, exp.trainer.keep_checkpoints)?;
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
    let device = Device::flex().autodiff();
    exp.agent
        .build(&spaces, &device, Some(exp.seed), Job { exp, opts, venv })?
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
}

impl WithAgent for Job<'_> {
    type Output = Result<TrainSummary, TrainError>;
    fn run<A: Agent>(self, agent: A) -> Self::Output {
        Trainer::new(self.exp, self.opts, self.venv, agent)?.run()
    }
}

struct Trainer<'a, A: Agent> {
    exp: &'a Experiment,
    opts: &'a TrainOptions,
    venv: VecEnv,
    model: A,
    optim: ModuleOptimizer,
    memory: A::Memory,
    state: TrainerState,
    logger: Logger,
    last_checkpoint: Option<PathBuf>,
    /// A curriculum stage reached during the last rollout, applied before the next.
    pending_stage: Option<usize>,
    /// Not checkpointed: a resumed run that is still collapsed says so again.
    collapse: CollapseDetector,
}

impl<'a, A: Agent> Trainer<'a, A> {
    fn new(
        exp: &'a Experiment,
        opts: &'a TrainOptions,
        mut venv: VecEnv,
        model: A,
    ) -> Result<Self, TrainError> {
        let mut optim = crate::adam::Adam::new(exp.trainer.adam_eps as f32).init();
        let mut memory = model.new_memory(venv.num_envs());
        let n = venv.num_envs();
        let (model, state, last_checkpoint) = if opts.resume {
            let ckpt = checkpoint::latest(&opts.run_dir)?;
            let model = checkpoint::load_model(&ckpt, model)?;
            optim = checkpoint::load_optim(&ckpt, optim)?;
            let mut state: TrainerState = checkpoint::load_state(&ckpt)?;
            match &state.env {
                Some(snap) => venv.restore(snap)?,
                // Envs without snapshots start fresh episodes.
                None => {
                    venv.reset(rand::RngCore::next_u64(&mut state.rng))?;
                    state.episode_start = vec![true; n];
                }
            }
            memory.restore(&state.memory).map_err(TrainError::Resume)?;
            (model, state, Some(ckpt))
        } else {
            venv.reset(exp.seed)?;
            let state = TrainerState {
                update: 0,
                env_steps: 0,
                rng: ChaCha8Rng::seed_from_u64(hwmrl_envs::splitmix64(exp.seed ^ 0x5eed)),
                curriculum: CurriculumState::default(),
                episodes: VecDeque::new(),
                env: None,
                memory: serde_json::Value::Null,
                episode_start: vec![true; n],
            };
            (model, state, None)
        };
        let logger = Logger::open(&opts.run_dir, exp.logging.tensorboard, state.update)?;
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
        })
    }

    fn total_updates(&self) -> usize {
        let per_update = (self.exp.trainer.n_steps * self.venv.num_envs()) as u64;
        self.exp.trainer.total_steps.div_ceil(per_update) as usize
    }

    fn run(mut self) -> Result<TrainSummary, TrainError> {
        let cfg = &self.exp.trainer;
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
            let (rollout, mut rollout_scalars, action_counts) = self.collect_rollout()?;
            let rollout_s = rollout_start.elapsed().as_secs_f64();
            let update_start = Instant::now();
            let progress_done = (self.state.env_steps as f64 / cfg.total_steps as f64).min(1.0);
            let sched = Schedules {
                learning_rate: cfg.lr_schedule.at(cfg.learning_rate, progress_done),
                clip_range: cfg.clip_schedule.at(cfg.clip_range, progress_done),
            };
            let (model, stats) = ppo::update(
                self.model.clone(),
                &mut self.optim,
                &rollout,
                cfg,
                &sched,
                &self.exp.loss_weights,
                &mut self.state.rng,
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
            let update_s = update_start.elapsed().as_secs_f64();
            let mut val_scalars = self.validate_if_due(rollout_steps_before)?;

            scalars = stats.scalars;
            scalars.append(&mut rollout_scalars);
            scalars.append(&mut self.episode_scalars());
            self.watch_collapse(&action_counts, &mut scalars);
            let validated = !val_scalars.is_empty();
            scalars.append(&mut val_scalars);
            let elapsed = start.elapsed().as_secs_f64();
            scalars.insert(
                "time/fps".into(),
                (self.state.env_steps - start_steps) as f64 / elapsed.max(1e-9),
            );
            // Where the wall time goes: acting + stepping vs the PPO update.
            scalars.insert("time/rollout_s".into(), rollout_s);
            scalars.insert("time/update_s".into(), update_s);
            scalars.insert(
                "curriculum/stage".into(),
                self.state.curriculum.stage as f64,
            );
            if self.state.update.is_multiple_of(self.exp.logging.log_every)
                || self.state.update == last
                || validated
            {
                self.logger
                    .log(self.state.env_steps, self.state.update, &scalars)?;
            }
            progress.update(self.state.env_steps, &scalars);

            interrupted = self.opts.stop.load(Ordering::SeqCst);
            if self.state.update.is_multiple_of(cfg.checkpoint_every)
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

    /// Run the policy for `n_steps` in every env; returns the rollout, rollout scalars (agent
    /// diagnostics averaged over the rollout, curriculum changes) and how often each env
    /// action was taken.
    fn collect_rollout(
        &mut self,
    ) -> Result<(Rollout, BTreeMap<String, f64>, Vec<u64>), TrainError> {
        let cfg = &self.exp.trainer;
        let gamma = cfg.gamma as f32;
        let policy = self.model.valid();
        let n = self.venv.num_envs();
        let mut rollout = Rollout::new(n, policy.heads().len());
        let mut diagnostics: BTreeMap<String, (f64, usize)> = BTreeMap::new();
        let mut scalars = BTreeMap::new();
        let mut action_counts = Vec::new();
        let mut env_time = std::time::Duration::ZERO;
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
            self.state.env_steps += n as u64;
            let finished: Vec<EpisodeRecordState> =
                self.venv.finished().iter().map(Into::into).collect();
            self.observe_episodes(&finished, n as u64, &mut scalars);
        }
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
        Ok((rollout, scalars, action_counts))
    }

    /// Validate the updated policy when `validation.every_steps` passed during the last
    /// rollout ([`crate::validation`]), with the current curriculum stage.
    fn validate_if_due(&self, before: u64) -> Result<BTreeMap<String, f64>, TrainError> {
        let cfg = &self.exp.validation;
        if !crate::validation::due(cfg, before, self.state.env_steps) {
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

    fn observe_episodes(
        &mut self,
        finished: &[EpisodeRecordState],
        steps: u64,
        scalars: &mut BTreeMap<String, f64>,
    ) {
        let window = self.exp.trainer.stats_window;
        for ep in finished {
            self.state.episodes.push_back(ep.clone());
            if self.state.episodes.len() > window {
                self.state.episodes.pop_front();
            }
        }
        let results: Vec<(f64, f64)> = finished
            .iter()
            .map(|e| (e.ret, e.metric("success").unwrap_or(0.0)))
            .collect();
        if let Some(stage) = self
            .state
            .curriculum
            .observe(&self.exp.curriculum, steps, &results)
        {
            let name = &self.exp.curriculum.stages[stage].name;
            self.opts.progress.message(&format!(
                "curriculum: stage {stage} ({name}) at {} env steps",
                self.state.env_steps
            ));
            scalars.insert("curriculum/stage_change".into(), stage as f64);
            self.pending_stage = Some(stage);
        }
    }

    /// Between rollouts, rebuild the envs with a new stage's settings (fresh episodes).
    fn apply_pending_stage(&mut self) -> Result<(), TrainError> {
        let Some(stage) = self.pending_stage.take() else {
            return Ok(());
        };
        let env_cfg = stage_env(&self.exp.env, &self.exp.curriculum, stage)?;
        self.venv = make_vec_env(&env_cfg)?;
        self.venv
            .reset(hwmrl_envs::splitmix64(self.exp.seed ^ stage as u64))?;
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

    fn checkpoint(&mut self) -> Result<(), TrainError> {
        self.state.env = self.venv.snapshot();
        self.state.memory = self.memory.snapshot();
        // Synced first, so that after a power loss the log still reaches this checkpoint.
        self.logger.sync()?;
        let name = format!("update-{:06}", self.state.update);
        let path = checkpoint::save(
            &self.opts.run_dir,
            &name,
            &self.model,
            &self.optim,
            &self.state,
            self.exp.trainer.keep_checkpoints,
        )?;
        self.state.env = None;
        self.last_checkpoint = Some(path);
        Ok(())
    }
}
