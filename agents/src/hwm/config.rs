//! HWM's configuration: the encoder, the two world models, the hierarchy and the ablations.

use serde::{Deserialize, Serialize};

use hwmrl_envs::check::{
    at_least_one, check, in_range, non_negative, positive, unit, within, Invalid,
};

use super::safety::Adapt;
use crate::encoder::EncoderConfig;
use crate::mlp::MAX_WIDTH;
use crate::prior::ActionPrior;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HwmConfig {
    pub encoder: EncoderConfig,
    /// Ablations: each `false` removes the component and its losses. Without
    /// `safety_aggregation` the high level ignores the local model: S = Q_h (no eq. 7), no
    /// blocked-sub-goal trigger, frontiers and edges without q̂ (the low level still reads it).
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
    /// Local model: history length L, horizon K, GRU size, risk distance τ_d (m), and the
    /// distance (m) beyond which its heads score a point as if at it (the env's farthest
    /// `target_rings` ring, so no node is scored where it never trained).
    pub history: usize,
    pub horizon: usize,
    pub local_hidden: usize,
    pub tau_d: f32,
    pub local_range: f32,
    /// The high-level head re-decides every M steps (or when its sub-goal is reached/blocked).
    pub high_period: usize,
    /// A sub-goal is blocked when the predicted feasibility of its direction falls below this.
    pub blocked_below: f32,
    /// The high level does not choose a candidate it has already reached (within
    /// `reach_radius`; the goal excepted) nor, with safety aggregation, one whose q̂ at its
    /// place is below `blocked_below`, while another candidate remains. Without it a reached or
    /// blocked sub-goal triggers a new decision that may pick it again, and the robot stays.
    pub prune_candidates: bool,
    /// The low level also reads the local model's GRU state, not detached, so the low level's
    /// PPO loss shapes the local model beside its own losses, as `single_wm`'s shapes its one
    /// state. Off, the low level reads only q̂ and r̂ at the 8 probes (detached). The paper's
    /// low level acts "from the current state" and leaves which state open.
    pub low_reads_local_state: bool,
    /// The high level's value head reads the encoder's state detached, so the high level's PPO
    /// terms train its own networks alone (eq. 5's GAT, Q_h, the value head; eq. 7's r̂, q̂ are
    /// always detached, [`super::safety`]). Off, as the paper trains "end-to-end", the high
    /// level's value loss also shapes the encoder.
    pub high_detach: bool,
    /// The risk shield: subtracted, times σ(r̂) of the probe straight ahead, from the low
    /// level's forward logit, at act time and in the update alike (so PPO's ratios see the
    /// policy that acted). The paper's low level is "modulated by the predicted local risk"
    /// without saying how; every contact is the robot's own forward move (pedestrians yield),
    /// so this is the one action to modulate. 0 turns it off.
    pub risk_shield: f32,
    /// The shield weighs σ(r̂) ahead less that of the safest probe, so it steers forward away
    /// from where risk is higher than elsewhere but leaves forward alone when every direction is
    /// equally risky (a pedestrian beside the robot waits for it: freezing then never ends).
    pub risk_shield_relative: bool,
    /// The risk block: FORWARD masked where σ(r̂) of the probe straight ahead exceeds this
    /// threshold, so the low level turns or waits instead. Unlike the shield's offset, a policy
    /// cannot learn around a mask. The mask of each step is stored at act time, so the update
    /// sees the policy that acted. `null` turns it off.
    pub risk_block: Option<f32>,
    /// The risk block masks FORWARD for at most this many steps in a row; then the low level
    /// may walk on (its shield still applies) until the risk ahead falls below the threshold.
    /// A pedestrian beside the robot makes σ(r̂) high in every direction, and, waiting on it,
    /// the robot would wait forever. `null`: no limit.
    pub risk_patience: Option<usize>,
    /// The low level may STOP only where its goal sensor reads at most the env's success
    /// distance ([`crate::stop_gate`]); without it agents learned to end episodes beside
    /// pedestrians, far from the goal.
    pub stop_gate: bool,
    /// The env's success distance (m), from its config (`AgentConfig::adopt_env`).
    #[serde(skip)]
    pub success_distance: f32,
    /// Added to the goal node's score S before the high level's softmax (not in the paper,
    /// which leaves the initial high-level policy open). Scores start near zero, so the
    /// untrained high level picks the goal with probability e^b / (e^b + n − 1) among n
    /// candidates (b = 3: 0.48 of 23, 0.83 of 5) instead of 1/n; early sub-goals then point at
    /// the goal, as the `no_global` ablation's always do, and the high level learns where a
    /// detour pays. 0 leaves the scores as eq. 7 gives them.
    pub goal_bias: f32,
    /// Eq. 8 ([`super::safety`]): its error signal, initial α, β and their ranges; for `errors`
    /// the rates η_α, η_β; for `surprise` the step η and the rate ρ of the error baseline ē.
    pub adapt: Adapt,
    pub alpha0: f32,
    pub beta0: f32,
    pub alpha_range: [f32; 2],
    pub beta_range: [f32; 2],
    pub eta_alpha: f32,
    pub eta_beta: f32,
    pub eta: f32,
    pub error_rate: f32,
    /// The low-level policy's initial action probabilities (uniform when absent); see
    /// [`crate::prior`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub action_prior: Option<ActionPrior>,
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
            local_range: 2.0,
            high_period: 10,
            blocked_below: 0.2,
            prune_candidates: false,
            low_reads_local_state: false,
            high_detach: false,
            risk_shield: 0.0,
            risk_shield_relative: false,
            risk_block: None,
            risk_patience: None,
            stop_gate: false,
            success_distance: hwmrl_envs::nav::NavConfig::default().success_distance,
            goal_bias: 0.0,
            adapt: Adapt::Surprise,
            alpha0: 1.0,
            beta0: 1.0,
            alpha_range: [0.0, 5.0],
            beta_range: [0.0, 5.0],
            eta_alpha: 0.02,
            eta_beta: 0.02,
            eta: 0.5,
            error_rate: 0.05,
            action_prior: None,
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

    /// Range checks and cross-checks; keys relative to the `agent` section.
    pub fn validate(&self) -> Result<(), Invalid> {
        self.encoder.validate().map_err(|e| e.under("encoder"))?;
        within("num_categories", self.num_categories, 1, 64)?;
        within("sem_grid", self.sem_grid, 1, 16)?;
        // The goal node and the node the robot stands on exist from the first step.
        within("max_nodes", self.max_nodes, 2, 1024)?;
        positive("d_node", self.d_node.into())?;
        positive("reach_radius", self.reach_radius.into())?;
        within("gat_hidden", self.gat_hidden, 1, MAX_WIDTH)?;
        within("gat_out", self.gat_out, 1, MAX_WIDTH)?;
        within("history", self.history, 1, 64)?;
        within("horizon", self.horizon, 1, 64)?;
        within("local_hidden", self.local_hidden, 1, MAX_WIDTH)?;
        non_negative("tau_d", self.tau_d.into())?;
        positive("local_range", self.local_range.into())?;
        within("high_period", self.high_period, 1, 10_000)?;
        unit("blocked_below", self.blocked_below.into())?;
        check(
            self.local_model || !self.low_reads_local_state,
            "low_reads_local_state",
            || "needs local_model: true".to_string(),
        )?;
        in_range("risk_shield", self.risk_shield.into(), 0.0, 100.0)?;
        check(
            self.local_model || self.risk_shield == 0.0,
            "risk_shield",
            || "needs local_model: true".to_string(),
        )?;
        check(
            self.risk_shield > 0.0 || !self.risk_shield_relative,
            "risk_shield_relative",
            || "needs risk_shield > 0".to_string(),
        )?;
        if let Some(tau) = self.risk_block {
            check(tau > 0.0 && tau < 1.0, "risk_block", || {
                format!("must be in (0, 1), got {tau}")
            })?;
            check(self.local_model, "risk_block", || {
                "needs local_model: true".to_string()
            })?;
        }
        if let Some(steps) = self.risk_patience {
            check(self.risk_block.is_some(), "risk_patience", || {
                "needs risk_block".to_string()
            })?;
            at_least_one("risk_patience", steps)?;
        }
        in_range("goal_bias", self.goal_bias.into(), -20.0, 20.0)?;
        for (name, range, start) in [
            ("alpha", self.alpha_range, self.alpha0),
            ("beta", self.beta_range, self.beta0),
        ] {
            let [lo, hi] = range.map(f64::from);
            let key = format!("{name}_range");
            non_negative(&format!("{key}.0"), lo)?;
            in_range(&format!("{key}.1"), hi, lo, 1e6)?;
            in_range(&format!("{name}0"), start.into(), lo, hi)?;
        }
        non_negative("eta_alpha", self.eta_alpha.into())?;
        non_negative("eta_beta", self.eta_beta.into())?;
        non_negative("eta", self.eta.into())?;
        check(
            self.error_rate > 0.0 && self.error_rate <= 1.0,
            "error_rate",
            || format!("must be in (0, 1], got {}", self.error_rate),
        )?;
        self.action_prior
            .as_ref()
            .map_or(Ok(()), |p| p.validate("action_prior"))
    }
}
