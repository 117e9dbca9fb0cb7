//! One step of a map agent: STOP inside the success radius, else plan from the robot's cell
//! to the goal (or the nearest frontier) and take the follower's action on that path. A path
//! to the goal is kept while every cell ahead of the robot stays passable, and replanned when
//! one is blocked, when the robot strays off it, or every [`REPLAN_EVERY`] steps (to take a
//! better way the map has since revealed): A* every step was most of an evaluation's time.

use hwmrl_envs::nav::geom::Vec2;

use super::body::Body;
use super::follower::{follow, Pose, STOP};
use super::grid::{Cell, GridFrame};
use super::planner::{plan, CostGrid, Plan, PlanKind};

/// STOP once the goal is within this share of the success radius (the geodesic distance the
/// env checks is at least the straight one the `goal` observation gives).
pub const STOP_FRACTION: f32 = 0.75;
/// How far ahead on the path the follower steers (m).
pub const LOOKAHEAD: f32 = 0.45;

/// Steps a path to the goal is followed before it is replanned anyway.
pub const REPLAN_EVERY: usize = 4;

/// The path to the goal kept between steps.
#[derive(Clone, Debug, Default)]
pub struct KeptPlan {
    cells: Vec<Cell>,
    age: usize,
}

impl KeptPlan {
    /// The kept path from the robot's position on, when it may be followed further: young
    /// enough, the robot within a cell and a half of it, every cell ahead passable.
    fn rest(&self, costs: &impl CostGrid, frame: &GridFrame, pos: Vec2) -> Option<Vec<Cell>> {
        if self.age >= REPLAN_EVERY {
            return None;
        }
        let (k, d) = self
            .cells
            .iter()
            .enumerate()
            .map(|(k, &c)| (k, frame.center(c).distance(pos)))
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        let ahead = &self.cells[k..];
        (d <= 1.5 * frame.cell && ahead[1..].iter().all(|&c| costs.cost(c).is_some()))
            .then(|| ahead.to_vec())
    }
}

/// What the agent decided and why.
#[derive(Clone, Debug, Default)]
pub struct Decision {
    pub action: usize,
    pub kind: PlanKind,
    /// The planned path's points in the map's frame (empty after STOP or with no path).
    pub path: Vec<Vec2>,
}

/// The robot's action at `pose` towards `goal` (`goal_distance` away) on `costs`, a grid laid
/// out as `frame`; `clearance` is the radius around the robot its own cell may be left through,
/// `kept` the path followed so far.
#[allow(clippy::too_many_arguments)]
pub fn navigate(
    costs: &impl CostGrid,
    frame: &GridFrame,
    pose: Pose,
    goal: Vec2,
    goal_distance: f32,
    body: &Body,
    clearance: f32,
    kept: &mut KeptPlan,
) -> Decision {
    if goal_distance <= body.success_distance * STOP_FRACTION {
        return Decision {
            action: STOP,
            kind: PlanKind::Goal,
            path: Vec::new(),
        };
    }
    let cells = |m: f32| (m / frame.cell).ceil() as usize;
    let (path, kind) = match kept.rest(costs, frame, pose.pos) {
        Some(rest) => {
            kept.age += 1;
            (rest, PlanKind::Goal)
        }
        None => {
            let Plan {
                cells: path, kind, ..
            } = plan(
                costs,
                frame.clamped_cell(pose.pos),
                frame.clamped_cell(goal),
                cells(body.success_distance * 0.5).saturating_sub(1),
                cells(clearance),
            );
            *kept = KeptPlan::default();
            if kind == PlanKind::Goal {
                kept.cells.clone_from(&path);
            }
            (path, kind)
        }
    };
    let mut path: Vec<Vec2> = path.iter().map(|&c| frame.center(c)).collect();
    if kind == PlanKind::Goal {
        path.push(goal);
    }
    Decision {
        action: follow(pose, &path, body, LOOKAHEAD),
        kind,
        path,
    }
}

/// The goal's position in the map's frame from a `goal` observation (distance, cos, sin of the
/// bearing in the robot frame) seen at `pose`.
pub fn goal_position(pose: Pose, goal: &[f32]) -> Vec2 {
    let bearing = goal[2].atan2(goal[1]);
    let a = pose.heading + bearing;
    pose.pos + Vec2::new(a.cos(), a.sin()) * goal[0]
}
