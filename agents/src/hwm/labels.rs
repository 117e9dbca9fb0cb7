//! Labels that need the rollout's time order, for one env's column of steps.
//!
//! `info[t]` is what the env returned after the action of step `t`, so "the next K steps" of
//! step `t` are the outcomes of steps t … t+K−1; a step `j > t` that begins an episode ends the
//! window (nothing after it belongs to this episode).

/// Eq. 4: y_t = 1 if a danger (contact with a moving obstacle, or d_obs < τ_d) occurs within
/// the next `horizon` steps of the episode. `None` (unlabelled) when the window runs past the
/// rollout's end before either a danger or the episode's end is seen.
pub fn risk_label(danger: &[bool], starts: &[bool], t: usize, horizon: usize) -> Option<bool> {
    for j in t..t + horizon {
        if j >= danger.len() {
            return None;
        }
        if j > t && starts[j] {
            return Some(false);
        }
        if danger[j] {
            return Some(true);
        }
    }
    Some(false)
}

/// Whether step t+k (k = 1..=horizon) is in the same episode and inside the rollout: the mask
/// of the latent-prediction targets z_{t+1:t+K}.
pub fn future_mask(starts: &[bool], t: usize, horizon: usize) -> Vec<bool> {
    let mut open = true;
    (1..=horizon)
        .map(|k| {
            let j = t + k;
            open = open && j < starts.len() && !starts[j];
            open
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn danger_within_the_horizon() {
        let d = [false, false, false, true, false, false];
        let s = [false; 6];
        assert_eq!(risk_label(&d, &s, 0, 3), Some(false));
        assert_eq!(risk_label(&d, &s, 1, 3), Some(true));
        assert_eq!(risk_label(&d, &s, 3, 3), Some(true));
        assert_eq!(risk_label(&d, &s, 4, 3), None);
    }

    #[test]
    fn episode_end_closes_the_window() {
        let d = [false, false, true, false];
        let s = [false, false, true, false];
        assert_eq!(risk_label(&d, &s, 0, 4), Some(false));
        assert_eq!(future_mask(&s, 0, 3), vec![true, false, false]);
        assert_eq!(future_mask(&s, 1, 3), vec![false, false, false]);
        assert_eq!(future_mask(&[false; 3], 1, 2), vec![true, false]);
    }
}
