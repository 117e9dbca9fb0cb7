//! Curriculum: stages of env settings, advanced by env steps or by recent performance.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use crate::config::{Curriculum, EnvConfig, Rule};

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
        let rule = stage
            .until
            .as_ref()
            .and_then(|u| u.rule().map(|r| (r, u.window)));
        let window = match rule {
            Some((Rule::SuccessRate(_) | Rule::MeanReturn(_), w)) => w,
            _ => 0,
        };
        while self.recent.len() > window {
            self.recent.pop_front();
        }
        let full = self.recent.len() == window && window > 0;
        let mean = |f: fn(&(f64, f64)) -> f64| {
            self.recent.iter().map(f).sum::<f64>() / self.recent.len() as f64
        };
        let advance = match rule {
            None => false,
            Some((Rule::EnvSteps(n), _)) => self.stage_steps >= n,
            Some((Rule::SuccessRate(t), _)) => full && mean(|e| e.1) >= t,
            Some((Rule::MeanReturn(t), _)) => full && mean(|e| e.0) >= t,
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
    let Some(s) = curriculum.stages.get(stage).filter(|s| !s.env.is_null()) else {
        return Ok(base.clone());
    };
    let mut tree = serde_yaml::to_value(base).map_err(|e| e.to_string())?;
    crate::config::merge(&mut tree, &s.env);
    serde_yaml::from_value(tree).map_err(|e| format!("curriculum stage `{}`: env: {e}", s.name))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Advance, Stage};

    fn rule(
        env_steps: Option<u64>,
        success_rate: Option<f64>,
        mean_return: Option<f64>,
        window: usize,
    ) -> Option<Advance> {
        Some(Advance {
            env_steps,
            success_rate,
            mean_return,
            window,
        })
    }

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
        let c = stages(vec![rule(Some(100), None, None, 100), None]);
        let mut s = CurriculumState::default();
        assert_eq!(s.observe(&c, 60, &[]), None);
        assert_eq!(s.observe(&c, 60, &[]), Some(1));
        assert_eq!(s.observe(&c, 1_000, &[]), None, "the last stage stays");
    }

    #[test]
    fn advances_on_success_rate_over_a_full_window() {
        let c = stages(vec![rule(None, Some(0.5), None, 4), None]);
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
        // Over the whole history the mean would stay below 10 (35 / 4).
        let c = stages(vec![rule(None, None, Some(10.0), 2), None]);
        let mut s = CurriculumState::default();
        assert_eq!(
            s.observe(&c, 1, &[(0.0, 0.0), (0.0, 0.0), (15.0, 0.0)]),
            None
        );
        assert_eq!(s.observe(&c, 1, &[(20.0, 0.0)]), Some(1));
    }
}
