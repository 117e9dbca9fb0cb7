//! Activations that are fast on the CPU, as ops with a hand-written backward.
//!
//! The flex backend evaluates `tanh` with scalar libm calls, which made up 60% of a CartPole
//! PPO run. Here one vectorised pass over the buffer computes the value (tanh: a rational
//! approximation, Eigen's `generic_fast_tanh_float`, max error a few ulp; σ(x) = (1 +
//! tanh(x/2)) / 2), and the backward reads the derivative off the output y: tanh′ = 1 − y²,
//! σ′ = y(1 − y). [`crate::dense`] applies the same activations fused with a dense layer. Both
//! ops are implemented for Flex, the backend hwmrl builds with, and autodiff over it; on any
//! other device (`wgpu`) they run burn's own ops ([`activate_with_burn`]).

use burn::backend::autodiff::checkpoint::{base::Checkpointer, strategy::CheckpointStrategy};
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::autodiff::Autodiff;
use burn::backend::flex::FlexTensor;
use burn::backend::tensor::FloatTensor;
use burn::backend::{backend_extension, Backend, Dispatch, Flex};
use burn::prelude::*;
use burn::tensor::DType;

const CLAMP: f32 = 7.905_311;
// Eigen's coefficients as Eigen writes them (the compiler rounds them to f32).
#[allow(clippy::excessive_precision)]
const ALPHA: [f32; 7] = [
    4.893_524_6e-3,
    6.372_619_3e-4,
    1.485_722_4e-5,
    5.122_297e-8,
    -8.604_671_5e-11,
    2.000_187_9e-13,
    -2.760_768_5e-16,
];
const BETA: [f32; 4] = [4.893_525e-3, 2.268_434_7e-3, 1.185_347_1e-4, 1.198_258_4e-6];

/// tanh of one value; branch-free (max/min, not `clamp`, which checks NaN order) so that a
/// loop over a slice vectorises.
#[inline(always)]
#[allow(clippy::manual_clamp)]
pub fn tanh_scalar(x: f32) -> f32 {
    let x = x.max(-CLAMP).min(CLAMP);
    let x2 = x * x;
    let p = (((((ALPHA[6] * x2 + ALPHA[5]) * x2 + ALPHA[4]) * x2 + ALPHA[3]) * x2 + ALPHA[2]) * x2
        + ALPHA[1])
        * x2
        + ALPHA[0];
    let q = ((BETA[3] * x2 + BETA[2]) * x2 + BETA[1]) * x2 + BETA[0];
    x * p / q
}

/// σ(x) = (1 + tanh(x/2)) / 2 of one value, with [`tanh_scalar`].
#[inline(always)]
pub fn sigmoid_scalar(x: f32) -> f32 {
    0.5 * tanh_scalar(0.5 * x) + 0.5
}

/// `f()`, compiled for AVX2 (twice SSE2's width) where the CPU has it: loops over slices in `f`
/// vectorise to the wider registers; the operations are the same, so are the results.
#[inline(always)]
fn vectorised<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        #[target_feature(enable = "avx2")]
        fn avx2<R>(f: impl FnOnce() -> R) -> R {
            f()
        }
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { avx2(f) };
    }
    f()
}

/// An elementwise activation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Nonlinearity {
    Identity,
    Tanh,
    Sigmoid,
    Relu,
}

impl Nonlinearity {
    /// act(z), in place.
    pub(crate) fn apply(self, z: &mut [f32]) {
        match self {
            Nonlinearity::Identity => {}
            Nonlinearity::Tanh => map(z, tanh_scalar),
            Nonlinearity::Sigmoid => map(z, sigmoid_scalar),
            Nonlinearity::Relu => map(z, |x| x.max(0.0)),
        }
    }

    /// grad · act′, in place, with act′ read from the output y.
    pub(crate) fn slope(self, grad: &mut [f32], y: &[f32]) {
        match self {
            Nonlinearity::Identity => {}
            Nonlinearity::Tanh => scale(grad, y, |y| 1.0 - y * y),
            Nonlinearity::Sigmoid => scale(grad, y, |y| y * (1.0 - y)),
            Nonlinearity::Relu => scale(grad, y, |y| (y > 0.0) as u8 as f32),
        }
    }
}

#[inline(always)]
fn map(z: &mut [f32], f: impl Fn(f32) -> f32) {
    vectorised(|| z.iter_mut().for_each(|z| *z = f(*z)))
}

/// g ← g · f(y).
#[inline(always)]
fn scale(grad: &mut [f32], y: &[f32], f: impl Fn(f32) -> f32) {
    vectorised(|| grad.iter_mut().zip(y).for_each(|(g, &y)| *g *= f(y)))
}

/// The values of `t` in a buffer of their own, to change in place (copied when `t` is a view
/// or shares its buffer).
pub(crate) fn owned(t: FlexTensor) -> FlexTensor {
    assert_eq!(t.dtype(), DType::F32, "f32 only");
    let mut own = t.to_contiguous();
    drop(t);
    let _ = own.storage_mut::<f32>(); // copies a buffer still shared
    own
}

#[backend_extension(Flex, Autodiff)]
pub trait ActivationOps: Backend {
    fn activate(x: FloatTensor<Self>, act: Nonlinearity) -> FloatTensor<Self>;
}

impl ActivationOps for Flex {
    fn activate(x: FlexTensor, act: Nonlinearity) -> FlexTensor {
        let mut y = owned(x);
        act.apply(y.storage_mut::<f32>());
        y
    }
}

#[derive(Debug)]
struct ActivationBackward(Nonlinearity);

impl Backward<Flex, 1> for ActivationBackward {
    /// The output y.
    type State = FlexTensor;

    fn backward(self, ops: Ops<Self::State, 1>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [node] = ops.parents;
        let mut grad = owned(grads.consume::<Flex>(&ops.node));
        self.0
            .slope(grad.storage_mut::<f32>(), ops.state.storage::<f32>());
        if let Some(node) = node {
            grads.register::<Flex>(node.id, grad);
        }
    }
}

impl<C: CheckpointStrategy> ActivationOps for Autodiff<Flex, C> {
    fn activate(x: FloatTensor<Self>, act: Nonlinearity) -> FloatTensor<Self> {
        let prepared = ActivationBackward(act)
            .prepare::<C>([x.node()])
            .compute_bound()
            .stateful();
        match prepared {
            OpsKind::Tracked(prep) => {
                let y = Flex::activate(x.into_primitive(), act);
                prep.finish(y.clone(), y)
            }
            OpsKind::UnTracked(prep) => prep.finish(Flex::activate(x.into_primitive(), act)),
        }
    }
}

/// act(x): the project's op on flex, burn's elsewhere.
pub fn activate<const D: usize>(x: Tensor<D>, act: Nonlinearity) -> Tensor<D> {
    if !crate::tensor::is_flex(&x.device()) {
        return activate_with_burn(x, act);
    }
    Tensor::from_dispatch(<Dispatch as ActivationOps>::activate(
        x.into_dispatch(),
        act,
    ))
}

/// act(x) with burn's own ops: the fallback on devices other than flex, and the tests'
/// reference.
pub fn activate_with_burn<const D: usize>(x: Tensor<D>, act: Nonlinearity) -> Tensor<D> {
    use burn::tensor::activation as burn_act;
    match act {
        Nonlinearity::Identity => x,
        Nonlinearity::Tanh => burn_act::tanh(x),
        Nonlinearity::Sigmoid => burn_act::sigmoid(x),
        Nonlinearity::Relu => burn_act::relu(x),
    }
}

pub fn tanh<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    activate(x, Nonlinearity::Tanh)
}

pub fn sigmoid<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    activate(x, Nonlinearity::Sigmoid)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_libm_tanh() {
        for i in -2000..=2000 {
            let x = i as f32 * 0.01;
            assert!((tanh_scalar(x) - x.tanh()).abs() < 5e-7, "x = {x}");
        }
    }

    #[test]
    fn value_and_gradient_match_burns_own_ops() {
        let device = Device::flex().autodiff();
        let data = [[-3.0f32, -0.5, 0.0, 0.7, 4.0]];
        for (ours, theirs) in [
            (
                tanh as fn(Tensor<2>) -> Tensor<2>,
                (|x| activate_with_burn(x, Nonlinearity::Tanh)) as fn(Tensor<2>) -> Tensor<2>,
            ),
            (sigmoid, |x| activate_with_burn(x, Nonlinearity::Sigmoid)),
            (
                |x| activate(x, Nonlinearity::Relu),
                |x| activate_with_burn(x, Nonlinearity::Relu),
            ),
        ] {
            let x1 = Tensor::<2>::from_floats(data, &device).require_grad();
            let x2 = Tensor::<2>::from_floats(data, &device).require_grad();
            let (y1, y2) = (ours(x1.clone()), theirs(x2.clone()));
            y1.clone()
                .to_data()
                .assert_approx_eq::<f32>(&y2.to_data(), burn::tensor::Tolerance::absolute(1e-6));
            // The loss weights every output differently, so a wrong slope shows.
            let c = Tensor::<2>::from_floats([[1.0, -2.0, 3.0, 0.5, 2.0]], &device);
            let (g1, g2) = (
                (y1 * c.clone()).sum().backward(),
                (theirs(x2.clone()) * c).sum().backward(),
            );
            x1.grad(&g1).unwrap().to_data().assert_approx_eq::<f32>(
                &x2.grad(&g2).unwrap().to_data(),
                burn::tensor::Tolerance::absolute(1e-5),
            );
        }
    }

    /// Five steps of a GRU cell, where outputs feed several ops and buffers are reused in
    /// place: values (with and without autodiff) and weight gradients as with burn's ops.
    #[test]
    fn recurrent_cell_matches_burns_own_ops() {
        type F = fn(Tensor<2>) -> Tensor<2>;
        let run = |sig: F, th: F, device: &Device| {
            let values = |n: usize, k: f32| -> Vec<f32> {
                (0..n)
                    .map(|i| ((i as f32 * k).sin() * 4e4).fract())
                    .collect()
            };
            let tensor = |n, k, shape: [usize; 2]| {
                Tensor::<2>::from_data(TensorData::new(values(n, k), shape), device)
            };
            let (mut wi, mut wh) = (tensor(27, 0.3, [3, 9]), tensor(27, 0.7, [3, 9]));
            if device.is_autodiff() {
                (wi, wh) = (wi.require_grad(), wh.require_grad());
            }
            let (mut h, s) = (Tensor::<2>::zeros([4, 3], device), 3);
            for t in 0..5 {
                let x = tensor(12, 0.1 + t as f32, [4, 3]);
                let (gi, gh) = (x.matmul(wi.clone()), h.clone().matmul(wh.clone()));
                let r = sig(gi.clone().narrow(1, 0, s) + gh.clone().narrow(1, 0, s));
                let z = sig(gi.clone().narrow(1, s, s) + gh.clone().narrow(1, s, s));
                let n = th(gi.narrow(1, 2 * s, s) + r * gh.narrow(1, 2 * s, s));
                h = (z.clone().neg() + 1.0) * n + z * h;
            }
            let mut out = crate::tensor::to_vec(h.clone());
            if device.is_autodiff() {
                let g = (h * tensor(12, 0.9, [4, 3])).sum().backward();
                out.extend(crate::tensor::to_vec(wi.grad(&g).unwrap()));
                out.extend(crate::tensor::to_vec(wh.grad(&g).unwrap()));
            }
            out
        };
        use burn::tensor::activation as burn_act;
        for device in [Device::flex(), Device::flex().autodiff()] {
            let ours = run(sigmoid, tanh, &device);
            let theirs = run(burn_act::sigmoid, burn_act::tanh, &device);
            assert_eq!(ours.len(), if device.is_autodiff() { 66 } else { 12 });
            for (a, b) in ours.iter().zip(&theirs) {
                assert!((a - b).abs() < 1e-5, "{a} vs {b}");
            }
        }
    }

    #[test]
    fn leaves_its_input_unchanged() {
        let x = Tensor::<1>::from_floats([-1.0, 0.5, 2.0], &Device::flex());
        let before = x.to_data();
        let _ = tanh(x.clone());
        x.to_data().assert_eq(&before, true);
    }
}
