//! Many envs stepped together, on worker threads, with automatic reset.

use crate::env::{Action, Env, EnvError, InfoRead, Metric, SnapshotError};
use crate::seeding::env_seed;
use crate::space::{ActionSpace, FieldMut, ObsBatch, ObsMut, ObsSpace};

/// What went wrong building, resetting, stepping or restoring a `VecEnv`.
#[derive(Debug, thiserror::Error)]
pub enum VecEnvError {
    #[error("a VecEnv needs at least one env")]
    NoEnvs,
    #[error("env {index} has another observation space than env 0")]
    SpaceMismatch { index: usize },
    #[error("cannot start the VecEnv's worker threads: {0}")]
    Threads(#[from] rayon::ThreadPoolBuildError),
    #[error("env {index} could not reset: {source}")]
    Reset { index: usize, source: EnvError },
    #[error("an earlier reset failed; reset the VecEnv before stepping it")]
    NeedsReset,
    #[error("the env snapshot holds {got} envs, this VecEnv {want} (or its buffers differ)")]
    SnapshotShape { got: usize, want: usize },
    #[error("cannot restore env {index} from the snapshot: {source}")]
    Restore { index: usize, source: SnapshotError },
}

/// One action per env.
#[derive(Clone, Debug, PartialEq)]
pub enum Actions {
    Discrete(Vec<usize>),
    /// `dim` scalars per env, row-major.
    Continuous {
        dim: usize,
        data: Vec<f32>,
    },
}

impl Actions {
    pub fn len(&self) -> usize {
        match self {
            Actions::Discrete(a) => a.len(),
            Actions::Continuous { dim, data } => data.len() / dim.max(&1),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn get(&self, i: usize) -> Action<'_> {
        match self {
            Actions::Discrete(a) => Action::Discrete(a[i]),
            Actions::Continuous { dim, data } => Action::Continuous(&data[i * dim..(i + 1) * dim]),
        }
    }
}

/// An episode that ended during the last `step`.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeRecord {
    pub env: usize,
    pub ret: f64,
    pub len: usize,
    pub metrics: Vec<Metric>,
}

impl EpisodeRecord {
    pub fn metric(&self, name: &str) -> Option<f64> {
        self.metrics
            .iter()
            .find(|(k, _)| *k == name)
            .map(|(_, v)| *v)
    }
}

/// Everything needed to continue a `VecEnv` exactly where it was.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct VecEnvSnapshot {
    envs: Vec<serde_json::Value>,
    returns: Vec<f64>,
    lengths: Vec<usize>,
    obs: ObsBatch,
}

struct Slot {
    env: Box<dyn Env>,
    ret: f64,
    len: usize,
}

/// A vector of envs with batched observation, info and reward buffers.
///
/// After [`VecEnv::step`], `obs()` holds the observations the policy acts on next: for an env
/// whose episode just ended, that is the first observation of its new episode, and the last
/// observation of the old one is in `final_obs()` (so a truncated episode can bootstrap from it).
/// Results do not depend on the number of threads: each env owns its generator.
pub struct VecEnv {
    slots: Vec<Slot>,
    threads: usize,
    /// `threads - 1` workers kept for the VecEnv's life: a thread spawned per step costs more
    /// than a navigation env step (on this machine each new stack is a fresh 2 MiB huge page).
    pool: Option<rayon::ThreadPool>,
    obs_space: ObsSpace,
    info_space: ObsSpace,
    action_space: ActionSpace,
    obs: ObsBatch,
    final_obs: ObsBatch,
    info: ObsBatch,
    rewards: Vec<f32>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    finished: Vec<EpisodeRecord>,
    /// A reset failed: some env has no episode until the next [`VecEnv::reset`].
    broken: bool,
}

impl VecEnv {
    /// `threads` = 0 means one per available core.
    pub fn new(envs: Vec<Box<dyn Env>>, threads: usize) -> Result<Self, VecEnvError> {
        let first = envs.first().ok_or(VecEnvError::NoEnvs)?;
        let obs_space = first.observation_space().clone();
        let info_space = first.info_space().clone();
        let action_space = first.action_space().clone();
        if let Some(index) = envs
            .iter()
            .position(|e| e.observation_space() != &obs_space)
        {
            return Err(VecEnvError::SpaceMismatch { index });
        }
        let n = envs.len();
        let threads = if threads == 0 {
            std::thread::available_parallelism().map_or(1, |p| p.get())
        } else {
            threads
        }
        .min(n);
        let pool = (threads > 1)
            .then(|| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads - 1)
                    .thread_name(|i| format!("vec-env-{i}"))
                    .build()
            })
            .transpose()?;
        Ok(Self {
            slots: envs
                .into_iter()
                .map(|env| Slot {
                    env,
                    ret: 0.0,
                    len: 0,
                })
                .collect(),
            threads,
            pool,
            obs: ObsBatch::zeros(&obs_space, n),
            final_obs: ObsBatch::zeros(&obs_space, n),
            info: ObsBatch::zeros(&info_space, n),
            obs_space,
            info_space,
            action_space,
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            finished: Vec::new(),
            broken: false,
        })
    }

    pub fn num_envs(&self) -> usize {
        self.slots.len()
    }
    pub fn threads(&self) -> usize {
        self.threads
    }
    pub fn observation_space(&self) -> &ObsSpace {
        &self.obs_space
    }
    pub fn info_space(&self) -> &ObsSpace {
        &self.info_space
    }
    pub fn action_space(&self) -> &ActionSpace {
        &self.action_space
    }
    pub fn obs(&self) -> &ObsBatch {
        &self.obs
    }
    pub fn final_obs(&self) -> &ObsBatch {
        &self.final_obs
    }
    pub fn info(&self) -> &ObsBatch {
        &self.info
    }
    pub fn rewards(&self) -> &[f32] {
        &self.rewards
    }
    pub fn terminated(&self) -> &[bool] {
        &self.terminated
    }
    pub fn truncated(&self) -> &[bool] {
        &self.truncated
    }
    /// Episodes that ended in the last step.
    pub fn finished(&self) -> &[EpisodeRecord] {
        &self.finished
    }
    /// Tell every env which info fields are read ([`Env::select_info`]).
    pub fn select_info(&mut self, read: &InfoRead) {
        for slot in &mut self.slots {
            slot.env.select_info(read);
        }
    }
    /// Direct access to env `i`, e.g. to change its settings between curriculum stages.
    pub fn env_mut(&mut self, i: usize) -> &mut dyn Env {
        self.slots[i].env.as_mut()
    }

    /// The state of every env and of the batch, when every env supports snapshots.
    pub fn snapshot(&self) -> Option<VecEnvSnapshot> {
        let envs = self
            .slots
            .iter()
            .map(|s| s.env.snapshot())
            .collect::<Option<Vec<_>>>()?;
        Some(VecEnvSnapshot {
            envs,
            returns: self.slots.iter().map(|s| s.ret).collect(),
            lengths: self.slots.iter().map(|s| s.len).collect(),
            obs: self.obs.clone(),
        })
    }

    pub fn restore(&mut self, snap: &VecEnvSnapshot) -> Result<(), VecEnvError> {
        let n = self.slots.len();
        let fits = [snap.envs.len(), snap.returns.len(), snap.lengths.len()] == [n; 3]
            && snap.obs.row_lens == self.obs.row_lens
            && snap.obs.fields.len() == self.obs.fields.len();
        if !fits {
            return Err(VecEnvError::SnapshotShape {
                got: snap.envs.len(),
                want: n,
            });
        }
        for (i, slot) in self.slots.iter_mut().enumerate() {
            slot.env
                .restore(&snap.envs[i])
                .map_err(|source| VecEnvError::Restore { index: i, source })?;
            slot.ret = snap.returns[i];
            slot.len = snap.lengths[i];
        }
        self.obs = snap.obs.clone();
        Ok(())
    }

    /// Reset every env, env `i` seeded with [`env_seed`]`(seed, i)`.
    pub fn reset(&mut self, seed: u64) -> Result<(), VecEnvError> {
        let seeds: Vec<Option<u64>> = (0..self.slots.len())
            .map(|i| Some(env_seed(seed, i)))
            .collect();
        self.reset_each(&seeds)
    }

    /// Reset env `i` with `seeds[i]`; `None` continues that env's generator (gymnasium's
    /// `reset(seed=None)`, or a list of seeds, as the Python bindings offer them).
    ///
    /// # Panics
    /// If `seeds` does not hold one entry per env.
    pub fn reset_each(&mut self, seeds: &[Option<u64>]) -> Result<(), VecEnvError> {
        assert_eq!(seeds.len(), self.slots.len(), "one seed per env");
        self.broken = true;
        for (i, (slot, mut row)) in self.slots.iter_mut().zip(self.obs.rows_mut()).enumerate() {
            slot.env
                .reset(seeds[i], &mut row)
                .map_err(|source| VecEnvError::Reset { index: i, source })?;
            slot.ret = 0.0;
            slot.len = 0;
        }
        self.broken = false;
        self.rewards.fill(0.0);
        self.terminated.fill(false);
        self.truncated.fill(false);
        self.finished.clear();
        Ok(())
    }

    /// Step every env with its action, resetting those whose episode ended. When an automatic
    /// reset fails, the error names the first such env; the VecEnv must then be reset.
    pub fn step(&mut self, actions: &Actions) -> Result<(), VecEnvError> {
        self.step_where(actions, |_| true)
    }

    /// [`VecEnv::step`] for the envs with `active[i]` only: the others keep their observation,
    /// final observation and info, with reward 0 and neither terminated nor truncated. An
    /// evaluation's envs that have played their share of episodes wait so, instead of playing
    /// episodes nobody counts.
    pub fn step_active(&mut self, actions: &Actions, active: &[bool]) -> Result<(), VecEnvError> {
        assert_eq!(active.len(), self.slots.len(), "one flag per env");
        self.step_where(actions, |i| active[i])
    }

    fn step_where(
        &mut self,
        actions: &Actions,
        active: impl Fn(usize) -> bool,
    ) -> Result<(), VecEnvError> {
        if self.broken {
            return Err(VecEnvError::NeedsReset);
        }
        let n = self.slots.len();
        assert_eq!(actions.len(), n, "one action per env");
        for i in (0..n).filter(|&i| !active(i)) {
            self.rewards[i] = 0.0;
            self.terminated[i] = false;
            self.truncated[i] = false;
        }
        let mut work: Vec<Work<'_>> = self
            .slots
            .iter_mut()
            .zip(self.obs.rows_mut())
            .zip(self.final_obs.rows_mut())
            .zip(self.info.rows_mut())
            .zip(
                self.rewards
                    .iter_mut()
                    .zip(self.terminated.iter_mut().zip(self.truncated.iter_mut())),
            )
            .enumerate()
            .filter(|(i, _)| active(*i))
            .map(
                |(i, ((((slot, obs), fin), info), (reward, (term, trunc))))| Work {
                    index: i,
                    action: actions.get(i),
                    slot,
                    obs,
                    fin,
                    info,
                    reward,
                    term,
                    trunc,
                    record: None,
                    error: None,
                },
            )
            .collect();

        match &self.pool {
            None => work.iter_mut().for_each(Work::run),
            Some(pool) => {
                // Each worker takes the next env from a queue rather than a fixed share: a reset
                // (new scene, obstacle routes) costs many steps, and a fixed split would leave
                // the other workers waiting for it.
                let (tx, rx) = crossbeam::channel::bounded(n);
                for w in work.iter_mut() {
                    tx.send(w).expect("queue holds every env");
                }
                drop(tx);
                let drain = |rx: crossbeam::channel::Receiver<&mut Work<'_>>| {
                    rx.iter().for_each(|w| w.run())
                };
                // This thread drains too; the pool's threads join it.
                pool.in_place_scope(|s| {
                    for _ in 0..pool.current_num_threads() {
                        let rx = rx.clone();
                        s.spawn(move |_| drain(rx));
                    }
                    drain(rx);
                });
            }
        }
        let mut failed = None;
        self.finished = Vec::new();
        for w in work {
            failed = failed.or(w.error.map(|e| (w.index, e)));
            self.finished.extend(w.record);
        }
        match failed {
            None => Ok(()),
            Some((index, source)) => {
                self.broken = true;
                Err(VecEnvError::Reset { index, source })
            }
        }
    }
}

struct Work<'a> {
    index: usize,
    action: Action<'a>,
    slot: &'a mut Slot,
    obs: ObsMut<'a>,
    fin: ObsMut<'a>,
    info: ObsMut<'a>,
    reward: &'a mut f32,
    term: &'a mut bool,
    trunc: &'a mut bool,
    record: Option<EpisodeRecord>,
    error: Option<EnvError>,
}

impl Work<'_> {
    fn run(&mut self) {
        let slot = &mut *self.slot;
        let step = slot.env.step(self.action, &mut self.obs, &mut self.info);
        slot.ret += step.reward as f64;
        slot.len += 1;
        *self.reward = step.reward;
        *self.term = step.terminated;
        *self.trunc = step.truncated;
        if step.done() {
            copy_row(&self.obs, &mut self.fin);
            self.record = Some(EpisodeRecord {
                env: self.index,
                ret: slot.ret,
                len: slot.len,
                metrics: slot.env.episode_metrics(),
            });
            self.error = slot.env.reset(None, &mut self.obs).err();
            slot.ret = 0.0;
            slot.len = 0;
        }
    }
}

fn copy_row(src: &ObsMut, dst: &mut ObsMut) {
    for (s, d) in src.fields.iter().zip(dst.fields.iter_mut()) {
        match (s, d) {
            (FieldMut::F32(s), FieldMut::F32(d)) => d.copy_from_slice(s),
            (FieldMut::U8(s), FieldMut::U8(d)) => d.copy_from_slice(s),
            (FieldMut::U16(s), FieldMut::U16(d)) => d.copy_from_slice(s),
            _ => unreachable!("rows of one space share dtypes"),
        }
    }
}
