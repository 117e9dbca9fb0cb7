//! Privileged observations for the `oracle` agent (`observations.privileged`, off by default):
//! what the simulator knows and no robot senses, written as observation fields because an
//! agent's `act` sees observations only.
//!
//! - `privileged_map` `[S, S]` u8: the robot's configuration space, 1 where the env's
//!   occupancy grid (inflated by `robot_radius`, the grid geodesic distances use) is not free,
//!   in a window of the grid's cells centred on the start cell, axis-aligned with the world;
//!   cells outside the scene are 1. `S` = 2 · ⌈(`geodesic_max` + [`MARGIN`]) / `grid_resolution`⌉,
//!   so every path of at most `geodesic_max` metres from the start lies inside.
//! - `privileged_frame` `[6]` f32: the window's lower corner (world x, y), its cell size, and the
//!   episode start (world x, y, heading), which turns `pose` (start frame) into world
//!   coordinates.
//! - `privileged_peds` `[PEDS, 5]` f32: every pedestrian's world position, velocity (m/s) and
//!   radius, nearest to the robot first; empty rows are zeros (radius 0).

use super::config::NavConfig;
use super::geom::Vec2;
use super::Episode;
use super::World;

/// Metres of window beyond `geodesic_max` on each side of the start.
pub const MARGIN: f32 = 1.0;
/// Rows of `privileged_peds` (the nearest pedestrians when there are more).
pub const PEDS: usize = 32;
/// Largest window side, in cells (`S²` bytes are written each step).
pub const MAX_SIDE: usize = 1024;

/// The window's side `S` in cells.
pub fn window_side(cfg: &NavConfig) -> usize {
    // In f64 and capped, so any geodesic_max (validation refuses sides over MAX_SIDE) is safe.
    let half = ((cfg.geodesic_max as f64 + MARGIN as f64) / cfg.grid_resolution as f64).ceil();
    (2.0 * half).clamp(0.0, 1e9) as usize
}

/// The window's lower-left cell (grid coordinates, may lie outside the grid).
fn window_corner(w: &World, ep: &Episode, side: usize) -> (i64, i64) {
    let g = &w.grid;
    let q = (ep.spec.start - g.origin) / g.res;
    let half = (side / 2) as i64;
    (q.x.floor() as i64 - half, q.y.floor() as i64 - half)
}

/// Write `privileged_map` (`out` has `side²` bytes, row-major, row = y).
pub fn write_map(w: &World, ep: &Episode, out: &mut [u8]) {
    let side = (out.len() as f64).sqrt() as usize;
    let (x0, y0) = window_corner(w, ep, side);
    let g = &w.grid;
    for (r, row) in out.chunks_exact_mut(side).enumerate() {
        let y = y0 + r as i64;
        for (c, v) in row.iter_mut().enumerate() {
            let x = x0 + c as i64;
            let inside = x >= 0 && y >= 0 && (x as usize) < g.w && (y as usize) < g.h;
            let free = inside && g.is_free((y as usize * g.w + x as usize) as u32, false);
            *v = !free as u8;
        }
    }
}

/// Write `privileged_frame` for a window of `side` cells.
pub fn write_frame(w: &World, ep: &Episode, side: usize, out: &mut [f32]) {
    let (x0, y0) = window_corner(w, ep, side);
    let g = &w.grid;
    let corner = g.origin + Vec2::new(x0 as f32, y0 as f32) * g.res;
    let s = ep.spec.start;
    out.copy_from_slice(&[corner.x, corner.y, g.res, s.x, s.y, ep.spec.heading]);
}

/// Write `privileged_peds`.
pub fn write_peds(ep: &Episode, out: &mut [f32]) {
    out.fill(0.0);
    let mut peds: Vec<_> = ep.pedestrians.iter().collect();
    peds.sort_by(|a, b| {
        let d = |p: &&super::obstacles::Pedestrian| p.disc.pos.distance(ep.pos);
        d(a).total_cmp(&d(b))
    });
    for (row, p) in out.chunks_exact_mut(5).zip(peds) {
        let (pos, v) = (p.disc.pos, p.vel);
        row.copy_from_slice(&[pos.x, pos.y, v.x, v.y, p.disc.radius]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nav::{NavEnv, ObstacleConfig, ObstaclePreset};
    use crate::{Buffer, Env, ObsBatch};

    /// The window against the env's own grid at random points, the frame against the episode,
    /// the pedestrian rows against the pedestrians.
    #[test]
    fn privileged_fields_copy_the_simulators_state() {
        let mut cfg = NavConfig {
            resolution: 16,
            obstacles: ObstacleConfig::preset(ObstaclePreset::Mild),
            ..NavConfig::default()
        };
        cfg.observations.privileged = true;
        let mut env = NavEnv::new(&cfg).unwrap();
        let mut obs = ObsBatch::zeros(env.observation_space(), 1);
        env.try_reset(Some(5), &mut obs.row_mut(0)).unwrap();
        let space = env.observation_space();
        let field = |n: &str| &obs.fields[space.index_of(n).unwrap()];
        let (Buffer::U8(map), Buffer::F32(frame), Buffer::F32(peds)) = (
            field("privileged_map"),
            field("privileged_frame"),
            field("privileged_peds"),
        ) else {
            panic!("field types")
        };
        let side = window_side(&cfg);
        assert_eq!(map.len(), side * side);
        let (w, ep) = (env.world().unwrap(), env.episode().unwrap());
        assert_eq!(
            &frame[3..],
            &[ep.spec.start.x, ep.spec.start.y, ep.spec.heading]
        );
        let mut checked = 0;
        for k in 0..2000u64 {
            let (r, c) = ((k * 7919) % side as u64, (k * 104729) % side as u64);
            let p = Vec2::new(frame[0], frame[1])
                + Vec2::new(c as f32 + 0.5, r as f32 + 0.5) * frame[2];
            let free = w.grid.cell(p).is_some_and(|i| w.grid.is_free(i, false));
            assert_eq!(
                map[r as usize * side + c as usize] == 0,
                free,
                "cell ({c}, {r})"
            );
            checked += free as usize;
        }
        assert!(checked > 50, "the window shows the scene's floor");
        let n = ep.pedestrians.len();
        assert_eq!(n, 3);
        for p in &ep.pedestrians {
            let row = peds
                .chunks_exact(5)
                .take(n)
                .find(|r| r[0] == p.disc.pos.x && r[1] == p.disc.pos.y)
                .unwrap();
            assert_eq!(
                row,
                &[p.disc.pos.x, p.disc.pos.y, p.vel.x, p.vel.y, p.disc.radius]
            );
        }
        assert!(peds[5 * n..].iter().all(|&v| v == 0.0));
    }
}
