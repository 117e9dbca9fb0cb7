//! The learned part of `semantic_map_astar`: a per-column semantic head. The env's renderer
//! draws each image column from one ray, so a column's RGB-D pixels (4·H values) are what
//! decides its pixels' categories; an MLP maps them to H per-pixel class logits. It trains with
//! `sem` (cross-entropy against the env's `semantic` info label) and labels the map's occupied
//! cells at act time; the ground-truth semantic image is never read there.

use burn::nn::Linear;
use burn::prelude::*;
use burn::tensor::activation::log_softmax;
use hwmrl_envs::{Buffer, ObsBatch};

use crate::activation::Nonlinearity;
use crate::dense::dense_layer;
use crate::init::{linear, HIDDEN_GAIN};
use crate::tensor::{int_tensor, to_vec};

#[derive(Module, Debug)]
pub struct ColumnHead {
    hidden: Linear,
    out: Linear,
    #[module(skip)]
    height: usize,
    #[module(skip)]
    categories: usize,
}

/// The per-column input `[rows · W, 4 · H]`: for each image (row of the batch) and column, the
/// column's R, G, B (÷255) and depth (÷65535) from top to bottom.
pub fn column_inputs(obs: &ObsBatch, rgb: usize, depth: usize, (h, w): (usize, usize)) -> Vec<f32> {
    let (Buffer::U8(rgb), Buffer::U16(depth)) = (&obs.fields[rgb], &obs.fields[depth]) else {
        unreachable!("rgb is u8 and depth u16 (checked when the agent was built)")
    };
    let n = h * w;
    let mut x = Vec::with_capacity(obs.batch * w * 4 * h);
    for b in 0..obs.batch {
        let (img, d) = (&rgb[b * 3 * n..(b + 1) * 3 * n], &depth[b * n..(b + 1) * n]);
        for c in 0..w {
            for ch in 0..3 {
                x.extend((0..h).map(|r| img[ch * n + r * w + c] as f32 / 255.0));
            }
            x.extend((0..h).map(|r| d[r * w + c] as f32 / 65535.0));
        }
    }
    x
}

impl ColumnHead {
    pub fn new(height: usize, hidden: usize, categories: usize, device: &Device) -> Self {
        Self {
            hidden: linear(4 * height, hidden, HIDDEN_GAIN, device),
            out: linear(hidden, height * categories, 1.0, device),
            height,
            categories,
        }
    }

    /// Per-pixel logits `[rows · W · H, categories]` (column-major within each image) from
    /// [`column_inputs`].
    pub fn logits(&self, inputs: Vec<f32>, device: &Device) -> Tensor<2> {
        let cols = inputs.len() / (4 * self.height);
        let x = Tensor::from_data(TensorData::new(inputs, [cols, 4 * self.height]), device);
        let z = dense_layer(&self.hidden, x, Nonlinearity::Relu);
        dense_layer(&self.out, z, Nonlinearity::Identity)
            .reshape([cols * self.height, self.categories])
    }

    /// The most likely category of every pixel, `[rows][H · W]` row-major like the images.
    pub fn classify(&self, logits: Tensor<2>, rows: usize, w: usize) -> Vec<Vec<u8>> {
        let (h, k) = (self.height, self.categories);
        let z = to_vec(logits);
        (0..rows)
            .map(|b| {
                let mut img = vec![0u8; h * w];
                for c in 0..w {
                    for r in 0..h {
                        let i = ((b * w + c) * h + r) * k;
                        let best = (0..k)
                            .max_by(|&p, &q| z[i + p].total_cmp(&z[i + q]))
                            .unwrap_or(0);
                        img[r * w + c] = best as u8;
                    }
                }
                img
            })
            .collect()
    }

    /// The labels of [`ColumnHead::logits`]'s rows from the `semantic` info field (`[H, W]`
    /// per row; ids beyond the categories clamp to the last).
    pub fn targets(&self, semantic: &[u8], rows: usize, w: usize) -> Vec<usize> {
        let h = self.height;
        let mut t = Vec::with_capacity(rows * w * h);
        for b in 0..rows {
            let img = &semantic[b * h * w..(b + 1) * h * w];
            for c in 0..w {
                t.extend((0..h).map(|r| (img[r * w + c] as usize).min(self.categories - 1)));
            }
        }
        t
    }

    /// Cross-entropy and pixel accuracy against `targets`.
    pub fn loss(&self, logits: Tensor<2>, targets: &[usize]) -> (Tensor<1>, f64) {
        let log_p = log_softmax(logits, 1);
        let idx = int_tensor(targets, &log_p.device()).unsqueeze_dim::<2>(1);
        let picked = log_p.clone().argmax(1);
        let hits = picked.equal(idx.clone()).int().sum().into_scalar::<i64>();
        let acc = hits as f64 / targets.len().max(1) as f64;
        (log_p.gather(1, idx).mean().neg(), acc)
    }
}
