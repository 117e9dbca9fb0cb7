//! The hierarchical consistency loss L_cons.
//!
//! L_cons = mean over steps with a sub-goal of −log π_low(a* | s), where a* is the action that
//! turns toward the sub-goal or moves to it: forward (1) when its bearing is within ±22.5°,
//! else left (2) for a positive (counter-clockwise) bearing, right (3) for a negative one. Steps
//! without a sub-goal, or already within the reached radius, are masked. It ties the low level
//! to the high level's choice: without it the low-level head only sees the sub-goal as an input
//! and may ignore it, so the high-level head's credit assignment would be meaningless; it is a
//! cross-entropy (not a KL to a soft target) so it only sharpens the direction already implied.

use burn::prelude::*;
use burn::tensor::activation::log_softmax;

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

/// L_cons for low-level `logits` [rows, 4]; `bearing` of the sub-goal and `valid` (has a
/// sub-goal farther than the reached radius) per row.
pub fn consistency_loss(logits: Tensor<2>, bearing: &[f32], valid: &[bool]) -> Tensor<1> {
    let device = logits.device();
    let target: Vec<usize> = bearing.iter().map(|&b| toward(b)).collect();
    let idx = int_tensor(&target, &device).unsqueeze_dim::<2>(1);
    let nll = log_softmax(logits, 1)
        .gather(1, idx)
        .squeeze_dim::<1>(1)
        .neg();
    masked_mean(nll, crate::tensor::mask_tensor(valid, &device))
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
}
