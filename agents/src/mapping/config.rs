//! The map's and planner's keys (`agent.map`), shared by the map-based agents.

use hwmrl_envs::check::{in_range, Invalid};
use hwmrl_envs::nav::geom::Vec2;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MapConfig {
    /// Cell side (m).
    pub cell: f32,
    /// Metres mapped beyond the goal's distance on each side of the start.
    pub margin: f32,
    /// Cost of crossing an unknown cell, relative to a cell seen free (≥ 1: unknown is
    /// traversable, at a price).
    pub unknown_cost: f32,
    /// Clearance kept from obstacles beyond the robot's radius (m): cells nearer than
    /// `robot_radius + clearance` to an occupied cell are not entered.
    pub clearance: f32,
    /// Width of the band beyond that clearance where cells cost double, so paths keep to the
    /// middle of passages (m).
    pub soft_band: f32,
}

impl Default for MapConfig {
    fn default() -> Self {
        Self {
            cell: 0.1,
            margin: 4.0,
            unknown_cost: 1.5,
            clearance: 0.05,
            soft_band: 0.15,
        }
    }
}

impl MapConfig {
    /// Range checks; keys relative to the section holding the map.
    pub fn validate(&self) -> Result<(), Invalid> {
        in_range("cell", self.cell as f64, 0.05, 0.25)?;
        in_range("margin", self.margin as f64, 0.0, 20.0)?;
        in_range("unknown_cost", self.unknown_cost as f64, 1.0, 20.0)?;
        in_range("clearance", self.clearance as f64, 0.0, 0.5)?;
        in_range("soft_band", self.soft_band as f64, 0.0, 1.0)
    }
}

impl MapConfig {
    /// An empty map of an episode whose goal starts `goal_distance` away, centred on the
    /// start, its inflation from `body`'s radius.
    pub fn grid(&self, body: &super::Body, goal_distance: f32) -> super::MapGrid {
        let hard = body.robot_radius + self.clearance;
        super::MapGrid::new(
            Vec2::ZERO,
            goal_distance + self.margin,
            self.cell,
            hard,
            hard + self.soft_band,
        )
    }
}
