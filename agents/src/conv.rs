//! A 2-D convolution with its bias and activation, y = act(conv(x, W) + b), as one autodiff op:
//! im2col and one matrix product forward, two products and a col2im backward.
//!
//! Why hand-written: at the encoder's shapes (4 → 16 → 32 → 32 channels, 3×3 / 2, 32² px,
//! batches of 16 envs in a rollout and 256 rows in an update) flex's convolution spent most of
//! a training step outside arithmetic: its small-channel path (the RGB-D layer) walks each
//! input plane once per output channel, strided, and its im2col path converts every input to
//! NHWC, zeroes its outputs and records bias and activation as separate ops. Here each layer is
//! one im2col pass, one `gemm` call (the crate flex itself uses) and the activation in place.
//! The layout stays NCHW, so parameters and checkpoints are those of burn's `Conv2d`. On any
//! device other than flex (`wgpu`) it runs burn's own convolution ([`conv2d_act_with_burn`]).

use burn::backend::autodiff::checkpoint::{base::Checkpointer, strategy::CheckpointStrategy};
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::autodiff::Autodiff;
use burn::backend::flex::FlexTensor;
use burn::backend::tensor::FloatTensor;
use burn::backend::{backend_extension, Backend, Dispatch, Flex};
use burn::nn::conv::Conv2d;
use burn::nn::PaddingConfig2d;
use burn::prelude::*;
use burn::tensor::DType;

use rayon::prelude::*;

use crate::activation::{activate_with_burn, owned, Nonlinearity};
use crate::dense::{matmul, product};

/// im2col and col2im values per parallel task: below this a layer's copy stays on one thread.
const TASK_VALUES: usize = 1 << 15;

/// Stride and (symmetric) zero padding of a square-kernel convolution.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Window {
    pub stride: usize,
    pub pad: usize,
}

/// Every size of one convolution, read off its input and weight shapes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Shape {
    batch: usize,
    c_in: usize,
    h: usize,
    w: usize,
    c_out: usize,
    k: usize,
    oh: usize,
    ow: usize,
    win: Window,
}

impl Shape {
    fn of(x: &FlexTensor, weight: &FlexTensor, win: Window) -> Self {
        let (xs, ws) = (x.layout().shape(), weight.layout().shape());
        assert!(xs.len() == 4 && ws.len() == 4, "conv: 4-D input and weight");
        assert!(
            ws[1] == xs[1] && ws[2] == ws[3],
            "conv: [c_out, c_in, k, k] weight"
        );
        let k = ws[2];
        let side = |s: usize| (s + 2 * win.pad - k) / win.stride + 1;
        assert!(
            xs[2] + 2 * win.pad >= k && xs[3] + 2 * win.pad >= k,
            "conv: kernel too large"
        );
        Self {
            batch: xs[0],
            c_in: xs[1],
            h: xs[2],
            w: xs[3],
            c_out: ws[0],
            k,
            oh: side(xs[2]),
            ow: side(xs[3]),
            win,
        }
    }

    /// Output positions per image.
    fn positions(&self) -> usize {
        self.oh * self.ow
    }

    /// Length of one im2col row: c_in · k · k.
    fn patch(&self) -> usize {
        self.c_in * self.k * self.k
    }

    fn rows(&self) -> usize {
        self.batch * self.positions()
    }

    /// The outputs `o` along a side of length `n` whose input `o·stride + j − pad` is inside
    /// it, for kernel offset `j`: a range `lo..hi` and the input coordinate at `lo`.
    fn valid(&self, j: usize, n: usize, outputs: usize) -> (usize, usize, usize) {
        let (s, pad) = (self.win.stride, self.win.pad);
        let lo = pad.saturating_sub(j).div_ceil(s);
        let hi = (n + pad).saturating_sub(j).div_ceil(s).min(outputs);
        (lo, hi.max(lo), (lo * s + j).saturating_sub(pad))
    }

    /// Values of one image's input [c_in, h, w].
    fn image(&self) -> usize {
        self.c_in * self.h * self.w
    }

    /// Calls `f(at, src, n)` for each run of image `b` in row `p` of the transposed im2col
    /// matrix [patch, rows] (rows are output positions (b, oy, ox)): `n` entries from `at` on,
    /// contiguous, read from the image's input at `src`, `src + stride`, … Zero padding is the
    /// entries no run covers.
    fn runs(&self, b: usize, p: usize, mut f: impl FnMut(usize, usize, usize)) {
        let (ci, ky, kx) = (p / (self.k * self.k), p / self.k % self.k, p % self.k);
        let (y_lo, y_hi, iy_lo) = self.valid(ky, self.h, self.oh);
        let (x_lo, x_hi, ix_lo) = self.valid(kx, self.w, self.ow);
        for oy in y_lo..y_hi {
            let iy = iy_lo + (oy - y_lo) * self.win.stride;
            let at = (b * self.oh + oy) * self.ow + x_lo;
            f(at, (ci * self.h + iy) * self.w + ix_lo, x_hi - x_lo);
        }
    }

    /// The transposed im2col matrix [patch, rows] of an NCHW input, a row per task.
    fn im2col(&self, x: &[f32]) -> Vec<f32> {
        let (rows, s) = (self.rows(), self.win.stride);
        let mut col = vec![0.0f32; self.patch() * rows];
        col.par_chunks_mut(rows)
            .with_min_len(TASK_VALUES.div_ceil(rows))
            .enumerate()
            .for_each(|(p, row)| {
                for (b, image) in x.chunks(self.image()).enumerate() {
                    self.runs(b, p, |at, src, n| {
                        let from = image[src..].iter().step_by(s);
                        row[at..at + n]
                            .iter_mut()
                            .zip(from)
                            .for_each(|(c, &v)| *c = v);
                    });
                }
            });
        col
    }

    /// The NCHW gradient of the input from that of its transposed im2col matrix (overlapping
    /// windows add), an image per task.
    fn col2im(&self, col: &[f32]) -> Vec<f32> {
        let (rows, s) = (self.rows(), self.win.stride);
        let mut x = vec![0.0f32; self.batch * self.image()];
        x.par_chunks_mut(self.image())
            .with_min_len(TASK_VALUES.div_ceil(self.patch() * self.positions()))
            .enumerate()
            .for_each(|(b, image)| {
                for (p, row) in col.chunks(rows).enumerate() {
                    self.runs(b, p, |at, dst, n| {
                        let to = image[dst..].iter_mut().step_by(s);
                        to.zip(&row[at..at + n]).for_each(|(v, &c)| *v += c);
                    });
                }
            });
        x
    }

    /// Swaps the two outer axes of `[a, b, positions]` values (each run of `positions` stays
    /// contiguous): [c_out, batch, P] ↔ [batch, c_out, P].
    fn swap_outer(&self, values: &[f32], a: usize, b: usize) -> Vec<f32> {
        let p = self.positions();
        let mut out = vec![0.0f32; values.len()];
        for (i, run) in values.chunks(p).enumerate() {
            let (ia, ib) = (i / b, i % b);
            out[(ib * a + ia) * p..][..p].copy_from_slice(run);
        }
        out
    }
}

fn tensor(values: Vec<f32>, shape: impl Into<Vec<usize>>) -> FlexTensor {
    FlexTensor::from_data(TensorData::new(values, shape.into()))
}

/// The weight [c_out, c_in, k, k] as the matrix [c_out, patch] (a view when contiguous).
fn weight_matrix(weight: &FlexTensor, s: &Shape) -> FlexTensor {
    weight.to_contiguous().reshape([s.c_out, s.patch()].into())
}

/// The transposed im2col matrix [patch, rows] of `x`.
fn im2col(x: &FlexTensor, s: &Shape) -> FlexTensor {
    tensor(s.im2col(x.to_contiguous().storage()), [s.patch(), s.rows()])
}

/// The forward pass, and the shape the backward needs.
fn forward(
    x: &FlexTensor,
    weight: &FlexTensor,
    bias: &FlexTensor,
    win: Window,
    act: Nonlinearity,
) -> (FlexTensor, Shape) {
    assert_eq!(x.dtype(), DType::F32, "conv: f32 only");
    let s = Shape::of(x, weight, win);
    let col = im2col(x, &s);
    // z = W·col + b as [c_out, rows]: one product for the whole batch.
    let bias = bias.to_contiguous();
    let mut z: Vec<f32> = (bias.storage::<f32>().iter())
        .flat_map(|&b| std::iter::repeat_n(b, s.rows()))
        .collect();
    matmul(&mut z, true, &weight_matrix(weight, &s), &col);
    act.apply(&mut z);
    let y = s.swap_outer(&z, s.c_out, s.batch);
    (tensor(y, [s.batch, s.c_out, s.oh, s.ow]), s)
}

#[backend_extension(Flex, Autodiff)]
pub trait ConvOps: Backend {
    /// act(conv(x, W) + b) for x [batch, c_in, h, w], W [c_out, c_in, k, k], b [c_out].
    fn conv2d_act(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        win: Window,
        act: Nonlinearity,
    ) -> FloatTensor<Self>;
}

impl ConvOps for Flex {
    fn conv2d_act(
        x: FlexTensor,
        weight: FlexTensor,
        bias: FlexTensor,
        win: Window,
        act: Nonlinearity,
    ) -> FlexTensor {
        forward(&x, &weight, &bias, win, act).0
    }
}

#[derive(Debug)]
struct ConvBackward {
    act: Nonlinearity,
    shape: Shape,
}

impl Backward<Flex, 3> for ConvBackward {
    /// The input x, W and the output y. The backward redoes x's im2col rather than keep it:
    /// for a 3×3 kernel at stride 1 it is 9 times x, which held most of an update's memory at
    /// 128² with the ResNet trunk; the copy is cheap next to the products.
    type State = (FlexTensor, FlexTensor, FlexTensor);

    fn backward(self, ops: Ops<Self::State, 3>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [node_x, node_w, node_b] = ops.parents;
        let (x, weight, y) = ops.state;
        let s = self.shape;
        let mut gy = owned(grads.consume::<Flex>(&ops.node));
        self.act.slope(gy.storage_mut::<f32>(), y.storage::<f32>());
        // The output's gradient as [c_out, rows], the layout of the forward's product.
        let gz = s.swap_outer(gy.storage::<f32>(), s.batch, s.c_out);
        if let Some(node) = node_b {
            let sum = gz.chunks(s.rows()).map(|row| row.iter().sum()).collect();
            grads.register::<Flex>(node.id, tensor(sum, [s.c_out]));
        }
        let gz = tensor(gz, [s.c_out, s.rows()]);
        if let Some(node) = node_w {
            // As its transpose col·gzᵀ [patch, c_out], so that gemm packs gz rather than col
            // (2-9 times larger): packing col was a quarter of an hwm_nav perf profile, and
            // ppo_nav's update is faster this way (docs/measurements-2026-12.md).
            let gw_t = product(&im2col(&x, &s), &gz.transpose(0, 1));
            let gw = gw_t.transpose(0, 1).to_contiguous();
            grads.register::<Flex>(node.id, gw.reshape([s.c_out, s.c_in, s.k, s.k].into()));
        }
        if let Some(node) = node_x {
            let gcol = product(&weight_matrix(&weight, &s).transpose(0, 1), &gz);
            let gx = s.col2im(gcol.storage::<f32>());
            grads.register::<Flex>(node.id, tensor(gx, [s.batch, s.c_in, s.h, s.w]));
        }
    }
}

impl<C: CheckpointStrategy> ConvOps for Autodiff<Flex, C> {
    fn conv2d_act(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        win: Window,
        act: Nonlinearity,
    ) -> FloatTensor<Self> {
        let nodes = [x.node(), weight.node(), bias.node()];
        let (xp, wp, bp) = (x.primitive(), weight.primitive(), bias.primitive());
        let (y, shape) = forward(xp, wp, bp, win, act);
        match (ConvBackward { act, shape })
            .prepare::<C>(nodes)
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => prep.finish((xp.clone(), wp.clone(), y.clone()), y),
            OpsKind::UnTracked(prep) => prep.finish(y),
        }
    }
}

/// act(conv(x, W) + b) for x [batch, c_in, h, w], W [c_out, c_in, k, k], b [c_out].
pub fn conv2d_act(
    x: Tensor<4>,
    weight: Tensor<4>,
    bias: Tensor<1>,
    win: Window,
    act: Nonlinearity,
) -> Tensor<4> {
    if !crate::tensor::is_flex(&x.device()) {
        return conv2d_act_with_burn(x, weight, bias, win, act);
    }
    Tensor::from_dispatch(<Dispatch as ConvOps>::conv2d_act(
        x.into_dispatch(),
        weight.into_dispatch(),
        bias.into_dispatch(),
        win,
        act,
    ))
}

/// act(conv(x, W) + b) with burn's own ops: the fallback on devices other than flex, and the
/// tests' reference.
pub fn conv2d_act_with_burn(
    x: Tensor<4>,
    weight: Tensor<4>,
    bias: Tensor<1>,
    win: Window,
    act: Nonlinearity,
) -> Tensor<4> {
    let (s, p) = (win.stride, win.pad);
    let options = burn::tensor::ops::ConvOptions::new([s, s], [p, p], [1, 1], 1);
    activate_with_burn(
        burn::tensor::module::conv2d(x, weight, Some(bias), options),
        act,
    )
}

/// `layer` followed by `act`. The layer is one the agents build: a square kernel and stride,
/// symmetric explicit (or no) padding, a bias, no dilation or groups.
pub fn conv_layer(layer: &Conv2d, x: Tensor<4>, act: Nonlinearity) -> Tensor<4> {
    let pad = match layer.padding {
        PaddingConfig2d::Valid => 0,
        PaddingConfig2d::Explicit(t, l, b, r) if t == l && t == b && t == r => t,
        ref p => panic!("conv_layer: padding {p:?} is not symmetric"),
    };
    assert!(
        layer.stride[0] == layer.stride[1] && layer.dilation == [1, 1] && layer.groups == 1,
        "conv_layer: square stride, no dilation or groups"
    );
    let bias = layer.bias.as_ref().expect("conv layers have biases");
    let win = Window {
        stride: layer.stride[0],
        pad,
    };
    conv2d_act(x, layer.weight.val(), bias.val(), win, act)
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::nn::conv::Conv2dConfig;
    use burn::tensor::activation::relu;
    use burn::tensor::Tolerance;

    fn values(shape: [usize; 4], k: f32, device: &Device) -> Tensor<4> {
        let n = shape.iter().product();
        let v = (0..n).map(|i| (i as f32 * k).sin() * 1.5).collect();
        Tensor::from_data(TensorData::new(v, shape), device)
    }

    /// Equal but for summation order: the weight gradient of the large case sums 10,240 rows.
    fn close<const D: usize>(a: Tensor<D>, b: Tensor<D>) {
        a.to_data()
            .assert_approx_eq::<f32>(&b.to_data(), Tolerance::rel_abs(1e-4, 5e-4));
    }

    /// burn's own convolution, bias and activation.
    fn reference(layer: &Conv2d, x: Tensor<4>, act: Nonlinearity) -> Tensor<4> {
        let y = layer.forward(x);
        match act {
            Nonlinearity::Relu => relu(y),
            _ => y,
        }
    }

    #[test]
    fn value_and_gradients_match_burns_conv2d() {
        let device = Device::flex().autodiff();
        // (batch, c_in, c_out, kernel, stride, pad, side): the encoder's layers (the first at a
        // size whose im2col and col2im split into parallel tasks), a stem and a skip.
        let cases = [
            (40, 4, 16, 3, 2, 1, 32),
            (3, 16, 32, 3, 2, 1, 8),
            (3, 3, 5, 3, 1, 1, 6),
            (3, 2, 6, 7, 2, 3, 11),
            (3, 6, 4, 1, 2, 0, 7),
            (3, 2, 3, 3, 1, 0, 5),
        ];
        for (batch, c_in, c_out, k, stride, pad, side) in cases {
            let mut layer = Conv2dConfig::new([c_in, c_out], [k, k])
                .with_stride([stride, stride])
                .with_padding(PaddingConfig2d::Explicit(pad, pad, pad, pad))
                .init(&device);
            layer.weight = layer
                .weight
                .map(|_| values([c_out, c_in, k, k], 0.37, &device).require_grad());
            let x = values([batch, c_in, side, side], 0.71, &device);
            let out = reference(&layer, x.clone(), Nonlinearity::Identity).dims();
            // The loss weights each output differently, so every gradient entry is checked.
            let c = values(out, 0.13, &device);
            for act in [Nonlinearity::Identity, Nonlinearity::Relu] {
                let (x1, x2) = (x.clone().require_grad(), x.clone().require_grad());
                let ours = conv_layer(&layer, x1.clone(), act);
                let theirs = reference(&layer, x2.clone(), act);
                close(ours.clone(), theirs.clone());
                let g1 = (ours * c.clone()).sum().backward();
                let g2 = (theirs * c.clone()).sum().backward();
                close(x1.grad(&g1).unwrap(), x2.grad(&g2).unwrap());
                let w = layer.weight.val();
                close(w.grad(&g1).unwrap(), w.grad(&g2).unwrap());
                let b = layer.bias.as_ref().unwrap().val();
                close(b.grad(&g1).unwrap(), b.grad(&g2).unwrap());
                assert!(w.grad(&g1).unwrap().abs().sum().into_scalar::<f32>() > 0.1);
            }
        }
    }

    /// What runs off flex is burn's own layer.
    #[test]
    fn the_fallback_is_burns_conv2d() {
        let device = Device::flex();
        for (stride, pad) in [(2, 1), (1, 0)] {
            let layer = Conv2dConfig::new([3, 5], [3, 3])
                .with_stride([stride, stride])
                .with_padding(PaddingConfig2d::Explicit(pad, pad, pad, pad))
                .init(&device);
            let x = values([2, 3, 9, 9], 0.71, &device);
            let bias = layer.bias.as_ref().unwrap().val();
            let win = Window { stride, pad };
            let ours =
                conv2d_act_with_burn(x.clone(), layer.weight.val(), bias, win, Nonlinearity::Relu);
            close(ours, reference(&layer, x, Nonlinearity::Relu));
        }
    }

    #[test]
    fn runs_without_autodiff_and_without_an_input_gradient() {
        let layer = |device: &Device| {
            Conv2dConfig::new([4, 8], [3, 3])
                .with_stride([2, 2])
                .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
                .init(device)
        };
        let device = Device::flex();
        let (plain, x) = (layer(&device), values([2, 4, 10, 10], 0.3, &device));
        close(
            conv_layer(&plain, x.clone(), Nonlinearity::Relu),
            reference(&plain, x, Nonlinearity::Relu),
        );
        // An observation is no leaf: only the parameters get gradients.
        let device = Device::flex().autodiff();
        let layer = layer(&device);
        let x = values([2, 4, 10, 10], 0.3, &device);
        let g = conv_layer(&layer, x, Nonlinearity::Relu).sum().backward();
        assert!(layer.weight.val().grad(&g).is_some());
    }
}
