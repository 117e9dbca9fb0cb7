//! Data-parallel training over processes, as decentralised distributed PPO (DD-PPO, Wijmans et
//! al., ICLR 2020) does it: every rank runs its own envs and collects its own rollout, and the
//! ranks stay in lock step by averaging each minibatch's gradients with one all-reduce before
//! the global-norm clip and the Adam step, so that every rank holds the same parameters and
//! optimiser state after every step. Nothing else is shared: no parameter server, no rollout
//! exchange.
//!
//! The trainer talks to the other ranks only through [`Collective`] and the helpers of this
//! module, whatever the build: [`Local`] is the single process (every operation is the
//! identity, and the helpers return before doing any work, so a run of one process computes
//! exactly what it computed before this module existed), and with the `mpi` cargo feature,
//! `Mpi` runs the same operations over MPI (OpenMPI, launched by `mpirun`). [`init`] picks one.
//!
//! What the ranks aggregate, and how:
//! - gradients: mean over ranks ([`average_gradients`]); a parameter no rank's loss reached
//!   keeps no gradient, as in one process;
//! - advantage normalisation: mean and variance over the minibatch of every rank
//!   ([`sum_f64`], two passes as in one process);
//! - the target-KL stop: the ranks' mean approximate KL, so that all ranks stop together;
//! - logged scalars: mean over the ranks that have each one ([`mean_scalars`]);
//! - curriculum: every rank observes every rank's finished episodes, step by step, after
//!   each rollout ([`gather_steps`]), so all of them advance at the same step;
//! - env streams: rank `r` of `N` with `n` envs each seeds env `i` as env `r·n + i` of one
//!   process with `N·n` envs ([`reset_envs`]); its sampling RNG is the single process's on
//!   ChaCha stream `r` ([`rank_rng`]), so rank 0 draws what one process draws.
//!
//! After every update the ranks compare a fingerprint of their parameters, update and
//! curriculum ([`check_in_step`]): a rank that drifted is an error, not a silently different
//! model. A rank that fails stops every rank ([`Collective::abort`]); a rank that dies is
//! noticed by `mpirun`, which ends the job.

use std::collections::BTreeMap;
use std::hash::Hasher;

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::GradientsParams;
use burn::prelude::*;
use burn::store::ModuleRecord;
use burn::tensor::{Bytes, TensorData};
use hwmrl_agents::tensor::to_vec;
use hwmrl_envs::{env_seed, VecEnv, VecEnvError};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[derive(Clone, Debug, thiserror::Error)]
pub enum DistError {
    #[error("this hwmrl was built without the `mpi` feature but runs as one of {0} MPI ranks; build it with `cargo build --release --features mpi`")]
    NoMpi(usize),
    #[error("MPI could not be initialised (it was initialised already)")]
    Init,
    #[error("rank {rank}: the parameters broadcast by rank 0 do not load: {message}")]
    Broadcast { rank: usize, message: String },
    #[error("rank {rank}: {what} differs from rank 0's after update {update}: the ranks no longer train the same model")]
    Diverged {
        rank: usize,
        update: usize,
        what: &'static str,
    },
    #[error("rank {rank}: a message from rank {from} is malformed")]
    Malformed { rank: usize, from: usize },
}

/// The operations data-parallel training needs from the group of processes. Every rank must
/// call the same operations in the same order with buffers of the same lengths (except
/// [`Collective::all_gather`]).
pub trait Collective {
    /// This process's index, 0 ≤ rank < size.
    fn rank(&self) -> usize;
    /// How many processes train together.
    fn size(&self) -> usize;
    /// Replace `values` by their element-wise sum over ranks (the same bits on every rank).
    fn sum_f32(&self, values: &mut [f32]);
    fn sum_f64(&self, values: &mut [f64]);
    /// Replace `bytes` by rank 0's.
    fn broadcast(&self, bytes: &mut Vec<u8>);
    /// Every rank's `bytes`, in rank order (lengths may differ).
    fn all_gather(&self, bytes: &[u8]) -> Vec<Vec<u8>>;
    /// Stop every rank with exit code `code` (after this process printed why).
    fn abort(&self, code: i32) -> !;
}

/// One process: every operation is the identity.
#[derive(Clone, Copy, Debug, Default)]
pub struct Local;

impl Collective for Local {
    fn rank(&self) -> usize {
        0
    }
    fn size(&self) -> usize {
        1
    }
    fn sum_f32(&self, _: &mut [f32]) {}
    fn sum_f64(&self, _: &mut [f64]) {}
    fn broadcast(&self, _: &mut Vec<u8>) {}
    fn all_gather(&self, bytes: &[u8]) -> Vec<Vec<u8>> {
        vec![bytes.to_vec()]
    }
    fn abort(&self, code: i32) -> ! {
        std::process::exit(code)
    }
}

/// The world size a launcher gave this process, if any (OpenMPI's `mpirun`; MPICH's hydra).
fn launched_size() -> Option<usize> {
    ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE"]
        .iter()
        .find_map(|k| std::env::var(k).ok()?.parse().ok())
}

/// The processes this one trains with: MPI's world when a launcher started it (with the `mpi`
/// feature), else [`Local`]. Without the feature, a process that a launcher started as one of
/// several is an error rather than a run that trains alone and writes the same run directory as
/// the others.
pub fn init() -> Result<Box<dyn Collective>, DistError> {
    match launched_size() {
        #[cfg(feature = "mpi")]
        Some(_) => Ok(Box::new(mpi_impl::Mpi::init()?)),
        #[cfg(not(feature = "mpi"))]
        Some(n) if n > 1 => Err(DistError::NoMpi(n)),
        _ => Ok(Box::new(Local)),
    }
}

#[cfg(feature = "mpi")]
mod mpi_impl {
    use mpi::datatype::PartitionMut;
    use mpi::environment::Universe;
    use mpi::topology::SimpleCommunicator;
    use mpi::traits::*;
    use mpi::Count;

    use super::{Collective, DistError};

    /// MPI's world communicator (dropping it finalises MPI).
    pub struct Mpi {
        world: SimpleCommunicator,
        _universe: Universe,
    }

    impl Mpi {
        /// Only the main thread calls MPI; the env and tensor worker threads do not.
        pub fn init() -> Result<Self, DistError> {
            let (universe, _) =
                mpi::initialize_with_threading(mpi::Threading::Funneled).ok_or(DistError::Init)?;
            Ok(Self {
                world: universe.world(),
                _universe: universe,
            })
        }
    }

    impl Collective for Mpi {
        fn rank(&self) -> usize {
            self.world.rank() as usize
        }
        fn size(&self) -> usize {
            self.world.size() as usize
        }
        fn sum_f32(&self, values: &mut [f32]) {
            let send = values.to_vec();
            self.world
                .all_reduce_into(&send[..], values, mpi::collective::SystemOperation::sum());
        }
        fn sum_f64(&self, values: &mut [f64]) {
            let send = values.to_vec();
            self.world
                .all_reduce_into(&send[..], values, mpi::collective::SystemOperation::sum());
        }
        fn broadcast(&self, bytes: &mut Vec<u8>) {
            let root = self.world.process_at_rank(0);
            let mut len = bytes.len() as u64;
            root.broadcast_into(&mut len);
            bytes.resize(len as usize, 0);
            root.broadcast_into(&mut bytes[..]);
        }
        fn all_gather(&self, bytes: &[u8]) -> Vec<Vec<u8>> {
            let mut counts = vec![0 as Count; self.size()];
            self.world
                .all_gather_into(&(bytes.len() as Count), &mut counts[..]);
            let displs: Vec<Count> = counts
                .iter()
                .scan(0, |at, &c| {
                    let start = *at;
                    *at += c;
                    Some(start)
                })
                .collect();
            let total = counts.iter().map(|&c| c as usize).sum();
            if total == 0 {
                // OpenMPI takes an empty gather for an invalid argument.
                return vec![Vec::new(); counts.len()];
            }
            let mut all = vec![0u8; total];
            let mut partition = PartitionMut::new(&mut all[..], &counts[..], &displs[..]);
            self.world.all_gather_varcount_into(bytes, &mut partition);
            displs
                .iter()
                .zip(&counts)
                .map(|(&d, &c)| all[d as usize..(d + c) as usize].to_vec())
                .collect()
        }
        fn abort(&self, code: i32) -> ! {
            self.world.abort(code)
        }
    }
}

/// Reset every env of this rank: env `i` of rank `r` with `n` envs is seeded as env `r·n + i`
/// of one process's `VecEnv::reset(seed)`, so N ranks of n envs run the streams of one process
/// with N·n envs (rank 0 of one process: exactly `reset(seed)`).
pub fn reset_envs(c: &dyn Collective, venv: &mut VecEnv, seed: u64) -> Result<(), VecEnvError> {
    let n = venv.num_envs();
    let seeds: Vec<Option<u64>> = (0..n)
        .map(|i| Some(env_seed(seed, c.rank() * n + i)))
        .collect();
    venv.reset_each(&seeds)
}

/// The trainer's sampling RNG of rank `rank`: the single process's (`seed`) on ChaCha stream
/// `rank` (stream 0 is the default stream, so rank 0 draws exactly what one process draws).
pub fn rank_rng(seed: u64, rank: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(rank as u64);
    rng
}

/// `values` summed over ranks (a copy; `values` itself for one process).
pub fn sum_f64<const N: usize>(c: &dyn Collective, mut values: [f64; N]) -> [f64; N] {
    c.sum_f64(&mut values);
    values
}

/// The gradients averaged over ranks, laid out as every float parameter that takes a gradient
/// in the module's visiting order, followed by one presence flag per parameter (so a parameter
/// that only some ranks' losses reached is averaged with zeros from the others, and one that
/// none reached keeps no gradient). One process: `grads`, untouched.
pub fn average_gradients<M: Module>(
    c: &dyn Collective,
    module: &M,
    mut grads: GradientsParams,
) -> GradientsParams {
    if c.size() == 1 {
        return grads;
    }
    let (mut flat, split) = flatten_grads(module, &grads);
    c.sum_f32(&mut flat);
    let (values, present) = flat.split_at(split);
    module.visit(&mut WriteBack {
        grads: &mut grads,
        values,
        present,
        at: 0,
        index: 0,
        ranks: c.size() as f32,
    });
    grads
}

/// This rank's gradients in [`average_gradients`]'s layout: values, then presence flags.
pub fn flatten_gradients<M: Module>(module: &M, grads: &GradientsParams) -> Vec<f32> {
    flatten_grads(module, grads).0
}

/// The layout and where its presence flags begin.
fn flatten_grads<M: Module>(module: &M, grads: &GradientsParams) -> (Vec<f32>, usize) {
    let mut v = FlattenGrads {
        grads,
        values: Vec::new(),
        present: Vec::new(),
    };
    module.visit(&mut v);
    let split = v.values.len();
    v.values.extend(v.present);
    (v.values, split)
}

struct FlattenGrads<'a> {
    grads: &'a GradientsParams,
    values: Vec<f32>,
    present: Vec<f32>,
}

impl ModuleVisitor for FlattenGrads<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if !param.is_require_grad() {
            return;
        }
        match self.grads.get::<D>(param.id) {
            Some(g) => {
                self.values.extend(to_vec(g));
                self.present.push(1.0);
            }
            None => {
                let n = param.shape().num_elements();
                self.values.extend(std::iter::repeat_n(0.0, n));
                self.present.push(0.0);
            }
        }
    }
}

struct WriteBack<'a> {
    grads: &'a mut GradientsParams,
    values: &'a [f32],
    present: &'a [f32],
    at: usize,
    index: usize,
    ranks: f32,
}

impl ModuleVisitor for WriteBack<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if !param.is_require_grad() {
            return;
        }
        let shape = param.shape();
        let n = shape.num_elements();
        let values = &self.values[self.at..self.at + n];
        self.at += n;
        let present = self.present[self.index] > 0.0;
        self.index += 1;
        if present {
            let mean: Vec<f32> = values.iter().map(|&g| g / self.ranks).collect();
            let device = param.device().inner();
            let grad = Tensor::from_data(TensorData::new(mean, shape), &device);
            self.grads.register::<D>(param.id, grad);
        }
    }
}

/// Every float parameter's values, in the module's visiting order.
pub fn flatten_parameters<M: Module>(module: &M) -> Vec<f32> {
    struct Flatten(Vec<f32>);
    impl ModuleVisitor for Flatten {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            self.0.extend(to_vec(param.val()));
        }
    }
    let mut v = Flatten(Vec::new());
    module.visit(&mut v);
    v.0
}

/// Rank 0's parameters on every rank, loaded through burn's own records (one process: the
/// module, untouched).
pub fn broadcast_module<M: Module>(c: &dyn Collective, module: M) -> Result<M, DistError> {
    if c.size() == 1 {
        return Ok(module);
    }
    let failed = |e: burn::store::RecordError| DistError::Broadcast {
        rank: c.rank(),
        message: e.to_string(),
    };
    let mut bytes = match c.rank() {
        0 => module
            .clone()
            .into_record()
            .into_bytes()
            .map_err(failed)?
            .to_vec(),
        _ => Vec::new(),
    };
    c.broadcast(&mut bytes);
    if c.rank() == 0 {
        return Ok(module);
    }
    let record = ModuleRecord::from_bytes(Bytes::from_bytes_vec(bytes)).map_err(failed)?;
    module.try_load_record(record).map_err(failed)
}

/// Check that every rank holds rank 0's parameters (by a 64-bit fingerprint of their bits) and
/// rank 0's `progress` (update, env steps, curriculum stage, …) after update `update`. One
/// process: nothing to check.
pub fn check_in_step<M: Module>(
    c: &dyn Collective,
    module: &M,
    update: usize,
    progress: &[u64],
) -> Result<(), DistError> {
    if c.size() == 1 {
        return Ok(());
    }
    let mut params = std::collections::hash_map::DefaultHasher::new();
    for x in flatten_parameters(module) {
        params.write_u32(x.to_bits());
    }
    let mine = [params.finish()]
        .iter()
        .chain(progress)
        .flat_map(|v| v.to_le_bytes())
        .collect::<Vec<u8>>();
    let all = c.all_gather(&mine);
    if all[0][..8] != mine[..8] {
        return Err(DistError::Diverged {
            rank: c.rank(),
            update,
            what: "the parameters' fingerprint",
        });
    }
    if all[0] != mine {
        return Err(DistError::Diverged {
            rank: c.rank(),
            update,
            what: "the training progress (update, env steps, curriculum)",
        });
    }
    Ok(())
}

/// Each scalar's mean over the ranks that logged it (ranks may lack some: episode statistics
/// before a rank's first finished episode, validation that rank 0 alone runs). One process:
/// `scalars`, untouched.
pub fn mean_scalars(
    c: &dyn Collective,
    scalars: BTreeMap<String, f64>,
) -> Result<BTreeMap<String, f64>, DistError> {
    if c.size() == 1 {
        return Ok(scalars);
    }
    let mut mine = Vec::new();
    for (k, v) in &scalars {
        mine.extend((k.len() as u32).to_le_bytes());
        mine.extend(k.as_bytes());
        mine.extend(v.to_le_bytes());
    }
    let mut sums: BTreeMap<String, (f64, usize)> = BTreeMap::new();
    for (from, bytes) in c.all_gather(&mine).iter().enumerate() {
        let malformed = || DistError::Malformed {
            rank: c.rank(),
            from,
        };
        let mut rest = &bytes[..];
        while !rest.is_empty() {
            let (len, tail) = split_u32(rest).ok_or_else(malformed)?;
            let (key, tail) = tail.split_at_checked(len as usize).ok_or_else(malformed)?;
            let (value, tail) = tail.split_at_checked(8).ok_or_else(malformed)?;
            let key = std::str::from_utf8(key).map_err(|_| malformed())?;
            let value = f64::from_le_bytes(value.try_into().map_err(|_| malformed())?);
            let e = sums.entry(key.to_string()).or_insert((0.0, 0));
            e.0 += value;
            e.1 += 1;
            rest = tail;
        }
    }
    Ok(sums
        .into_iter()
        .map(|(k, (s, n))| (k, s / n as f64))
        .collect())
}

fn split_u32(bytes: &[u8]) -> Option<(u32, &[u8])> {
    let (head, tail) = bytes.split_at_checked(4)?;
    Some((u32::from_le_bytes(head.try_into().ok()?), tail))
}

/// Rank 0's `path` (one process: `path`).
pub fn broadcast_path(c: &dyn Collective, path: std::path::PathBuf) -> std::path::PathBuf {
    if c.size() == 1 {
        return path;
    }
    let mut bytes = path.to_string_lossy().into_owned().into_bytes();
    c.broadcast(&mut bytes);
    String::from_utf8_lossy(&bytes).into_owned().into()
}

/// Per step, every rank's pairs of that step in rank order (one process: `steps`). All ranks
/// pass the same number of steps.
pub fn gather_steps(
    c: &dyn Collective,
    steps: Vec<Vec<(f64, f64)>>,
) -> Result<Vec<Vec<(f64, f64)>>, DistError> {
    if c.size() == 1 {
        return Ok(steps);
    }
    let mine: Vec<u8> = steps
        .iter()
        .enumerate()
        .flat_map(|(t, pairs)| pairs.iter().map(move |&(a, b)| [t as f64, a, b]))
        .flatten()
        .flat_map(f64::to_le_bytes)
        .collect();
    let mut out = vec![Vec::new(); steps.len()];
    for (from, bytes) in c.all_gather(&mine).iter().enumerate() {
        let malformed = DistError::Malformed {
            rank: c.rank(),
            from,
        };
        if bytes.len() % 24 != 0 {
            return Err(malformed);
        }
        let f = |b: &[u8]| f64::from_le_bytes(b.try_into().expect("8 bytes"));
        for e in bytes.chunks_exact(24) {
            let step = out.get_mut(f(&e[..8]) as usize).ok_or(malformed.clone())?;
            step.push((f(&e[8..16]), f(&e[16..])));
        }
    }
    Ok(out)
}

/// Whether any rank's `flag` is set (one process: `flag`).
pub fn any(c: &dyn Collective, flag: bool) -> bool {
    sum_f64(c, [f64::from(u8::from(flag))])[0] > 0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngCore;

    #[test]
    fn rank_zero_draws_what_one_process_draws() {
        let mut one = ChaCha8Rng::seed_from_u64(42);
        let mut zero = rank_rng(42, 0);
        let mut other = rank_rng(42, 1);
        let a: Vec<u64> = (0..8).map(|_| one.next_u64()).collect();
        assert_eq!(a, (0..8).map(|_| zero.next_u64()).collect::<Vec<_>>());
        assert_ne!(a, (0..8).map(|_| other.next_u64()).collect::<Vec<_>>());
    }

    #[test]
    fn one_process_leaves_everything_as_it_is() {
        let s: BTreeMap<String, f64> = [("a".to_string(), f64::NAN)].into();
        let out = mean_scalars(&Local, s).unwrap();
        assert!(out["a"].is_nan());
        let steps = vec![vec![(1.0, 0.0)], vec![]];
        assert_eq!(gather_steps(&Local, steps.clone()).unwrap(), steps);
        assert!(any(&Local, true) && !any(&Local, false));
    }
}
