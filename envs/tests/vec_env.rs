//! VecEnv: automatic reset, final observations, results independent of the thread count, and
//! errors (a failed reset, bad inputs) as values.

use hwmrl_envs::cartpole::CartPole;
use hwmrl_envs::nav::NavError;
use hwmrl_envs::{
    Action, ActionSpace, Actions, Env, EnvError, ObsMut, ObsSpace, Step, VecEnv, VecEnvError,
};
use rand::{Rng, SeedableRng};

fn cartpoles(n: usize, threads: usize) -> VecEnv {
    VecEnv::new(
        (0..n)
            .map(|_| Box::new(CartPole::default()) as Box<dyn Env>)
            .collect(),
        threads,
    )
    .unwrap()
}

/// One step's observations, final observations, rewards, terminated and truncated flags.
type Trace = (Vec<f32>, Vec<f32>, Vec<f32>, Vec<bool>, Vec<bool>);

/// Every buffer of every step of a run with random actions.
fn trace(threads: usize) -> Vec<Trace> {
    let mut venv = cartpoles(7, threads);
    venv.reset(11).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    (0..600)
        .map(|_| {
            let actions = Actions::Discrete((0..7).map(|_| rng.random_range(0..2)).collect());
            venv.step(&actions).unwrap();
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
    venv.reset(3).unwrap();
    let mut finished = 0;
    for _ in 0..200 {
        venv.step(&Actions::Discrete(vec![1, 1])).unwrap();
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
fn inactive_envs_wait_while_the_others_run_as_if_all_stepped() {
    let (mut all, mut some) = (cartpoles(3, 2), cartpoles(3, 2));
    all.reset(7).unwrap();
    some.reset(7).unwrap();
    let row = |v: &VecEnv, i: usize| v.obs().fields[0].to_f32()[4 * i..4 * i + 4].to_vec();
    let waiting = row(&some, 1);
    let actions = Actions::Discrete(vec![1, 1, 0]);
    let mut ended = 0;
    for _ in 0..100 {
        all.step(&actions).unwrap();
        some.step_active(&actions, &[true, false, true]).unwrap();
        for i in [0, 2] {
            assert_eq!(row(&some, i), row(&all, i));
            assert_eq!(some.rewards()[i], all.rewards()[i]);
            assert_eq!(some.terminated()[i], all.terminated()[i]);
        }
        assert_eq!(row(&some, 1), waiting);
        assert_eq!(
            (some.rewards()[1], some.terminated()[1], some.truncated()[1]),
            (0.0, false, false)
        );
        assert!(some.finished().iter().all(|ep| ep.env != 1));
        ended += some.finished().len();
    }
    assert!(ended > 5, "the active envs' episodes ended and reset");
}

#[test]
fn env_seeds_differ_and_repeat() {
    let mut a = cartpoles(3, 1);
    let mut b = cartpoles(3, 2);
    a.reset(1).unwrap();
    b.reset(1).unwrap();
    assert_eq!(a.obs(), b.obs());
    let o = a.obs().fields[0].to_f32();
    assert_ne!(o[0..4], o[4..8], "envs get distinct seeds");
    b.reset(2).unwrap();
    assert_ne!(a.obs(), b.obs());
}

#[test]
fn snapshots_continue_exactly() {
    let mut a = cartpoles(3, 1);
    a.reset(9).unwrap();
    for _ in 0..30 {
        a.step(&Actions::Discrete(vec![0, 1, 1])).unwrap();
    }
    let snap = a.snapshot().expect("CartPole supports snapshots");
    let mut b = cartpoles(3, 1);
    b.reset(0).unwrap();
    b.restore(&snap).unwrap();
    for _ in 0..100 {
        a.step(&Actions::Discrete(vec![1, 0, 1])).unwrap();
        b.step(&Actions::Discrete(vec![1, 0, 1])).unwrap();
        assert_eq!(a.obs(), b.obs());
        assert_eq!(a.finished(), b.finished());
    }
}

/// A CartPole whose automatic resets fail.
struct FailingReset(CartPole);

impl Env for FailingReset {
    fn observation_space(&self) -> &ObsSpace {
        self.0.observation_space()
    }
    fn action_space(&self) -> &ActionSpace {
        self.0.action_space()
    }
    fn info_space(&self) -> &ObsSpace {
        self.0.info_space()
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut ObsMut) -> Result<(), EnvError> {
        match seed {
            Some(_) => self.0.reset(seed, obs),
            None => Err(NavError::NoValidEpisode {
                scene: 0,
                min: 1.0,
                max: 2.0,
            }
            .into()),
        }
    }
    fn step(&mut self, action: Action, obs: &mut ObsMut, info: &mut ObsMut) -> Step {
        self.0.step(action, obs, info)
    }
}

#[test]
fn a_failed_automatic_reset_is_an_error_naming_the_env() {
    let envs: Vec<Box<dyn Env>> = vec![
        Box::new(CartPole::default()),
        Box::new(FailingReset(CartPole::default())),
    ];
    let mut venv = VecEnv::new(envs, 2).unwrap();
    venv.reset(0).unwrap();
    let right = Actions::Discrete(vec![1, 1]);
    let err = (0..500)
        .find_map(|_| venv.step(&right).err())
        .expect("the pole falls");
    assert!(matches!(err, VecEnvError::Reset { index: 1, .. }), "{err}");
    assert!(std::error::Error::source(&err).is_some());
    assert!(matches!(venv.step(&right), Err(VecEnvError::NeedsReset)));
    venv.reset(1).unwrap();
    venv.step(&right).unwrap();
}

#[test]
fn bad_inputs_are_errors() {
    assert!(matches!(
        VecEnv::new(Vec::new(), 1),
        Err(VecEnvError::NoEnvs)
    ));
    let snap = cartpoles(3, 1).snapshot().unwrap();
    let mut two = cartpoles(2, 1);
    assert!(matches!(
        two.restore(&snap),
        Err(VecEnvError::SnapshotShape { got: 3, want: 2 })
    ));
}
