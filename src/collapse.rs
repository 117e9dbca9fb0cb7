//! Detects a policy that has collapsed onto one action, the failure PPO falls into in the
//! navigation world when STOP beats a random walk (see `hwmrl_agents::prior`): once nearly
//! every step is the same action the entropy bonus's gradient vanishes and the policy rarely
//! recovers, so a run that got there is worth a loud message rather than a silent curve.

/// One action on at least this share of a rollout's steps …
pub const TOP_ACTION_SHARE: f64 = 0.99;
/// … or a mean episode length (over the trainer's full stats window) at most this.
pub const MAX_EPISODE_LEN: f64 = 2.0;

/// What one rollout showed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RolloutShape {
    /// The share of env steps that took the rollout's most common action.
    pub top_action_share: f64,
    /// Mean length of the last episodes, when the stats window is full.
    pub ep_len_mean: Option<f64>,
}

impl RolloutShape {
    /// From the env actions of a rollout (`counts[a]` = steps that took action `a`).
    pub fn new(counts: &[u64], ep_len_mean: Option<f64>) -> Self {
        let total: u64 = counts.iter().sum();
        let top = counts.iter().copied().max().unwrap_or(0);
        Self {
            top_action_share: if total == 0 {
                0.0
            } else {
                top as f64 / total as f64
            },
            ep_len_mean,
        }
    }

    pub fn collapsed(&self) -> bool {
        self.top_action_share >= TOP_ACTION_SHARE
            || self.ep_len_mean.is_some_and(|l| l <= MAX_EPISODE_LEN)
    }
}

/// Tracks whether the policy is collapsed, and says when that changes.
#[derive(Clone, Copy, Debug, Default)]
pub struct CollapseDetector {
    collapsed: bool,
}

/// A change of state worth a log line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Change {
    Collapsed,
    Recovered,
}

impl CollapseDetector {
    pub fn observe(&mut self, shape: &RolloutShape) -> Option<Change> {
        let now = shape.collapsed();
        let change = match (self.collapsed, now) {
            (false, true) => Some(Change::Collapsed),
            (true, false) => Some(Change::Recovered),
            _ => None,
        };
        self.collapsed = now;
        change
    }

    pub fn is_collapsed(&self) -> bool {
        self.collapsed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_action_or_one_step_episodes_is_a_collapse() {
        assert!(RolloutShape::new(&[990, 5, 3, 2], None).collapsed());
        assert!(!RolloutShape::new(&[980, 10, 5, 5], None).collapsed());
        assert!(RolloutShape::new(&[400, 300, 200, 100], Some(1.5)).collapsed());
        assert!(!RolloutShape::new(&[400, 300, 200, 100], Some(2.5)).collapsed());
        assert!(!RolloutShape::new(&[0, 0], None).collapsed());
    }

    #[test]
    fn changes_are_reported_once() {
        let mut d = CollapseDetector::default();
        let (bad, good) = (
            RolloutShape::new(&[100, 0], None),
            RolloutShape::new(&[50, 50], None),
        );
        assert_eq!(d.observe(&good), None);
        assert_eq!(d.observe(&bad), Some(Change::Collapsed));
        assert_eq!(d.observe(&bad), None);
        assert!(d.is_collapsed());
        assert_eq!(d.observe(&good), Some(Change::Recovered));
    }
}
