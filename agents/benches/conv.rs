//! The small CNN's three convolutions (`agents/src/conv.rs`) at the shapes training runs them:
//! forward and backward over an update's minibatch (256 rows of 32² RGB-D), and the forward of
//! a rollout step (16 envs, no autodiff). What an update of `configs/ppo_nav.yaml` spends in
//! its encoder is mostly this.

use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::PaddingConfig2d;
use burn::prelude::*;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use hwmrl_agents::activation::Nonlinearity;
use hwmrl_agents::conv::conv_layer;

/// The encoder's `small_cnn`: 4 → 16 → 32 → 32 channels, 3×3 / 2, padding 1.
fn small_cnn(device: &Device) -> Vec<Conv2d> {
    [(4, 16), (16, 32), (32, 32)]
        .iter()
        .map(|&(a, b)| {
            Conv2dConfig::new([a, b], [3, 3])
                .with_stride([2, 2])
                .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
                .init(device)
        })
        .collect()
}

fn images(batch: usize, device: &Device) -> Tensor<4> {
    let n = batch * 4 * 32 * 32;
    let v: Vec<f32> = (0..n).map(|i| (i as f32 * 0.37).sin()).collect();
    Tensor::from_data(TensorData::new(v, [batch, 4, 32, 32]), device)
}

fn forward(cnn: &[Conv2d], mut x: Tensor<4>) -> Tensor<4> {
    for c in cnn {
        x = conv_layer(c, x, Nonlinearity::Relu);
    }
    x
}

fn conv(c: &mut Criterion) {
    let mut g = c.benchmark_group("small_cnn");
    let device = Device::flex().autodiff();
    let (cnn, x) = (small_cnn(&device), images(256, &device));
    g.throughput(Throughput::Elements(256));
    g.bench_function("update_256", |b| {
        b.iter(|| forward(&cnn, x.clone()).sum().backward())
    });
    let device = Device::flex();
    let (cnn, x) = (small_cnn(&device), images(16, &device));
    g.throughput(Throughput::Elements(16));
    g.bench_function("act_16", |b| {
        b.iter(|| forward(&cnn, x.clone()).into_data())
    });
    g.finish();
}

criterion_group!(benches, conv);
criterion_main!(benches);
