//! The Rust `VecEnv` for gymnasium's `VectorEnv`: its worker threads step every env (with the
//! GIL released), reset finished episodes in the same step and keep their final observations;
//! each step's observations, rewards, flags and labels come out as batched numpy arrays.

use std::sync::{Mutex, MutexGuard};

use hwmrl::env_factory::make_vec_env;
use hwmrl_envs::{Actions, VecEnv};
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::fields::{checked_action, num_actions, Description, Fields, Rows};
use crate::{experiment, runtime};

struct Vector {
    venv: VecEnv,
    obs_fields: Fields,
    info_fields: Fields,
    /// Every env has an episode (a reset succeeded and no automatic reset failed since).
    ready: bool,
}

/// An episode that ended in the last step: the env's index and its metrics.
type Finished = (usize, Vec<(&'static str, f64)>);

/// What `step` returns: obs, rewards, terminated, truncated, labels (all batched) and the
/// episodes that ended.
type StepOut<'py> = (
    Bound<'py, PyDict>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyDict>,
    Vec<Finished>,
);

/// The Rust side of `hwmrl.NavVectorEnv`.
#[pyclass(frozen, module = "hwmrl._hwmrl")]
pub struct VecCore(Mutex<Vector>);

#[pymethods]
impl VecCore {
    /// As `NavCore`; `env.num_envs` and `env.threads` of the config size the vector.
    #[new]
    fn new(kind: &str, value: &str, sets: Vec<String>, float_depth: bool) -> PyResult<Self> {
        let loaded = experiment::load(kind, value, &sets)?;
        let cfg = experiment::nav_config(&loaded)?;
        let depth = float_depth.then_some((cfg.depth_min, cfg.depth_max));
        let venv =
            make_vec_env(&loaded.config.env).map_err(|e| experiment::build_error(&loaded, e))?;
        Ok(VecCore(Mutex::new(Vector {
            obs_fields: Fields::new(venv.observation_space(), depth),
            info_fields: Fields::new(venv.info_space(), None),
            venv,
            ready: false,
        })))
    }

    fn num_envs(&self) -> PyResult<usize> {
        Ok(self.lock()?.venv.num_envs())
    }

    fn threads(&self) -> PyResult<usize> {
        Ok(self.lock()?.venv.threads())
    }

    fn observation_fields(&self) -> PyResult<Vec<Description>> {
        Ok(self.lock()?.obs_fields.describe())
    }

    fn info_fields(&self) -> PyResult<Vec<Description>> {
        Ok(self.lock()?.info_fields.describe())
    }

    fn num_actions(&self) -> PyResult<usize> {
        Ok(num_actions(self.lock()?.venv.action_space()))
    }

    /// Reset every env, env `i` seeded with `env_seed(seed, i)` (as the trainer does).
    fn reset<'py>(&self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyDict>> {
        let mut s = self.lock()?;
        s.ready = false;
        let venv = &mut s.venv;
        py.detach(|| venv.reset(seed)).map_err(runtime)?;
        s.ready = true;
        s.obs_fields.arrays(py, s.venv.obs(), Rows::All)
    }

    /// Reset env `i` with `seeds[i]` (`None` continues its generator).
    fn reset_each<'py>(
        &self,
        py: Python<'py>,
        seeds: Vec<Option<u64>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let mut s = self.lock()?;
        let n = s.venv.num_envs();
        if seeds.len() != n {
            return Err(PyValueError::new_err(format!(
                "seed: a list needs one seed per env ({n}), got {}",
                seeds.len()
            )));
        }
        s.ready = false;
        let venv = &mut s.venv;
        py.detach(|| venv.reset_each(&seeds)).map_err(runtime)?;
        s.ready = true;
        s.obs_fields.arrays(py, s.venv.obs(), Rows::All)
    }

    fn step<'py>(&self, py: Python<'py>, actions: PyReadonlyArray1<i64>) -> PyResult<StepOut<'py>> {
        let mut s = self.lock()?;
        if !s.ready {
            return Err(runtime("call reset() before step()"));
        }
        let n = s.venv.num_envs();
        let k = num_actions(s.venv.action_space());
        let actions = actions.as_slice()?;
        if actions.len() != n {
            return Err(PyValueError::new_err(format!(
                "actions: one per env ({n}), got {}",
                actions.len()
            )));
        }
        let actions = actions
            .iter()
            .map(|&a| checked_action(a, k))
            .collect::<PyResult<Vec<_>>>()?;
        s.ready = false;
        let venv = &mut s.venv;
        py.detach(|| venv.step(&Actions::Discrete(actions)))
            .map_err(runtime)?;
        s.ready = true;
        let v = &s.venv;
        let rewards: Vec<f64> = v.rewards().iter().map(|&r| r as f64).collect();
        let finished = v
            .finished()
            .iter()
            .map(|ep| (ep.env, ep.metrics.clone()))
            .collect();
        Ok((
            s.obs_fields.arrays(py, v.obs(), Rows::All)?,
            PyArray1::from_vec(py, rewards),
            PyArray1::from_slice(py, v.terminated()),
            PyArray1::from_slice(py, v.truncated()),
            s.info_fields.arrays(py, v.info(), Rows::All)?,
            finished,
        ))
    }

    /// The last observation of env `i`'s episode that ended in the last step.
    fn final_obs<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        let s = self.lock()?;
        if i >= s.venv.num_envs() {
            return Err(PyValueError::new_err(format!("no env {i}")));
        }
        s.obs_fields.arrays(py, s.venv.final_obs(), Rows::One(i))
    }
}

impl VecCore {
    fn lock(&self) -> PyResult<MutexGuard<'_, Vector>> {
        crate::lock(&self.0)
    }
}
