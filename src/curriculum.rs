//! Curriculum: stages of env settings, advanced by env steps or by recent performance.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use crate::config::{Advance, Curriculum, EnvConfig};

/// Where training is in its curriculum (saved in checkpoints).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CurriculumState {
    pub stage: usize,
    /// Env steps since the stage began.
    pub stage_steps: u64,
    /// Recent episodes of this stage: (return, success).
    pub recent: VecDeque<(f64, f64)>,
}

impl CurriculumState {
    /// Record finished episodes and the steps taken; returns the new stage's index when the
    /// current stage's rule is met.
    pub fn observe(
        &mut self,
        curriculum: &Curriculum,
        steps: u64,
        episodes: &[(f64, f64)],
    ) -> Option<usize> {
        let stage = curriculum.stages.get(self.stage)?;
        self.stage_steps += steps;
        self.recent.extend(episodes.iter().copied());
        let window = match stage.until {
            Some(Advance::SuccessRate { window, .. } | Advance::MeanReturn { window, .. }) => {
                window
            }
            _ => 0,
        };
        while self.recent.len() > window {
            self.recent.pop_front();
        }
        let full = self.recent.len() == window && window > 0;
        let mean = |f: fn(&(f64, f64)) -> f64| {
            self.recent.iter().map(f).sum::<f64>() / self.recent.len() as f64
        };
        let advance = match stage.until {
            None => false,
            Some(Advance::EnvSteps(n)) => self.stage_steps >= n,
            Some(Advance::SuccessRate { threshold, .. }) => full && mean(|e| e.1) >= threshold,
            Some(Advance::MeanReturn { threshold, .. }) => full && mean(|e| e.0) >= threshold,
        };
        if advance && self.stage + 1 < curriculum.stages.len() {
            *self = CurriculumState {
                stage: self.stage + 1,
                ..Default::default()
            };
            Some(self.stage)
        } else {
            None
        }
    }
}

/// The env settings of a stage: the stage's `env` tree merged onto the base section.
pub fn stage_env(
    base: &EnvConfig,
    curriculum: &Curriculum,
    stage: usize,
) -> Result<EnvConfig, String> {
    let Some(s) = curriculum.stages.get(stage) else {
        return Ok(base.clone());
    };
    let mut tree = serde_yaml::to_value(base).map_err(|e| e.to_string())?;
    crate::config::merge(&mut tree, &s.env);
    serde_yaml::from_value(tree).map_err(|e| format!("curriculum stage `{}`: env: {e}", s.name))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Stage;

    fn stages(rules: Vec<Option<Advance>>) -> Curriculum {
        Curriculum {
            stages: rules
                .into_iter()
                .enumerate()
                .map(|(i, until)| Stage {
                    name: format!("s{i}"),
                    env: serde_yaml::Value::Null,
                    until,
                })
                .collect(),
        }
    }

    #[test]
    fn advances_after_env_steps() {
        let c = stages(vec![Some(Advance::EnvSteps(100)), None]);
        let mut s = CurriculumState::default();
        assert_eq!(s.observe(&c, 60, &[]), None);
        assert_eq!(s.observe(&c, 60, &[]), Some(1));
        assert_eq!(s.observe(&c, 1_000, &[]), None, "the last stage stays");
    }

    #[test]
    fn advances_on_success_rate_over_a_full_window() {
        let c = stages(vec![
            Some(Advance::SuccessRate {
                threshold: 0.5,
                window: 4,
            }),
            None,
        ]);
        let mut s = CurriculumState::default();
        assert_eq!(
            s.observe(&c, 10, &[(0.0, 1.0), (0.0, 1.0), (0.0, 1.0)]),
            None,
            "window not full"
        );
        assert_eq!(s.observe(&c, 10, &[(0.0, 0.0)]), Some(1));
        assert!(s.recent.is_empty(), "a new stage starts a new window");
    }

    #[test]
    fn mean_return_uses_only_the_latest_window() {
        let c = stages(vec![
            Some(Advance::MeanReturn {
                threshold: 10.0,
                window: 2,
            }),
            None,
        ]);
        let mut s = CurriculumState::default();
        assert_eq!(
            s.observe(&c, 1, &[(0.0, 0.0), (0.0, 0.0), (20.0, 0.0)]),
            None
        );
        assert_eq!(s.observe(&c, 1, &[(20.0, 0.0)]), Some(1));
    }
}
