//! Validation of (authored) scenes: each problem becomes a [`NavError`] naming it.

use super::category::{known_names, Category};
use super::Scene;
use crate::nav::error::NavError;
use crate::nav::geom::Vec2;
use crate::nav::planner::NavGrid;

pub fn validate(scene: &Scene, robot_radius: f32, grid_resolution: f32) -> Result<(), NavError> {
    let bad = |m: String| Err(NavError::InvalidScene(m));
    if scene.rooms.is_empty() {
        return bad("a scene needs at least one room".into());
    }
    if !(scene.ceiling_height > 0.5
        && scene.door_height > 0.0
        && scene.door_height <= scene.ceiling_height)
    {
        return bad("need 0.5 < ceiling_height and 0 < door_height <= ceiling_height".into());
    }
    for (i, r) in scene
        .rooms
        .iter()
        .map(|r| &r.rect)
        .chain(scene.walls.iter().map(|w| &w.rect))
        .enumerate()
    {
        if !(r.w() > 0.0 && r.h() > 0.0) || r.min.iter().chain(&r.max).any(|v| !v.is_finite()) {
            return bad(format!(
                "rectangle {i} (rooms first, then walls) is empty or not finite"
            ));
        }
    }
    for (index, f) in scene.furniture.iter().enumerate() {
        if Category::from_name(&f.category).is_none_or(|c| c.id() < Category::Bed.id()) {
            return Err(NavError::UnknownCategory {
                index,
                name: f.category.clone(),
                known: known_names(),
            });
        }
        if !(f.z[1] > f.z[0] && f.rect.w() > 0.0 && f.rect.h() > 0.0) {
            return bad(format!("furniture {index} has an empty box"));
        }
    }
    // Walls may touch and overlap at corners and T-junctions (one thickness squared), no more.
    for a in 0..scene.walls.len() {
        for b in a + 1..scene.walls.len() {
            let (ra, rb) = (&scene.walls[a].rect, &scene.walls[b].rect);
            let (ox, oy) = ra.overlap(rb);
            let t = ra.w().min(ra.h()).max(rb.w().min(rb.h()));
            if ox > 1e-4 && oy > 1e-4 && ox * oy > 1.05 * t * t {
                return Err(NavError::OverlappingWalls { a, b });
            }
        }
    }
    let Some(ep) = &scene.episode else {
        return Ok(());
    };
    let start = Vec2::new(ep.start[0], ep.start[1]);
    let goal = Vec2::new(ep.goal[0], ep.goal[1]);
    check_point(scene, "start", start, robot_radius)?;
    check_point(scene, "goal", goal, 0.0)?;
    let grid = NavGrid::new(scene, robot_radius, 1.0, grid_resolution);
    let field = grid.distance_field(goal);
    if !grid
        .snap(start, false)
        .is_some_and(|c| field.cell(c).is_finite())
    {
        return Err(NavError::UnreachableGoal {
            x: goal.x,
            y: goal.y,
        });
    }
    Ok(())
}

/// `p` must be on a room floor and `clearance` away from every solid the robot can hit.
fn check_point(scene: &Scene, what: &str, p: Vec2, clearance: f32) -> Result<(), NavError> {
    let err = |hit: String| {
        Err(NavError::InsideGeometry {
            what: format!("{what} ({:.2}, {:.2})", p.x, p.y),
            hit,
        })
    };
    if scene.room_at(p).is_none() {
        return err("no room".into());
    }
    for s in scene.solids().iter().filter(|s| s.z[0] < 1.0) {
        if s.rect.distance(p) < clearance || s.rect.contains(p) {
            return err(format!(
                "{} at ({:.2}, {:.2})",
                s.category.name(),
                s.rect.min[0],
                s.rect.min[1]
            ));
        }
    }
    Ok(())
}
