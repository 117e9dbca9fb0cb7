//! Generalised advantage estimation, as Stable-Baselines3's
//! `RolloutBuffer.compute_returns_and_advantage`, extended to heads that act on some steps only
//! (a high level choosing a sub-goal every few steps): their decisions form a semi-Markov
//! process, so the reward of every step up to the next decision, discounted from the decision,
//! is one transition, and the next decision's value is the bootstrap (γ to the power of the
//! steps between). With every step acted this is SB3's GAE, to the bit.

/// Arrays are step-major: index `t * envs + e`.
/// `acted[i]`: the head decided at step i; other steps carry only their reward.
/// `episode_start[t]`: step t begins a new episode, so nothing flows back into step t − 1.
/// `last_values` / `last_dones`: the value and episode start of the step after the buffer.
/// Truncated episodes are bootstrapped by the caller (reward += γ·V(final observation)).
/// Returns (advantages, returns = advantages + values); both are 0 + value where not acted.
#[allow(clippy::too_many_arguments)]
pub fn gae(
    rewards: &[f32],
    values: &[f32],
    acted: &[bool],
    episode_start: &[bool],
    last_values: &[f32],
    last_dones: &[bool],
    gamma: f32,
    lambda: f32,
) -> (Vec<f32>, Vec<f32>) {
    let envs = last_values.len();
    let steps = rewards.len() / envs;
    let mut adv = vec![0.0; rewards.len()];
    // Per env, walking back: the value and advantage of the next decision, the discounted
    // reward from this step up to it, and the discount to it (0 past an episode's end).
    let mut next_value = last_values.to_vec();
    let mut next_adv = vec![0.0f32; envs];
    let mut reward = vec![0.0f32; envs];
    let mut discount = vec![1.0f32; envs];
    for t in (0..steps).rev() {
        for e in 0..envs {
            let i = t * envs + e;
            let next_start = if t + 1 == steps {
                last_dones[e]
            } else {
                episode_start[i + envs]
            };
            let non_terminal = if next_start { 0.0 } else { 1.0 };
            reward[e] = rewards[i] + gamma * non_terminal * reward[e];
            discount[e] *= gamma * non_terminal;
            if acted[i] {
                let delta = reward[e] + discount[e] * next_value[e] - values[i];
                next_adv[e] = delta + lambda * discount[e] * next_adv[e];
                adv[i] = next_adv[e];
                next_value[e] = values[i];
                reward[e] = 0.0;
                discount[e] = 1.0;
            }
        }
    }
    let returns = adv.iter().zip(values).map(|(a, v)| a + v).collect();
    (adv, returns)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One env, 6 steps, decisions at 0, 3 and 4; the episode ends after step 4 (step 5 starts
    /// a new one, and decides).
    #[test]
    fn decisions_bootstrap_from_the_next_decision() {
        let (g, l) = (0.9f32, 0.8f32);
        let r = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let v = [10.0, 0.0, 0.0, 20.0, 30.0, 40.0];
        let acted = [true, false, false, true, true, true];
        let starts = [true, false, false, false, false, true];
        let (adv, ret) = gae(&r, &v, &acted, &starts, &[50.0], &[false], g, l);
        let a5 = 6.0 + g * 50.0 - 40.0;
        let a4 = 5.0 - 30.0; // the episode ends after step 4: no bootstrap
        let a3 = 4.0 + g * 30.0 - 20.0 + l * g * a4;
        let a0 = (1.0 + g * 2.0 + g * g * 3.0) + g.powi(3) * 20.0 - 10.0 + l * g.powi(3) * a3;
        let want = [a0, 0.0, 0.0, a3, a4, a5];
        for (k, (a, w)) in adv.iter().zip(want).enumerate() {
            assert!((a - w).abs() < 1e-4, "adv[{k}] = {a}, want {w}");
        }
        assert!((ret[0] - (a0 + 10.0)).abs() < 1e-4);
        assert_eq!(ret[1], 0.0);
    }

    /// Steps before a rollout's first decision belong to a decision of the previous rollout.
    #[test]
    fn leading_steps_without_a_decision_get_nothing() {
        let (adv, _) = gae(
            &[1.0, 1.0, 1.0],
            &[0.0, 5.0, 0.0],
            &[false, true, false],
            &[false, false, false],
            &[7.0],
            &[false],
            0.5,
            1.0,
        );
        assert_eq!(adv[0], 0.0);
        assert_eq!(adv[2], 0.0);
        assert!((adv[1] - (1.0 + 0.5 * 1.0 + 0.25 * 7.0 - 5.0)).abs() < 1e-6);
    }
}
