//! The hierarchical consistency loss L_cons.
//!
//! L_cons = mean over steps with an intermediate sub-goal of −log π_low(a* | s), where a* is the
//! action that turns toward the sub-goal or moves to it: forward (1) when its bearing is within
//! ±22.5°, else left (2) for a positive (counter-clockwise) bearing, right (3) for a negative one.
//! It ties the low level to the high level's choice: without it the low-level head only sees the
//! sub-goal as an input and may ignore it, so the high-level head's credit assignment would be
//! meaningless; it is a cross-entropy (not a KL to a soft target) so it only sharpens the
//! direction already implied.
//!
//! Masked out are steps whose sub-goal
//! - is the goal itself: there the levels cannot disagree, the reward already scores the low
//!   level against that target, and a straight line is a wrong prior in rooms with walls
//!   (measured: with it, the high level chose the goal on 97 % of test steps and the low level
//!   followed the straight-line action, CE ≈ 0.3, stopping where walls blocked it);
//! - lies within the reached radius;
//! - lies in a direction the simulator's `reach` label marks as not reachable: a straight line
//!   to a sub-goal behind a wall is no behaviour to copy.

use burn::prelude::*;
use burn::tensor::activation::log_softmax;

use super::directions::{self, NUM_DIRECTIONS};
use super::losses::masked_mean;
use crate::tensor::int_tensor;

pub const FORWARD: usize = 1;
pub const LEFT: usize = 2;
pub const RIGHT: usize = 3;

/// Half-width of the "straight ahead" cone (radians).
const AHEAD: f32 = std::f32::consts::PI / 8.0;

/// The action pointing toward a sub-goal at robot-frame `bearing`.
pub fn toward(bearing: f32) -> usize {
    if bearing.abs() <= AHEAD {
        FORWARD
    } else if bearing > 0.0 {
        LEFT
    } else {
        RIGHT
    }
}

/// L_cons for low-level `logits` [rows, 4]; per row the sub-goal as (distance, cos, sin of its
/// bearing), whether it is the goal node, and the env's 8-direction `reach` label.
pub fn consistency_loss(
    logits: Tensor<2>,
    subgoal: &[f32],
    is_goal: &[bool],
    reach: &[f32],
    reach_radius: f32,
) -> Tensor<1> {
    let device = logits.device();
    let bearing: Vec<f32> = subgoal.chunks(3).map(|s| s[2].atan2(s[1])).collect();
    let target: Vec<usize> = bearing.iter().map(|&b| toward(b)).collect();
    let valid = constrained(subgoal, &bearing, is_goal, reach, reach_radius);
    let idx = int_tensor(&target, &device).unsqueeze_dim::<2>(1);
    let nll = log_softmax(logits, 1)
        .gather(1, idx)
        .squeeze_dim::<1>(1)
        .neg();
    masked_mean(nll, crate::tensor::mask_tensor(&valid, &device))
}

/// The rows L_cons constrains: an intermediate sub-goal farther than `reach_radius` whose
/// nearest direction is reachable.
fn constrained(
    subgoal: &[f32],
    bearing: &[f32],
    is_goal: &[bool],
    reach: &[f32],
    reach_radius: f32,
) -> Vec<bool> {
    subgoal
        .chunks(3)
        .zip(bearing)
        .zip(is_goal)
        .zip(reach.chunks(NUM_DIRECTIONS))
        .map(|(((s, &b), &goal), r)| {
            !goal && s[0] > reach_radius && r[directions::nearest(b)] > 0.5
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn target_actions() {
        assert_eq!(toward(0.1), FORWARD);
        assert_eq!(toward(1.0), LEFT);
        assert_eq!(toward(-1.0), RIGHT);
    }

    #[test]
    fn masks_the_goal_reached_and_unreachable_sub_goals() {
        let sub = |d: f32, b: f32| [d, b.cos(), b.sin()];
        // Ahead and reachable; ahead but blocked; reached; to the left (direction 2), reachable;
        // the goal node, ahead and reachable.
        let subgoal: Vec<f32> = [
            sub(3.0, 0.0),
            sub(3.0, 0.1),
            sub(0.2, 0.0),
            sub(2.0, 1.6),
            sub(3.0, 0.0),
        ]
        .concat();
        let is_goal = [false, false, false, false, true];
        let mut reach = vec![1.0; 5 * NUM_DIRECTIONS];
        reach[NUM_DIRECTIONS] = 0.0;
        reach[3 * NUM_DIRECTIONS] = 0.0;
        let bearing = [0.0, 0.1, 0.0, 1.6, 0.0];
        assert_eq!(
            constrained(&subgoal, &bearing, &is_goal, &reach, 0.5),
            [true, false, false, true, false]
        );

        // Only the constrained rows count: their targets are FORWARD and LEFT.
        let d = Device::flex();
        let logits = Tensor::<2>::from_floats([[0.0, 2.0, 0.0, 0.0]; 5], &d);
        let got =
            crate::tensor::to_vec(consistency_loss(logits, &subgoal, &is_goal, &reach, 0.5))[0];
        let lse = (3.0f32 + 2.0f32.exp()).ln();
        let want = ((lse - 2.0) + lse) / 2.0;
        assert!((got - want).abs() < 1e-5, "{got} vs {want}");
    }
}
