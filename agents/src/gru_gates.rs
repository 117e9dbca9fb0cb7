//! A GRU step's gates, h′ = (1 − z)·n + z·h, as one autodiff op with a hand-written backward.
//!
//! From the input and hidden projections gi = x·W_i + b_i and gh = h·W_h + b_h (each
//! [batch, 3·size], gate blocks r | z | n), with PyTorch's equations:
//! r = σ(gi_r + gh_r), z = σ(gi_z + gh_z), n = tanh(gi_n + r·gh_n). Composed of burn's ops a
//! step records about seventeen (six narrows, the adds, two sigmoids, a tanh, the products)
//! on [batch, size] tensors, so its autodiff bookkeeping, not the arithmetic, is most of it;
//! the recurrent agents run a step per env step in `act` and per sequence step in the update.
//! Here the forward is one pass, the backward one pass that recomputes the gates. Implemented
//! for Flex, the backend hwmrl builds with, and autodiff over it, like [`crate::dense`]; on any
//! other device (`wgpu`) [`gru_gates`] runs burn's own ops.

use burn::backend::autodiff::checkpoint::{base::Checkpointer, strategy::CheckpointStrategy};
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::autodiff::Autodiff;
use burn::backend::flex::FlexTensor;
use burn::backend::tensor::FloatTensor;
use burn::backend::{backend_extension, Backend, Dispatch, Flex};
use burn::prelude::*;
use burn::tensor::DType;

use crate::activation::{sigmoid, sigmoid_scalar, tanh, tanh_scalar};

#[backend_extension(Flex, Autodiff)]
pub trait GruGatesOps: Backend {
    /// h′ for gi, gh [batch, 3·size] and h [batch, size].
    fn gru_gates(
        gi: FloatTensor<Self>,
        gh: FloatTensor<Self>,
        h: FloatTensor<Self>,
    ) -> FloatTensor<Self>;
}

/// One row's gates at column k: (r, z, n).
#[inline(always)]
fn gates(gi: &[f32], gh: &[f32], s: usize, k: usize) -> (f32, f32, f32) {
    let r = sigmoid_scalar(gi[k] + gh[k]);
    let z = sigmoid_scalar(gi[s + k] + gh[s + k]);
    let n = tanh_scalar(gi[2 * s + k] + r * gh[2 * s + k]);
    (r, z, n)
}

/// `t` with its values contiguous (a row range of a larger tensor already is, uncopied), to
/// read with [`flat`].
fn contiguous(t: FlexTensor) -> FlexTensor {
    assert_eq!(t.dtype(), DType::F32, "gru_gates: f32 only");
    match t.as_slice::<f32>() {
        Some(_) => t,
        None => t.to_contiguous(),
    }
}

fn flat(t: &FlexTensor) -> &[f32] {
    t.as_slice::<f32>().expect("made contiguous")
}

impl GruGatesOps for Flex {
    fn gru_gates(gi: FlexTensor, gh: FlexTensor, h: FlexTensor) -> FlexTensor {
        let (rows, s) = (h.layout().shape()[0], h.layout().shape()[1]);
        let (gi, gh, h) = (contiguous(gi), contiguous(gh), contiguous(h));
        let (gi, gh, hv) = (flat(&gi), flat(&gh), flat(&h));
        assert!(
            gi.len() == rows * 3 * s && gh.len() == gi.len(),
            "gru_gates: shapes"
        );
        let mut out = vec![0.0f32; rows * s];
        for (row, o) in out.chunks_mut(s).enumerate() {
            let (gi, gh) = (&gi[row * 3 * s..][..3 * s], &gh[row * 3 * s..][..3 * s]);
            for (k, o) in o.iter_mut().enumerate() {
                let (_, z, n) = gates(gi, gh, s, k);
                *o = (-z + 1.0) * n + z * hv[row * s + k];
            }
        }
        FlexTensor::from_data(TensorData::new(out, [rows, s]))
    }
}

#[derive(Debug)]
struct GruGatesBackward;

impl Backward<Flex, 3> for GruGatesBackward {
    /// gi, gh and h.
    type State = (FlexTensor, FlexTensor, FlexTensor);

    fn backward(self, ops: Ops<Self::State, 3>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [node_gi, node_gh, node_h] = ops.parents;
        let (gi, gh, h) = ops.state;
        let (rows, s) = (h.layout().shape()[0], h.layout().shape()[1]);
        let g = contiguous(grads.consume::<Flex>(&ops.node));
        let (gi, gh, h) = (contiguous(gi), contiguous(gh), contiguous(h));
        let (g, gi, gh, h) = (flat(&g), flat(&gi), flat(&gh), flat(&h));
        // ∂/∂gi and ∂/∂gh differ only in the n block (gh_n enters multiplied by r).
        let mut d_gi = vec![0.0f32; rows * 3 * s];
        let mut d_gh = vec![0.0f32; rows * 3 * s];
        let mut d_h = vec![0.0f32; rows * s];
        for row in 0..rows {
            let (gi, gh) = (&gi[row * 3 * s..][..3 * s], &gh[row * 3 * s..][..3 * s]);
            let (d_gi, d_gh) = (
                &mut d_gi[row * 3 * s..][..3 * s],
                &mut d_gh[row * 3 * s..][..3 * s],
            );
            for k in 0..s {
                let (r, z, n) = gates(gi, gh, s, k);
                let (g, hk) = (g[row * s + k], h[row * s + k]);
                d_h[row * s + k] = g * z;
                let d_n = g * (-z + 1.0) * (1.0 - n * n);
                let d_z = g * (hk - n) * z * (1.0 - z);
                let d_r = d_n * gh[2 * s + k] * r * (1.0 - r);
                d_gi[k] = d_r;
                d_gi[s + k] = d_z;
                d_gi[2 * s + k] = d_n;
                d_gh[k] = d_r;
                d_gh[s + k] = d_z;
                d_gh[2 * s + k] = d_n * r;
            }
        }
        let tensor =
            |v: Vec<f32>, cols: usize| FlexTensor::from_data(TensorData::new(v, [rows, cols]));
        if let Some(node) = node_gi {
            grads.register::<Flex>(node.id, tensor(d_gi, 3 * s));
        }
        if let Some(node) = node_gh {
            grads.register::<Flex>(node.id, tensor(d_gh, 3 * s));
        }
        if let Some(node) = node_h {
            grads.register::<Flex>(node.id, tensor(d_h, s));
        }
    }
}

impl<C: CheckpointStrategy> GruGatesOps for Autodiff<Flex, C> {
    fn gru_gates(
        gi: FloatTensor<Self>,
        gh: FloatTensor<Self>,
        h: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        let prepared = GruGatesBackward
            .prepare::<C>([gi.node(), gh.node(), h.node()])
            .compute_bound()
            .stateful();
        let (gi, gh, h) = (gi.into_primitive(), gh.into_primitive(), h.into_primitive());
        match prepared {
            OpsKind::Tracked(prep) => {
                let out = Flex::gru_gates(gi.clone(), gh.clone(), h.clone());
                prep.finish((gi, gh, h), out)
            }
            OpsKind::UnTracked(prep) => prep.finish(Flex::gru_gates(gi, gh, h)),
        }
    }
}

/// h′ from gi, gh [batch, 3·size] and h [batch, size]: one op on flex, burn's elsewhere.
pub fn gru_gates(gi: Tensor<2>, gh: Tensor<2>, h: Tensor<2>) -> Tensor<2> {
    if !crate::tensor::is_flex(&h.device()) {
        return gru_gates_with_burn(gi, gh, h);
    }
    Tensor::from_dispatch(<Dispatch as GruGatesOps>::gru_gates(
        gi.into_dispatch(),
        gh.into_dispatch(),
        h.into_dispatch(),
    ))
}

/// The same with burn's own ops: the fallback on devices other than flex, and the tests'
/// reference.
pub fn gru_gates_with_burn(gi: Tensor<2>, gh: Tensor<2>, h: Tensor<2>) -> Tensor<2> {
    let s = h.dims()[1];
    let r = sigmoid(gi.clone().narrow(1, 0, s) + gh.clone().narrow(1, 0, s));
    let z = sigmoid(gi.clone().narrow(1, s, s) + gh.clone().narrow(1, s, s));
    let n = tanh(gi.narrow(1, 2 * s, s) + r * gh.narrow(1, 2 * s, s));
    (z.clone().neg() + 1.0) * n + z * h
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Tolerance;

    fn close(a: Tensor<2>, b: Tensor<2>) {
        a.to_data()
            .assert_approx_eq::<f32>(&b.to_data(), Tolerance::absolute(1e-5));
    }

    fn values(n: usize, k: f32) -> Vec<f32> {
        (0..n).map(|i| (i as f32 * k).sin() * 2.0).collect()
    }

    #[test]
    fn value_and_gradients_match_burns_own_ops() {
        let device = Device::flex().autodiff();
        let (rows, s) = (3, 5);
        let t = |v: Vec<f32>, cols: usize| {
            Tensor::<2>::from_data(TensorData::new(v, [rows, cols]), &device)
        };
        // gh arrives as a narrowed view, as a projection's slice would.
        let gi = t(values(rows * 3 * s, 0.7), 3 * s);
        let gh_wide = t(values(rows * 4 * s, 1.3), 4 * s);
        let h = t(values(rows * s, 2.1), s);
        let c = t(values(rows * s, 0.3), s);
        let leaves = || {
            (
                gi.clone().require_grad(),
                gh_wide.clone().require_grad(),
                h.clone().require_grad(),
            )
        };
        let ((gi1, gh1, h1), (gi2, gh2, h2)) = (leaves(), leaves());
        let ours = gru_gates(gi1.clone(), gh1.clone().narrow(1, s, 3 * s), h1.clone());
        let theirs = gru_gates_with_burn(gi2.clone(), gh2.clone().narrow(1, s, 3 * s), h2.clone());
        close(ours.clone(), theirs.clone());
        let g1 = (ours * c.clone()).sum().backward();
        let g2 = (theirs * c).sum().backward();
        close(gi1.grad(&g1).unwrap(), gi2.grad(&g2).unwrap());
        close(gh1.grad(&g1).unwrap(), gh2.grad(&g2).unwrap());
        close(h1.grad(&g1).unwrap(), h2.grad(&g2).unwrap());
        for grad in [gi1.grad(&g1), gh1.grad(&g1), h1.grad(&g1)] {
            assert!(grad.unwrap().abs().sum().into_scalar::<f32>() > 0.1);
        }
    }

    #[test]
    fn runs_without_autodiff() {
        let device = Device::flex();
        let t = |v: Vec<f32>, cols: usize| {
            Tensor::<2>::from_data(TensorData::new(v, [2, cols]), &device)
        };
        let (gi, gh, h) = (
            t(values(12, 0.4), 6),
            t(values(12, 0.9), 6),
            t(values(4, 1.7), 2),
        );
        close(
            gru_gates(gi.clone(), gh.clone(), h.clone()),
            gru_gates_with_burn(gi, gh, h),
        );
    }
}
