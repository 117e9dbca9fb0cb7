//! The single world model's auxiliary heads, all reading the one state h_t: the next K latents
//! ĥ_{t+1:t+K}, feasibility q̂ per `reach` direction, eq. 4's risk r̂, and the semantic grid.
//! Each head is its own network, so each loss trains its head and the shared state only.

use burn::nn::Linear;
use burn::prelude::*;

use crate::activation::Nonlinearity;
use crate::dense::dense_layer;
use crate::init::linear;
use crate::mlp::{Activation, Mlp};

#[derive(Module, Debug)]
pub struct Predictions {
    pub latent: Linear,
    pub reach: Mlp,
    pub risk: Mlp,
    pub semantic: Linear,
    #[module(skip)]
    cells: usize,
    #[module(skip)]
    categories: usize,
}

/// The heads' outputs for `rows` states.
pub struct Predicted {
    /// ĥ_{t+1:t+K}: `[rows, K * d]`.
    pub latents: Tensor<2>,
    /// Logits of q̂ `[rows, directions]`, r̂ `[rows]` and the semantic grid
    /// `[rows, cells, categories]`.
    pub feasibility: Tensor<2>,
    pub risk: Tensor<1>,
    pub semantic: Tensor<3>,
}

impl Predictions {
    /// Heads on states of width `d`: K latents ahead, `directions` feasibilities, and a
    /// `grid`×`grid` map of `categories`; `hidden`: width of the feasibility and risk heads.
    pub fn new(
        d: usize,
        horizon: usize,
        directions: usize,
        (grid, categories): (usize, usize),
        hidden: usize,
        device: &Device,
    ) -> Self {
        let head = |out| Mlp::new(d, &[hidden], out, 1.0, Activation::Relu, device);
        Self {
            latent: linear(d, horizon * d, 1.0, device),
            reach: head(directions),
            risk: head(1),
            semantic: linear(d, grid * grid * categories, 1.0, device),
            cells: grid * grid,
            categories,
        }
    }

    pub fn forward(&self, h: Tensor<2>) -> Predicted {
        let rows = h.dims()[0];
        Predicted {
            latents: dense_layer(&self.latent, h.clone(), Nonlinearity::Identity),
            feasibility: self.reach.forward(h.clone()),
            risk: self.risk.forward(h.clone()).squeeze_dim::<1>(1),
            semantic: dense_layer(&self.semantic, h, Nonlinearity::Identity).reshape([
                rows,
                self.cells,
                self.categories,
            ]),
        }
    }
}
