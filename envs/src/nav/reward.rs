//! Habitat-PointNav reward: slack + progress in geodesic distance + success bonus, minus
//! contact penalties.

use super::config::RewardConfig;

pub fn reward(
    w: &RewardConfig,
    prev_geo: f32,
    geo: f32,
    success: bool,
    contact_moving: bool,
    contact_static: bool,
) -> f32 {
    // An unreachable position (should not happen) gives no progress signal rather than ±inf.
    let progress = if prev_geo.is_finite() && geo.is_finite() {
        prev_geo - geo
    } else {
        0.0
    };
    w.slack + w.progress * progress + if success { w.success_bonus } else { 0.0 }
        - if contact_moving {
            w.moving_contact_penalty
        } else {
            0.0
        }
        - if contact_static {
            w.static_contact_penalty
        } else {
            0.0
        }
}
