//! One navigation env for gymnasium's `Env`: reset, step, the labels of each step, the episode
//! metrics at its end and the top-down map.

use std::sync::{Mutex, MutexGuard};

use hwmrl_envs::nav::NavEnv;
use hwmrl_envs::{Action, Env, ObsBatch};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::fields::{checked_action, num_actions, Description, Fields, Rows};
use crate::{experiment, runtime};

struct Single {
    env: NavEnv,
    obs: ObsBatch,
    info: ObsBatch,
    obs_fields: Fields,
    info_fields: Fields,
    /// An episode is running (reset succeeded).
    ready: bool,
}

/// What `step` returns: obs, reward, terminated, truncated, labels, and the episode's metrics
/// when it ended.
type StepOut<'py> = (
    Bound<'py, PyDict>,
    f32,
    bool,
    bool,
    Bound<'py, PyDict>,
    Option<Vec<(&'static str, f64)>>,
);

/// The Rust side of `hwmrl.NavEnv` (a `Mutex`, as Python may call from any thread).
#[pyclass(frozen, module = "hwmrl._hwmrl")]
pub struct NavCore(Mutex<Single>);

#[pymethods]
impl NavCore {
    /// `kind`, `value`, `sets`: see `experiment::load`; `float_depth`: depth in metres (f32).
    #[new]
    fn new(kind: &str, value: &str, sets: Vec<String>, float_depth: bool) -> PyResult<Self> {
        let loaded = experiment::load(kind, value, &sets)?;
        let cfg = experiment::nav_config(&loaded)?;
        let env = NavEnv::new(cfg).map_err(|e| experiment::nav_error(&loaded, e))?;
        let depth = float_depth.then_some((cfg.depth_min, cfg.depth_max));
        Ok(NavCore(Mutex::new(Single {
            obs: ObsBatch::zeros(env.observation_space(), 1),
            info: ObsBatch::zeros(env.info_space(), 1),
            obs_fields: Fields::new(env.observation_space(), depth),
            info_fields: Fields::new(env.info_space(), None),
            env,
            ready: false,
        })))
    }

    fn observation_fields(&self) -> PyResult<Vec<Description>> {
        Ok(self.lock()?.obs_fields.describe())
    }

    fn info_fields(&self) -> PyResult<Vec<Description>> {
        Ok(self.lock()?.info_fields.describe())
    }

    fn num_actions(&self) -> PyResult<usize> {
        Ok(num_actions(self.lock()?.env.action_space()))
    }

    /// Start an episode; `seed` re-seeds the env, `None` continues its generator.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyDict>> {
        let mut s = self.lock()?;
        let s = &mut *s;
        s.ready = false;
        s.env.reset(seed, &mut s.obs.row_mut(0)).map_err(runtime)?;
        s.ready = true;
        s.obs_fields.arrays(py, &s.obs, Rows::One(0))
    }

    fn step<'py>(&self, py: Python<'py>, action: i64) -> PyResult<StepOut<'py>> {
        let mut s = self.lock()?;
        let s = &mut *s;
        if !s.ready {
            return Err(runtime("call reset() before step()"));
        }
        let a = checked_action(action, num_actions(s.env.action_space()))?;
        let step = s.env.step(
            Action::Discrete(a),
            &mut s.obs.row_mut(0),
            &mut s.info.row_mut(0),
        );
        let metrics = step.done().then(|| s.env.episode_metrics());
        Ok((
            s.obs_fields.arrays(py, &s.obs, Rows::One(0))?,
            step.reward,
            step.terminated,
            step.truncated,
            s.info_fields.arrays(py, &s.info, Rows::One(0))?,
            metrics,
        ))
    }

    /// The top-down map of the current episode, `[H, W, 3]` u8.
    fn render<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let image = self.lock()?.env.map_image(None).map_err(runtime)?;
        let (w, h) = image.dimensions();
        let flat = PyArray1::from_vec(py, image.into_raw());
        Ok(flat.reshape([h as usize, w as usize, 3])?.into_any())
    }
}

impl NavCore {
    fn lock(&self) -> PyResult<MutexGuard<'_, Single>> {
        crate::lock(&self.0)
    }
}
