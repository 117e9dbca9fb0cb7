//! Habitat-PointNav reward: slack + progress in geodesic distance + success bonus, minus
//! contact penalties and the penalty of a STOP away from the goal.

use super::config::RewardConfig;

/// What happened during one step, as far as the reward is concerned.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepEvents {
    /// The action was STOP (the episode ends).
    pub stopped: bool,
    /// STOP within the success distance.
    pub success: bool,
    pub contact_moving: bool,
    pub contact_static: bool,
}

pub fn reward(w: &RewardConfig, prev_geo: f32, geo: f32, events: StepEvents) -> f32 {
    // An unreachable position (should not happen) gives no progress signal rather than ±inf.
    let progress = if prev_geo.is_finite() && geo.is_finite() {
        prev_geo - geo
    } else {
        0.0
    };
    let paid = |on: bool, amount: f32| if on { amount } else { 0.0 };
    w.slack + w.progress * progress + paid(events.success, w.success_bonus)
        - paid(events.contact_moving, w.moving_contact_penalty)
        - paid(events.contact_static, w.static_contact_penalty)
        - paid(events.stopped && !events.success, w.failed_stop_penalty)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_event_pays_its_weight() {
        let w = RewardConfig {
            success_bonus: 2.5,
            slack: -0.01,
            progress: 1.0,
            moving_contact_penalty: 0.25,
            static_contact_penalty: 0.1,
            failed_stop_penalty: 1.5,
        };
        let r = |geo: f32, events| reward(&w, 3.0, geo, events);
        let close = |a: f32, b: f32| (a - b).abs() < 1e-6;
        assert!(close(r(2.75, StepEvents::default()), 0.24));
        let success = StepEvents {
            stopped: true,
            success: true,
            ..StepEvents::default()
        };
        assert!(close(r(3.0, success), 2.49));
        let failed = StepEvents {
            stopped: true,
            ..StepEvents::default()
        };
        assert!(close(r(3.0, failed), -1.51));
        let bumped = StepEvents {
            contact_moving: true,
            contact_static: true,
            ..StepEvents::default()
        };
        assert!(close(r(3.0, bumped), -0.36));
        assert!(close(
            reward(&w, f32::INFINITY, 3.0, StepEvents::default()),
            -0.01
        ));
    }
}
