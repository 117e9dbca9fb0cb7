//! Moving obstacles: pedestrians (upright cylinders) spawned on free floor away from the robot,
//! following a patrol loop along shortest paths, a back-and-forth line, or a line across the
//! robot's shortest path to the goal.

use rand::Rng;

use super::config::ObstacleParams;
use super::error::NavError;
use super::geom::{from_heading, Vec2};
use super::physics::{Disc, Physics};
use super::planner::NavGrid;

pub const PEDESTRIAN_HEIGHT: f32 = 1.7;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pattern {
    Patrol,
    BackAndForth,
    Crossing,
}

#[derive(Clone, Debug)]
pub struct Pedestrian {
    pub disc: Disc,
    pub vel: Vec2,
    pub speed: f32,
    pub pattern: Pattern,
    pub shirt: [u8; 3],
    route: Vec<Vec2>,
    /// Loop (patrol) or ping-pong (lines).
    looped: bool,
    next: usize,
    forward: bool,
    /// Steps spent waiting for other pedestrians or the robot.
    waited: usize,
}

/// Steps a pedestrian waits for another, or for the robot, before turning back.
const PATIENCE: usize = 6;
/// Gap pedestrians keep between each other (m).
const PED_GAP: f32 = 0.05;

/// Most pedestrians a free area holds: each claims a disc of twice its radius.
pub fn capacity(free_area: f32, radius: f32) -> usize {
    (free_area / (std::f32::consts::PI * 4.0 * radius * radius)).floor() as usize
}

const SHIRTS: [[u8; 3]; 6] = [
    [200, 40, 40],
    [40, 120, 200],
    [230, 190, 40],
    [60, 160, 90],
    [150, 60, 170],
    [230, 110, 30],
];

/// Spawn `p.count` pedestrians on `grid` (inflated by their radius), at least `clearance` from
/// the robot's surface. `robot_path` is the robot's shortest path, for crossing patterns.
pub fn spawn(
    p: &ObstacleParams,
    grid: &NavGrid,
    robot: &Disc,
    clearance: f32,
    robot_path: &[Vec2],
    rng: &mut impl Rng,
) -> Result<Vec<Pedestrian>, NavError> {
    let free: Vec<u32> = grid.free_cells().collect();
    let max = capacity(grid.free_area(), p.radius);
    let impossible = |max| NavError::ObstacleCountImpossible {
        count: p.count,
        max,
        free_area: grid.free_area(),
    };
    if p.count > max {
        return Err(impossible(max));
    }
    let mut peds: Vec<Pedestrian> = Vec::with_capacity(p.count);
    let total: f32 = p.pattern_weights.iter().sum();
    let disc_at = |pos| Disc {
        pos,
        radius: p.radius,
        height: PEDESTRIAN_HEIGHT,
    };
    while peds.len() < p.count {
        let mut placed = false;
        for _ in 0..200 {
            let mut pick = rng.random_range(0.0..total);
            let mut pattern = Pattern::Patrol;
            for (w, pat) in p.pattern_weights.iter().zip([
                Pattern::Patrol,
                Pattern::BackAndForth,
                Pattern::Crossing,
            ]) {
                if pick < *w {
                    pattern = pat;
                    break;
                }
                pick -= w;
            }
            let fits = |pos| {
                let disc = disc_at(pos);
                disc.gap(robot) >= clearance && peds.iter().all(|o| o.disc.gap(&disc) >= 0.1)
            };
            if let Some((route, looped)) = route(pattern, grid, &free, robot_path, fits, rng) {
                let disc = disc_at(route[0]);
                let speed = if p.speed_max > p.speed_min {
                    rng.random_range(p.speed_min..p.speed_max)
                } else {
                    p.speed_min
                };
                let shirt = SHIRTS[rng.random_range(0..SHIRTS.len())];
                peds.push(Pedestrian {
                    disc,
                    vel: Vec2::ZERO,
                    speed,
                    pattern,
                    shirt,
                    route,
                    looped,
                    next: 1,
                    forward: true,
                    waited: 0,
                });
                placed = true;
                break;
            }
        }
        if !placed {
            return Err(impossible(peds.len()));
        }
    }
    Ok(peds)
}

fn random_free(grid: &NavGrid, free: &[u32], rng: &mut impl Rng) -> Vec2 {
    grid.center(free[rng.random_range(0..free.len())])
}

/// The longest free straight run (up to `max`) from `from` along `dir`, sampled finely enough
/// that every point lies in a free cell.
fn ray_on_grid(grid: &NavGrid, from: Vec2, dir: Vec2, max: f32) -> Vec2 {
    let step = grid.res / 4.0;
    let mut last = from;
    let mut s = step;
    while s <= max {
        let p = from + dir * s;
        if !grid.cell(p).is_some_and(|c| grid.is_free(c, false)) {
            break;
        }
        last = p;
        s += step;
    }
    last
}

/// A route for `pattern` that starts where `fits`. The start is checked after the pattern's
/// last random draw, so a rejected start uses the same random numbers as an accepted one, and
/// before the A* legs, which are most of a dense reset.
fn route(
    pattern: Pattern,
    grid: &NavGrid,
    free: &[u32],
    robot_path: &[Vec2],
    fits: impl Fn(Vec2) -> bool,
    rng: &mut impl Rng,
) -> Option<(Vec<Vec2>, bool)> {
    if free.is_empty() {
        return None;
    }
    match pattern {
        Pattern::Patrol => {
            let n = rng.random_range(2..=4);
            let points: Vec<Vec2> = (0..n).map(|_| random_free(grid, free, rng)).collect();
            if !fits(points[0]) {
                return None;
            }
            let mut route = vec![points[0]];
            for k in 0..n {
                let leg = grid.path(points[k], points[(k + 1) % n])?;
                route.extend(leg.into_iter().skip(1));
            }
            (route.len() >= 2).then_some((simplify(route), true))
        }
        Pattern::BackAndForth => {
            let a = random_free(grid, free, rng);
            let dir = from_heading(rng.random_range(0..8) as f32 * std::f32::consts::FRAC_PI_4);
            let b = ray_on_grid(grid, a, dir, rng.random_range(1.5..4.0));
            (a.distance(b) >= 0.8 && fits(a)).then_some((vec![a, b], false))
        }
        Pattern::Crossing => {
            if robot_path.len() < 6 {
                return None;
            }
            let n = robot_path.len();
            let k = rng.random_range((n * 3 / 10).max(2)..(n * 7 / 10).min(n - 2).max(3));
            let c = robot_path[k];
            let tangent = (robot_path[k + 2] - robot_path[k - 2]).normalize_or_zero();
            let normal = Vec2::new(-tangent.y, tangent.x);
            let (a, b) = (
                ray_on_grid(grid, c, normal, 2.5),
                ray_on_grid(grid, c, -normal, 2.5),
            );
            if a.distance(b) < 1.0 || !grid.cell(c).is_some_and(|i| grid.is_free(i, false)) {
                return None;
            }
            let (a, b) = if rng.random_bool(0.5) { (a, b) } else { (b, a) };
            fits(a).then_some((vec![a, b], false))
        }
    }
}

/// Drop points that lie on a straight line between their neighbours.
fn simplify(route: Vec<Vec2>) -> Vec<Vec2> {
    let mut out: Vec<Vec2> = Vec::with_capacity(route.len());
    for p in route {
        if out.len() >= 2 {
            let (a, b) = (out[out.len() - 2], out[out.len() - 1]);
            if (b - a).perp_dot(p - b).abs() < 1e-5 && (b - a).dot(p - b) > 0.0 {
                out.pop();
            }
        }
        out.push(p);
    }
    out
}

impl Pedestrian {
    fn advance_target(&mut self) {
        let n = self.route.len();
        if self.looped {
            self.next = if self.forward {
                (self.next + 1) % n
            } else {
                (self.next + n - 1) % n
            };
        } else if self.forward {
            if self.next + 1 < n {
                self.next += 1;
            } else {
                self.forward = false;
                self.next = n.saturating_sub(2);
            }
        } else if self.next > 0 {
            self.next -= 1;
        } else {
            self.forward = true;
            self.next = 1;
        }
    }

    /// Turn back along the route: the new target is the vertex just passed.
    fn turn_back(&mut self) {
        let n = self.route.len();
        self.forward = !self.forward;
        self.next = match (self.looped, self.forward) {
            (true, true) => (self.next + 1) % n,
            (true, false) => (self.next + n - 1) % n,
            (false, true) => (self.next + 1).min(n - 1),
            (false, false) => self.next.saturating_sub(1),
        };
    }

    /// Walk `speed * dt` along the route, one leg at a time, stopping at the robot and
    /// waiting for it or for `others` (pedestrians) in the way; after `PATIENCE` steps of waiting
    /// it turns back, so two pedestrians meeting in a corridor part again and a robot that
    /// stands its ground is not pressed forever. Returns true when the robot blocked the walk.
    pub fn step(&mut self, dt: f32, robot: &Disc, others: &[Disc]) -> bool {
        let start = self.disc.pos;
        let mut left = self.speed * dt;
        let mut blocked = false;
        while left > 1e-6 {
            let target = self.route[self.next];
            let to = target - self.disc.pos;
            let d = to.length();
            let hop = d.min(left);
            let delta = if d > 1e-9 { to * (hop / d) } else { Vec2::ZERO };
            let (pos, hit) = Physics::sweep_against(&self.disc, delta, robot);
            let moved = Disc { pos, ..self.disc };
            let in_way = |o: &Disc| moved.gap(o) < PED_GAP && moved.gap(o) < self.disc.gap(o);
            if hit || others.iter().any(in_way) {
                if hit {
                    self.disc.pos = pos;
                    blocked = true;
                }
                self.waited += 1;
                if self.waited >= PATIENCE {
                    self.waited = 0;
                    self.turn_back();
                }
                break;
            }
            self.waited = 0;
            self.disc.pos = pos;
            left -= hop;
            if hop >= d {
                self.advance_target();
            }
        }
        self.vel = (self.disc.pos - start) / dt;
        blocked
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pedestrian walking a line through a robot that never moves.
    fn walker_towards_robot() -> (Pedestrian, Disc) {
        let disc = Disc {
            pos: Vec2::new(0.0, 0.0),
            radius: 0.25,
            height: PEDESTRIAN_HEIGHT,
        };
        let ped = Pedestrian {
            disc,
            vel: Vec2::ZERO,
            speed: 1.0,
            pattern: Pattern::BackAndForth,
            shirt: [0; 3],
            route: vec![Vec2::new(0.0, 0.0), Vec2::new(4.0, 0.0)],
            looped: false,
            next: 1,
            forward: true,
            waited: 0,
        };
        let robot = Disc {
            pos: Vec2::new(1.5, 0.0),
            radius: 0.18,
            height: 0.88,
        };
        (ped, robot)
    }

    #[test]
    fn a_pedestrian_blocked_by_the_robot_turns_back() {
        let (mut ped, robot) = walker_towards_robot();
        let blocked: Vec<bool> = (0..12).map(|_| ped.step(0.25, &robot, &[])).collect();
        let first = blocked
            .iter()
            .position(|&b| b)
            .expect("walks into the robot");
        let run = blocked[first..].iter().take_while(|&&b| b).count();
        assert_eq!(run, PATIENCE, "{blocked:?}");
        assert!(!ped.forward, "turned back");
        assert!(!ped.step(0.25, &robot, &[]));
        assert!(
            ped.disc.gap(&robot) > 0.5,
            "walked away: {:?}",
            ped.disc.pos
        );
    }
}
