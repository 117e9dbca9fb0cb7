//! Helpers for people: a goal-seeking policy and PNG dumps of an episode.

use std::path::{Path, PathBuf};

use image::{GrayImage, Luma, Rgb, RgbImage};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::config::NavConfig;
use super::error::NavError;
use super::geom::{from_heading, Vec2};
use super::planner::reachable_many;
use super::render::{draw_map, MapView, Overlay};
use super::scene::{Category, CATEGORIES};
use super::NavEnv;
use crate::{Action, Buffer, Env, ObsBatch};

impl NavEnv {
    /// A simple expert: turn towards the neighbour direction that lowers the geodesic distance
    /// most, walk, and STOP at the goal. `explore` is the chance of a random move.
    pub fn goal_seeking_action(&self, rng: &mut impl Rng, explore: f64) -> usize {
        let (Some(w), Some(ep)) = (self.world(), self.episode()) else {
            return 0;
        };
        let cfg = self.config();
        if rng.random_bool(explore) {
            return rng.random_range(1..4);
        }
        let geo = |p| ep.spec.field.at(&w.grid, p);
        if geo(ep.pos) <= cfg.success_distance * 0.7 {
            return 0;
        }
        let turn = cfg.turn_degrees.to_radians();
        let n = (std::f32::consts::PI / turn).ceil() as i32;
        // Prefer directions whose next position is free on the inflated grid.
        let score = |k: i32| {
            let p = ep.pos + from_heading(ep.heading + k as f32 * turn) * cfg.forward_step;
            let free = w.grid.cell(p).is_some_and(|c| w.grid.is_free(c, false));
            geo(p) + 0.01 * k.abs() as f32 + if free { 0.0 } else { 100.0 }
        };
        let best = (-n..=n)
            .min_by(|&a, &b| score(a).total_cmp(&score(b)))
            .unwrap_or(0);
        match best {
            0 => 1,
            k if k > 0 => 2,
            _ => 3,
        }
    }

    /// Why the current episode is not one [`NavEnv::try_reset`] should sample (`None`: it is):
    /// its start's geodesic distance outside the config's range, or its goal not reachable
    /// within that distance plus 0.5 m. Tests check every sampled episode with it.
    pub fn episode_problem(&self) -> Option<String> {
        let (Some(w), Some(ep)) = (self.world(), self.episode()) else {
            return Some("no episode is running".into());
        };
        let c = self.config();
        let g = ep.spec.field.at(&w.grid, ep.spec.start);
        if !(g.is_finite() && g >= c.geodesic_min - 0.1 && g <= c.geodesic_max + 0.2) {
            let (lo, hi) = (c.geodesic_min, c.geodesic_max);
            return Some(format!("geodesic distance {g} outside {lo}..{hi}"));
        }
        let mut reached = [0.0];
        let (start, goal) = (ep.spec.start, ep.spec.goal);
        reachable_many(&w.grid, start, &[goal], g + 0.5, false, &mut reached);
        (reached != [1.0]).then(|| format!("goal not reachable within {} m", g + 0.5))
    }

    /// Write the current map (with trajectory) as PNG.
    pub fn save_map(&self, path: &Path) -> Result<(), NavError> {
        self.save_map_with(path, None)
    }

    /// Write the current map with an agent's annotations (a replay) as PNG.
    pub fn save_map_with(&self, path: &Path, overlay: Option<&Overlay>) -> Result<(), NavError> {
        save(self.map_image(overlay)?.save(path), path)
    }

    /// The current map (with trajectory and an agent's annotations, if any) as an image, e.g.
    /// for gymnasium's `render()`.
    pub fn map_image(&self, overlay: Option<&Overlay>) -> Result<RgbImage, NavError> {
        let (Some(w), Some(ep)) = (self.world(), self.episode()) else {
            return Err(NavError::InvalidScene(
                "no episode to draw (reset first)".into(),
            ));
        };
        let peds: Vec<_> = ep
            .pedestrians
            .iter()
            .map(|p| (p.disc.pos, p.disc.radius, p.vel))
            .collect();
        let view = MapView {
            robot: (ep.pos, ep.heading),
            robot_radius: self.config().robot_radius,
            start: ep.spec.start,
            goal: ep.spec.goal,
            success_distance: self.config().success_distance,
            pedestrians: &peds,
            trajectory: &ep.trajectory,
            overlay,
        };
        Ok(draw_map(&w.scene, &view, 40.0))
    }

    /// A point of the episode's start frame (where `pose` is measured) in world coordinates.
    pub fn start_frame_to_world(&self, p: [f32; 2]) -> Option<Vec2> {
        let spec = &self.episode()?.spec;
        let (s, c) = spec.heading.sin_cos();
        Some(spec.start + Vec2::new(c * p[0] - s * p[1], s * p[0] + c * p[1]))
    }
}

fn save(r: image::ImageResult<()>, path: &Path) -> Result<(), NavError> {
    r.map_err(|source| NavError::Image {
        path: path.into(),
        source,
    })
}

/// Planar `[3, H, W]` bytes to an image, `scale`× enlarged (nearest) for viewing.
fn rgb_image(planes: &[u8], h: usize, w: usize, scale: u32) -> RgbImage {
    let n = h * w;
    RgbImage::from_fn(w as u32 * scale, h as u32 * scale, |x, y| {
        let i = (y / scale) as usize * w + (x / scale) as usize;
        Rgb([planes[i], planes[n + i], planes[2 * n + i]])
    })
}

/// Category colours for the semantic PNG, with the structure classes (close in RGB) made
/// distinct.
fn semantic_color(c: Category) -> [u8; 3] {
    match c {
        Category::Wall => [150, 175, 215],
        Category::Ceiling => [245, 245, 245],
        Category::Floor => [120, 95, 70],
        c => c.color(),
    }
}

fn steps_to_save(steps: usize) -> Vec<usize> {
    if steps <= 12 {
        return (1..=steps).collect();
    }
    let mut v: Vec<usize> = (0..12).map(|k| 1 + k * (steps - 1) / 11).collect();
    v.dedup();
    v
}

/// Run an episode of `steps` steps with the goal-seeking policy (10 % random moves) and write
/// RGB, depth, semantic and map PNGs of up to 12 evenly spaced steps into `out`. The episode may
/// end early (STOP at the goal); frames are then written up to its end.
pub fn render_to_dir(
    cfg: &NavConfig,
    seed: u64,
    steps: usize,
    out: &Path,
) -> Result<Vec<PathBuf>, NavError> {
    let mut cfg = cfg.clone();
    cfg.observations.rgb = true;
    cfg.observations.depth = true;
    std::fs::create_dir_all(out).map_err(|source| NavError::Io {
        path: out.into(),
        source,
    })?;
    let mut env = NavEnv::new(&cfg)?;
    let mut obs = ObsBatch::zeros(env.observation_space(), 1);
    let mut info = ObsBatch::zeros(env.info_space(), 1);
    env.try_reset(Some(seed), &mut obs.row_mut(0))?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xAC71);
    let (n, wanted) = (cfg.resolution, steps_to_save(steps));
    let scale = (256 / n).max(1) as u32;
    let (irgb, idepth) = (
        env.observation_space().index_of("rgb"),
        env.observation_space().index_of("depth"),
    );
    let mut written = Vec::new();
    for t in 1..=steps {
        let a = env.goal_seeking_action(&mut rng, 0.1);
        let step = env.step(
            Action::Discrete(a),
            &mut obs.row_mut(0),
            &mut info.row_mut(0),
        );
        if !(wanted.contains(&t) || step.done()) {
            continue;
        }
        let stem = out.join(format!("step_{t:04}"));
        let path = |s: &str| PathBuf::from(format!("{}_{s}.png", stem.display()));
        if let Some(Buffer::U8(v)) = irgb.map(|i| &obs.fields[i]) {
            let p = path("rgb");
            save(rgb_image(v, n, n, scale).save(&p), &p)?;
            written.push(p);
        }
        if let Some(Buffer::U16(v)) = idepth.map(|i| &obs.fields[i]) {
            let p = path("depth");
            let img = GrayImage::from_fn(n as u32 * scale, n as u32 * scale, |x, y| {
                Luma([(v[(y / scale) as usize * n + (x / scale) as usize] >> 8) as u8])
            });
            save(img.save(&p), &p)?;
            written.push(p);
        }
        if let Buffer::U8(sem) = &info.fields[0] {
            let p = path("semantic");
            let img = RgbImage::from_fn(n as u32 * scale, n as u32 * scale, |x, y| {
                let id = sem[(y / scale) as usize * n + (x / scale) as usize] as usize;
                Rgb(CATEGORIES
                    .get(id)
                    .map_or([255, 0, 255], |&c| semantic_color(c)))
            });
            save(img.save(&p), &p)?;
            written.push(p);
        }
        let p = path("map");
        env.save_map(&p)?;
        written.push(p);
        if step.done() {
            break;
        }
    }
    Ok(written)
}
