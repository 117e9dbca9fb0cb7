//! The Rust env's own trajectory, the reference `tests/test_reference.py` compares the Python
//! env with: `NavEnv` stepped through the `Env` trait with the given actions from
//! `reset(seed)`, reset with its continued generator whenever an episode ends (as a gymnasium
//! loop does), every buffer written out by serde_json (f32 widened exactly to f64). It shares
//! nothing with the numpy conversion of [`crate::fields`].

use hwmrl_envs::nav::NavEnv;
use hwmrl_envs::{Action, Env, ObsBatch, ObsSpace};
use pyo3::prelude::*;
use serde_json::{json, Map, Value};

use crate::fields::{checked_action, num_actions};
use crate::{experiment, runtime};

/// A JSON list of events: `{"reset": OBS}` and `{"step": {obs, reward, terminated, truncated,
/// info, metrics}}` with `metrics` null until an episode ends; OBS and info map a field's name
/// to its values, flattened.
#[pyfunction]
pub fn reference_trajectory(
    kind: &str,
    value: &str,
    sets: Vec<String>,
    seed: u64,
    actions: Vec<i64>,
) -> PyResult<String> {
    let loaded = experiment::load(kind, value, &sets)?;
    let mut env = NavEnv::new(experiment::nav_config(&loaded)?)
        .map_err(|e| experiment::nav_error(&loaded, e))?;
    let mut obs = ObsBatch::zeros(env.observation_space(), 1);
    let mut info = ObsBatch::zeros(env.info_space(), 1);
    env.reset(Some(seed), &mut obs.row_mut(0))
        .map_err(runtime)?;
    let mut events = vec![json!({ "reset": fields(env.observation_space(), &obs) })];
    for a in actions {
        let a = checked_action(a, num_actions(env.action_space()))?;
        let step = env.step(
            Action::Discrete(a),
            &mut obs.row_mut(0),
            &mut info.row_mut(0),
        );
        let metrics = step.done().then(|| {
            env.episode_metrics()
                .into_iter()
                .map(|(k, v)| (k.to_owned(), json!(v)))
                .collect::<Map<_, _>>()
        });
        events.push(json!({ "step": {
            "obs": fields(env.observation_space(), &obs),
            "reward": step.reward as f64,
            "terminated": step.terminated,
            "truncated": step.truncated,
            "info": fields(env.info_space(), &info),
            "metrics": metrics,
        }}));
        if step.done() {
            env.reset(None, &mut obs.row_mut(0)).map_err(runtime)?;
            events.push(json!({ "reset": fields(env.observation_space(), &obs) }));
        }
    }
    Ok(Value::Array(events).to_string())
}

fn fields(space: &ObsSpace, batch: &ObsBatch) -> Value {
    let values = space.fields.iter().zip(&batch.fields).map(|(spec, buf)| {
        let flat: Vec<f64> = buf.to_f32().into_iter().map(f64::from).collect();
        (spec.name.clone(), json!(flat))
    });
    Value::Object(values.collect())
}
