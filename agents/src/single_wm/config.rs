//! `single_wm`'s configuration: the encoder and the auxiliary predictions, whose defaults are
//! `hwm`'s so that both learn from the same labels.

use serde::{Deserialize, Serialize};

use hwmrl_envs::check::{non_negative, within, Invalid};

use crate::encoder::EncoderConfig;
use crate::hwm::HwmConfig;
use crate::mlp::MAX_WIDTH;
use crate::prior::ActionPrior;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SingleWmConfig {
    pub encoder: EncoderConfig,
    /// Semantic categories of the `semantic` label and side of its downsampled grid.
    pub num_categories: usize,
    pub sem_grid: usize,
    /// K: the latents predicted ahead and eq. 4's window; τ_d, eq. 4's distance (m).
    pub horizon: usize,
    pub tau_d: f32,
    /// Width of the hidden layer of the feasibility and risk heads.
    pub head_hidden: usize,
    /// Initial action probabilities (uniform when absent); see [`crate::prior`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub action_prior: Option<ActionPrior>,
    /// No STOP beyond the env's success distance ([`crate::stop_gate`]).
    pub stop_gate: bool,
    /// The env's success distance (m), from its config (`AgentConfig::adopt_env`).
    #[serde(skip)]
    pub success_distance: f32,
}

impl Default for SingleWmConfig {
    fn default() -> Self {
        let hwm = HwmConfig::default();
        Self {
            encoder: hwm.encoder,
            num_categories: hwm.num_categories,
            sem_grid: hwm.sem_grid,
            horizon: hwm.horizon,
            tau_d: hwm.tau_d,
            head_hidden: hwm.local_hidden,
            action_prior: None,
            stop_gate: hwm.stop_gate,
            success_distance: hwm.success_distance,
        }
    }
}

impl SingleWmConfig {
    /// The auxiliary losses, in `hwm`'s order.
    pub fn aux_loss_names(&self) -> Vec<&'static str> {
        vec!["sem", "reach", "risk", "latent"]
    }

    /// Range checks; keys relative to the `agent` section.
    pub fn validate(&self) -> Result<(), Invalid> {
        self.encoder.validate().map_err(|e| e.under("encoder"))?;
        within("num_categories", self.num_categories, 1, 64)?;
        within("sem_grid", self.sem_grid, 1, 16)?;
        within("horizon", self.horizon, 1, 64)?;
        non_negative("tau_d", self.tau_d.into())?;
        within("head_hidden", self.head_hidden, 1, MAX_WIDTH)?;
        self.action_prior
            .as_ref()
            .map_or(Ok(()), |p| p.validate("action_prior"))
    }
}
