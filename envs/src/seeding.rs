//! Deterministic seeds for many envs from one run seed.

/// SplitMix64 finaliser: a well-mixed 64-bit function of its input.
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of env `index` in a run seeded with `run_seed`: distinct per env, and independent of
/// how envs are spread over threads.
pub fn env_seed(run_seed: u64, index: usize) -> u64 {
    splitmix64(splitmix64(run_seed) ^ (index as u64).wrapping_mul(0xD1B5_4A32_D192_ED03))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn env_seeds_are_distinct() {
        let seeds: std::collections::HashSet<u64> = (0..1000).map(|i| env_seed(7, i)).collect();
        assert_eq!(seeds.len(), 1000);
        assert_ne!(env_seed(1, 0), env_seed(2, 0));
    }
}
