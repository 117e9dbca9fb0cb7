//! A dense layer, y = act(x·W + b), as one autodiff op with a hand-written backward.
//!
//! Composed of burn's ops a layer records four (matmul, bias add, and two for the activation),
//! each with its own buffers and graph bookkeeping; on CartPole's 64-64 MLPs that bookkeeping,
//! not the arithmetic, is most of a gradient step. Here the forward is one matrix product onto
//! the bias and one pass for the activation, the backward one pass (act′ from y, bias
//! gradient) and the two products. It is implemented for Flex, the backend hwmrl builds with,
//! and autodiff over it; on any other device (`wgpu`) [`dense`] runs burn's own ops.

use burn::backend::autodiff::checkpoint::{base::Checkpointer, strategy::CheckpointStrategy};
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::autodiff::Autodiff;
use burn::backend::flex::FlexTensor;
use burn::backend::tensor::FloatTensor;
use burn::backend::{backend_extension, Backend, Dispatch, Flex};
use burn::nn::Linear;
use burn::prelude::*;
use burn::tensor::DType;

use crate::activation::{activate_with_burn, owned, Nonlinearity};

#[backend_extension(Flex, Autodiff)]
pub trait DenseOps: Backend {
    /// act(x·W + b) for x [rows, in], W [in, out], b [out].
    fn dense(
        x: FloatTensor<Self>,
        w: FloatTensor<Self>,
        b: FloatTensor<Self>,
        act: Nonlinearity,
    ) -> FloatTensor<Self>;
}

impl DenseOps for Flex {
    fn dense(x: FlexTensor, w: FlexTensor, b: FlexTensor, act: Nonlinearity) -> FlexTensor {
        let (rows, out) = (x.layout().shape()[0], w.layout().shape()[1]);
        let b = b.to_contiguous(); // covers its whole buffer
        let mut z: Vec<f32> = b.storage::<f32>().repeat(rows);
        matmul(&mut z, true, &x, &w);
        act.apply(&mut z);
        FlexTensor::from_data(TensorData::new(z, [rows, out]))
    }
}

/// out = a·b (`accumulate`: out += a·b) for 2-D f32 tensors, strided views included; `out` is
/// row-major. gemm as flex calls it, but into a buffer of our own: flex zeroes each op's
/// output and then copies it once more to align it.
pub(crate) fn matmul(out: &mut [f32], accumulate: bool, a: &FlexTensor, b: &FlexTensor) {
    let view = |t: &FlexTensor| {
        assert_eq!(t.dtype(), DType::F32, "dense: f32 only");
        let (l, s) = (t.layout(), t.layout().strides());
        assert_eq!(s.len(), 2, "dense: 2-D tensors only");
        let data = t.storage::<f32>();
        assert!(l.start_offset() < data.len().max(1));
        // SAFETY: the offset is inside the buffer (checked above).
        let ptr = unsafe { data.as_ptr().add(l.start_offset()) };
        (l.shape()[0], l.shape()[1], ptr, s[0], s[1])
    };
    let (m, k, a_ptr, a_rs, a_cs) = view(a);
    let (k2, n, b_ptr, b_rs, b_cs) = view(b);
    assert!(k == k2 && out.len() == m * n, "dense: shapes do not match");
    // flex's rule: both cores only for products of 192³ multiply-adds or more.
    let parallelism = match m * n * k >= 192 * 192 * 192 {
        true => gemm::Parallelism::Rayon(0),
        false => gemm::Parallelism::None,
    };
    // SAFETY: the views' shapes and strides are their tensors' own, which address only their
    // buffers; `out` holds m·n values with row stride n.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            out.as_mut_ptr(),
            1,
            n as isize,
            accumulate,
            a_ptr,
            a_cs,
            a_rs,
            b_ptr,
            b_cs,
            b_rs,
            accumulate as u8 as f32,
            1.0,
            false,
            false,
            false,
            parallelism,
        );
    }
}

/// a·b as a new tensor.
pub(crate) fn product(a: &FlexTensor, b: &FlexTensor) -> FlexTensor {
    let (m, n) = (a.layout().shape()[0], b.layout().shape()[1]);
    let mut out = vec![0.0f32; m * n];
    matmul(&mut out, false, a, b);
    FlexTensor::from_data(TensorData::new(out, [m, n]))
}

#[derive(Debug)]
struct DenseBackward {
    act: Nonlinearity,
}

impl Backward<Flex, 3> for DenseBackward {
    /// x, W and the output y.
    type State = (FlexTensor, FlexTensor, FlexTensor);

    fn backward(self, ops: Ops<Self::State, 3>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [node_x, node_w, node_b] = ops.parents;
        let (x, w, y) = ops.state;
        let mut gz = owned(grads.consume::<Flex>(&ops.node));
        self.act.slope(gz.storage_mut::<f32>(), y.storage::<f32>());
        if let Some(node) = node_b {
            let out = w.layout().shape()[1];
            let mut sum = vec![0.0f32; out];
            for row in gz.storage::<f32>().chunks(out) {
                for (s, &g) in sum.iter_mut().zip(row) {
                    *s += g;
                }
            }
            let sum = FlexTensor::from_data(TensorData::new(sum, [out]));
            grads.register::<Flex>(node.id, sum);
        }
        if let Some(node) = node_w {
            grads.register::<Flex>(node.id, product(&x.transpose(0, 1), &gz));
        }
        if let Some(node) = node_x {
            grads.register::<Flex>(node.id, product(&gz, &w.transpose(0, 1)));
        }
    }
}

impl<C: CheckpointStrategy> DenseOps for Autodiff<Flex, C> {
    fn dense(
        x: FloatTensor<Self>,
        w: FloatTensor<Self>,
        b: FloatTensor<Self>,
        act: Nonlinearity,
    ) -> FloatTensor<Self> {
        let prepared = (DenseBackward { act })
            .prepare::<C>([x.node(), w.node(), b.node()])
            .compute_bound()
            .stateful();
        match prepared {
            OpsKind::Tracked(prep) => {
                let (x, w) = (x.primitive().clone(), w.primitive().clone());
                let y = Flex::dense(x.clone(), w.clone(), b.into_primitive(), act);
                prep.finish((x, w, y.clone()), y)
            }
            OpsKind::UnTracked(prep) => prep.finish(Flex::dense(
                x.into_primitive(),
                w.into_primitive(),
                b.into_primitive(),
                act,
            )),
        }
    }
}

/// act(x·W + b) for x [rows, in], W [in, out], b [out]: one op on flex, burn's elsewhere.
pub fn dense(x: Tensor<2>, w: Tensor<2>, b: Tensor<1>, act: Nonlinearity) -> Tensor<2> {
    if !crate::tensor::is_flex(&x.device()) {
        return dense_with_burn(x, w, b, act);
    }
    Tensor::from_dispatch(<Dispatch as DenseOps>::dense(
        x.into_dispatch(),
        w.into_dispatch(),
        b.into_dispatch(),
        act,
    ))
}

/// act(x·W + b) with burn's own ops: the fallback on devices other than flex, and the tests'
/// reference.
pub fn dense_with_burn(x: Tensor<2>, w: Tensor<2>, b: Tensor<1>, act: Nonlinearity) -> Tensor<2> {
    activate_with_burn(x.matmul(w) + b.unsqueeze_dim::<2>(0), act)
}

/// `layer` (which has a bias) followed by `act`.
pub fn dense_layer(layer: &Linear, x: Tensor<2>, act: Nonlinearity) -> Tensor<2> {
    let bias = layer.bias.as_ref().expect("dense layers have biases");
    dense(x, layer.weight.val(), bias.val(), act)
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Tolerance;

    /// burn's own ops: the fallback off flex.
    use super::dense_with_burn as reference;

    const NONLINEARITIES: [Nonlinearity; 4] = [
        Nonlinearity::Identity,
        Nonlinearity::Tanh,
        Nonlinearity::Sigmoid,
        Nonlinearity::Relu,
    ];

    fn close(a: Tensor<2>, b: Tensor<2>) {
        a.to_data()
            .assert_approx_eq::<f32>(&b.to_data(), Tolerance::absolute(1e-5));
    }

    #[test]
    fn value_and_gradients_match_burns_own_ops() {
        let device = Device::flex().autodiff();
        let values =
            |n: usize, k: f32| -> Vec<f32> { (0..n).map(|i| (i as f32 * k).sin() * 1.5).collect() };
        // x arrives transposed (a strided view), and the loss weights each output differently.
        let xt = Tensor::<2>::from_data(TensorData::new(values(15, 0.7), [3, 5]), &device);
        let w = Tensor::<2>::from_data(TensorData::new(values(12, 1.3), [3, 4]), &device);
        let b = Tensor::<1>::from_data(TensorData::new(values(4, 2.1), [4]), &device);
        let c = Tensor::<2>::from_data(TensorData::new(values(20, 0.3), [5, 4]), &device);
        for act in NONLINEARITIES {
            let leaves = || {
                (
                    xt.clone().require_grad(),
                    w.clone().require_grad(),
                    b.clone().require_grad(),
                )
            };
            let (x1, w1, b1) = leaves();
            let (x2, w2, b2) = leaves();
            let ours = dense(x1.clone().transpose(), w1.clone(), b1.clone(), act);
            let theirs = reference(x2.clone().transpose(), w2.clone(), b2.clone(), act);
            close(ours.clone(), theirs.clone());
            let g1 = (ours * c.clone()).sum().backward();
            let g2 = (theirs * c.clone()).sum().backward();
            close(x1.grad(&g1).unwrap(), x2.grad(&g2).unwrap());
            close(w1.grad(&g1).unwrap(), w2.grad(&g2).unwrap());
            let bias = |b: &Tensor<1>, g| b.grad(g).unwrap().unsqueeze_dim::<2>(0);
            close(bias(&b1, &g1), bias(&b2, &g2));
            assert!(w1.grad(&g1).unwrap().abs().sum().into_scalar::<f32>() > 0.1);
        }
    }

    #[test]
    fn runs_without_autodiff() {
        let device = Device::flex();
        let x = Tensor::<2>::from_floats([[1.0, -2.0], [0.5, 3.0]], &device);
        let w = Tensor::<2>::from_floats([[0.3, -0.1, 2.0], [0.7, 0.2, -1.0]], &device);
        let b = Tensor::<1>::from_floats([0.1, 0.0, -0.5], &device);
        for act in NONLINEARITIES {
            close(
                dense(x.clone(), w.clone(), b.clone(), act),
                reference(x.clone(), w.clone(), b.clone(), act),
            );
        }
        // Large enough for the product to run on every core.
        let n = 200;
        let big = |k: f32| {
            let v = (0..n * n)
                .map(|i| ((i as f32 * k).sin() * 4e4).fract() * 0.2)
                .collect();
            Tensor::<2>::from_data(TensorData::new(v, [n, n]), &device)
        };
        let (x, w) = (big(0.37), big(0.11));
        let b = Tensor::<1>::zeros([n], &device);
        let (ours, theirs) = (
            dense(x.clone(), w.clone(), b.clone(), Nonlinearity::Tanh),
            reference(x, w, b, Nonlinearity::Tanh),
        );
        assert!(theirs.clone().abs().max().into_scalar::<f32>() > 0.1);
        close(ours, theirs);
    }
}
