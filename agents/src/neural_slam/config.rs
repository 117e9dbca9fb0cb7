//! `neural_slam`'s keys (the `agent` section).

use hwmrl_envs::check::{in_range, within, Invalid};
use hwmrl_envs::nav::LocalMapConfig;
use serde::{Deserialize, Serialize};

use crate::encoder::EncoderConfig;
use crate::mapping::{Body, MapConfig};
use crate::mlp::MAX_WIDTH;
use crate::prior::ActionPrior;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NeuralSlamConfig {
    /// The visual encoder and GRU, shared by the mapper (which reads its visual features) and
    /// the local policy (which reads its state).
    pub encoder: EncoderConfig,
    /// The local policy's initial action probabilities (uniform when absent).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub action_prior: Option<ActionPrior>,
    /// The global map and the planner.
    pub map: MapConfig,
    /// Width of the mapper's hidden layer.
    pub mapper_hidden: usize,
    /// Steps between the global policy's decisions (ANS: 25); it also decides when its
    /// long-term goal is reached.
    pub global_every: usize,
    /// The global policy's view of the map: `global_cells`² coarse cells of `global_cell` m
    /// around the robot, turned to the goal's direction.
    pub global_cells: usize,
    pub global_cell: f32,
    pub global_hidden: usize,
    /// How far from the robot the long-term goals other than the goal itself lie (m).
    pub long_term_distance: f32,
    /// The untrained global policy's probability of choosing the goal itself (the rest is
    /// spread over the other directions): the bias towards the goal ANS gives PointNav.
    pub goal_prior: f32,
    /// The robot and camera, from the env's config (`AgentConfig::adopt_env`).
    #[serde(skip)]
    pub body: Body,
    /// The mapper's patch, from the env's `local_map` label.
    #[serde(skip)]
    pub patch: LocalMapConfig,
}

impl Default for NeuralSlamConfig {
    fn default() -> Self {
        Self {
            encoder: EncoderConfig::default(),
            action_prior: None,
            map: MapConfig::default(),
            mapper_hidden: 256,
            global_every: 25,
            global_cells: 12,
            global_cell: 0.4,
            global_hidden: 128,
            long_term_distance: 2.0,
            goal_prior: 0.6,
            body: Body::default(),
            patch: LocalMapConfig::default(),
        }
    }
}

impl NeuralSlamConfig {
    /// Range checks; keys relative to the `agent` section.
    pub fn validate(&self) -> Result<(), Invalid> {
        self.encoder.validate().map_err(|e| e.under("encoder"))?;
        if let Some(p) = &self.action_prior {
            p.validate("action_prior")?;
        }
        self.map.validate().map_err(|e| e.under("map"))?;
        within("mapper_hidden", self.mapper_hidden, 1, MAX_WIDTH)?;
        within("global_every", self.global_every, 1, 500)?;
        within("global_cells", self.global_cells, 2, 32)?;
        in_range("global_cell", self.global_cell as f64, 0.1, 2.0)?;
        within("global_hidden", self.global_hidden, 1, MAX_WIDTH)?;
        in_range(
            "long_term_distance",
            self.long_term_distance as f64,
            0.5,
            10.0,
        )?;
        in_range("goal_prior", self.goal_prior as f64, 0.01, 0.99)
    }
}
