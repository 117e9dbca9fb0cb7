//! The 8 fixed directions the local model scores: 45° apart in the robot frame, index 0 straight
//! ahead, counter-clockwise (the layout of the env's `reach` label).

use std::f32::consts::PI;

pub const NUM_DIRECTIONS: usize = 8;
pub const STEP: f32 = PI / 4.0;

/// The angle of direction `k` in the robot frame.
pub fn angle(k: usize) -> f32 {
    k as f32 * STEP
}

/// The direction nearest to a robot-frame bearing (radians, counter-clockwise).
pub fn nearest(bearing: f32) -> usize {
    let k = (bearing / STEP).round() as i64;
    k.rem_euclid(NUM_DIRECTIONS as i64) as usize
}

/// The angle wrapped into (−π, π].
pub fn wrap(a: f32) -> f32 {
    let mut a = (a + PI).rem_euclid(2.0 * PI) - PI;
    if a <= -PI {
        a += 2.0 * PI;
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_direction_wraps() {
        assert_eq!(nearest(0.1), 0);
        assert_eq!(nearest(PI / 2.0), 2);
        assert_eq!(nearest(-PI / 4.0), 7);
        assert_eq!(nearest(PI), 4);
        assert_eq!(nearest(2.0 * PI - 0.1), 0);
    }
}
