//! The encoder's `small_cnn` (three convolutions of `agents/src/conv.rs`) at the shapes training
//! runs it: forward and backward over an update's minibatch (256 rows of 32² RGB-D), and the
//! forward of a rollout step (16 envs, no autodiff). What an update of `configs/ppo_nav.yaml`
//! spends in its encoder is mostly this.

use burn::prelude::*;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use hwmrl_agents::encoder::{Backbone, Cnn};

fn images(batch: usize, device: &Device) -> Tensor<4> {
    let n = batch * 4 * 32 * 32;
    let v: Vec<f32> = (0..n).map(|i| (i as f32 * 0.37).sin()).collect();
    Tensor::from_data(TensorData::new(v, [batch, 4, 32, 32]), device)
}

fn conv(c: &mut Criterion) {
    let mut g = c.benchmark_group("small_cnn");
    let device = Device::flex().autodiff();
    let ((cnn, _), x) = (
        Cnn::new(Backbone::SmallCnn, 32, 32, &device),
        images(256, &device),
    );
    g.throughput(Throughput::Elements(256));
    g.bench_function("update_256", |b| {
        b.iter(|| cnn.forward(x.clone()).sum().backward())
    });
    let device = Device::flex();
    let ((cnn, _), x) = (
        Cnn::new(Backbone::SmallCnn, 32, 32, &device),
        images(16, &device),
    );
    g.throughput(Throughput::Elements(16));
    g.bench_function("act_16", |b| b.iter(|| cnn.forward(x.clone()).into_data()));
    g.finish();
}

criterion_group!(benches, conv);
criterion_main!(benches);
