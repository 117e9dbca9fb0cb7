//! Per-step labels: contact, distance to moving obstacles, reachability around the robot, the
//! eq. 4 risk label over whole sequences, and eq. 4's risk per target point (walking to it).

use super::geom::{from_heading, wrap_angle, Vec2};
use super::physics::Disc;
use super::planner::{reachable_many, reachable_within, NavGrid};

/// Surface distance from the robot to the nearest moving obstacle, capped at `cap`.
pub fn d_obs(robot: &Disc, obstacles: &[Disc], cap: f32) -> f32 {
    obstacles
        .iter()
        .map(|o| robot.gap(o))
        .fold(cap, f32::min)
        .max(0.0)
}

/// The 8 reach targets: `dist` metres from the robot at 0°, 45°, … counter-clockwise from its
/// heading.
pub fn reach_targets(pos: Vec2, heading: f32, dist: f32) -> [Vec2; 8] {
    std::array::from_fn(|k| {
        pos + from_heading(heading + k as f32 * std::f32::consts::FRAC_PI_4) * dist
    })
}

/// `out[k]` = 1 when target `k` is reachable within `budget` metres of grid path.
pub fn reach(
    grid: &NavGrid,
    pos: Vec2,
    heading: f32,
    dist: f32,
    budget: f32,
    with_obstacles: bool,
    out: &mut [f32],
) {
    reachable_many(
        grid,
        pos,
        &reach_targets(pos, heading, dist),
        budget,
        with_obstacles,
        out,
    );
}

/// [`reach`] at several distances with one search: `out` holds 8 labels per distance, in
/// order; each target's budget is its distance plus `detour` metres.
pub fn reach_rings(
    grid: &NavGrid,
    pos: Vec2,
    heading: f32,
    dists: &[f32],
    detour: f32,
    with_obstacles: bool,
    out: &mut [f32],
) {
    let budgets = dists.iter().flat_map(|&d| [d + detour; 8]);
    let targets: Vec<(Vec2, f32)> = ring_targets(pos, heading, dists)
        .into_iter()
        .zip(budgets)
        .collect();
    reachable_within(grid, pos, &targets, with_obstacles, out);
}

/// The targets of `rings`: for each distance in order, the 8 [`reach_targets`] at it.
pub fn ring_targets(pos: Vec2, heading: f32, rings: &[f32]) -> Vec<Vec2> {
    rings
        .iter()
        .flat_map(|&d| reach_targets(pos, heading, d))
        .collect()
}

/// How the robot moves per control step: `forward` m, or a turn of `turn` radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gait {
    pub forward: f32,
    pub turn: f32,
}

/// The robot walking straight to `target`: it turns in place first (the turns the bearing
/// needs, rounded), then steps forward until it arrives or static geometry (`grid`, inflated by
/// the robot) is in the way. `out[k]` is where it stands after step k + 1.
pub fn straight_walk(
    grid: &NavGrid,
    pos: Vec2,
    heading: f32,
    target: Vec2,
    gait: Gait,
    steps: usize,
) -> Vec<Vec2> {
    let to = target - pos;
    let bearing = wrap_angle(to.y.atan2(to.x) - heading);
    let turns = (bearing.abs() / gait.turn).round() as usize;
    let (dir, dist) = (to.normalize_or_zero(), to.length());
    let free = |p: Vec2| grid.cell(p).is_some_and(|c| grid.is_free(c, false));
    let mut at = pos;
    (0..steps)
        .map(|k| {
            if k >= turns {
                let next = pos + dir * (gait.forward * (k + 1 - turns) as f32).min(dist);
                if free(next) || !free(at) {
                    at = next;
                }
            }
            at
        })
        .collect()
}

/// The distance from `p` to the segment `a`–`b`.
fn segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let t = if ab.length_squared() > 0.0 {
        ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.distance(a + ab * t)
}

/// Eq. 4's danger on a walk: true when a step of `walk` (the robot's positions after each
/// step, from `start`) brings a pedestrian within `tau_d` of the robot's surface. Within a step
/// the env moves the robot first, then the pedestrians, so both moves are swept: the robot's
/// against the pedestrians where they stood, then each pedestrian's (`now`, then `future[k]`,
/// as [`super::obstacles::future_positions`] gives them) against the robot where it arrived.
pub fn walk_is_risky(
    start: Vec2,
    walk: &[Vec2],
    robot_radius: f32,
    now: &[Disc],
    future: &[Vec<Vec2>],
    tau_d: f32,
) -> bool {
    let mut from = start;
    let mut peds: Vec<Vec2> = now.iter().map(|d| d.pos).collect();
    for (&to, next) in walk.iter().zip(future) {
        for ((p, &q), d) in peds.iter_mut().zip(next).zip(now) {
            let near = tau_d + robot_radius + d.radius;
            if segment_distance(*p, from, to) < near || segment_distance(to, *p, q) < near {
                return true;
            }
            *p = q;
        }
        from = to;
    }
    false
}

/// Eq. 4 risk labels. Arrays are per time step `t` of a stream of episodes laid end to end:
/// `contact[t]` and `d_obs[t]` are the labels of the observation at `t`; `episode_start[t]` is
/// true where a new episode begins.
///
/// `y_t = 1` iff some `j` in `t+1 ..= t+K` (within the arrays, and without crossing into the
/// next episode, i.e. no `episode_start[i]` for `t < i <= j`) has `contact[j]` or
/// `d_obs[j] < tau_d`. Step `t` itself is not in its window.
pub fn risk_labels(
    contact: &[bool],
    d_obs: &[f32],
    episode_start: &[bool],
    k: usize,
    tau_d: f32,
) -> Vec<f32> {
    let n = contact.len();
    assert!(
        d_obs.len() == n && episode_start.len() == n,
        "label arrays must have one length"
    );
    let risky: Vec<bool> = (0..n).map(|j| contact[j] || d_obs[j] < tau_d).collect();
    // Scan backwards: `next_risk` is the nearest risky step after t in t's episode.
    let mut y = vec![0.0; n];
    let mut next_risk: Option<usize> = None;
    for t in (0..n).rev() {
        if t + 1 < n {
            if episode_start[t + 1] {
                next_risk = None;
            } else if risky[t + 1] {
                next_risk = Some(t + 1);
            }
        }
        if next_risk.is_some_and(|j| j - t <= k) {
            y[t] = 1.0;
        }
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::nav::obstacles::{future_positions, line_walker};
    use crate::nav::scene::Scene;

    const GAIT: Gait = Gait {
        forward: 0.25,
        turn: 10.0 * std::f32::consts::PI / 180.0,
    };

    /// An empty 8 × 4 m room, its grid inflated by the robot (0.18 m) or a pedestrian.
    fn room(inflate: f32) -> NavGrid {
        NavGrid::new(&Scene::single_room("office", 8.0, 4.0), inflate, 1.7, 0.1)
    }

    /// The risk of walking from (2, 2), heading +x, to `target` for K = 5 steps with one
    /// pedestrian walking `from` → `to` at 1 m/s.
    fn risk_with(target: Vec2, from: Vec2, to: Vec2) -> bool {
        let (grid, ped_grid) = (room(0.18), room(0.3));
        let start = Vec2::new(2.0, 2.0);
        let mut peds = vec![line_walker(from, to, 1.0, 0.25)];
        let now: Vec<Disc> = peds.iter().map(|p| p.disc).collect();
        let future = future_positions(&mut peds, 5, 0.25, &ped_grid);
        let walk = straight_walk(&grid, start, 0.0, target, GAIT, 5);
        walk_is_risky(start, &walk, 0.18, &now, &future, 0.3)
    }

    #[test]
    fn a_pedestrian_crossing_the_path_within_k_steps_is_a_risk() {
        // Walking ahead to (3, 2), the robot is at x = 2.75 after step 3; the pedestrian
        // crosses y = 2 at x = 2.75 after step 4.
        let ahead = Vec2::new(3.0, 2.0);
        let (from, to) = (Vec2::new(2.75, 1.0), Vec2::new(2.75, 3.5));
        assert!(risk_with(ahead, from, to));
        // The same pedestrian is no risk for a walk to the left, away from its crossing.
        assert!(!risk_with(Vec2::new(1.5, 3.0), from, to));
    }

    #[test]
    fn a_pedestrian_walking_away_is_no_risk() {
        let ahead = Vec2::new(3.0, 2.0);
        assert!(!risk_with(ahead, Vec2::new(3.5, 2.5), Vec2::new(3.5, 3.8)));
        // Nor one crossing the line beyond the target, where the robot stops: it passes
        // x = 4 at y = 2 after step 4, 0.57 m from the robot's surface.
        let (from, to) = (Vec2::new(4.0, 1.0), Vec2::new(4.0, 3.5));
        assert!(!risk_with(ahead, from, to));
        // Walking on past the target, the robot would meet it.
        assert!(risk_with(
            Vec2::new(5.0, 2.0),
            Vec2::new(3.5, 1.0),
            Vec2::new(3.5, 3.5)
        ));
    }

    #[test]
    fn a_straight_walk_turns_first_and_stops_at_walls() {
        let grid = room(0.18);
        let start = Vec2::new(2.0, 2.0);
        // 90° to the left takes 9 turns of 10°, then steps towards y = 4 (the wall at 3.82).
        let walk = straight_walk(&grid, start, 0.0, Vec2::new(2.0, 5.0), GAIT, 16);
        assert!(walk[..9].iter().all(|&p| p == start), "{walk:?}");
        assert_eq!(walk[9], Vec2::new(2.0, 2.25));
        let last = walk[15];
        assert!(
            last.y > 3.3 && last.y < 3.82,
            "stopped before the wall: {walk:?}"
        );
        // Arrives and stays.
        let walk = straight_walk(&grid, start, 0.0, Vec2::new(2.6, 2.0), GAIT, 5);
        assert_eq!(walk[2..], [Vec2::new(2.6, 2.0); 3]);
    }

    #[test]
    fn risk_window_is_t_plus_1_to_t_plus_k() {
        let c = [false, false, false, true, false, false];
        let d = [9.0; 6];
        let s = [true, false, false, false, false, false];
        assert_eq!(
            risk_labels(&c, &d, &s, 2, 0.3),
            vec![0.0, 1.0, 1.0, 0.0, 0.0, 0.0]
        );
        assert_eq!(
            risk_labels(&c, &d, &s, 1, 0.3),
            vec![0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
        );
    }

    #[test]
    fn risk_uses_distance_and_stops_at_episode_boundaries() {
        let c = [false; 6];
        let d = [9.0, 9.0, 9.0, 0.1, 9.0, 0.2];
        // A new episode starts at 3: steps 0..=2 do not see the close call at 3.
        let s = [true, false, false, true, false, false];
        assert_eq!(
            risk_labels(&c, &d, &s, 3, 0.3),
            vec![0.0, 0.0, 0.0, 1.0, 1.0, 0.0]
        );
        // d_obs equal to tau_d is not risky (strict <).
        assert_eq!(
            risk_labels(&[false, false], &[1.0, 0.3], &[true, false], 1, 0.3),
            vec![0.0, 0.0]
        );
    }
}
