//! Following a planned path with the four actions: turn towards a point a little ahead on the
//! path until it lies within about half a turn of the heading, then step forward.

use hwmrl_envs::nav::geom::{wrap_angle, Vec2};

use super::body::Body;

pub const STOP: usize = 0;
pub const FORWARD: usize = 1;
pub const LEFT: usize = 2;
pub const RIGHT: usize = 3;

/// Where the robot is and where it faces, in the map's frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose {
    pub pos: Vec2,
    pub heading: f32,
}

impl Pose {
    /// From a `pose` observation (x, y, heading in the start frame).
    pub fn from_obs(p: &[f32]) -> Self {
        Self {
            pos: Vec2::new(p[0], p[1]),
            heading: p[2],
        }
    }

    /// The bearing of `p` from the robot, counter-clockwise from the heading, in (−π, π].
    pub fn bearing(&self, p: Vec2) -> f32 {
        let d = p - self.pos;
        wrap_angle(d.y.atan2(d.x) - self.heading)
    }
}

/// The path's point to steer for: the first at least `lookahead` metres from the robot, or the
/// last.
pub fn waypoint(pose: Pose, path: &[Vec2], lookahead: f32) -> Option<Vec2> {
    path.iter()
        .find(|p| p.distance(pose.pos) >= lookahead)
        .or(path.last())
        .copied()
}

/// The action that turns towards `target`, or steps forward when it is about ahead.
pub fn steer(pose: Pose, target: Vec2, body: &Body) -> usize {
    let b = pose.bearing(target);
    if b.abs() <= body.turn * 0.6 {
        FORWARD
    } else if b > 0.0 {
        LEFT
    } else {
        RIGHT
    }
}

/// The action that follows `path` (its points in the map frame, from the robot on); a turn
/// to the left when there is none, which scans the surroundings.
pub fn follow(pose: Pose, path: &[Vec2], body: &Body, lookahead: f32) -> usize {
    match waypoint(pose, path, lookahead) {
        Some(t) if t.distance(pose.pos) > 1e-3 => steer(pose, t, body),
        _ => LEFT,
    }
}
