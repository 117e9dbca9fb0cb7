//! Train / val / test split of scene seeds by a hash of the seed (70 / 15 / 15).

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::splitmix64;

#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    Train,
    Val,
    Test,
}

const SALT: u64 = 0x5CE7_E5EE_D5A1_7000;

pub fn split_of(seed: u64) -> Split {
    match splitmix64(seed ^ SALT) % 100 {
        0..70 => Split::Train,
        70..85 => Split::Val,
        _ => Split::Test,
    }
}

/// A random scene seed belonging to `split` (rejection sampling: ~1.4–6.7 draws).
pub fn sample_scene_seed(rng: &mut impl Rng, split: Split) -> u64 {
    loop {
        let s: u64 = rng.random();
        if split_of(s) == split {
            return s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_shares_are_70_15_15() {
        let mut n = [0usize; 3];
        for s in 0..20_000u64 {
            n[split_of(s) as usize] += 1;
        }
        let share = |i: usize| n[i] as f64 / 20_000.0;
        assert!((share(0) - 0.70).abs() < 0.015, "{n:?}");
        assert!((share(1) - 0.15).abs() < 0.015, "{n:?}");
        assert!((share(2) - 0.15).abs() < 0.015, "{n:?}");
    }
}
