//! HWM's configuration: the encoder, the two world models, the hierarchy and the ablations.

use serde::{Deserialize, Serialize};

use crate::encoder::EncoderConfig;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HwmConfig {
    pub encoder: EncoderConfig,
    /// Ablations: each `false` removes the component and its losses.
    pub global_model: bool,
    pub local_model: bool,
    pub safety_aggregation: bool,
    /// Semantic categories of the `semantic` label and side of its downsampled grid.
    pub num_categories: usize,
    pub sem_grid: usize,
    /// Graph: most nodes per env, spacing of explored nodes (m), sub-goal reached radius (m).
    pub max_nodes: usize,
    pub d_node: f32,
    pub reach_radius: f32,
    /// GAT widths.
    pub gat_hidden: usize,
    pub gat_out: usize,
    /// Local model: history length L, horizon K, GRU size, risk distance τ_d (m).
    pub history: usize,
    pub horizon: usize,
    pub local_hidden: usize,
    pub tau_d: f32,
    /// The high-level head re-decides every M steps (or when its sub-goal is reached/blocked).
    pub high_period: usize,
    /// A sub-goal is blocked when the predicted feasibility of its direction falls below this.
    pub blocked_below: f32,
    /// Eq. 8: initial α, β, their ranges, step η and the rate ρ of the error baseline ē.
    pub alpha0: f32,
    pub beta0: f32,
    pub alpha_range: [f32; 2],
    pub beta_range: [f32; 2],
    pub eta: f32,
    pub error_rate: f32,
}

impl Default for HwmConfig {
    fn default() -> Self {
        Self {
            encoder: EncoderConfig::default(),
            global_model: true,
            local_model: true,
            safety_aggregation: true,
            num_categories: 16,
            sem_grid: 4,
            max_nodes: 24,
            d_node: 1.0,
            reach_radius: 0.5,
            gat_hidden: 64,
            gat_out: 64,
            history: 4,
            horizon: 5,
            local_hidden: 128,
            tau_d: 0.3,
            high_period: 10,
            blocked_below: 0.2,
            alpha0: 1.0,
            beta0: 1.0,
            alpha_range: [0.0, 5.0],
            beta_range: [0.0, 5.0],
            eta: 0.5,
            error_rate: 0.05,
        }
    }
}

impl HwmConfig {
    /// The auxiliary losses this configuration computes.
    pub fn aux_loss_names(&self) -> Vec<&'static str> {
        let mut names = Vec::new();
        if self.global_model {
            names.push("sem");
        }
        if self.local_model {
            names.extend(["reach", "risk"]);
        }
        // L_cons ties the low level to the high level's sub-goal choice: none without a graph.
        if self.global_model {
            names.push("cons");
        }
        if self.local_model {
            names.push("latent");
        }
        names
    }
}
