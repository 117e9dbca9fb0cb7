//! Indoor navigation among moving obstacles: procedural apartments and HM3D-like homes on
//! rapier3d, a fast column renderer for RGB / depth / semantics, habitat PointNav rewards and
//! metrics, and per-step safety labels.
//!
//! Actions (`Discrete(4)`): 0 stop, 1 forward `forward_step` m, 2 turn left, 3 turn right
//! (`turn_degrees`). STOP ends the episode (success when the geodesic distance to the goal is
//! within `success_distance`); `max_steps` truncates.
//!
//! Observations (each can be switched off): `rgb` `[3,H,W]` u8, `depth` `[1,H,W]` u16 (planar depth
//! clipped to `depth_min..depth_max`, mapped linearly to 0..65535), `pose` `[3]` f32 (x, y,
//! heading relative to the episode start), `prev_action` `[4]` f32 one-hot (zeros after reset),
//! `goal` `[3]` f32 (distance, cos, sin of the bearing in the robot frame), `alert` `[1]` f32 (1
//! when a moving obstacle's surface is within `alert_radius`), `obstacles` `[k,5]` f32: per tracked
//! obstacle (x, y, vx, vy, age s) in the robot frame, nearest first; empty rows are
//! `[0, 0, 0, 0, -1]`.
//!
//! Noise ([`NoiseConfig`], off by default): depth carries multiplicative Gaussian noise, `pose`
//! and `goal` report a believed position that drifts as a random walk, and turns and forward
//! moves come out a few percent off. Info labels and episode metrics stay ground truth.
//!
//! Info: `semantic` `[H,W]` u8 of the observation the action was taken from ([`scene::Category`] ids: 0 void, 1 floor, 2 wall, 3 ceiling,
//! 4 door, 5 person, 6 bed, 7 chair, 8 table, 9 sofa, 10 cabinet, 11 plant, 12 toilet, 13 tv,
//! 14 sink, 15 shelf, 16 counter, 17 refrigerator, 18 bathtub, 19 pillar, 20 clutter),
//! `contact_moving` `[1]` (the robot's move was stopped by a pedestrian, a pedestrian that does
//! not yield was stopped by the robot, or a surface gap <= `contact_distance`), `contact_static` `[1]` (the forward move
//! hit static geometry; with sliding the robot may still have moved), `d_obs` `[1]` (surface gap
//! to the nearest pedestrian, capped at `sensing_range`), `reach` `[8]` (target `k` lies
//! `reach_distance` away at `45°·k` counter-clockwise from the heading: 0 ahead, 2 left, 4
//! behind, 6 right), `geo_dist` `[1]` (m), and with `target_rings` `target_reach` and
//! `target_risk` `[8·rings]` (the 8 targets of each ring; risk: eq. 4 within `risk_k` steps of
//! walking straight to the target, from the pedestrians' own future walks) and `target_xy`
//! `[8·rings, 2]` (the targets in the robot frame), all f32; with `local_map.cells` P,
//! `local_map` `[2, P, P]` u8 (occupied, visible: the static scene in front of the robot, see
//! [`local_map`]).
//! `semantic`, `reach`, the target labels and `local_map` describe the observation the action was taken
//! from; the others are the step's outcome. `reach`, the target labels and `local_map` cost
//! searches: a consumer that reads none of them ([`Env::select_info`]) gets zeros instead.
//!
//! Frames: the floor plane is (x, y) in metres, heading counter-clockwise from +x; "robot frame"
//! is x ahead, y left. Rapier is y-up, so floor point (x, y) at height z is rapier (x, z, y).

pub mod bench;
pub mod config;
pub mod episode;
mod error;
pub mod geom;
pub mod labels;
pub mod local_map;
pub mod metrics;
pub mod noise;
pub mod obstacles;
pub mod physics;
pub mod planner;
pub mod privileged;
pub mod render;
pub mod reward;
pub mod scene;
pub mod sensors;
mod spaces;
mod tools;

pub use bench::{bench_env, BenchError, BenchReport, FrameBuffers};
pub use config::{
    NavConfig, NoiseConfig, ObsToggles, ObstacleConfig, ObstacleParams, ObstaclePreset,
    RewardConfig,
};
pub use error::NavError;
pub use labels::risk_labels;
pub use local_map::LocalMapConfig;
pub use planner::NavGrid;
pub use scene::{Category, Family, Scene, Split};
pub use tools::render_to_dir;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::{Action, ActionSpace, Env, EnvError, InfoRead, Metric, ObsMut, ObsSpace, Step};
use episode::EpisodeSpec;
use geom::{from_heading, wrap_angle, Vec2};
use metrics::EpisodeStats;
use noise::Noise;
use obstacles::Pedestrian;
use physics::{Disc, Physics};
use render::{Frame, PedView, Renderer};
use sensors::Tracker;
use spaces::*;

/// Everything that depends on the scene only.
pub struct World {
    pub scene: Scene,
    pub physics: Physics,
    /// Inflated by the robot radius.
    pub grid: NavGrid,
    /// Inflated by the pedestrian radius (plus half a cell diagonal, so paths between free cell
    /// centres keep clear).
    pub ped_grid: NavGrid,
    /// Not inflated: the scene's own occupancy, for the `local_map` label (built only with it).
    pub bare_grid: Option<NavGrid>,
    pub renderer: Renderer,
}

impl World {
    pub fn new(scene: Scene, cfg: &NavConfig) -> Self {
        let res = cfg.grid_resolution;
        let ped_r = cfg.obstacles.resolve().radius;
        World {
            physics: Physics::new(&scene),
            grid: NavGrid::new(&scene, cfg.robot_radius, cfg.robot_height, res),
            ped_grid: NavGrid::new(
                &scene,
                ped_r + res * std::f32::consts::FRAC_1_SQRT_2,
                obstacles::PEDESTRIAN_HEIGHT,
                res,
            ),
            bare_grid: cfg
                .local_map
                .enabled()
                .then(|| NavGrid::new(&scene, 0.0, cfg.robot_height, res)),
            renderer: Renderer::new(
                &scene,
                cfg.resolution,
                cfg.hfov_degrees.to_radians(),
                cfg.camera_height,
                (cfg.depth_min, cfg.depth_max),
            ),
            scene,
        }
    }
}

/// State of the running episode.
pub struct Episode {
    pub spec: EpisodeSpec,
    pub pos: Vec2,
    pub heading: f32,
    pub pedestrians: Vec<Pedestrian>,
    pub t: usize,
    pub stats: EpisodeStats,
    pub trajectory: Vec<Vec2>,
    tracker: Tracker,
    prev_action: Option<usize>,
    prev_geo: f32,
    robot_vel: Vec2,
    /// Believed minus true position (pose drift, [`NoiseConfig::pose_sd`]).
    drift: Vec2,
}

impl Episode {
    /// Where the robot believes it is: `pos` plus the pose drift.
    pub fn believed_pos(&self) -> Vec2 {
        // Adding a zero drift could still turn a -0.0 into 0.0.
        if self.drift == Vec2::ZERO {
            self.pos
        } else {
            self.pos + self.drift
        }
    }
}

/// The navigation environment.
pub struct NavEnv {
    cfg: NavConfig,
    pending: Option<NavConfig>,
    authored: Option<Scene>,
    obs_space: ObsSpace,
    idx: ObsIndex,
    info_space: ObsSpace,
    action_space: ActionSpace,
    rng: ChaCha8Rng,
    /// Sensor and actuation noise, on streams of their own so `rng` draws the same with or
    /// without it.
    noise: Noise,
    world: Option<World>,
    scene_seed: u64,
    episodes_in_scene: usize,
    ep: Option<Episode>,
    /// The semantic image of the current observation. `step` reports it in its info before
    /// rendering the next view, so that a rollout's info row t labels observation t.
    semantic: Vec<u8>,
    /// The current observation's reach and target labels, reported the same way.
    labels: ObsLabels,
    /// `target_xy` of the config's rings (the same every step).
    target_xy: Vec<f32>,
    /// Index of the `local_map` info field, when the config has it.
    local_map_field: Option<usize>,
    /// Which of the searched labels are read.
    labelled: Labelled,
}

/// The labels that cost a search, and whether some consumer reads each.
#[derive(Clone, Copy, Debug)]
struct Labelled {
    reach: bool,
    /// `target_reach` and `target_risk` (one search serves both).
    targets: bool,
    local_map: bool,
}

impl Labelled {
    fn of(read: &InfoRead) -> Self {
        Labelled {
            reach: read.reads("reach"),
            targets: read.reads("target_reach") || read.reads("target_risk"),
            local_map: read.reads("local_map"),
        }
    }
}

/// The robot-frame (x, y) of every ring target, flat.
fn target_xy(cfg: &NavConfig) -> Vec<f32> {
    labels::ring_targets(Vec2::ZERO, 0.0, &cfg.target_rings)
        .into_iter()
        .flat_map(|t| [t.x, t.y])
        .collect()
}

/// The labels of one observation that describe its surroundings rather than the step's outcome.
#[derive(Clone, Debug, Default)]
struct ObsLabels {
    reach: [f32; 8],
    target_reach: Vec<f32>,
    target_risk: Vec<f32>,
    local_map: Vec<u8>,
}

/// How many scenes a reset tries before giving up.
const SCENE_TRIES: usize = 20;

fn load_authored(cfg: &NavConfig) -> Result<Option<Scene>, NavError> {
    let Some(path) = &cfg.scene_file else {
        return Ok(None);
    };
    let scene = Scene::load(path)?;
    scene.validate(cfg.robot_radius, cfg.grid_resolution)?;
    Ok(Some(scene))
}

impl NavEnv {
    pub fn new(cfg: &NavConfig) -> Result<NavEnv, NavError> {
        cfg.validate().map_err(NavError::config)?;
        let authored = load_authored(cfg)?;
        // Fail early when the obstacle count cannot fit (on the authored or a sample scene).
        let probe = match &authored {
            Some(s) => s.clone(),
            None => Scene::generate(
                cfg.family,
                scene::sample_scene_seed(&mut ChaCha8Rng::seed_from_u64(0), cfg.split),
            ),
        };
        check_capacity(&probe, cfg)?;
        let (obs_space, idx) = observation_space(cfg);
        let info_space = info_space(cfg);
        Ok(NavEnv {
            cfg: cfg.clone(),
            pending: None,
            authored,
            obs_space,
            idx,
            local_map_field: info_space.index_of("local_map"),
            info_space,
            action_space: ActionSpace::Discrete(4),
            rng: ChaCha8Rng::seed_from_u64(0),
            noise: Noise::new(0),
            world: None,
            scene_seed: 0,
            episodes_in_scene: 0,
            ep: None,
            semantic: Vec::new(),
            labels: ObsLabels::default(),
            target_xy: target_xy(cfg),
            labelled: Labelled::of(&InfoRead::All),
        })
    }

    pub fn config(&self) -> &NavConfig {
        &self.cfg
    }

    /// Change settings from the next reset on (curriculum stages). Settings that change the
    /// observation or info spaces (resolution, toggles, `k_nearest`, the number of
    /// `target_rings`) are refused.
    pub fn apply_config(&mut self, cfg: &NavConfig) -> Result<(), NavError> {
        cfg.validate().map_err(NavError::config)?;
        let same = |a: &NavConfig, b: &NavConfig| {
            a.resolution == b.resolution
                && a.observations == b.observations
                && a.k_nearest == b.k_nearest
                && a.target_rings.len() == b.target_rings.len()
                && a.local_map.cells == b.local_map.cells
                && (!a.observations.privileged
                    || privileged::window_side(a) == privileged::window_side(b))
        };
        if !same(cfg, &self.cfg) {
            return Err(NavError::Config {
                key: "resolution/observations/k_nearest/target_rings/local_map.cells".into(),
                message: "cannot change the observation space of a running env".into(),
            });
        }
        if let Some(s) = load_authored(cfg)?.as_ref().or(self.authored.as_ref()) {
            check_capacity(s, cfg)?;
        }
        self.pending = Some(cfg.clone());
        Ok(())
    }

    /// Replace the obstacle settings from the next reset on.
    pub fn set_obstacles(&mut self, obstacles: ObstacleConfig) -> Result<(), NavError> {
        let mut cfg = self.pending.clone().unwrap_or_else(|| self.cfg.clone());
        cfg.obstacles = obstacles;
        self.apply_config(&cfg)
    }

    pub fn world(&self) -> Option<&World> {
        self.world.as_ref()
    }

    pub fn episode(&self) -> Option<&Episode> {
        self.ep.as_ref()
    }

    /// The seed of the current scene (generated scenes).
    pub fn scene_seed(&self) -> u64 {
        self.scene_seed
    }

    fn take_pending(&mut self) -> Result<(), NavError> {
        let Some(cfg) = self.pending.take() else {
            return Ok(());
        };
        let scene_changed = cfg.family != self.cfg.family
            || cfg.split != self.cfg.split
            || cfg.scene_file != self.cfg.scene_file
            || cfg.robot_radius != self.cfg.robot_radius
            || cfg.grid_resolution != self.cfg.grid_resolution
            || cfg.obstacles.resolve().radius != self.cfg.obstacles.resolve().radius
            || cfg.hfov_degrees != self.cfg.hfov_degrees
            || cfg.camera_height != self.cfg.camera_height;
        if scene_changed {
            self.authored = load_authored(&cfg)?;
            self.world = None;
        }
        self.target_xy = target_xy(&cfg);
        self.cfg = cfg;
        Ok(())
    }

    /// Start an episode; errors when no scene yields a valid episode with the obstacles asked.
    pub fn try_reset(&mut self, seed: Option<u64>, obs: &mut ObsMut) -> Result<(), NavError> {
        if let Some(seed) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(seed);
            self.noise = Noise::new(seed);
            self.world = None;
        }
        self.take_pending()?;
        let mut last_err = None;
        for _ in 0..SCENE_TRIES {
            if self.world.is_none() || self.episodes_in_scene >= self.cfg.episodes_per_scene {
                self.new_world();
            }
            match self.new_episode() {
                Ok(ep) => {
                    self.ep = Some(ep);
                    self.episodes_in_scene += 1;
                    self.render_current(obs);
                    return Ok(());
                }
                Err(e) => {
                    if self.authored.is_some() {
                        return Err(e);
                    }
                    last_err = Some(e);
                    self.world = None;
                }
            }
        }
        Err(last_err.expect("at least one try"))
    }

    fn new_world(&mut self) {
        let scene = match &self.authored {
            Some(s) => s.clone(),
            None => {
                self.scene_seed = scene::sample_scene_seed(&mut self.rng, self.cfg.split);
                Scene::generate(self.cfg.family, self.scene_seed)
            }
        };
        self.world = Some(World::new(scene, &self.cfg));
        self.episodes_in_scene = 0;
    }

    fn new_episode(&mut self) -> Result<Episode, NavError> {
        let cfg = &self.cfg;
        let w = self.world.as_ref().expect("world built before episodes");
        let spec = match &w.scene.episode {
            Some(a) => episode::authored(&w.grid, a.start, a.goal),
            None => episode::sample(
                &w.grid,
                (cfg.geodesic_min, cfg.geodesic_max),
                &mut self.rng,
                10,
            )
            .ok_or(NavError::NoValidEpisode {
                scene: self.scene_seed,
                min: cfg.geodesic_min,
                max: cfg.geodesic_max,
            })?,
        };
        let robot = Disc {
            pos: spec.start,
            radius: cfg.robot_radius,
            height: cfg.robot_height,
        };
        let path = w.grid.path(spec.start, spec.goal).unwrap_or_default();
        let params = cfg.obstacles.resolve();
        let pedestrians = obstacles::spawn(
            &params,
            &w.ped_grid,
            &robot,
            cfg.obstacle_spawn_clearance,
            &path,
            &mut self.rng,
        )?;
        let mut tracker = Tracker::new(cfg.publish_every, cfg.publish_latency, cfg.publish_drop);
        tracker.reset(&mut self.rng);
        tracker.capture(
            0,
            pedestrians.iter().map(|p| (p.disc.pos, p.vel)),
            &mut self.rng,
        );
        Ok(Episode {
            pos: spec.start,
            heading: spec.heading,
            prev_geo: spec.geodesic,
            stats: EpisodeStats {
                geodesic: spec.geodesic,
                ..Default::default()
            },
            trajectory: vec![spec.start],
            spec,
            pedestrians,
            t: 0,
            tracker,
            prev_action: None,
            robot_vel: Vec2::ZERO,
            drift: Vec2::ZERO,
        })
    }

    fn robot(&self, pos: Vec2) -> Disc {
        Disc {
            pos,
            radius: self.cfg.robot_radius,
            height: self.cfg.robot_height,
        }
    }

    /// Write the observation row and keep its semantic image.
    fn render_current(&mut self, obs: &mut ObsMut) {
        let mut semantic = std::mem::take(&mut self.semantic);
        semantic.resize(self.cfg.resolution * self.cfg.resolution, 0);
        self.write_obs(obs, Some(&mut semantic));
        self.semantic = semantic;
        self.label_current();
    }

    /// The current observation's `reach`, target labels (with `target_rings`) and
    /// `local_map`, those that are read.
    fn label_current(&mut self) {
        let (cfg, labels, read) = (&self.cfg, &mut self.labels, self.labelled);
        let w = self.world.as_mut().expect("a world is built");
        let ep = self.ep.as_mut().expect("an episode is running");
        let discs: Vec<Disc> = ep.pedestrians.iter().map(|p| p.disc).collect();
        let rings: &[f32] = if read.targets { &cfg.target_rings } else { &[] };
        // `reach` and the rings in one search.
        let dists: Vec<f32> = read
            .reach
            .then_some(cfg.reach_distance)
            .into_iter()
            .chain(rings.iter().copied())
            .collect();
        let mut reach = vec![0.0; 8 * dists.len()];
        if !dists.is_empty() {
            if cfg.reach_with_obstacles {
                let blocked: Vec<(Vec2, f32)> = discs.iter().map(|d| (d.pos, d.radius)).collect();
                w.grid.set_obstacles(&blocked);
            }
            let detour = cfg.reach_budget() - cfg.reach_distance;
            labels::reach_rings(
                &w.grid,
                ep.pos,
                ep.heading,
                &dists,
                detour,
                cfg.reach_with_obstacles,
                &mut reach,
            );
        }
        let lm = &cfg.local_map;
        labels.local_map.resize(2 * lm.cells * lm.cells, 0);
        match w.bare_grid.as_ref().filter(|_| read.local_map) {
            Some(bare) => {
                let view = local_map::View {
                    hfov: cfg.hfov_degrees.to_radians(),
                    range: cfg.depth_max,
                };
                local_map::write(bare, ep.pos, ep.heading, view, lm, &mut labels.local_map);
            }
            None => labels.local_map.fill(0),
        }
        let (sectors, targets) = reach.split_at(if read.reach { 8 } else { 0 });
        labels.reach = sectors.try_into().unwrap_or_default();
        let n = 8 * cfg.target_rings.len();
        labels.target_reach.clear();
        labels.target_reach.extend_from_slice(targets);
        labels.target_reach.resize(n, 0.0);
        labels.target_risk.clear();
        labels.target_risk.resize(n, 0.0);
        if rings.is_empty() || discs.is_empty() {
            return;
        }
        let steps = cfg.risk_k.min(cfg.max_steps.saturating_sub(ep.t));
        let future =
            obstacles::future_positions(&mut ep.pedestrians, steps, cfg.step_seconds, &w.ped_grid);
        let gait = labels::Gait {
            forward: cfg.forward_step,
            turn: cfg.turn_degrees.to_radians(),
        };
        let targets = labels::ring_targets(ep.pos, ep.heading, rings);
        for (out, target) in labels.target_risk.iter_mut().zip(targets) {
            let walk = labels::straight_walk(&w.grid, ep.pos, ep.heading, target, gait, steps);
            let risky = labels::walk_is_risky(
                ep.pos,
                &walk,
                cfg.robot_radius,
                &discs,
                &future,
                cfg.risk_tau_d,
            );
            *out = f32::from(u8::from(risky));
        }
    }

    /// Write the observation row and, when given, the rendered semantic image.
    fn write_obs(&mut self, obs: &mut ObsMut, semantic: Option<&mut [u8]>) {
        let ep = self.ep.as_ref().expect("an episode is running");
        let w = self.world.as_mut().expect("a world is built");
        let cfg = &self.cfg;
        let robot = Disc {
            pos: ep.pos,
            radius: cfg.robot_radius,
            height: cfg.robot_height,
        };
        let discs: Vec<Disc> = ep.pedestrians.iter().map(|p| p.disc).collect();
        let d_obs = labels::d_obs(&robot, &discs, cfg.sensing_range);
        let (mut rgb, mut depth) = (None, None);
        for (i, f) in obs.fields.iter_mut().enumerate() {
            let i = Some(i);
            if i == self.idx.rgb {
                rgb = Some(f.u8());
            } else if i == self.idx.depth {
                depth = Some(f.u16());
            } else if i == self.idx.pose {
                f.f32().copy_from_slice(&sensors::pose(
                    ep.spec.start,
                    ep.spec.heading,
                    ep.believed_pos(),
                    ep.heading,
                ));
            } else if i == self.idx.prev_action {
                let v = f.f32();
                v.fill(0.0);
                if let Some(a) = ep.prev_action {
                    v[a] = 1.0;
                }
            } else if i == self.idx.goal {
                f.f32().copy_from_slice(&sensors::goal(
                    ep.believed_pos(),
                    ep.heading,
                    ep.spec.goal,
                ));
            } else if i == self.idx.alert {
                f.f32()[0] = (!discs.is_empty() && d_obs <= cfg.alert_radius) as u8 as f32;
            } else if i == self.idx.obstacles {
                ep.tracker.write(
                    ep.t,
                    cfg.step_seconds,
                    ep.pos,
                    ep.heading,
                    ep.robot_vel,
                    cfg.sensing_range,
                    f.f32(),
                );
            } else if i == self.idx.privileged_map {
                privileged::write_map(w, ep, f.u8());
            } else if i == self.idx.privileged_frame {
                privileged::write_frame(w, ep, privileged::window_side(cfg), f.f32());
            } else if i == self.idx.privileged_peds {
                privileged::write_peds(ep, f.f32());
            }
        }
        if rgb.is_some() || depth.is_some() || semantic.is_some() {
            let peds: Vec<PedView> = ep
                .pedestrians
                .iter()
                .map(|p| PedView {
                    pos: p.disc.pos,
                    radius: p.disc.radius,
                    height: p.disc.height,
                    shirt: p.shirt,
                })
                .collect();
            w.renderer.render(
                ep.pos,
                ep.heading,
                &peds,
                Frame {
                    rgb,
                    depth: depth.as_deref_mut(),
                    semantic,
                },
            );
        }
        if let Some(depth) = depth {
            let range = (cfg.depth_min, cfg.depth_max);
            self.noise.depth(&cfg.noise, depth, range);
        }
    }
}

fn check_capacity(scene: &Scene, cfg: &NavConfig) -> Result<(), NavError> {
    let p = cfg.obstacles.resolve();
    let res = cfg.grid_resolution;
    let grid = NavGrid::new(
        scene,
        p.radius + res * std::f32::consts::FRAC_1_SQRT_2,
        obstacles::PEDESTRIAN_HEIGHT,
        res,
    );
    let max = obstacles::capacity(grid.free_area(), p.radius);
    if p.count > max {
        return Err(NavError::ObstacleCountImpossible {
            count: p.count,
            max,
            free_area: grid.free_area(),
        });
    }
    Ok(())
}

impl Env for NavEnv {
    fn observation_space(&self) -> &ObsSpace {
        &self.obs_space
    }
    fn action_space(&self) -> &ActionSpace {
        &self.action_space
    }
    fn info_space(&self) -> &ObsSpace {
        &self.info_space
    }

    /// Takes effect from the next observation on.
    fn select_info(&mut self, read: &InfoRead) {
        self.labelled = Labelled::of(read);
    }

    /// [`NavEnv::try_reset`], its error wrapped for the generic API.
    fn reset(&mut self, seed: Option<u64>, obs: &mut ObsMut) -> Result<(), EnvError> {
        Ok(self.try_reset(seed, obs)?)
    }

    fn step(&mut self, action: Action, obs: &mut ObsMut, info: &mut ObsMut) -> Step {
        let Action::Discrete(a) = action else {
            panic!("NavEnv takes a discrete action")
        };
        assert!(a < 4, "NavEnv action must be 0..4, got {a}");
        let cfg = self.cfg.clone();
        let robot_now = self.robot(self.ep.as_ref().expect("reset before step").pos);
        let w = self.world.as_mut().expect("a world is built");
        let ep = self.ep.as_mut().expect("reset before step");
        let old = ep.pos;
        let (mut contact_moving, mut contact_static) = (false, false);
        let turn = cfg.turn_degrees.to_radians();
        match a {
            1 => {
                let others: Vec<Disc> = ep.pedestrians.iter().map(|p| p.disc).collect();
                let step = cfg.forward_step * self.noise.forward(&cfg.noise);
                let m = w.physics.sweep(
                    &robot_now,
                    from_heading(ep.heading) * step,
                    &others,
                    cfg.allow_sliding,
                );
                ep.pos = m.pos;
                contact_static = m.hit_static;
                contact_moving = m.hit_moving.is_some();
            }
            2 => ep.heading = wrap_angle(ep.heading + turn * self.noise.turn(&cfg.noise)),
            3 => ep.heading = wrap_angle(ep.heading - turn * self.noise.turn(&cfg.noise)),
            _ => {}
        }
        let robot = Disc {
            pos: ep.pos,
            ..robot_now
        };
        contact_moving |=
            obstacles::step_all(&mut ep.pedestrians, cfg.step_seconds, &robot, &w.ped_grid);
        ep.t += 1;
        ep.drift += self.noise.drift(&cfg.noise);
        ep.robot_vel = (ep.pos - old) / cfg.step_seconds;
        ep.prev_action = Some(a);
        ep.tracker.capture(
            ep.t,
            ep.pedestrians.iter().map(|p| (p.disc.pos, p.vel)),
            &mut self.rng,
        );
        let discs: Vec<Disc> = ep.pedestrians.iter().map(|p| p.disc).collect();
        let d_obs = labels::d_obs(&robot, &discs, cfg.sensing_range);
        contact_moving |= !discs.is_empty() && d_obs <= cfg.contact_distance;
        let geo = ep.spec.field.at(&w.grid, ep.pos);
        let terminated = a == 0;
        let success = terminated && geo <= cfg.success_distance;
        let truncated = !terminated && ep.t >= cfg.max_steps;
        let events = reward::StepEvents {
            stopped: terminated,
            success,
            contact_moving,
            contact_static,
        };
        let reward = reward::reward(&cfg.reward, ep.prev_geo, geo, events);
        ep.prev_geo = geo;
        ep.stats.record(
            ep.pos.distance(old),
            contact_moving,
            contact_static,
            d_obs,
            cfg.psc_radius,
        );
        ep.stats.success = success;
        ep.stats.stopped = terminated;
        ep.trajectory.push(ep.pos);

        for (i, f) in info.fields.iter_mut().enumerate() {
            match i {
                _ if Some(i) == self.local_map_field => {
                    f.u8().copy_from_slice(&self.labels.local_map)
                }
                INFO_SEMANTIC => f.u8().copy_from_slice(&self.semantic),
                INFO_CONTACT_MOVING => f.f32()[0] = contact_moving as u8 as f32,
                INFO_CONTACT_STATIC => f.f32()[0] = contact_static as u8 as f32,
                INFO_D_OBS => f.f32()[0] = d_obs,
                INFO_REACH => f.f32().copy_from_slice(&self.labels.reach),
                INFO_GEO_DIST => f.f32()[0] = geo,
                INFO_TARGET_REACH => f.f32().copy_from_slice(&self.labels.target_reach),
                INFO_TARGET_RISK => f.f32().copy_from_slice(&self.labels.target_risk),
                INFO_TARGET_XY => f.f32().copy_from_slice(&self.target_xy),
                _ => {}
            }
        }
        self.render_current(obs);
        Step {
            reward,
            terminated,
            truncated,
        }
    }

    fn episode_metrics(&self) -> Vec<Metric> {
        self.ep
            .as_ref()
            .map(|e| e.stats.metrics())
            .unwrap_or_default()
    }
}
