//! The hierarchical policy (section 3.7). High level (`high`): Q_h(v_i | H_t, g) per candidate
//! node from its GAT embedding and the goal; its value reads the encoder state and the pooled
//! graph. Low level (`low`): four actions from the encoder state, the sub-goal's relative
//! position and the local model's (detached) predictions.

use burn::prelude::*;

use crate::init::{POLICY_GAIN, VALUE_GAIN};
use crate::mlp::{Activation, Mlp};

/// Distances enter the networks divided by this.
pub const DIST_SCALE: f32 = 10.0;

#[derive(Module, Debug)]
pub struct HighHead {
    q: Mlp,
    value: Mlp,
}

impl HighHead {
    pub fn new(
        d_state: usize,
        d_node: usize,
        d_goal: usize,
        hidden: usize,
        device: &Device,
    ) -> Self {
        Self {
            q: Mlp::new(
                d_node + d_goal,
                &[hidden],
                1,
                POLICY_GAIN,
                Activation::Tanh,
                device,
            ),
            value: Mlp::new(
                d_state + d_node,
                &[hidden],
                1,
                VALUE_GAIN,
                Activation::Tanh,
                device,
            ),
        }
    }

    /// Q_h `[B, N]` for node embeddings `[B, N, D]` and the goal `[B, G]`.
    pub fn q_values(&self, nodes: Tensor<3>, goal: Tensor<2>) -> Tensor<2> {
        let [b, n, d] = nodes.dims();
        let g = goal.dims()[1];
        let goal = goal.unsqueeze_dim::<3>(1).repeat_dim(1, n);
        let x = Tensor::cat(vec![nodes, goal], 2).reshape([b * n, d + g]);
        self.q.forward(x).reshape([b, n])
    }

    /// The high-level value from the state `[B, S]` and the mask-pooled nodes.
    pub fn value(&self, state: Tensor<2>, nodes: Tensor<3>, mask: Tensor<2>) -> Tensor<1> {
        let m = mask.clone().unsqueeze_dim::<3>(2);
        let count = mask.sum_dim(1).clamp_min(1.0);
        let pooled = (nodes * m).sum_dim(1).squeeze_dim::<2>(1) / count;
        self.value
            .forward(Tensor::cat(vec![state, pooled], 1))
            .squeeze_dim::<1>(1)
    }
}

#[derive(Module, Debug)]
pub struct LowHead {
    policy: Mlp,
    value: Mlp,
}

impl LowHead {
    pub fn new(d_in: usize, hidden: usize, actions: usize, device: &Device) -> Self {
        Self {
            policy: Mlp::new(
                d_in,
                &[hidden],
                actions,
                POLICY_GAIN,
                Activation::Tanh,
                device,
            ),
            value: Mlp::new(d_in, &[hidden], 1, VALUE_GAIN, Activation::Tanh, device),
        }
    }

    pub fn forward(&self, x: Tensor<2>) -> (Tensor<2>, Tensor<1>) {
        (
            self.policy.forward(x.clone()),
            self.value.forward(x).squeeze_dim::<1>(1),
        )
    }
}
