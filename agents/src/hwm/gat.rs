//! A 2-layer graph attention network (eq. 5, Veličković et al. 2018), single head, batched over
//! `[B, N, F]` node features with an adjacency mask `[B, N, N]`:
//! e_ij = LeakyReLU(aᵀ[W h_i ‖ W h_j]) for j ∈ N(i) ∪ {i}, α_ij = softmax_j(e_ij),
//! h'_i = Σ_j α_ij W h_j, with ELU between the layers.
//!
//! `adj` holds edge weights w_ij ∈ (0, 1] (0: no edge); they enter as the attention bias
//! ln w_ij, i.e. α_ij ∝ w_ij exp(e_ij), so less passable edges carry less attention. With
//! unit weights this is exactly the original GAT.

use burn::module::Param;
use burn::prelude::*;
use burn::tensor::activation::{elu, leaky_relu, softmax};

use crate::init::HIDDEN_GAIN;
use burn::nn::Initializer;

/// LeakyReLU slope of the original GAT.
pub const NEGATIVE_SLOPE: f64 = 0.2;

#[derive(Module, Debug)]
pub struct GatLayer {
    /// W: `[F_in, F_out]`.
    pub weight: Param<Tensor<2>>,
    /// The two halves of a: `[F_out, 1]` each (a = [a_src ‖ a_dst]).
    pub a_src: Param<Tensor<2>>,
    pub a_dst: Param<Tensor<2>>,
}

impl GatLayer {
    pub fn new(d_in: usize, d_out: usize, device: &Device) -> Self {
        let init =
            |shape: [usize; 2]| Initializer::Orthogonal { gain: HIDDEN_GAIN }.init(shape, device);
        Self {
            weight: init([d_in, d_out]),
            a_src: init([d_out, 1]),
            a_dst: init([d_out, 1]),
        }
    }

    /// `x` [B, N, F_in], `adj` [B, N, N] with w_ij > 0 where j is a neighbour of i (the
    /// diagonal, weight 1, is added here). Returns [B, N, F_out].
    pub fn forward(&self, x: Tensor<3>, adj: Tensor<3>) -> Tensor<3> {
        let [b, n, f] = x.dims();
        // Shared weights as one [B·N, F] product, not a weight copy per graph.
        let wh = x.reshape([b * n, f]).matmul(self.weight.val());
        let d = wh.dims()[1];
        let src = wh.clone().matmul(self.a_src.val()).reshape([b, n, 1]);
        let dst = wh.clone().matmul(self.a_dst.val()).reshape([b, n, 1]);
        let wh = wh.reshape([b, n, d]);
        let e = leaky_relu(src + dst.swap_dims(1, 2), NEGATIVE_SLOPE); // [B,N,N]
        let eye: Tensor<3> = Tensor::<2>::eye(n, &e.device()).unsqueeze::<3>();
        let weights = adj + eye;
        let allowed = weights.clone().greater_elem(0.0);
        let e = (e + weights.clamp_min(1e-6).log()).mask_fill(allowed.bool_not(), -1e9);
        let alpha = softmax(e, 2);
        let out = alpha.matmul(wh);
        debug_assert_eq!(out.dims(), [b, n, d]);
        out
    }
}

#[derive(Module, Debug)]
pub struct Gat {
    pub layer1: GatLayer,
    pub layer2: GatLayer,
}

impl Gat {
    pub fn new(d_in: usize, d_hidden: usize, d_out: usize, device: &Device) -> Self {
        Self {
            layer1: GatLayer::new(d_in, d_hidden, device),
            layer2: GatLayer::new(d_hidden, d_out, device),
        }
    }

    pub fn forward(&self, x: Tensor<3>, adj: Tensor<3>) -> Tensor<3> {
        let h = elu(self.layer1.forward(x, adj.clone()), 1.0);
        self.layer2.forward(h, adj)
    }
}
