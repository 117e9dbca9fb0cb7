//! Moving obstacles: pedestrians (upright cylinders) spawned on free floor away from the robot,
//! following a patrol loop along shortest paths, a back-and-forth line, or a line across the
//! robot's shortest path to the goal.

use rand::Rng;
use rand_distr::{Bernoulli, Distribution, Uniform};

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
    route: Route,
    next: usize,
    forward: bool,
    /// Steps spent waiting for other pedestrians or the robot.
    waited: usize,
    /// The surface gap kept to the robot ([`ObstacleParams::yield_gap`]).
    yield_gap: f32,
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
            if let Some(mut route) = route(pattern, grid, &free, robot_path, fits, rng) {
                let disc = disc_at(route.points[0]);
                route.plan_to(1, grid);
                // An offset from the minimum: `Uniform::new(min, max)` could shrink its scale by
                // an ulp and shift every speed; from 0 it draws what `random_range` drew.
                let speed = p.speed_min
                    + Uniform::new(0.0, p.speed_max - p.speed_min).map_or(0.0, |u| u.sample(rng));
                let shirt = SHIRTS[rng.random_range(0..SHIRTS.len())];
                peds.push(Pedestrian {
                    disc,
                    vel: Vec2::ZERO,
                    speed,
                    pattern,
                    shirt,
                    route,
                    next: 1,
                    forward: true,
                    waited: 0,
                    yield_gap: p.yield_gap,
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

/// A fair coin: `Bernoulli` is what `random_bool` draws with.
fn coin() -> Bernoulli {
    Bernoulli::new(0.5).expect("0.5 is a probability")
}

/// A uniformly drawn free cell. `random_range` rather than an integer `Uniform`, which rejects
/// by another rule and would shift the stream (`tests/rand_distr_streams.rs`).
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
/// last random draw, so a rejected start uses the same random numbers as an accepted one.
fn route(
    pattern: Pattern,
    grid: &NavGrid,
    free: &[u32],
    robot_path: &[Vec2],
    fits: impl Fn(Vec2) -> bool,
    rng: &mut impl Rng,
) -> Option<Route> {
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
            // Every leg has a path, and the loop moves, exactly when planning them all would
            // find so; the legs are planned as they are walked.
            let p0 = points[0];
            let legs_exist = points.iter().all(|&p| grid.connected(p0, p));
            let moves = points.iter().any(|&p| grid.cell(p) != grid.cell(p0));
            (legs_exist && moves).then(|| Route::patrol(&points))
        }
        Pattern::BackAndForth => {
            let a = random_free(grid, free, rng);
            let dir = from_heading(rng.random_range(0..8) as f32 * std::f32::consts::FRAC_PI_4);
            let b = ray_on_grid(grid, a, dir, rng.random_range(1.5..4.0));
            (a.distance(b) >= 0.8 && fits(a)).then(|| Route::line(a, b))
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
            let (a, b) = if coin().sample(rng) { (a, b) } else { (b, a) };
            fits(a).then(|| Route::line(a, b))
        }
    }
}

/// Append `p` to a route, dropping the last point when it lies on a straight line between
/// its neighbours. Only the last point can be dropped later: the others are final.
fn push_simplified(out: &mut Vec<Vec2>, p: Vec2) {
    if out.len() >= 2 {
        let (a, b) = (out[out.len() - 2], out[out.len() - 1]);
        if (b - a).perp_dot(p - b).abs() < 1e-5 && (b - a).dot(p - b) > 0.0 {
            out.pop();
        }
    }
    out.push(p);
}

/// A pedestrian's route: a loop of A* legs through random points (patrol) or a straight line
/// walked back and forth. Patrol legs are planned when the walk needs their vertices: a dense
/// reset planned ten pedestrians' loops in full, most of which no episode lasts long enough to
/// walk. The vertices are those of planning every leg and simplifying the whole loop.
#[derive(Clone, Debug)]
struct Route {
    /// Simplified vertices planned so far; all but the last are final while legs are pending.
    points: Vec<Vec2>,
    /// Waypoints still to plan legs to, in reverse order (a loop's last is its start).
    pending: Vec<Vec2>,
    /// The waypoint the last planned leg ended at.
    reached: Vec2,
    /// Loop (patrol) or ping-pong (lines).
    looped: bool,
}

impl Route {
    fn line(a: Vec2, b: Vec2) -> Self {
        Route {
            points: vec![a, b],
            pending: Vec::new(),
            reached: b,
            looped: false,
        }
    }

    fn patrol(points: &[Vec2]) -> Self {
        let start = points[0];
        Route {
            points: vec![start],
            pending: std::iter::once(start)
                .chain(points[1..].iter().rev().copied())
                .collect(),
            reached: start,
            looped: true,
        }
    }

    fn is_final(&self, i: usize) -> bool {
        i + 1 < self.points.len() || self.pending.is_empty()
    }

    /// Plan legs until vertex `i` is final or the route is complete.
    fn plan_to(&mut self, i: usize, grid: &NavGrid) {
        while !self.is_final(i) {
            self.plan_leg(grid);
        }
    }

    fn plan_all(&mut self, grid: &NavGrid) {
        while !self.pending.is_empty() {
            self.plan_leg(grid);
        }
    }

    /// Plan the leg to the next pending waypoint.
    fn plan_leg(&mut self, grid: &NavGrid) {
        let to = self.pending.pop().expect("pending legs");
        let leg = grid
            .path(self.reached, to)
            .expect("checked connected at spawn");
        for p in leg.into_iter().skip(1) {
            push_simplified(&mut self.points, p);
        }
        self.reached = to;
    }
}

impl Pedestrian {
    /// Plan what one step from `next` in the walking direction needs (the whole loop to wrap
    /// back past its start) and return the vertex count: the route's, or a bound above
    /// `next + 1` that indexes as it would.
    fn planned_len(&mut self, grid: &NavGrid) -> usize {
        if self.forward {
            self.route.plan_to(self.next + 1, grid);
        } else if self.next == 0 {
            self.route.plan_all(grid);
        }
        self.route.points.len()
    }

    fn advance_target(&mut self, grid: &NavGrid) {
        let n = self.planned_len(grid);
        if self.route.looped {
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
    fn turn_back(&mut self, grid: &NavGrid) {
        self.forward = !self.forward;
        let n = self.planned_len(grid);
        self.next = match (self.route.looped, self.forward) {
            (true, true) => (self.next + 1) % n,
            (true, false) => (self.next + n - 1) % n,
            (false, true) => (self.next + 1).min(n - 1),
            (false, false) => self.next.saturating_sub(1),
        };
    }

    /// Walk `speed * dt` along the route, one leg at a time, waiting rather than step within
    /// `yield_gap` of the robot (stopping at it when that is 0) or into `others`
    /// (pedestrians); after `PATIENCE` steps of waiting it turns back, so two pedestrians
    /// meeting in a corridor part again and a robot that stands its ground is not pressed
    /// forever. Returns true when the walk ran into the robot.
    /// `grid` is the one the pedestrian spawned on, for the legs still to plan.
    pub fn step(&mut self, dt: f32, robot: &Disc, others: &[Disc], grid: &NavGrid) -> bool {
        let start = self.disc.pos;
        let mut left = self.speed * dt;
        let mut blocked = false;
        while left > 1e-6 {
            let target = self.route.points[self.next];
            let to = target - self.disc.pos;
            let d = to.length();
            let hop = d.min(left);
            let delta = if d > 1e-9 { to * (hop / d) } else { Vec2::ZERO };
            let (pos, hit) = Physics::sweep_against(&self.disc, delta, robot);
            let moved = Disc { pos, ..self.disc };
            let closer = |o: &Disc, gap: f32| moved.gap(o) < gap && moved.gap(o) < self.disc.gap(o);
            let yields = self.yield_gap > 0.0 && closer(robot, self.yield_gap);
            if hit || yields || others.iter().any(|o| closer(o, PED_GAP)) {
                // A yielding pedestrian waits where it is rather than step into the robot too,
                // so that every contact is the robot's own move.
                if hit && self.yield_gap == 0.0 {
                    self.disc.pos = pos;
                    blocked = true;
                }
                self.waited += 1;
                if self.waited >= PATIENCE {
                    self.waited = 0;
                    self.turn_back(grid);
                }
                break;
            }
            self.waited = 0;
            self.disc.pos = pos;
            left -= hop;
            if hop >= d {
                self.advance_target(grid);
            }
        }
        self.vel = (self.disc.pos - start) / dt;
        blocked
    }
}

/// A pedestrian walking the line `from`–`to` back and forth, for hand-made scenes in tests.
#[cfg(test)]
pub(crate) fn line_walker(from: Vec2, to: Vec2, speed: f32, radius: f32) -> Pedestrian {
    Pedestrian {
        disc: Disc {
            pos: from,
            radius,
            height: PEDESTRIAN_HEIGHT,
        },
        vel: Vec2::ZERO,
        speed,
        pattern: Pattern::BackAndForth,
        shirt: [0; 3],
        route: Route::line(from, to),
        next: 1,
        forward: true,
        waited: 0,
        yield_gap: super::config::YIELD_GAP,
    }
}

/// One control step of every pedestrian, in order, each seeing the others where they stand at
/// its turn (the earlier ones already moved). Returns true when one of them ran into the robot.
pub fn step_all(peds: &mut [Pedestrian], dt: f32, robot: &Disc, grid: &NavGrid) -> bool {
    let mut touched = false;
    let mut others = Vec::with_capacity(peds.len());
    for i in 0..peds.len() {
        others.clear();
        others.extend(
            peds.iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, p)| p.disc),
        );
        touched |= peds[i].step(dt, robot, &others, grid);
    }
    touched
}

/// Where the pedestrians will be over the next `steps` control steps if no robot were in
/// their way: `out[k][i]` is pedestrian `i` after step k + 1. Pedestrians react to the robot
/// only within their `yield_gap` of it (or on contact), so for a robot that stays farther away
/// this is their future exactly. The route legs the walk needs are planned into `peds` too:
/// planning is deterministic and lazy, so that changes none of their walks.
pub fn future_positions(
    peds: &mut [Pedestrian],
    steps: usize,
    dt: f32,
    grid: &NavGrid,
) -> Vec<Vec<Vec2>> {
    let mut ahead = peds.to_vec();
    // A robot far away (parry's cylinders need a positive size).
    let nobody = Disc {
        pos: Vec2::splat(1e6),
        radius: 0.1,
        height: 1.0,
    };
    let out = (0..steps)
        .map(|_| {
            step_all(&mut ahead, dt, &nobody, grid);
            ahead.iter().map(|p| p.disc.pos).collect()
        })
        .collect();
    for (p, a) in peds.iter_mut().zip(ahead) {
        p.route = a.route;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A floor the line walkers never leave (lines plan no legs).
    fn open_floor() -> NavGrid {
        let scene = crate::nav::scene::Scene::single_room("office", 8.0, 4.0);
        NavGrid::new(&scene, 0.25, PEDESTRIAN_HEIGHT, 0.1)
    }

    /// A pedestrian walking a line through a robot that never moves.
    fn walker_towards_robot() -> (Pedestrian, Disc) {
        let mut ped = line_walker(Vec2::new(0.0, 0.0), Vec2::new(4.0, 0.0), 1.0, 0.25);
        ped.yield_gap = 0.0;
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
        let grid = open_floor();
        let blocked: Vec<bool> = (0..12)
            .map(|_| ped.step(0.25, &robot, &[], &grid))
            .collect();
        let first = blocked
            .iter()
            .position(|&b| b)
            .expect("walks into the robot");
        let run = blocked[first..].iter().take_while(|&&b| b).count();
        assert_eq!(run, PATIENCE, "{blocked:?}");
        assert!(!ped.forward, "turned back");
        assert!(!ped.step(0.25, &robot, &[], &grid));
        assert!(
            ped.disc.gap(&robot) > 0.5,
            "walked away: {:?}",
            ped.disc.pos
        );
    }

    #[test]
    fn a_yielding_pedestrian_keeps_its_gap_and_turns_back() {
        let (mut ped, robot) = walker_towards_robot();
        ped.yield_gap = 0.1;
        let grid = open_floor();
        let gaps: Vec<f32> = (0..11)
            .map(|_| {
                assert!(
                    !ped.step(0.25, &robot, &[], &grid),
                    "never touches the robot"
                );
                ped.disc.gap(&robot)
            })
            .collect();
        let closest = gaps.iter().copied().fold(f32::INFINITY, f32::min);
        assert!(closest >= 0.1 - 1e-5, "kept its gap: {gaps:?}");
        assert!(closest < 0.1 + 0.25, "came up to its gap: {gaps:?}");
        let waited = gaps.iter().filter(|&&g| g == closest).count();
        assert_eq!(waited, PATIENCE + 1, "waited, then walked away: {gaps:?}");
        assert!(gaps[10] > closest + 0.2, "walked away: {gaps:?}");
    }

    #[test]
    fn a_yielding_pedestrian_whose_step_would_touch_the_robot_waits() {
        // Steps of 0.25 m towards the robot from wherever the walk starts: some start puts
        // the pedestrian less than a step but more than its gap away (world version 1 let it
        // step into the robot from there).
        let grid = open_floor();
        for start in [0.0, 0.05, 0.12, 0.2] {
            let (_, robot) = walker_towards_robot();
            let mut ped = line_walker(Vec2::new(start, 0.0), Vec2::new(4.0, 0.0), 1.0, 0.25);
            ped.yield_gap = 0.1;
            for _ in 0..12 {
                assert!(!ped.step(0.25, &robot, &[], &grid), "from {start}: touched");
                assert!(ped.disc.gap(&robot) >= 0.1 - 1e-5, "from {start}");
            }
        }
    }

    /// Every leg of every route planned at spawn, as before routes were planned lazily.
    fn planned_in_full(peds: &[Pedestrian], grid: &NavGrid) -> Vec<Pedestrian> {
        let mut full = peds.to_vec();
        for p in &mut full {
            p.route.plan_all(grid);
        }
        full
    }

    /// Patrol loops by A* legs between their points, simplified as one sequence.
    fn reference_loop(points: &[Vec2], grid: &NavGrid) -> Vec<Vec2> {
        let mut raw = vec![points[0]];
        for k in 0..points.len() {
            let leg = grid
                .path(points[k], points[(k + 1) % points.len()])
                .unwrap();
            raw.extend(leg.into_iter().skip(1));
        }
        raw.into_iter().fold(Vec::new(), |mut out, p| {
            push_simplified(&mut out, p);
            out
        })
    }

    #[test]
    fn lazily_planned_routes_walk_as_fully_planned_ones() {
        use rand::SeedableRng;
        let params = super::super::config::ObstacleConfig::preset(
            super::super::config::ObstaclePreset::Dense,
        )
        .resolve();
        let (mut wraps, mut back_past_start, mut turns, mut saved) = (0, 0, 0, 0);
        for seed in 0..6 {
            let scene =
                crate::nav::scene::Scene::generate(crate::nav::scene::Family::Apartment, seed);
            let grid = NavGrid::new(&scene, params.radius + 0.071, PEDESTRIAN_HEIGHT, 0.1);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let free: Vec<u32> = grid.free_cells().collect();
            let robot = Disc {
                pos: grid.center(free[free.len() / 2]),
                radius: 0.18,
                height: 0.88,
            };
            let mut lazy = spawn(&params, &grid, &robot, 0.5, &[], &mut rng).unwrap();
            let mut full = planned_in_full(&lazy, &grid);
            // Planned in full, a loop is the simplified sequence of all its legs.
            for _ in 0..10 {
                let n = rand::Rng::random_range(&mut rng, 2..=4);
                let points: Vec<Vec2> = (0..n)
                    .map(|_| random_free(&grid, &free, &mut rng))
                    .collect();
                if points.iter().all(|&p| grid.connected(points[0], p)) {
                    let mut route = Route::patrol(&points);
                    route.plan_all(&grid);
                    assert_eq!(route.points, reference_loop(&points, &grid));
                }
            }
            for t in 0..400 {
                for i in 0..lazy.len() {
                    let others = |peds: &[Pedestrian]| -> Vec<Disc> {
                        peds.iter()
                            .enumerate()
                            .filter(|(j, _)| *j != i)
                            .map(|(_, p)| p.disc)
                            .collect()
                    };
                    let (ol, of) = (others(&lazy), others(&full));
                    let (before, forward) = (lazy[i].next, lazy[i].forward);
                    let a = lazy[i].step(0.25, &robot, &ol, &grid);
                    let b = full[i].step(0.25, &robot, &of, &grid);
                    assert_eq!(a, b, "seed {seed} step {t} pedestrian {i}");
                    assert_eq!(
                        lazy[i].disc.pos, full[i].disc.pos,
                        "seed {seed} step {t} ped {i}"
                    );
                    assert_eq!(lazy[i].next, full[i].next);
                    if lazy[i].route.looped {
                        turns += (forward != lazy[i].forward) as usize;
                        wraps += (forward && lazy[i].forward && lazy[i].next < before) as usize;
                        back_past_start +=
                            (!lazy[i].forward && before == 0 && lazy[i].next > 0) as usize;
                    }
                }
                if t == 25 {
                    let planned = |peds: &[Pedestrian]| -> usize {
                        peds.iter().map(|p| p.route.points.len()).sum()
                    };
                    saved += planned(&full) - planned(&lazy);
                }
            }
            for (l, f) in lazy.iter().zip(&full) {
                assert_eq!(
                    l.route.points[..l.route.points.len() - 1],
                    f.route.points[..l.route.points.len() - 1]
                );
            }
        }
        assert!(
            wraps > 0 && back_past_start > 0 && turns > 0,
            "{wraps} wraps, {back_past_start} back past the start, {turns} turns"
        );
        assert!(
            saved > 0,
            "lazy planning leaves legs unplanned after 25 steps"
        );
    }
}
