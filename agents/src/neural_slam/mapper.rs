//! The Neural SLAM module's mapper: from the encoder's visual features of one RGB-D frame to
//! the egocentric top-down patch in front of the robot (per cell: occupied, and visible at
//! all), supervised by the env's `local_map` label (`env.nav.local_map`) as ANS's mapper is by
//! the simulator's ground-truth map. The pose is the env's (`pose` observation), so ANS's pose
//! estimator has nothing to correct here and is left out. [`register`] adds a predicted patch
//! to the global map; the ground-truth patch is never read at act time.

use burn::nn::Linear;
use burn::prelude::*;
use hwmrl_envs::nav::local_map::patch_point;
use hwmrl_envs::nav::LocalMapConfig;

use crate::activation::Nonlinearity;
use crate::dense::dense_layer;
use crate::hwm::losses::{bce_with_logits, masked_mean};
use crate::init::{linear, HIDDEN_GAIN};
use crate::mapping::projection::clear_footprint;
use crate::mapping::{Body, MapGrid, Pose};

#[derive(Module, Debug)]
pub struct PatchMapper {
    hidden: Linear,
    out: Linear,
    #[module(skip)]
    cells: usize,
}

/// Per-cell hits and counts of a predicted patch against its label: occupancy over the cells
/// the label calls visible, visibility over all.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Hits {
    pub occupied: (usize, usize),
    pub visible: (usize, usize),
}

impl Hits {
    /// Of rows of logits (`2 · n` each: `n` cells a channel, logit > 0 predicting 1) against
    /// their labels.
    pub fn of(logits: &[f32], label: &[u8], n: usize) -> Self {
        let mut h = Hits::default();
        for (z, y) in logits.chunks_exact(2 * n).zip(label.chunks_exact(2 * n)) {
            for i in 0..n {
                let seen = y[n + i] == 1;
                h.visible.0 += ((z[n + i] > 0.0) == seen) as usize;
                h.visible.1 += 1;
                if seen {
                    h.occupied.0 += ((z[i] > 0.0) == (y[i] == 1)) as usize;
                    h.occupied.1 += 1;
                }
            }
        }
        h
    }

    pub fn occupied_accuracy(&self) -> f64 {
        self.occupied.0 as f64 / self.occupied.1.max(1) as f64
    }

    pub fn visible_accuracy(&self) -> f64 {
        self.visible.0 as f64 / self.visible.1.max(1) as f64
    }
}

impl PatchMapper {
    pub fn new(d_in: usize, hidden: usize, cells: usize, device: &Device) -> Self {
        Self {
            hidden: linear(d_in, hidden, HIDDEN_GAIN, device),
            out: linear(hidden, 2 * cells * cells, 1.0, device),
            cells,
        }
    }

    /// Patch logits `[rows, 2 · P²]` (occupied channel, then visible), row-major as the label.
    pub fn logits(&self, visual: Tensor<2>) -> Tensor<2> {
        let z = dense_layer(&self.hidden, visual, Nonlinearity::Relu);
        dense_layer(&self.out, z, Nonlinearity::Identity)
    }

    /// The mapper loss (visibility over every cell plus occupancy over the cells the label
    /// calls visible, each a mean cross-entropy) and the hits behind its accuracy.
    pub fn loss(&self, logits: Tensor<2>, label: &[u8]) -> (Tensor<1>, Hits) {
        let [rows, _] = logits.dims();
        let n = self.cells * self.cells;
        let hits = Hits::of(&crate::tensor::to_vec(logits.clone()), label, n);
        let device = logits.device();
        let y: Vec<f32> = label.iter().map(|&v| v as f32).collect();
        let y = Tensor::<2>::from_data(TensorData::new(y, [rows, 2 * n]), &device);
        let (occ_y, vis_y) = (y.clone().narrow(1, 0, n), y.narrow(1, n, n));
        let (occ_z, vis_z) = (logits.clone().narrow(1, 0, n), logits.narrow(1, n, n));
        let occ = masked_mean(bce_with_logits(occ_z, occ_y), vis_y.clone());
        let vis = bce_with_logits(vis_z, vis_y).mean();
        (occ + vis, hits)
    }
}

/// Add one predicted patch (a row of [`PatchMapper::logits`]) seen from `pose` to `map`: a cell
/// predicted visible is seen, as a surface where predicted occupied and free otherwise; the
/// robot's footprint is free.
pub fn register(
    map: &mut MapGrid,
    pose: Pose,
    logits: &[f32],
    patch: &LocalMapConfig,
    body: &Body,
) {
    let p = patch.cells;
    let n = p * p;
    for r in 0..p {
        for c in 0..p {
            let i = r * p + c;
            if logits[n + i] <= 0.0 {
                continue;
            }
            if let Some(cell) = map.cell_of(patch_point(pose.pos, pose.heading, r, c, patch)) {
                if logits[i] > 0.0 {
                    map.see_surface(cell, 0);
                } else {
                    map.see_free(cell);
                }
            }
        }
    }
    clear_footprint(map, pose.pos, body.robot_radius);
    map.end_frame();
}

#[cfg(test)]
mod tests {
    use super::*;
    use hwmrl_envs::nav::geom::Vec2;

    const PATCH: LocalMapConfig = LocalMapConfig {
        cells: 4,
        cell: 0.1,
    };

    #[test]
    fn hits_count_occupancy_over_visible_cells_row_by_row() {
        // Two rows of 4 cells a channel; logit > 0 predicts 1.
        let logits = [
            [1.0, -1.0, 1.0, -1.0, 1.0, 1.0, -1.0, -1.0],
            [-1.0, -1.0, -1.0, -1.0, 1.0, 1.0, 1.0, 1.0],
        ]
        .concat();
        let label = [[1, 1, 0, 0, 1, 1, 1, 0], [0, 0, 0, 1, 1, 1, 1, 1]].concat();
        let h = Hits::of(&logits, &label, 4);
        // Row 0: cells 0-2 visible, occupancy right at 0 only. Row 1: all visible, right at
        // 0-2.
        assert_eq!(h.occupied, (4, 7));
        // Visibility: row 0 right at 0, 1, 3; row 1 right at all four.
        assert_eq!(h.visible, (7, 8));
    }

    #[test]
    fn a_registered_patch_marks_what_it_predicts_where_the_robot_looks() {
        let mut map = MapGrid::new(Vec2::ZERO, 2.0, 0.1, 0.2, 0.3);
        // Facing +y: row r lies (r + ½)·0.1 ahead. Row 3 occupied, rows 0-2 free, column 3 unseen.
        let mut logits = vec![-1.0; 32];
        for c in 0..4 {
            logits[3 * 4 + c] = 1.0;
            for r in 0..4 {
                logits[16 + r * 4 + c] = if c == 3 { -1.0 } else { 1.0 };
            }
        }
        let pose = Pose {
            pos: Vec2::new(0.05, 0.55),
            heading: std::f32::consts::FRAC_PI_2,
        };
        register(&mut map, pose, &logits, &PATCH, &Body::default());
        let at = |x: f32, y: f32| map.cell_of(Vec2::new(x, y)).unwrap();
        // Column 0 is leftmost: facing +y, left is −x, so column c lies at x = 0.05 + (c − 1.5)·0.1.
        assert!(map.is_occupied(at(-0.1, 0.9)), "row 3, column 0");
        assert!(map.is_explored(at(-0.1, 0.75)) && !map.is_occupied(at(-0.1, 0.75)));
        assert!(
            !map.is_explored(at(0.2, 0.9)),
            "column 3 was predicted unseen"
        );
    }
}
