//! Non-image sensors: pose, PointGoal GPS+compass, proximity alert, and obstacle tracks that
//! arrive at a lower rate than control and are aligned to the current step.

use std::collections::VecDeque;

use rand::Rng;

use super::geom::{to_local, wrap_angle, Vec2};

/// Pose relative to the episode start: (x, y) in the start frame, heading difference.
pub fn pose(start: Vec2, start_heading: f32, pos: Vec2, heading: f32) -> [f32; 3] {
    let p = to_local(pos - start, start_heading);
    [p.x, p.y, wrap_angle(heading - start_heading)]
}

/// Habitat PointGoal with GPS+compass: (distance, cos bearing, sin bearing) in the robot frame.
pub fn goal(pos: Vec2, heading: f32, goal: Vec2) -> [f32; 3] {
    let rel = goal - pos;
    let bearing = wrap_angle(rel.y.atan2(rel.x) - heading);
    [rel.length(), bearing.cos(), bearing.sin()]
}

/// One published sample of every obstacle: world position and velocity.
#[derive(Clone, Debug)]
struct Sample {
    stamp: usize,
    obstacles: Vec<(Vec2, Vec2)>,
}

/// Values of an empty `obstacles` row: zeros with age −1 (valid rows have age >= 0).
pub const EMPTY_ROW: [f32; 5] = [0.0, 0.0, 0.0, 0.0, -1.0];

/// Obstacle tracker: samples captured every `every` steps (with a random phase), arriving
/// `latency` steps later, each lost with probability `drop`.
pub struct Tracker {
    every: usize,
    latency: usize,
    drop: f32,
    phase: usize,
    buf: VecDeque<Sample>,
}

impl Tracker {
    pub fn new(every: usize, latency: usize, drop: f32) -> Self {
        Self {
            every,
            latency,
            drop,
            phase: 0,
            buf: VecDeque::new(),
        }
    }

    /// A random phase. `random_range` rather than an integer `Uniform`, which would shift the
    /// stream (`tests/rand_distr_streams.rs`).
    pub fn reset(&mut self, rng: &mut impl Rng) {
        self.phase = rng.random_range(0..self.every);
        self.buf.clear();
    }

    /// Capture at step `t` if the sensor fires then. Step 0 always captures, so an episode
    /// starts with tracks.
    pub fn capture(
        &mut self,
        t: usize,
        obstacles: impl Iterator<Item = (Vec2, Vec2)>,
        rng: &mut impl Rng,
    ) {
        let fires = t == 0 || (t + self.phase).is_multiple_of(self.every);
        // One f32 draw against `drop`: a `Bernoulli` would draw a u64 (two ChaCha words) and
        // shift the stream of every run with drops.
        if !fires || (t > 0 && self.drop > 0.0 && rng.random::<f32>() < self.drop) {
            return;
        }
        self.buf.push_back(Sample {
            stamp: t,
            obstacles: obstacles.collect(),
        });
        // Keep what alignment can still pick: everything not yet arrived plus the latest arrived.
        while self.buf.len() > self.latency / self.every + 3 {
            self.buf.pop_front();
        }
    }

    /// The arrived sample whose stamp is nearest to step `t`.
    fn aligned(&self, t: usize) -> Option<&Sample> {
        self.buf
            .iter()
            .filter(|s| s.stamp + self.latency <= t)
            .min_by_key(|s| t.abs_diff(s.stamp))
    }

    /// Write the `k` nearest tracked obstacles within `range` as rows (x, y, vx, vy, age) in
    /// the robot frame: position relative to the robot, velocity relative to the robot's, age in
    /// seconds. Missing rows are [`EMPTY_ROW`].
    #[allow(clippy::too_many_arguments)]
    pub fn write(
        &self,
        t: usize,
        dt: f32,
        pos: Vec2,
        heading: f32,
        robot_vel: Vec2,
        range: f32,
        out: &mut [f32],
    ) {
        for row in out.chunks_exact_mut(5) {
            row.copy_from_slice(&EMPTY_ROW);
        }
        let Some(s) = self.aligned(t) else { return };
        let mut near: Vec<(f32, Vec2, Vec2)> = s
            .obstacles
            .iter()
            .map(|&(p, v)| (p.distance(pos), p, v))
            .filter(|(d, _, _)| *d <= range)
            .collect();
        near.sort_by(|a, b| a.0.total_cmp(&b.0));
        let age = (t - s.stamp) as f32 * dt;
        for (row, (_, p, v)) in out.chunks_exact_mut(5).zip(near) {
            let rp = to_local(p - pos, heading);
            let rv = to_local(v - robot_vel, heading);
            row.copy_from_slice(&[rp.x, rp.y, rv.x, rv.y, age]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn goal_in_robot_frame() {
        let g = goal(Vec2::ZERO, std::f32::consts::FRAC_PI_2, Vec2::new(0.0, 2.0));
        assert!((g[0] - 2.0).abs() < 1e-6 && (g[1] - 1.0).abs() < 1e-6 && g[2].abs() < 1e-6);
        let g = goal(Vec2::ZERO, 0.0, Vec2::new(0.0, 1.0));
        assert!(
            g[1].abs() < 1e-6 && (g[2] - 1.0).abs() < 1e-6,
            "goal on the left has sin bearing +1"
        );
    }

    #[test]
    fn tracks_are_aligned_and_aged() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let mut tr = Tracker::new(3, 0, 0.0);
        tr.phase = 0;
        let mut out = [0.0; 10];
        for t in 0..5 {
            tr.capture(
                t,
                [(Vec2::new(t as f32, 0.0), Vec2::X)].into_iter(),
                &mut rng,
            );
        }
        // Samples at t = 0 and 3; at t = 4 the nearest is 3, one step old.
        tr.write(4, 0.25, Vec2::ZERO, 0.0, Vec2::ZERO, 10.0, &mut out);
        assert_eq!(&out[..5], &[3.0, 0.0, 1.0, 0.0, 0.25]);
        assert_eq!(&out[5..], &EMPTY_ROW);
        // With latency 2 the sample of t = 3 has not arrived at t = 4.
        let mut tr = Tracker::new(3, 2, 0.0);
        for t in 0..5 {
            tr.capture(
                t,
                [(Vec2::new(t as f32, 0.0), Vec2::X)].into_iter(),
                &mut rng,
            );
        }
        tr.write(4, 0.25, Vec2::ZERO, 0.0, Vec2::ZERO, 10.0, &mut out);
        assert_eq!(out[4], 4.0 * 0.25);
    }
}
