//! Generalised advantage estimation, as Stable-Baselines3's
//! `RolloutBuffer.compute_returns_and_advantage`.

/// Arrays are step-major: index `t * envs + e`.
/// `episode_start[t]`: step t begins a new episode, so nothing flows back into step t − 1.
/// `last_values` / `last_dones`: the value and episode start of the step after the buffer.
/// Truncated episodes are bootstrapped by the caller (reward += γ·V(final observation)).
/// Returns (advantages, returns = advantages + values).
pub fn gae(
    rewards: &[f32],
    values: &[f32],
    episode_start: &[bool],
    last_values: &[f32],
    last_dones: &[bool],
    gamma: f32,
    lambda: f32,
) -> (Vec<f32>, Vec<f32>) {
    let envs = last_values.len();
    let steps = rewards.len() / envs;
    let mut adv = vec![0.0; rewards.len()];
    let mut last_gae = vec![0.0f32; envs];
    for t in (0..steps).rev() {
        for e in 0..envs {
            let i = t * envs + e;
            let (next_value, next_start) = if t + 1 == steps {
                (last_values[e], last_dones[e])
            } else {
                (values[i + envs], episode_start[i + envs])
            };
            let non_terminal = if next_start { 0.0 } else { 1.0 };
            let delta = rewards[i] + gamma * next_value * non_terminal - values[i];
            last_gae[e] = delta + gamma * lambda * non_terminal * last_gae[e];
            adv[i] = last_gae[e];
        }
    }
    let returns = adv.iter().zip(values).map(|(a, v)| a + v).collect();
    (adv, returns)
}
