//! The `local_map` info label (`env.nav.local_map`, off by default): the ground-truth
//! egocentric top-down patch in front of the robot, which `neural_slam`'s mapper learns to
//! predict from RGB-D as Active Neural SLAM's mapper is supervised (Chaplot et al., ICLR 2020).
//!
//! `[2, P, P]` u8 with P = `cells`:
//! - channel 0, occupied: the cell's centre lies in a wall or in furniture lower than the
//!   robot's top, or outside the scene's rooms (from the scene; pedestrians are not in it);
//! - channel 1, visible: the centre lies in the camera's field of view, within its depth range,
//!   and no occupied centre lies between the camera and it (an occupied cell itself is visible:
//!   its surface is what the camera sees).
//!
//! Row `r` lies (r + ½)·`cell` ahead of the robot, column `c` (P/2 − c − ½)·`cell` to its left:
//! row 0 is nearest, column 0 leftmost, as in an image looking down from above with the robot
//! facing up. [`patch_point`] is that geometry, for the agent registering the patch into its map.

use serde::{Deserialize, Serialize};

use super::geom::{wrap_angle, Vec2};
use super::planner::NavGrid;
use crate::check::Invalid;

#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LocalMapConfig {
    /// Cells per side P; 0 (the default) leaves the label out.
    pub cells: usize,
    /// Cell side (m).
    pub cell: f32,
}

impl Default for LocalMapConfig {
    fn default() -> Self {
        Self {
            cells: 0,
            cell: 0.1,
        }
    }
}

impl LocalMapConfig {
    pub fn enabled(&self) -> bool {
        self.cells > 0
    }

    /// Range checks; keys relative to the section.
    pub fn validate(&self) -> Result<(), Invalid> {
        crate::check::within("cells", self.cells, 0, 64)?;
        crate::check::in_range("cell", self.cell as f64, 0.05, 0.25)
    }
}

/// The centre of patch cell (`row`, `col`) for a robot at `pos` facing `heading`.
pub fn patch_point(pos: Vec2, heading: f32, row: usize, col: usize, cfg: &LocalMapConfig) -> Vec2 {
    let ahead = (row as f32 + 0.5) * cfg.cell;
    let left = (cfg.cells as f32 / 2.0 - col as f32 - 0.5) * cfg.cell;
    let (s, c) = heading.sin_cos();
    pos + Vec2::new(c * ahead - s * left, s * ahead + c * left)
}

/// The camera's reach, for the visible channel.
#[derive(Clone, Copy, Debug)]
pub struct View {
    pub hfov: f32,
    pub range: f32,
}

/// Whether `p` is occupied on `bare` (a grid of the scene not inflated by any radius).
fn occupied(bare: &NavGrid, p: Vec2) -> bool {
    bare.cell(p).is_none_or(|i| !bare.is_free(i, false))
}

/// Whether the camera at `from` sees `to`: no occupied point on the segment before `to`'s own
/// grid cell, sampled every half grid cell.
fn in_sight(bare: &NavGrid, from: Vec2, to: Vec2) -> bool {
    let target = bare.cell(to);
    let d = from.distance(to);
    let n = (d / (0.5 * bare.res)).ceil() as usize;
    (1..n)
        .map(|k| from + (to - from) * (k as f32 / n as f32))
        .take_while(|&p| bare.cell(p) != target)
        .all(|p| !occupied(bare, p))
}

/// Write the label of a robot at `pos` facing `heading` into `out` (`2 · P²` bytes).
pub fn write(
    bare: &NavGrid,
    pos: Vec2,
    heading: f32,
    view: View,
    cfg: &LocalMapConfig,
    out: &mut [u8],
) {
    let n = cfg.cells * cfg.cells;
    let (occ, vis) = out.split_at_mut(n);
    for r in 0..cfg.cells {
        for c in 0..cfg.cells {
            let p = patch_point(pos, heading, r, c, cfg);
            let i = r * cfg.cells + c;
            occ[i] = occupied(bare, p) as u8;
            let d = p - pos;
            let bearing = wrap_angle(d.y.atan2(d.x) - heading);
            vis[i] = (bearing.abs() <= view.hfov / 2.0
                && d.length() <= view.range
                && in_sight(bare, pos, p)) as u8;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nav::scene::Scene;

    const CFG: LocalMapConfig = LocalMapConfig {
        cells: 24,
        cell: 0.1,
    };
    const VIEW: View = View {
        hfov: std::f32::consts::FRAC_PI_2,
        range: 5.0,
    };

    /// The label of a robot in an empty 8 × 4 m room (walls at x = 0, 8 and y = 0, 4).
    fn label(pos: Vec2, heading: f32) -> (Vec<u8>, Vec<u8>) {
        let bare = NavGrid::new(&Scene::single_room("office", 8.0, 4.0), 0.0, 0.88, 0.1);
        let mut out = vec![9; 2 * 24 * 24];
        write(&bare, pos, heading, VIEW, &CFG, &mut out);
        let vis = out.split_off(24 * 24);
        (out, vis)
    }

    #[test]
    fn a_wall_one_metre_ahead_is_occupied_and_hides_what_lies_behind_it() {
        let (occ, vis) = label(Vec2::new(7.0, 2.0), 0.0);
        let at = |r: usize| r * 24 + 12;
        for r in 0..10 {
            assert_eq!((occ[at(r)], vis[at(r)]), (0, 1), "row {r}: free and seen");
        }
        assert_eq!(
            (occ[at(10)], vis[at(10)]),
            (1, 1),
            "the wall's face is seen"
        );
        for r in 11..24 {
            assert_eq!((occ[at(r)], vis[at(r)]), (1, 0), "row {r}: behind the wall");
        }
    }

    #[test]
    fn only_cells_in_the_field_of_view_and_range_are_visible() {
        // Facing −x from (7, 2): 7 m of free floor ahead, the side walls 2 m away.
        let (occ, vis) = label(Vec2::new(7.0, 2.0), std::f32::consts::PI);
        assert!(occ.iter().all(|&o| o == 0), "all floor ahead");
        // Row 0, column 0: 0.05 m ahead and 1.15 m to the left, 87° off the axis.
        assert_eq!(vis[0], 0);
        // Row 20, column 0: 2.05 m ahead, 1.15 m left, 29° off.
        assert_eq!(vis[20 * 24], 1);
        let seen = vis.iter().filter(|&&v| v == 1).count();
        assert!(seen > 24 * 24 / 2 && seen < 24 * 24, "{seen} cells seen");
        let short = View { range: 1.0, ..VIEW };
        let bare = NavGrid::new(&Scene::single_room("office", 8.0, 4.0), 0.0, 0.88, 0.1);
        let mut out = vec![0; 2 * 24 * 24];
        write(
            &bare,
            Vec2::new(7.0, 2.0),
            std::f32::consts::PI,
            short,
            &CFG,
            &mut out,
        );
        assert_eq!(
            out[24 * 24 + 15 * 24 + 12],
            0,
            "1.55 m ahead is out of a 1 m range"
        );
    }

    #[test]
    fn the_patch_turns_with_the_heading() {
        let p = |h: f32, r, c| patch_point(Vec2::new(1.0, 1.0), h, r, c, &CFG);
        let close = |a: Vec2, b: Vec2| a.distance(b) < 1e-5;
        // Facing +x, column 12 lies 0.05 m to the right (−y).
        assert!(close(p(0.0, 0, 12), Vec2::new(1.05, 0.95)));
        // Facing +y, right is +x.
        assert!(close(
            p(std::f32::consts::FRAC_PI_2, 0, 12),
            Vec2::new(1.05, 1.05)
        ));
        // Column 0 is leftmost: 1.15 m to the left.
        assert!(close(p(0.0, 3, 0), Vec2::new(1.35, 2.15)));
    }
}
