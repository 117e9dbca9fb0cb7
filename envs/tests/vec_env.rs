//! VecEnv: automatic reset, final observations, and results independent of the thread count.

use hwmrl_envs::cartpole::CartPole;
use hwmrl_envs::{Actions, Env, VecEnv};
use rand::{Rng, SeedableRng};

fn cartpoles(n: usize, threads: usize) -> VecEnv {
    VecEnv::new(
        (0..n)
            .map(|_| Box::new(CartPole::default()) as Box<dyn Env>)
            .collect(),
        threads,
    )
}

/// Every buffer of every step of a run with random actions.
fn trace(threads: usize) -> Vec<(Vec<f32>, Vec<f32>, Vec<f32>, Vec<bool>, Vec<bool>)> {
    let mut venv = cartpoles(7, threads);
    venv.reset(11);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    (0..600)
        .map(|_| {
            let actions = Actions::Discrete((0..7).map(|_| rng.random_range(0..2)).collect());
            venv.step(&actions);
            (
                venv.obs().fields[0].to_f32(),
                venv.final_obs().fields[0].to_f32(),
                venv.rewards().to_vec(),
                venv.terminated().to_vec(),
                venv.truncated().to_vec(),
            )
        })
        .collect()
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let one = trace(1);
    assert_eq!(one, trace(2));
    assert_eq!(one, trace(3));
    assert!(
        one.iter().any(|s| s.3.iter().any(|&d| d)),
        "some episodes ended"
    );
}

#[test]
fn ended_episodes_reset_and_keep_their_final_observation() {
    let mut venv = cartpoles(2, 1);
    venv.reset(3);
    let mut finished = 0;
    for _ in 0..200 {
        venv.step(&Actions::Discrete(vec![1, 1]));
        for ep in venv.finished() {
            finished += 1;
            let fin = venv.final_obs().fields[0].to_f32();
            let new = venv.obs().fields[0].to_f32();
            let (f, n) = (
                &fin[ep.env * 4..ep.env * 4 + 4],
                &new[ep.env * 4..ep.env * 4 + 4],
            );
            assert!(
                f[2].abs() > 0.2 || f[0].abs() > 2.4,
                "final observation is terminal: {f:?}"
            );
            assert!(
                n.iter().all(|x| x.abs() <= 0.05),
                "new episode starts near zero: {n:?}"
            );
            assert_eq!(ep.ret, ep.len as f64, "CartPole pays 1 per step");
        }
    }
    assert!(finished >= 4);
}

#[test]
fn env_seeds_differ_and_repeat() {
    let mut a = cartpoles(3, 1);
    let mut b = cartpoles(3, 2);
    a.reset(1);
    b.reset(1);
    assert_eq!(a.obs(), b.obs());
    let o = a.obs().fields[0].to_f32();
    assert_ne!(o[0..4], o[4..8], "envs get distinct seeds");
    b.reset(2);
    assert_ne!(a.obs(), b.obs());
}

#[test]
fn snapshots_continue_exactly() {
    let mut a = cartpoles(3, 1);
    a.reset(9);
    for _ in 0..30 {
        a.step(&Actions::Discrete(vec![0, 1, 1]));
    }
    let snap = a.snapshot().expect("CartPole supports snapshots");
    let mut b = cartpoles(3, 1);
    b.reset(0);
    b.restore(&snap).unwrap();
    for _ in 0..100 {
        a.step(&Actions::Discrete(vec![1, 0, 1]));
        b.step(&Actions::Discrete(vec![1, 0, 1]));
        assert_eq!(a.obs(), b.obs());
        assert_eq!(a.finished(), b.finished());
    }
}
