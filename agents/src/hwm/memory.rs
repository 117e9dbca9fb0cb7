//! HWM's per-env state between `act` calls: the encoder's GRU state, the local model's history
//! window, its last latent prediction, the graph, the sub-goal and the eq. 8 weights.

use serde::{Deserialize, Serialize};

use super::graph::TopoGraph;
use super::safety::{AdaptiveWeights, RiskErrors};
use super::trace::TraceStep;
use crate::agent::Memory;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnvState {
    pub hidden: Vec<f32>,
    /// The last L steps `[z ‖ prev_action]`, oldest first (zeros before the episode).
    pub window: Vec<f32>,
    /// ĥ_{t+1|t}: the local model's prediction of the next latent.
    pub predicted: Option<Vec<f32>>,
    pub graph: Option<TopoGraph>,
    pub subgoal: usize,
    pub since_high: usize,
    pub weights: AdaptiveWeights,
    /// Eq. 8 (`adapt: errors`): risk predictions awaiting their label, and q̂ per direction
    /// from the last step, awaiting its reach labels.
    #[serde(default)]
    pub risk_errors: RiskErrors,
    #[serde(default)]
    pub feasibility: Vec<f32>,
    /// Steps in a row the risk block has masked FORWARD (`risk_patience`).
    #[serde(default)]
    pub blocked_for: usize,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HwmMemory {
    pub envs: Vec<EnvState>,
    /// A fresh env's state (what `reset` restores).
    pub fresh: EnvState,
    /// The trace of the last `act` call, one entry per env, when `tracing`.
    #[serde(skip)]
    pub trace: Vec<TraceStep>,
    #[serde(skip)]
    pub tracing: bool,
}

impl HwmMemory {
    pub fn new(fresh: EnvState, envs: usize) -> Self {
        Self {
            envs: vec![fresh.clone(); envs],
            fresh,
            trace: Vec::new(),
            tracing: false,
        }
    }

    /// The given envs' states, as a memory of their own (to look ahead without advancing).
    pub fn select(&self, envs: &[usize]) -> Self {
        Self {
            envs: envs.iter().map(|&e| self.envs[e].clone()).collect(),
            fresh: self.fresh.clone(),
            trace: Vec::new(),
            tracing: false,
        }
    }

    pub fn last_trace(&self) -> &[TraceStep] {
        &self.trace
    }
}

impl Memory for HwmMemory {
    fn reset(&mut self, env: usize) {
        self.envs[env] = self.fresh.clone();
    }
    fn snapshot(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
    }
    fn set_tracing(&mut self, on: bool) {
        self.tracing = on;
    }
    fn trace(&self) -> Vec<serde_json::Value> {
        self.trace
            .iter()
            .map(|t| serde_json::to_value(t).unwrap_or_default())
            .collect()
    }
    fn restore(&mut self, state: &serde_json::Value) -> Result<(), String> {
        let m: HwmMemory = serde_json::from_value(state.clone()).map_err(|e| e.to_string())?;
        if m.envs.len() != self.envs.len() || m.fresh != self.fresh {
            return Err(format!(
                "memory of {} envs with another layout, expected {}",
                m.envs.len(),
                self.envs.len()
            ));
        }
        *self = m;
        Ok(())
    }
}
