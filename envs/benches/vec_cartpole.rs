//! VecEnv stepping of 8 CartPoles (gymnasium's SyncVectorEnv does ~122k steps/s on this
//! machine). Reports env steps per second through criterion's throughput.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use hwmrl_envs::cartpole::CartPole;
use hwmrl_envs::{Actions, Env, VecEnv};

fn vec_cartpole(c: &mut Criterion) {
    let mut group = c.benchmark_group("vec_cartpole");
    group.throughput(Throughput::Elements(8));
    let mut venv = VecEnv::new(
        (0..8)
            .map(|_| Box::new(CartPole::default()) as Box<dyn Env>)
            .collect(),
        1,
    )
    .unwrap();
    venv.reset(0).unwrap();
    let actions = [
        Actions::Discrete(vec![0, 1, 0, 1, 1, 0, 1, 0]),
        Actions::Discrete(vec![1, 0, 1, 0, 0, 1, 0, 1]),
    ];
    let mut i = 0;
    group.bench_function("8 envs, 1 thread", |b| {
        b.iter(|| {
            i ^= 1;
            venv.step(&actions[i]).unwrap();
        })
    });
    group.finish();
}

criterion_group!(benches, vec_cartpole);
criterion_main!(benches);
