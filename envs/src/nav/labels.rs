//! Per-step labels: contact, distance to moving obstacles, reachability around the robot, and
//! the eq. 4 risk label over whole sequences.

use super::geom::{from_heading, Vec2};
use super::physics::Disc;
use super::planner::{reachable_many, NavGrid};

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
