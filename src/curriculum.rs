//! Curriculum: stages of env settings, advanced by env steps or by recent performance.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use crate::config::loader::{from_section, lookup};
use crate::config::{merge, Curriculum, EnvConfig, Invalid, Rule, Stage};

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

/// The env settings of stage `index`: the stage's `env` tree merged onto the base section,
/// checked as a whole env section. An error names the stage's key that caused it, e.g.
/// `curriculum.stages.2.env.nav.resolution`.
pub fn stage_env(
    base: &EnvConfig,
    curriculum: &Curriculum,
    index: usize,
) -> Result<EnvConfig, Invalid> {
    let Some(stage) = curriculum.stages.get(index).filter(|s| !s.env.is_null()) else {
        return Ok(base.clone());
    };
    let blame = |e: Invalid| blame_stage(stage, index, e);
    let mut tree =
        serde_yaml::to_value(base).map_err(|e| blame(Invalid::new("", e.to_string())))?;
    merge(&mut tree, &stage.env);
    let env: EnvConfig = from_section(&tree).map_err(blame)?;
    env.check().map_err(blame)?;
    Ok(env)
}

/// An error about the merged env of stage `index` (key relative to `env`), placed at the
/// deepest key of the stage's override on its path: the base section was valid on its own.
fn blame_stage(stage: &Stage, index: usize, e: Invalid) -> Invalid {
    let segments: Vec<&str> = e.key.split('.').filter(|s| !s.is_empty()).collect();
    let set = (1..=segments.len())
        .rev()
        .find(|&n| lookup(&stage.env, &segments[..n].join(".")).is_some())
        .unwrap_or(0);
    let message = if set == segments.len() {
        e.message
    } else {
        format!("makes env.{} invalid: {}", e.key, e.message)
    };
    let at = Invalid::new(segments[..set].join("."), message);
    at.under(&format!("curriculum.stages.{index}.env"))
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
