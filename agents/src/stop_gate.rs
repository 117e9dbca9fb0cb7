//! The STOP gate: a navigation policy's STOP masked in the rows whose goal sensor reads beyond
//! the env's success distance. A STOP there cannot succeed (the geodesic distance the env
//! checks is at least the straight one the sensor gives); the map agents stop by the same rule.
//! An agent config turns it on with `stop_gate: true` and takes the distance from the env's
//! config (`AgentConfig::adopt_env`).

use burn::prelude::*;
use hwmrl_envs::ObsBatch;

use crate::distribution::mask_action;

/// The navigation world's STOP action.
pub const STOP: usize = 0;

/// `logits` `[rows, actions]` with STOP masked in the rows whose goal distance is beyond
/// `radius`.
pub fn gate_stop(logits: Tensor<2>, goal_dist: &[f32], radius: f32) -> Tensor<2> {
    mask_action(logits, STOP, |row| goal_dist[row] > radius)
}

/// The goal sensor's distance per row: the first of each row's values of field `goal`
/// (habitat's PointGoal: distance, cos and sin of the bearing).
pub fn goal_distances(obs: &ObsBatch, goal: usize) -> Vec<f32> {
    let values = obs.fields[goal].to_f32();
    let per_row = values.len() / obs.batch.max(1);
    values.into_iter().step_by(per_row.max(1)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::distribution::{choose, MASKED};
    use crate::tensor::{tensor2, to_vec};

    #[test]
    fn masks_stop_only_beyond_the_radius() {
        let device = Device::flex();
        let logits = tensor2(vec![3.0, 0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0], 2, 4, &device);
        let out = to_vec(gate_stop(logits, &[0.3, 0.5], 0.36));
        assert_eq!(out[..4], [3.0, 0.0, 0.0, 0.0]);
        assert_eq!(out[4], 3.0 + MASKED);
        assert_eq!(out[5..], [0.0, 0.0, 0.0]);
        let (action, _) = choose(&out, 4, None);
        assert_eq!(action, [STOP, 1]);
    }
}
