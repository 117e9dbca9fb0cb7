//! Which `rand_distr` distribution objects draw exactly what the `Rng` calls they replaced drew
//! (so the switch kept every stream, and every earlier result, bit for bit), and which would
//! not (those draws stay `random_range`).

use std::f32::consts::PI;
use std::fmt::Debug;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Bernoulli, Distribution, Uniform};

/// Whether `a` and `b` draw the same 100 000 values from one seed and leave the generator in
/// the same state.
fn same_stream<T: PartialEq + Debug>(
    mut a: impl FnMut(&mut ChaCha8Rng) -> T,
    mut b: impl FnMut(&mut ChaCha8Rng) -> T,
) -> bool {
    let (mut ra, mut rb) = (ChaCha8Rng::seed_from_u64(9), ChaCha8Rng::seed_from_u64(9));
    (0..100_000).all(|_| a(&mut ra) == b(&mut rb)) && ra == rb
}

#[test]
fn bernoulli_draws_what_random_bool_draws() {
    for p in [0.5, 0.03, 0.9] {
        let d = Bernoulli::new(p).unwrap();
        assert!(
            same_stream(|r| d.sample(r), |r| r.random_bool(p)),
            "p = {p}"
        );
    }
}

#[test]
fn uniform_heading_draws_what_random_range_draws() {
    let d = Uniform::new(-PI, PI).unwrap();
    assert!(same_stream(|r| d.sample(r), |r| r.random_range(-PI..PI)));
}

/// `Uniform::new(lo, hi)` may shrink its scale by an ulp so that no draw rounds up to `hi`;
/// `random_range` does not. From 0 it never shrinks, so a uniform offset from `lo` is exact.
#[test]
fn uniform_offset_from_the_minimum_draws_what_random_range_draws() {
    for (lo, hi) in [(0.25, 0.6), (0.5, 1.2), (0.0, 1.0), (0.3, 2.9), (1.5, 4.0)] {
        let d = Uniform::new(0.0f32, hi - lo).unwrap();
        assert!(
            same_stream(|r| lo + d.sample(r), |r| r.random_range(lo..hi)),
            "{lo}..{hi}"
        );
    }
}

/// Integer `Uniform` rejects by Lemire's zone, `random_range` by Canon's method: the first
/// draw agrees but they consume the stream differently when the range is wide.
#[test]
fn uniform_integers_would_shift_the_stream() {
    let n = 3u32 << 30;
    let d = Uniform::new(0, n).unwrap();
    assert!(!same_stream(|r| d.sample(r), |r| r.random_range(0..n)));
}
