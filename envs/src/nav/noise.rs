//! Gaussian sensor and actuation noise ([`NoiseConfig`]). Each kind draws from its own stream of
//! the env's seed, so switching one on or off shifts neither the others nor the env's main
//! generator; a kind whose SD is 0 draws nothing and leaves its values exactly as without noise.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::config::NoiseConfig;
use super::geom::Vec2;
use super::render::{decode_depth, encode_depth};

/// The noise generators of one env, one ChaCha stream per kind (the main generator is stream 0).
pub struct Noise {
    depth: ChaCha8Rng,
    pose: ChaCha8Rng,
    turn: ChaCha8Rng,
    forward: ChaCha8Rng,
}

/// `sd` · N(0, 1), or 0 without a draw when `sd` is 0.
fn gauss(rng: &mut ChaCha8Rng, sd: f32) -> f32 {
    if sd == 0.0 {
        return 0.0;
    }
    let z: f32 = StandardNormal.sample(rng);
    sd * z
}

impl Noise {
    pub fn new(seed: u64) -> Self {
        let stream = |id| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(id);
            rng
        };
        Self {
            depth: stream(1),
            pose: stream(2),
            turn: stream(3),
            forward: stream(4),
        }
    }

    /// The executed share of a commanded turn: 1 + N(0, `turn_sd`).
    pub fn turn(&mut self, cfg: &NoiseConfig) -> f32 {
        1.0 + gauss(&mut self.turn, cfg.turn_sd)
    }

    /// The executed share of a commanded forward step: 1 + N(0, `forward_sd`).
    pub fn forward(&mut self, cfg: &NoiseConfig) -> f32 {
        1.0 + gauss(&mut self.forward, cfg.forward_sd)
    }

    /// One step of the pose drift's random walk (world frame, m): N(0, `pose_sd`) per axis.
    pub fn drift(&mut self, cfg: &NoiseConfig) -> Vec2 {
        let mut axis = || gauss(&mut self.pose, cfg.pose_sd);
        Vec2::new(axis(), axis())
    }

    /// Multiply each pixel's depth by 1 + N(0, `depth_sd`). Pixels clipped at either end of
    /// `range` stay clipped: the sensor reports no depth there to perturb.
    pub fn depth(&mut self, cfg: &NoiseConfig, depth: &mut [u16], range: (f32, f32)) {
        if cfg.depth_sd == 0.0 {
            return;
        }
        for v in depth.iter_mut().filter(|v| **v != 0 && **v != u16::MAX) {
            let d = decode_depth(*v, range.0, range.1);
            *v = encode_depth(
                d * (1.0 + gauss(&mut self.depth, cfg.depth_sd)),
                range.0,
                range.1,
            );
        }
    }
}

/// The empirical mean and SD of each kind are tested through the env (`tests/nav_noise.rs`).
#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_noise_draws_nothing() {
        let (mut a, b) = (Noise::new(5), Noise::new(5));
        let off = NoiseConfig::default();
        let mut depth = vec![1000u16, 30_000, 65_000];
        a.depth(&off, &mut depth, (0.1, 5.0));
        assert_eq!(depth, [1000, 30_000, 65_000]);
        assert_eq!(
            (a.turn(&off), a.forward(&off), a.drift(&off)),
            (1.0, 1.0, Vec2::ZERO)
        );
        assert!(
            a.depth == b.depth && a.pose == b.pose && a.turn == b.turn && a.forward == b.forward
        );
    }
}
