//! Layer construction with PPO's usual initialisation: orthogonal weights with a gain chosen by
//! the layer's role (√2 hidden, 0.01 policy head, 1.0 value head) and zero biases.

use burn::module::Param;
use burn::nn::{Initializer, Linear};
use burn::prelude::*;

pub const HIDDEN_GAIN: f64 = std::f64::consts::SQRT_2;
pub const POLICY_GAIN: f64 = 0.01;
pub const VALUE_GAIN: f64 = 1.0;

/// Above this side, [`linear`] draws its orthogonal weights with a thin QR of its own.
pub const THIN_QR_SIDE: usize = 4096;

pub fn linear(d_in: usize, d_out: usize, gain: f64, device: &Device) -> Linear {
    let weight = if d_in.max(d_out) > THIN_QR_SIDE {
        // Lazy, as burn's initialisers are: a config check that builds the agent pays nothing.
        Param::uninitialized(
            burn::module::ParamId::new(),
            move |device, require_grad| {
                let w = thin_orthogonal(d_in, d_out, gain, device);
                if require_grad {
                    w.require_grad()
                } else {
                    w
                }
            },
            device.clone(),
            true,
            [d_in, d_out].into(),
        )
    } else {
        Initializer::Orthogonal { gain }.init([d_in, d_out], device)
    };
    Linear {
        weight,
        bias: Some(Param::from_tensor(Tensor::zeros([d_out], device))),
    }
}

/// An orthogonal `[rows, cols]` matrix times `gain`, as burn's (and PyTorch's) orthogonal
/// initialiser makes it — Q of the QR of a standard normal draw, its columns' signs set by R's
/// diagonal — but by nalgebra's thin Householder QR on the host. burn's QR formed square
/// matrices of the long side: for the 32,768 × 512 layer after the ResNet trunk at 128² it took
/// 12.9 GB and minutes, on the first forward pass (parameters initialise lazily).
pub fn thin_orthogonal(rows: usize, cols: usize, gain: f64, device: &Device) -> Tensor<2> {
    use burn::tensor::Distribution;
    let draw = Tensor::<2>::random([rows, cols], Distribution::Normal(0.0, 1.0), device);
    let values = crate::tensor::to_vec(draw);
    let tall = rows >= cols;
    let (m, k) = if tall { (rows, cols) } else { (cols, rows) };
    // Column-major m × k: the draw itself when wide (its transpose), transposed when tall.
    let a = if tall {
        nalgebra::DMatrix::from_row_slice(m, k, &values)
    } else {
        nalgebra::DMatrix::from_column_slice(m, k, &values)
    };
    let qr = a.qr();
    let (mut q, r) = (qr.q(), qr.r());
    for j in 0..k {
        if r[(j, j)] < 0.0 {
            q.column_mut(j).neg_mut();
        }
    }
    q *= gain as f32;
    // Back to row-major [rows, cols].
    let out: Vec<f32> = if tall {
        q.transpose().as_slice().to_vec()
    } else {
        q.as_slice().to_vec()
    };
    Tensor::from_data(TensorData::new(out, [rows, cols]), device)
}

/// Serialises seeded construction: burn's random initialisation draws from one process-global
/// generator (`Backend::seed`), which concurrent constructions (tests on several threads) would
/// otherwise interleave.
static SEEDED: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// burn's generator to the caller alone, as [`seeded`] holds it: a test that draws parameters
/// outside `seeded` takes it, or a seeded draw in a test beside it may differ.
#[cfg(test)]
pub(crate) fn unseeded_draws() -> std::sync::MutexGuard<'static, ()> {
    SEEDED
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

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

    /// WᵀW = gain² I for a tall layer (and W Wᵀ for a wide one), the same from the same seed.
    #[test]
    fn thin_orthogonal_weights_are_orthogonal_and_seeded() {
        let device = Device::flex();
        for (rows, cols) in [(5000, 24), (24, 5000)] {
            let draw = |seed| {
                seeded(&device, seed, || {
                    Ok::<_, ()>(linear(rows, cols, 2.0, &device))
                })
                .unwrap()
                .weight
                .val()
            };
            let w = draw(3);
            assert_eq!(w.dims(), [rows, cols]);
            let gram = if rows > cols {
                w.clone().transpose().matmul(w.clone())
            } else {
                w.clone().matmul(w.clone().transpose())
            };
            let n = rows.min(cols);
            let eye = Tensor::<2>::eye(n, &device) * 4.0;
            let err = crate::tensor::to_vec((gram - eye).abs().max())[0];
            assert!(err < 1e-3, "{rows}x{cols}: {err}");
            assert_eq!(w.clone().into_data(), draw(3).into_data());
            assert_ne!(w.into_data(), draw(4).into_data());
        }
    }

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
