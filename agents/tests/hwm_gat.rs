//! The GAT layer against a hand-computed 3-node graph (plus an isolated padded node).

use burn::module::Param;
use burn::prelude::*;
use hwmrl_agents::hwm::gat::{Gat, GatLayer};
use hwmrl_agents::tensor::to_vec;

fn layer(device: &Device) -> GatLayer {
    let t = |v: Vec<f32>, s: [usize; 2]| {
        Param::from_tensor(Tensor::<2>::from_data(TensorData::new(v, s), device))
    };
    GatLayer {
        weight: t(vec![1.0, 0.0, 0.0, 1.0], [2, 2]),
        a_src: t(vec![1.0, 0.0], [2, 1]),
        a_dst: t(vec![0.0, 1.0], [2, 1]),
    }
}

fn graph(device: &Device) -> (Tensor<3>, Tensor<3>) {
    // x1 = (−1, 0), x2 = (0, 1), x3 = (1, 1), x4 = (3, 4) padded; edges 1–2, 2–3.
    let x = Tensor::<1>::from_floats([-1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 3.0, 4.0], device)
        .reshape([1, 4, 2]);
    let mut adj = vec![0.0f32; 16];
    for (i, j) in [(0, 1), (1, 0), (1, 2), (2, 1)] {
        adj[i * 4 + j] = 1.0;
    }
    let adj = Tensor::<3>::from_data(TensorData::new(adj, [1, 4, 4]), device);
    (x, adj)
}

fn expected_layer() -> Vec<f32> {
    let e = 1f32.exp();
    // With W = I: src_i = x_i[0], dst_j = x_j[1], e_ij = LeakyReLU_0.2(src_i + dst_j).
    // Node 1, neighbours {1, 2}: e = (−0.2, 0).
    let (w11, w12) = ((-0.2f32).exp(), 1.0);
    let out1 = [-w11 / (w11 + w12), w12 / (w11 + w12)];
    // Node 2, neighbours {1, 2, 3}: e = (0, 1, 1).
    let z2 = 1.0 + 2.0 * e;
    let out2 = [(-1.0 + e) / z2, 2.0 * e / z2];
    // Node 3, neighbours {2, 3}: e = (2, 2), equal weights.
    let out3 = [0.5, 1.0];
    // Node 4 attends only to itself.
    let out4 = [3.0, 4.0];
    [out1, out2, out3, out4].concat()
}

fn close(a: &[f32], b: &[f32]) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() < 1e-5, "{a:?} vs {b:?}");
    }
}

#[test]
fn one_layer_matches_hand_computation() {
    let device = Device::flex();
    let (x, adj) = graph(&device);
    let out = layer(&device).forward(x, adj);
    close(&to_vec(out.reshape([8])), &expected_layer());
}

#[test]
fn two_layers_apply_elu_between() {
    let device = Device::flex();
    let (x, adj) = graph(&device);
    let gat = Gat {
        layer1: layer(&device),
        layer2: layer(&device),
    };
    let out = to_vec(gat.forward(x, adj.clone()).reshape([8]));
    let h: Vec<f32> = expected_layer()
        .iter()
        .map(|&v| if v > 0.0 { v } else { v.exp() - 1.0 })
        .collect();
    let h = Tensor::<3>::from_data(TensorData::new(h, [1, 4, 2]), &device);
    let again = to_vec(layer(&device).forward(h, adj).reshape([8]));
    close(&out, &again);
}

#[test]
fn edge_weights_scale_attention() {
    let device = Device::flex();
    let (x, _) = graph(&device);
    // Only edge 1–2, with weight ½: node 1's attention ∝ (e^−0.2, ½·e^0).
    let mut adj = vec![0.0f32; 16];
    adj[1] = 0.5;
    adj[4] = 0.5;
    let adj = Tensor::<3>::from_data(TensorData::new(adj, [1, 4, 4]), &device);
    let out = to_vec(layer(&device).forward(x, adj).reshape([8]));
    let (w11, w12) = ((-0.2f32).exp(), 0.5);
    close(&out[..2], &[-w11 / (w11 + w12), w12 / (w11 + w12)]);
}
