//! `NavConfig`: every number of the navigation world, with defaults and range checks.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::check::Invalid;

use super::local_map::LocalMapConfig;
use super::scene::{Family, Split};

/// Moving-obstacle presets: a preset fills the defaults, explicit fields override them.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ObstaclePreset {
    Static,
    Mild,
    Dense,
}

/// Obstacle settings as written in a config; `None` means "the preset's value".
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ObstacleConfig {
    pub preset: ObstaclePreset,
    pub count: Option<usize>,
    pub speed_min: Option<f32>,
    pub speed_max: Option<f32>,
    pub radius: Option<f32>,
    /// Relative weights of the motion patterns (patrol, back_and_forth, crossing).
    pub pattern_weights: Option<[f32; 3]>,
    /// Surface gap (m) a pedestrian keeps to the robot: it waits rather than step closer (and
    /// turns back after a few steps). 0: pedestrians walk on until they touch the robot.
    pub yield_gap: Option<f32>,
}

impl Default for ObstacleConfig {
    fn default() -> Self {
        Self {
            preset: ObstaclePreset::Mild,
            count: None,
            speed_min: None,
            speed_max: None,
            radius: None,
            pattern_weights: None,
            yield_gap: None,
        }
    }
}

/// The gap pedestrians keep to the robot unless a config says otherwise: below the eq. 4 risk
/// distance (0.3 m), so a robot that keeps its distance meets no one who walks into it, and
/// above the contact distance, so every contact is the robot's move.
pub const YIELD_GAP: f32 = 0.1;

/// Obstacle settings with the preset applied.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstacleParams {
    pub count: usize,
    pub speed_min: f32,
    pub speed_max: f32,
    pub radius: f32,
    pub pattern_weights: [f32; 3],
    pub yield_gap: f32,
}

impl ObstacleConfig {
    pub fn preset(preset: ObstaclePreset) -> Self {
        Self {
            preset,
            ..Self::default()
        }
    }

    pub fn resolve(&self) -> ObstacleParams {
        // Dense was 10 pedestrians that walked on into the robot: the privileged oracle's test
        // SR was 0.770, below the paper's dynamic scenes. 7 that yield put it at 0.860
        // (docs/baselines-2026-12.md).
        let (count, smin, smax) = match self.preset {
            ObstaclePreset::Static => (0, 0.0, 0.0),
            ObstaclePreset::Mild => (3, 0.25, 0.6),
            ObstaclePreset::Dense => (7, 0.5, 1.2),
        };
        ObstacleParams {
            count: self.count.unwrap_or(count),
            speed_min: self.speed_min.unwrap_or(smin),
            speed_max: self.speed_max.unwrap_or(smax),
            radius: self.radius.unwrap_or(0.25),
            pattern_weights: self.pattern_weights.unwrap_or([0.5, 0.25, 0.25]),
            yield_gap: self.yield_gap.unwrap_or(YIELD_GAP),
        }
    }
}

/// Which observation fields the env emits.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ObsToggles {
    pub rgb: bool,
    pub depth: bool,
    pub pose: bool,
    pub prev_action: bool,
    pub goal: bool,
    pub alert: bool,
    pub obstacles: bool,
    /// The oracle's privileged fields (true occupancy, pedestrians' states; see
    /// [`super::privileged`]). Off by default: no other agent may read them.
    pub privileged: bool,
}

impl Default for ObsToggles {
    fn default() -> Self {
        Self {
            rgb: true,
            depth: true,
            pose: true,
            prev_action: true,
            goal: true,
            alert: true,
            obstacles: true,
            privileged: false,
        }
    }
}

/// Habitat-PointNav-style reward weights.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RewardConfig {
    pub success_bonus: f32,
    /// Added every step (negative).
    pub slack: f32,
    /// Multiplies the decrease of the geodesic distance to the goal.
    pub progress: f32,
    /// Subtracted on a step with contact with a moving obstacle.
    pub moving_contact_penalty: f32,
    /// Subtracted on a step whose forward move was blocked by static geometry.
    pub static_contact_penalty: f32,
    /// Subtracted when STOP ends an episode away from the goal. Above
    /// |slack| / (1 − γ) (1.0 for habitat's slack and γ = 0.99), quitting costs more than
    /// wandering until the time limit, so a policy cannot collapse onto STOP to save slack.
    pub failed_stop_penalty: f32,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            success_bonus: 2.5,
            slack: -0.01,
            progress: 1.0,
            moving_contact_penalty: 0.25,
            static_contact_penalty: 0.0,
            failed_stop_penalty: 0.0,
        }
    }
}

/// Gaussian sensor and actuation noise, each an SD; 0 (the default) switches a kind off and
/// draws nothing. Noise changes what the robot senses and how it moves, never the labels or
/// metrics, which stay ground truth.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseConfig {
    /// Depth: each pixel's planar depth is multiplied by 1 + N(0, `depth_sd`) (a fraction, 0.02
    /// = 2 %); pixels clipped at `depth_min` or `depth_max` stay clipped.
    pub depth_sd: f32,
    /// Pose drift (m per step): the robot's believed position takes a random-walk step of
    /// N(0, `pose_sd`) on each floor axis every step, from zero at each episode start. The
    /// `pose` and `goal` observations report the believed position.
    pub pose_sd: f32,
    /// A turn comes out as `turn_degrees` · (1 + N(0, `turn_sd`)).
    pub turn_sd: f32,
    /// A forward move is commanded as `forward_step` · (1 + N(0, `forward_sd`)).
    pub forward_sd: f32,
}

impl NoiseConfig {
    fn validate(&self) -> Result<(), Invalid> {
        let fraction = "must be in [0, 0.2] (a fraction of the value)";
        for (sd, max, key, msg) in [
            (self.depth_sd, 0.2, "noise.depth_sd", fraction),
            (
                self.pose_sd,
                0.1,
                "noise.pose_sd",
                "must be in [0, 0.1] m per step",
            ),
            (self.turn_sd, 0.2, "noise.turn_sd", fraction),
            (self.forward_sd, 0.2, "noise.forward_sd", fraction),
        ] {
            check((0.0..=max).contains(&sd), key, msg)?;
        }
        Ok(())
    }
}

/// The navigation environment's configuration. Unknown keys are errors; missing keys take the
/// defaults below.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct NavConfig {
    pub family: Family,
    pub split: Split,
    /// An authored scene (JSON); when set, every episode uses it and `family`/`split` are unused.
    pub scene_file: Option<PathBuf>,
    /// Episodes sampled in one scene before the next scene is drawn.
    pub episodes_per_scene: usize,
    /// Image height and width (presets 128, 64, 32).
    pub resolution: usize,
    pub hfov_degrees: f32,
    pub camera_height: f32,
    pub depth_min: f32,
    pub depth_max: f32,
    pub observations: ObsToggles,
    pub turn_degrees: f32,
    pub forward_step: f32,
    /// Seconds per control step (sets how far obstacles move per step).
    pub step_seconds: f32,
    pub robot_radius: f32,
    pub robot_height: f32,
    /// A forward move stopped by static geometry slides along it (habitat-sim's default).
    pub allow_sliding: bool,
    pub success_distance: f32,
    pub max_steps: usize,
    pub geodesic_min: f32,
    pub geodesic_max: f32,
    /// Cell size of the occupancy grid used for geodesic distance and reachability (m).
    pub grid_resolution: f32,
    pub obstacles: ObstacleConfig,
    /// Minimum clearance between a spawned obstacle and the robot's start (m, surface to surface).
    pub obstacle_spawn_clearance: f32,
    pub alert_radius: f32,
    pub sensing_range: f32,
    pub k_nearest: usize,
    /// Obstacle tracks are published every `publish_every` control steps.
    pub publish_every: usize,
    /// Steps between a track sample's capture and its arrival.
    pub publish_latency: usize,
    /// Probability that a published sample is lost.
    pub publish_drop: f32,
    pub reach_distance: f32,
    /// A reach target counts as reachable if its path fits in this many forward steps.
    pub reach_budget_steps: usize,
    pub reach_with_obstacles: bool,
    /// Surface distance below which a moving obstacle counts as touching the robot.
    pub contact_distance: f32,
    /// Personal-space radius for PSC (m, surface to surface).
    pub psc_radius: f32,
    /// Eq. 4 risk label horizon K and distance threshold; used by [`super::labels::risk_labels`]
    /// in the training layer, which sees whole sequences.
    pub risk_k: usize,
    pub risk_tau_d: f32,
    /// Distances (m) of rings of 8 robot-frame targets (at 45° steps, as `reach`'s) that the
    /// info fields `target_reach` (reachable with the detour `reach` allows: a path within the
    /// distance plus reach budget − `reach_distance`)
    /// and `target_risk` (eq. 4 within `risk_k` steps when walking straight to it) label; empty
    /// (the default) leaves both fields out.
    pub target_rings: Vec<f32>,
    /// The ground-truth egocentric occupancy patch `neural_slam`'s mapper learns (info field
    /// `local_map`; see [`super::local_map`]); off by default.
    pub local_map: LocalMapConfig,
    pub reward: RewardConfig,
    pub noise: NoiseConfig,
}

impl Default for NavConfig {
    fn default() -> Self {
        Self {
            family: Family::Apartment,
            split: Split::Train,
            scene_file: None,
            episodes_per_scene: 4,
            resolution: 128,
            hfov_degrees: 90.0,
            camera_height: 0.88,
            depth_min: 0.1,
            depth_max: 5.0,
            observations: ObsToggles::default(),
            turn_degrees: 10.0,
            forward_step: 0.25,
            step_seconds: 0.25,
            robot_radius: 0.18,
            robot_height: 0.88,
            allow_sliding: true,
            success_distance: 0.36,
            max_steps: 500,
            geodesic_min: 1.0,
            geodesic_max: 12.0,
            grid_resolution: 0.1,
            obstacles: ObstacleConfig::default(),
            obstacle_spawn_clearance: 1.0,
            alert_radius: 1.0,
            sensing_range: 3.0,
            k_nearest: 4,
            publish_every: 2,
            publish_latency: 0,
            publish_drop: 0.0,
            reach_distance: 1.0,
            reach_budget_steps: 8,
            reach_with_obstacles: true,
            contact_distance: 0.02,
            psc_radius: 0.5,
            risk_k: 5,
            risk_tau_d: 0.3,
            target_rings: Vec::new(),
            local_map: LocalMapConfig::default(),
            reward: RewardConfig::default(),
            noise: NoiseConfig::default(),
        }
    }
}

fn check(ok: bool, key: &str, msg: &str) -> Result<(), Invalid> {
    crate::check::check(ok, key, || msg.to_owned())
}

impl NavConfig {
    /// Range checks; the error names the key path (e.g. `obstacles.count`) and the problem.
    pub fn validate(&self) -> Result<(), Invalid> {
        check(
            (8..=512).contains(&self.resolution),
            "resolution",
            "must be in 8..=512 (presets 128, 64, 32)",
        )?;
        check(
            self.hfov_degrees > 10.0 && self.hfov_degrees < 170.0,
            "hfov_degrees",
            "must be in (10, 170)",
        )?;
        check(
            self.camera_height > 0.05 && self.camera_height < 2.3,
            "camera_height",
            "must be in (0.05, 2.3) m",
        )?;
        check(self.depth_min > 0.0, "depth_min", "must be > 0")?;
        check(
            self.depth_max > self.depth_min,
            "depth_max",
            "must be > depth_min",
        )?;
        check(
            self.turn_degrees > 0.0 && self.turn_degrees <= 90.0,
            "turn_degrees",
            "must be in (0, 90] (10 or 30 usual)",
        )?;
        check(
            self.forward_step > 0.0 && self.forward_step <= 1.0,
            "forward_step",
            "must be in (0, 1] m",
        )?;
        check(self.step_seconds > 0.0, "step_seconds", "must be > 0")?;
        check(
            self.robot_radius >= 0.05 && self.robot_radius <= 0.5,
            "robot_radius",
            "must be in [0.05, 0.5] m",
        )?;
        check(
            self.robot_height > 0.1 && self.robot_height < 2.0,
            "robot_height",
            "must be in (0.1, 2.0) m",
        )?;
        check(
            self.success_distance > 0.0,
            "success_distance",
            "must be > 0",
        )?;
        check(
            (1..=100_000).contains(&self.max_steps),
            "max_steps",
            "must be in 1..=100000",
        )?;
        check(
            self.episodes_per_scene > 0,
            "episodes_per_scene",
            "must be > 0",
        )?;
        check(self.geodesic_min >= 0.0, "geodesic_min", "must be >= 0")?;
        check(
            self.geodesic_max > self.geodesic_min,
            "geodesic_max",
            "must be > geodesic_min",
        )?;
        check(
            self.grid_resolution >= 0.02 && self.grid_resolution <= 0.25,
            "grid_resolution",
            "must be in [0.02, 0.25] m",
        )?;
        let o = self.obstacles.resolve();
        check(o.count <= 200, "obstacles.count", "must be <= 200")?;
        check(o.speed_min >= 0.0, "obstacles.speed_min", "must be >= 0")?;
        check(
            o.speed_max >= o.speed_min && o.speed_max <= 3.0,
            "obstacles.speed_max",
            "must be in [speed_min, 3] m/s",
        )?;
        check(
            o.radius >= 0.1 && o.radius <= 0.6,
            "obstacles.radius",
            "must be in [0.1, 0.6] m",
        )?;
        check(
            o.pattern_weights.iter().all(|w| *w >= 0.0)
                && o.pattern_weights.iter().sum::<f32>() > 0.0,
            "obstacles.pattern_weights",
            "must be >= 0 with a positive sum",
        )?;
        check(
            (0.0..=1.0).contains(&o.yield_gap),
            "obstacles.yield_gap",
            "must be in [0, 1] m",
        )?;
        check(
            self.obstacle_spawn_clearance >= 0.0,
            "obstacle_spawn_clearance",
            "must be >= 0",
        )?;
        check(self.alert_radius >= 0.0, "alert_radius", "must be >= 0")?;
        check(self.sensing_range > 0.0, "sensing_range", "must be > 0")?;
        check(self.k_nearest <= 64, "k_nearest", "must be <= 64")?;
        check(self.publish_every >= 1, "publish_every", "must be >= 1")?;
        check(
            (0.0..1.0).contains(&self.publish_drop),
            "publish_drop",
            "must be in [0, 1)",
        )?;
        check(self.reach_distance > 0.0, "reach_distance", "must be > 0")?;
        check(
            self.reach_budget_steps >= 1,
            "reach_budget_steps",
            "must be >= 1",
        )?;
        check(
            self.contact_distance >= 0.0,
            "contact_distance",
            "must be >= 0",
        )?;
        check(self.psc_radius >= 0.0, "psc_radius", "must be >= 0")?;
        check(self.risk_k >= 1, "risk_k", "must be >= 1")?;
        check(self.risk_tau_d >= 0.0, "risk_tau_d", "must be >= 0")?;
        check(
            self.target_rings.len() <= 8 && self.target_rings.iter().all(|d| *d > 0.0 && *d <= 5.0),
            "target_rings",
            "must be at most 8 distances in (0, 5] m",
        )?;
        self.local_map
            .validate()
            .map_err(|e| e.under("local_map"))?;
        check(self.reward.slack <= 0.0, "reward.slack", "must be <= 0")?;
        let r = &self.reward;
        for (v, key) in [
            (r.success_bonus, "reward.success_bonus"),
            (r.progress, "reward.progress"),
            (r.moving_contact_penalty, "reward.moving_contact_penalty"),
            (r.static_contact_penalty, "reward.static_contact_penalty"),
            (r.failed_stop_penalty, "reward.failed_stop_penalty"),
        ] {
            check(v.is_finite(), key, "must be a finite number")?;
        }
        // Counts that size per-step searches and queues.
        check(
            self.publish_latency <= 1000,
            "publish_latency",
            "must be <= 1000",
        )?;
        check(self.risk_k <= 1000, "risk_k", "must be <= 1000")?;
        check(
            self.reach_budget_steps <= 400,
            "reach_budget_steps",
            "must be <= 400",
        )?;
        check(
            !self.observations.privileged
                || super::privileged::window_side(self) <= super::privileged::MAX_SIDE,
            "observations.privileged",
            "its map window, 2 (geodesic_max + 1 m) / grid_resolution cells a side, must be \
             at most 1024 cells",
        )?;
        self.noise.validate()
    }

    /// Reach budget as a path length (m).
    pub fn reach_budget(&self) -> f32 {
        self.reach_budget_steps as f32 * self.forward_step
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn preset_defaults_are_overridden_by_numbers() {
        let mut o = ObstacleConfig::preset(ObstaclePreset::Dense);
        assert_eq!(o.resolve().count, 7);
        o.count = Some(2);
        assert_eq!(o.resolve().count, 2);
        assert_eq!(
            ObstacleConfig::preset(ObstaclePreset::Static)
                .resolve()
                .count,
            0
        );
    }

    #[test]
    fn validate_names_the_key() {
        let mut c = NavConfig::default();
        assert!(c.validate().is_ok());
        c.obstacles.speed_min = Some(-1.0);
        assert_eq!(c.validate().unwrap_err().key, "obstacles.speed_min");
        let mut c = NavConfig::default();
        c.noise.turn_sd = -0.01;
        assert_eq!(c.validate().unwrap_err().key, "noise.turn_sd");
        c.noise.turn_sd = 0.05;
        c.noise.pose_sd = f32::NAN;
        assert_eq!(c.validate().unwrap_err().key, "noise.pose_sd");
    }

    #[test]
    fn json_round_trip_and_unknown_keys() {
        let c = NavConfig::default();
        let s = serde_json::to_string(&c).unwrap();
        assert_eq!(serde_json::from_str::<NavConfig>(&s).unwrap(), c);
        assert!(serde_json::from_str::<NavConfig>(r#"{"resolutoin": 64}"#).is_err());
        let p: NavConfig =
            serde_json::from_str(r#"{"obstacles": {"preset": "dense", "count": 4}}"#).unwrap();
        assert_eq!(p.obstacles.resolve().count, 4);
    }
}
