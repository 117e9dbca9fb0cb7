//! The robot's body, camera and actions as the env configures them.

use hwmrl_envs::nav::NavConfig;

/// What a map agent must know of the robot it drives. It is taken from the env's config
/// (`AgentConfig::adopt_env`, which every command's config loading calls), never from keys of
/// the agent's own, so the two cannot disagree.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// Horizontal field of view (rad); the image is square with square pixels.
    pub hfov: f32,
    pub camera_height: f32,
    pub depth_min: f32,
    pub depth_max: f32,
    pub robot_radius: f32,
    pub robot_height: f32,
    pub forward_step: f32,
    /// One turn action (rad).
    pub turn: f32,
    pub success_distance: f32,
    pub step_seconds: f32,
}

impl From<&NavConfig> for Body {
    fn from(c: &NavConfig) -> Self {
        Self {
            hfov: c.hfov_degrees.to_radians(),
            camera_height: c.camera_height,
            depth_min: c.depth_min,
            depth_max: c.depth_max,
            robot_radius: c.robot_radius,
            robot_height: c.robot_height,
            forward_step: c.forward_step,
            turn: c.turn_degrees.to_radians(),
            success_distance: c.success_distance,
            step_seconds: c.step_seconds,
        }
    }
}

impl Default for Body {
    fn default() -> Self {
        Self::from(&NavConfig::default())
    }
}
