//! ANS's global policy, for PointNav: every `global_every` steps (and when its last choice is
//! reached) it picks a long-term goal on the map. The choices are the goal itself and
//! `long_term_distance` away in 8 directions turned from the goal's (so the choice set is
//! biased to the goal direction, and the untrained policy picks the goal itself with
//! probability `goal_prior`). Its input is the map around the robot in coarse cells, turned to
//! the goal's direction, and the goal's distance.

use burn::nn::Linear;
use burn::prelude::*;
use hwmrl_envs::nav::geom::{from_heading, Vec2};

use crate::activation::Nonlinearity;
use crate::dense::dense_layer;
use crate::init::{linear, HIDDEN_GAIN, POLICY_GAIN, VALUE_GAIN};
use crate::mapping::MapGrid;
use crate::prior::ActionPrior;

/// The goal itself and 8 directions.
pub const CHOICES: usize = 9;
/// The goal's distance is fed divided by this (m).
const DISTANCE_SCALE: f32 = 10.0;

/// The long-term goal of choice `k` for a robot at `pos` with the goal at `goal`.
pub fn long_term_goal(k: usize, pos: Vec2, goal: Vec2, distance: f32) -> Vec2 {
    if k == 0 {
        return goal;
    }
    let d = goal - pos;
    let a = d.y.atan2(d.x) + (k - 1) as f32 * std::f32::consts::FRAC_PI_4;
    pos + from_heading(a) * distance
}

/// The input's length for `cells`² coarse cells.
pub fn input_len(cells: usize) -> usize {
    2 * cells * cells + 1
}

/// The global policy's input: per coarse cell (`cells`² of `coarse` m, centred on `pos`, rows
/// along the goal's direction) the share of its map cells seen occupied, then the share seen
/// at all, then the goal's distance ÷ 10 m.
pub fn summary(map: &MapGrid, pos: Vec2, goal: Vec2, cells: usize, coarse: f32) -> Vec<f32> {
    let d = goal - pos;
    let ahead = if d.length() > 1e-6 {
        d / d.length()
    } else {
        Vec2::X
    };
    let left = Vec2::new(-ahead.y, ahead.x);
    let k = ((coarse / map.cell).round() as usize).max(1);
    let fine = coarse / k as f32;
    let n = cells * cells;
    let mut out = vec![0.0; input_len(cells)];
    let half = cells as f32 * coarse / 2.0;
    for r in 0..cells {
        for c in 0..cells {
            let (mut occupied, mut seen) = (0usize, 0usize);
            for i in 0..k {
                for j in 0..k {
                    let a = r as f32 * coarse + (i as f32 + 0.5) * fine - half;
                    let l = half - c as f32 * coarse - (j as f32 + 0.5) * fine;
                    if let Some(cell) = map.cell_of(pos + ahead * a + left * l) {
                        occupied += map.is_occupied(cell) as usize;
                        seen += map.is_explored(cell) as usize;
                    }
                }
            }
            let share = 1.0 / (k * k) as f32;
            out[r * cells + c] = occupied as f32 * share;
            out[n + r * cells + c] = seen as f32 * share;
        }
    }
    out[2 * n] = d.length() / DISTANCE_SCALE;
    out
}

#[derive(Module, Debug)]
pub struct GlobalPolicy {
    hidden: Linear,
    policy: Linear,
    value: Linear,
}

impl GlobalPolicy {
    pub fn new(cells: usize, hidden: usize, goal_prior: f32, device: &Device) -> Self {
        let rest = (1.0 - goal_prior) / (CHOICES - 1) as f32;
        let mut prior = vec![rest; CHOICES];
        prior[0] = goal_prior;
        Self {
            hidden: linear(input_len(cells), hidden, HIDDEN_GAIN, device),
            policy: ActionPrior(prior).apply(linear(hidden, CHOICES, POLICY_GAIN, device)),
            value: linear(hidden, 1, VALUE_GAIN, device),
        }
    }

    /// Logits `[rows, CHOICES]` and values `[rows]` of inputs `[rows, input_len]`.
    pub fn forward(&self, x: Tensor<2>) -> (Tensor<2>, Tensor<1>) {
        let z = dense_layer(&self.hidden, x, Nonlinearity::Tanh);
        (
            dense_layer(&self.policy, z.clone(), Nonlinearity::Identity),
            dense_layer(&self.value, z, Nonlinearity::Identity).squeeze_dim::<1>(1),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_choices_are_the_goal_and_eight_directions_turned_from_its() {
        let (pos, goal) = (Vec2::new(1.0, 1.0), Vec2::new(1.0, 5.0));
        assert_eq!(long_term_goal(0, pos, goal, 2.0), goal);
        let ahead = long_term_goal(1, pos, goal, 2.0);
        assert!(ahead.distance(Vec2::new(1.0, 3.0)) < 1e-5);
        // Choice 3 is 90° counter-clockwise of the goal direction (+y): −x.
        assert!(long_term_goal(3, pos, goal, 2.0).distance(Vec2::new(-1.0, 1.0)) < 1e-5);
    }

    #[test]
    fn the_summary_sees_the_map_in_the_goals_frame() {
        // A 4 m map of 0.1 m cells, a wall seen 0.75 m to the goal's side (+y) of the robot.
        let mut map = MapGrid::new(Vec2::ZERO, 2.0, 0.1, 0.2, 0.3);
        for x in -20..20 {
            let c = map.cell_of(Vec2::new(x as f32 * 0.1 + 0.05, 0.75)).unwrap();
            map.see_surface(c, 0);
        }
        map.end_frame();
        let s = summary(&map, Vec2::ZERO, Vec2::new(0.0, 3.0), 4, 0.5);
        // Rows run along +y from −1 m: the wall at y = 0.75 falls in the last row.
        let occupied = |r: usize| (0..4).map(|c| s[r * 4 + c]).sum::<f32>();
        assert!(occupied(3) > 0.3, "{s:?}");
        assert_eq!(occupied(0) + occupied(1) + occupied(2), 0.0);
        assert!((s[32] - 0.3).abs() < 1e-6, "distance 3 m ÷ 10");
        let prior = GlobalPolicy::new(4, 8, 0.6, &Device::flex());
        let (logits, _) = prior.forward(Tensor::zeros([1, input_len(4)], &Device::flex()));
        let p = crate::distribution::probs(logits);
        let p0 = crate::tensor::to_vec(p)[0];
        assert!(
            (p0 - 0.6).abs() < 0.02,
            "the untrained policy picks the goal: {p0}"
        );
    }
}
