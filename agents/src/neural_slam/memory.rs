//! `neural_slam`'s per-env state: the GRU state, the map agent's state (map, kept path,
//! what a replay draws) and the hierarchy's own (the long-term goal, the inputs the heads
//! read, the mapper's last prediction and how it fared).

use hwmrl_envs::nav::geom::Vec2;
use serde_json::Value;

use crate::agent::Memory;
use crate::gru::Hidden;
use crate::mapping::MapMemory;

use super::mapper::Hits;

#[derive(Clone, Debug, Default)]
pub struct SlamEnv {
    /// The global policy's current long-term goal (map frame).
    pub long_term_goal: Option<Vec2>,
    /// Steps since the global policy last chose.
    pub since_global: usize,
    /// The local policy's planner input of the last step (distance, cos, sin of the waypoint).
    pub waypoint: [f32; 3],
    /// The global policy's input of its last decision.
    pub global_in: Vec<f32>,
    /// The mapper's logits of the last observation, graded by `observe`.
    pub predicted: Vec<f32>,
    /// How that prediction fared against the env's label.
    pub hits: Option<Hits>,
}

pub struct SlamMemory {
    pub hidden: Hidden,
    pub maps: MapMemory,
    pub envs: Vec<SlamEnv>,
}

impl SlamMemory {
    pub fn new(num_envs: usize, hidden: usize) -> Self {
        Self {
            hidden: Hidden::zeros(num_envs, hidden),
            maps: MapMemory::new(num_envs),
            envs: vec![SlamEnv::default(); num_envs],
        }
    }
}

/// The GRU state is snapshotted; maps are not (see [`MapMemory`]), so a restored memory starts
/// every env's map and long-term goal afresh.
impl Memory for SlamMemory {
    fn reset(&mut self, env: usize) {
        self.hidden.reset(env);
        self.maps.reset(env);
        self.envs[env] = SlamEnv::default();
    }

    fn snapshot(&self) -> Value {
        self.hidden.snapshot()
    }

    fn restore(&mut self, state: &Value) -> Result<(), String> {
        self.hidden.restore(state)?;
        self.maps.restore(&Value::Null)?;
        self.envs.fill(SlamEnv::default());
        Ok(())
    }

    fn set_tracing(&mut self, on: bool) {
        self.maps.set_tracing(on);
    }

    /// The map agent's record per env, with `long_term_goal`, `global` (whether the global
    /// policy chose this step) and `map_occupied_acc` / `map_visible_acc` (the mapper's
    /// previous prediction against its label).
    fn trace(&self) -> Vec<Value> {
        self.maps.trace()
    }

    fn picture(&self, env: usize) -> Value {
        self.maps.picture(env)
    }
}
