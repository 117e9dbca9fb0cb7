//! Depth back-projection into the grid. The env's camera is a pinhole with square pixels whose
//! depth is planar (along the optical axis), so pixel (row r, column c) at depth s is the point
//! s·(1, −x_c) in the robot's ground frame (x ahead, y left) at height `camera_height` + y_r·s,
//! with x_c, y_r the pixel centre's image-plane coordinates (`tan(hfov/2)` at the border).
//!
//! A pixel whose point is above the floor and below the robot's top is a surface (an
//! obstacle); floor and anything overhead is not. Along each column's ground line, cells are
//! seen free from where the bottom row first sees the floor up to the nearest surface of the
//! column (or the farthest depth it saw), and the surface cells are seen occupied. Nearer than
//! the bottom row's floor distance the camera sees nothing low, so those cells are left alone
//! except under the robot's own footprint, which is free.

use hwmrl_envs::nav::geom::Vec2;

use super::body::Body;
use super::follower::Pose;
use super::grid::MapGrid;

/// Points this high above the floor (m) or more count as surfaces.
const FLOOR_TOLERANCE: f32 = 0.05;

/// Pixel-centre coordinates on the image plane at unit depth: `tan(hfov/2)` at the border,
/// positive to the right for columns and up for rows.
fn plane_coords(n: usize, half_tan: f32) -> impl Iterator<Item = f32> {
    (0..n).map(move |i| (2.0 * (i as f32 + 0.5) / n as f32 - 1.0) * half_tan)
}

/// Add one depth image (`[h, w]`, the env's u16 encoding) seen from `pose` to `map`;
/// `semantic`, when given, is the category of each pixel (`[h, w]`).
pub fn project(
    map: &mut MapGrid,
    body: &Body,
    pose: Pose,
    depth: &[u16],
    (h, w): (usize, usize),
    semantic: Option<&[u8]>,
) {
    let tan = (body.hfov / 2.0).tan();
    let rows: Vec<f32> = plane_coords(h, tan).map(|y| -y).collect();
    let fwd = Vec2::new(pose.heading.cos(), pose.heading.sin());
    let left = Vec2::new(-fwd.y, fwd.x);
    let range = body.depth_max - body.depth_min;
    let far = body.depth_max - 1e-3 * range;
    // The bottom row's floor distance: nearer than this no low surface is visible.
    let near = body.camera_height / rows[h - 1].abs().max(1e-3);
    for (c, xc) in plane_coords(w, tan).enumerate() {
        // Planar depth s reaches the ground point pos + dir·s.
        let dir = fwd - left * xc;
        let (mut nearest, mut farthest) = (f32::INFINITY, 0.0f32);
        for (r, &yr) in rows.iter().enumerate() {
            let s = body.depth_min + depth[r * w + c] as f32 / 65535.0 * range;
            farthest = farthest.max(s.min(far));
            let z = body.camera_height + yr * s;
            if s >= far || z <= FLOOR_TOLERANCE || z >= body.robot_height + FLOOR_TOLERANCE {
                continue;
            }
            nearest = nearest.min(s);
            if let Some(cell) = map.cell_of(pose.pos + dir * s) {
                map.see_surface(cell, semantic.map_or(0, |m| m[r * w + c]));
            }
        }
        let free_to = nearest.min(farthest);
        // Half-cell steps along the ground line, stopping half a cell short of the surface.
        let step = map.cell * 0.5 / dir.length();
        let mut s = near;
        while s < free_to - step {
            if let Some(cell) = map.cell_of(pose.pos + dir * s) {
                map.see_free(cell);
            }
            s += step;
        }
    }
    clear_footprint(map, pose.pos, body.robot_radius);
    map.end_frame();
}

/// The cells under the robot are free.
pub(crate) fn clear_footprint(map: &mut MapGrid, pos: Vec2, radius: f32) {
    let frame = map.frame;
    frame.cells_within(pos, radius, |c| map.set_free(c));
}
