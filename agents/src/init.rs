//! Layer construction with PPO's usual initialisation: orthogonal weights with a gain chosen by
//! the layer's role (√2 hidden, 0.01 policy head, 1.0 value head) and zero biases.

use burn::module::Param;
use burn::nn::{Initializer, Linear};
use burn::prelude::*;

pub const HIDDEN_GAIN: f64 = std::f64::consts::SQRT_2;
pub const POLICY_GAIN: f64 = 0.01;
pub const VALUE_GAIN: f64 = 1.0;

pub fn linear(d_in: usize, d_out: usize, gain: f64, device: &Device) -> Linear {
    let weight = Initializer::Orthogonal { gain }.init([d_in, d_out], device);
    Linear {
        weight,
        bias: Some(Param::from_tensor(Tensor::zeros([d_out], device))),
    }
}

/// Serialises seeded construction: burn's random initialisation draws from one process-global
/// generator (`Backend::seed`), which concurrent constructions (tests on several threads) would
/// otherwise interleave.
static SEEDED: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Build a module whose random initialisation depends on `seed` alone: under a process-wide
/// lock, seed the backend, build, and draw every parameter in the module's field order (burn
/// draws lazily, on first use, which would otherwise happen later and outside the lock).
///
/// ```
/// use burn::prelude::*;
/// use hwmrl_agents::init::{linear, seeded};
/// let device = Device::flex();
/// let build = || seeded(&device, 7, || Ok::<_, ()>(linear(3, 2, 1.0, &device))).unwrap();
/// let (a, b) = (build(), build());
/// assert_eq!(a.weight.val().into_data(), b.weight.val().into_data());
/// ```
pub fn seeded<M: Module, E>(
    device: &Device,
    seed: u64,
    build: impl FnOnce() -> Result<M, E>,
) -> Result<M, E> {
    let _guard = SEEDED
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    device.seed(seed);
    let module = build()?;
    module.visit(&mut Materialise);
    Ok(module)
}

/// Reads every float parameter once, which initialises the lazy ones.
struct Materialise;

impl burn::module::ModuleVisitor for Materialise {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let _ = param.val();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn weights(seed: u64) -> Vec<f32> {
        let device = Device::flex();
        let layer = seeded(&device, seed, || {
            Ok::<_, ()>(linear(32, 16, HIDDEN_GAIN, &device))
        });
        crate::tensor::to_vec(layer.unwrap().weight.val().flatten::<1>(0, 1))
    }

    #[test]
    fn seeded_builds_agree_across_threads_and_differ_across_seeds() {
        let want = weights(5);
        let handles: Vec<_> = (0..4u64)
            .map(|i| std::thread::spawn(move || (i, weights(5 + i % 2))))
            .collect();
        for h in handles {
            let (i, got) = h.join().unwrap();
            assert_eq!(got == want, i % 2 == 0, "thread {i}");
        }
    }
}
