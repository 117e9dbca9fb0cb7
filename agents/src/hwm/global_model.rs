//! The global semantic world model M^g = (V, E, H): the per-env graph (graph.rs) is built on the
//! CPU; here are its learnt parts: the semantic head (L_sem; its class confidences become node
//! features) and the GAT that turns the padded graph into node embeddings H_t.

use burn::nn::Linear;
use burn::prelude::*;
use burn::tensor::activation::{log_softmax, softmax};

use super::gat::Gat;
use crate::init::linear;
use crate::tensor::int_tensor;

#[derive(Module, Debug)]
pub struct GlobalModel {
    pub semantic: Linear,
    pub gat: Gat,
    #[module(skip)]
    categories: usize,
    #[module(skip)]
    cells: usize,
}

impl GlobalModel {
    pub fn new(
        d_visual: usize,
        categories: usize,
        grid: usize,
        d_node: usize,
        gat_hidden: usize,
        gat_out: usize,
        device: &Device,
    ) -> Self {
        Self {
            semantic: linear(d_visual, grid * grid * categories, 1.0, device),
            gat: Gat::new(d_node, gat_hidden, gat_out, device),
            categories,
            cells: grid * grid,
        }
    }

    /// Semantic logits of the downsampled map: `[rows, cells, categories]`.
    pub fn semantic_logits(&self, visual: Tensor<2>) -> Tensor<3> {
        let rows = visual.dims()[0];
        self.semantic
            .forward(visual)
            .reshape([rows, self.cells, self.categories])
    }

    /// Mean class probabilities over the cells `[rows, categories]` (a node's semantic
    /// confidence).
    pub fn confidence(&self, logits: Tensor<3>) -> Tensor<2> {
        softmax(logits, 2).mean_dim(1).squeeze_dim::<2>(1)
    }

    pub fn embed(&self, nodes: Tensor<3>, adjacency: Tensor<3>) -> Tensor<3> {
        self.gat.forward(nodes, adjacency)
    }
}

/// L_sem: cross-entropy of semantic logits `[rows, cells, categories]` against per-cell class ids
/// (`rows * cells`, from [`semantic_classes`]).
pub fn semantic_loss(logits: Tensor<3>, classes: &[usize]) -> Tensor<1> {
    let [rows, cells, c] = logits.dims();
    let log_p = log_softmax(logits.reshape([rows * cells, c]), 1);
    let idx = int_tensor(classes, &log_p.device()).unsqueeze_dim::<2>(1);
    log_p.gather(1, idx).mean().neg()
}

/// The targets of L_sem: the env's `semantic` info rows (`h`×`w` class ids each, as f32),
/// [`downsample`]d to `grid`×`grid` cells.
pub fn semantic_classes(
    semantic: &[f32],
    h: usize,
    w: usize,
    grid: usize,
    categories: usize,
) -> Vec<usize> {
    semantic
        .chunks(h * w)
        .flat_map(|m| {
            let m: Vec<u8> = m.iter().map(|&v| v as u8).collect();
            downsample(&m, h, w, grid, categories)
        })
        .collect()
}

/// The class at the centre of each cell of a `grid`×`grid` partition of an `h`×`w` map (ids
/// beyond `categories` clamp to the last class).
pub fn downsample(
    semantic: &[u8],
    h: usize,
    w: usize,
    grid: usize,
    categories: usize,
) -> Vec<usize> {
    let mut out = Vec::with_capacity(grid * grid);
    for gy in 0..grid {
        for gx in 0..grid {
            let y = (gy * h + h / 2) / grid;
            let x = (gx * w + w / 2) / grid;
            out.push((semantic[y * w + x] as usize).min(categories - 1));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn downsample_takes_cell_centres() {
        let mut map = vec![0u8; 16];
        map[4 + 1] = 3; // (1,1): centre of cell (0,0) of a 2x2 grid over 4x4
        map[3 * 4 + 3] = 9;
        assert_eq!(super::downsample(&map, 4, 4, 2, 5), vec![3, 0, 0, 4]);
    }
}
