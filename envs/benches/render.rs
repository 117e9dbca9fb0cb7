//! Render fps at 128² and 64² and full env steps on the dense preset: at 128², and at 32² with
//! and without the local model's target-ring labels (`configs/hwm_nav.yaml`'s rings), which
//! shows what those labels cost.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use hwmrl_envs::nav::{FrameBuffers, NavConfig, NavEnv, ObstacleConfig, ObstaclePreset};
use hwmrl_envs::{Action, Env, ObsBatch};
use rand::SeedableRng;

fn dense(resolution: usize) -> NavConfig {
    NavConfig {
        resolution,
        obstacles: ObstacleConfig::preset(ObstaclePreset::Dense),
        ..Default::default()
    }
}

fn render(c: &mut Criterion) {
    let mut g = c.benchmark_group("render");
    g.throughput(Throughput::Elements(1));
    for n in [128, 64] {
        let mut env = NavEnv::new(&dense(n)).unwrap();
        let mut obs = ObsBatch::zeros(env.observation_space(), 1);
        env.try_reset(Some(1), &mut obs.row_mut(0)).unwrap();
        let mut frame = FrameBuffers::new(n);
        g.bench_function(format!("rgbd_semantic_{n}"), |b| {
            b.iter(|| frame.render_next(&mut env))
        });
    }
    g.finish();
}

fn step(c: &mut Criterion) {
    let mut g = c.benchmark_group("env");
    g.throughput(Throughput::Elements(1));
    let rings = NavConfig {
        target_rings: vec![0.5, 1.0, 2.0],
        ..dense(32)
    };
    for (name, cfg) in [
        ("step_128_dense", dense(128)),
        ("step_32_dense", dense(32)),
        ("step_32_dense_rings", rings),
    ] {
        let mut env = NavEnv::new(&cfg).unwrap();
        let mut obs = ObsBatch::zeros(env.observation_space(), 1);
        let mut info = ObsBatch::zeros(env.info_space(), 1);
        env.try_reset(Some(1), &mut obs.row_mut(0)).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        g.bench_function(name, |b| {
            b.iter_batched(
                || hwmrl_envs::nav::bench::random_action(&mut rng),
                |a| {
                    let s = env.step(
                        Action::Discrete(a),
                        &mut obs.row_mut(0),
                        &mut info.row_mut(0),
                    );
                    if s.done() {
                        env.reset(None, &mut obs.row_mut(0)).unwrap();
                    }
                },
                BatchSize::SmallInput,
            )
        });
    }
    g.finish();
}

criterion_group!(benches, render, step);
criterion_main!(benches);
