//! Sensor and actuation noise through the public API. Off (the default), it changes nothing: a
//! fixed run's observations, labels and rewards hash to the value recorded before the option
//! existed. On, each kind's empirical mean and SD match the configured ones (seeded, so exact).

use hwmrl_envs::nav::geom::wrap_angle;
use hwmrl_envs::nav::scene::{AuthoredEpisode, Scene};
use hwmrl_envs::nav::{NavConfig, NavEnv, NoiseConfig, ObstacleConfig, ObstaclePreset};
use hwmrl_envs::{Action, Buffer, Env, ObsBatch};
use rand::{Rng, SeedableRng};

fn cfg(preset: ObstaclePreset, noise: NoiseConfig) -> NavConfig {
    NavConfig {
        resolution: 32,
        obstacles: ObstacleConfig::preset(preset),
        max_steps: 3000,
        noise,
        ..Default::default()
    }
}

/// FNV-1a over every value of `batches`.
fn fnv(batches: &[&ObsBatch], mut h: u64) -> u64 {
    let mut eat = |bytes: &[u8]| {
        for b in bytes {
            h = (h ^ *b as u64).wrapping_mul(0x100_0000_01b3);
        }
    };
    for batch in batches {
        for f in &batch.fields {
            match f {
                Buffer::F32(v) => v.iter().for_each(|x| eat(&x.to_bits().to_le_bytes())),
                Buffer::U8(v) => eat(v),
                Buffer::U16(v) => v.iter().for_each(|x| eat(&x.to_le_bytes())),
            }
        }
    }
    h
}

/// The hash of 120 steps of random actions (episodes reset as they end) in the dense preset.
fn run_hash(c: &NavConfig) -> u64 {
    let mut env = NavEnv::new(c).unwrap();
    let mut obs = ObsBatch::zeros(env.observation_space(), 1);
    let mut info = ObsBatch::zeros(env.info_space(), 1);
    env.reset(Some(3), &mut obs.row_mut(0)).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut h = fnv(&[&obs], 0xcbf2_9ce4_8422_2325);
    for _ in 0..120 {
        let a = rng.random_range(0..4);
        let s = env.step(
            Action::Discrete(a),
            &mut obs.row_mut(0),
            &mut info.row_mut(0),
        );
        h = fnv(&[&obs, &info], h ^ s.reward.to_bits() as u64);
        if s.done() {
            env.reset(None, &mut obs.row_mut(0)).unwrap();
            h = fnv(&[&obs], h);
        }
    }
    h
}

#[test]
fn noise_off_changes_nothing() {
    // Recorded with the build before the noise option (and before rand_distr) existed, as
    // 0x675d_a1fd_80e8_9125; re-recorded when dense became 7 pedestrians that yield to the
    // robot and `reach` moved to the info of the step taken from the observation it labels.
    const BEFORE: u64 = 0x73f1_db5d_a905_bd42;
    let c = cfg(ObstaclePreset::Dense, NoiseConfig::default());
    assert_eq!(run_hash(&c), BEFORE, "{:#x}", run_hash(&c));
}

/// Mean and population SD.
fn moments(xs: &[f32]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().map(|&x| x as f64).sum::<f64>() / n;
    let var = xs.iter().map(|&x| (x as f64 - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
}

/// Within five standard errors of the mean and of the SD of `n` normal draws.
fn assert_normal(what: &str, xs: &[f32], mean: f64, sd: f64) {
    let (m, s) = moments(xs);
    let n = xs.len() as f64;
    assert!(n >= 500.0, "{what}: only {n} samples");
    assert!(
        (m - mean).abs() < 5.0 * sd / n.sqrt(),
        "{what}: mean {m}, want {mean}"
    );
    assert!(
        (s - sd).abs() < 5.0 * sd / (2.0 * n).sqrt(),
        "{what}: sd {s}, want {sd}"
    );
}

struct Run {
    env: NavEnv,
    obs: ObsBatch,
    info: ObsBatch,
}

impl Run {
    fn new(c: &NavConfig, seed: u64) -> Run {
        let mut env = NavEnv::new(c).unwrap();
        let mut obs = ObsBatch::zeros(env.observation_space(), 1);
        let info = ObsBatch::zeros(env.info_space(), 1);
        env.reset(Some(seed), &mut obs.row_mut(0)).unwrap();
        Run { env, obs, info }
    }

    fn step(&mut self, a: usize) {
        let s = self.env.step(
            Action::Discrete(a),
            &mut self.obs.row_mut(0),
            &mut self.info.row_mut(0),
        );
        assert!(!s.done());
    }

    fn field(&self, name: &str) -> Vec<f32> {
        self.obs.fields[self.env.observation_space().index_of(name).unwrap()].to_f32()
    }
}

#[test]
fn turns_and_pose_drift_have_the_configured_mean_and_spread() {
    let noise = NoiseConfig {
        turn_sd: 0.05,
        pose_sd: 0.01,
        ..Default::default()
    };
    let c = cfg(ObstaclePreset::Static, noise);
    let mut run = Run::new(&c, 5);
    let turn = c.turn_degrees.to_radians();
    let (mut turns, mut drift) = (Vec::new(), Vec::new());
    for _ in 0..1500 {
        let (h0, p0) = (run.env.episode().unwrap().heading, run.field("pose"));
        run.step(2);
        let (h1, p1) = (run.env.episode().unwrap().heading, run.field("pose"));
        turns.push(wrap_angle(h1 - h0) / turn);
        // The robot only turns: its believed position moves by the drift alone.
        drift.extend([p1[0] - p0[0], p1[1] - p0[1]]);
    }
    assert_normal("turn share", &turns, 1.0, 0.05);
    assert_normal("drift step", &drift, 0.0, 0.01);
    let ep = run.env.episode().unwrap();
    assert_eq!(ep.pos, ep.spec.start, "drift is belief only");
}

/// A 30 × 30 m hall, so forward moves never meet a wall.
fn hall() -> NavConfig {
    let mut scene = Scene::single_room("hall", 30.0, 30.0);
    scene.episode = Some(AuthoredEpisode {
        start: [15.0, 15.0, 0.0],
        goal: [25.0, 15.0],
    });
    let dir = std::env::temp_dir().join(format!("hwmrl-nav-noise-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("hall.json");
    scene.save(&path).unwrap();
    NavConfig {
        scene_file: Some(path),
        turn_degrees: 90.0,
        ..cfg(
            ObstaclePreset::Static,
            NoiseConfig {
                forward_sd: 0.05,
                ..Default::default()
            },
        )
    }
}

#[test]
fn forward_steps_have_the_configured_mean_and_spread() {
    let c = hall();
    let mut run = Run::new(&c, 2);
    let mut steps = Vec::new();
    for _ in 0..800 {
        let p0 = run.env.episode().unwrap().pos;
        run.step(1);
        steps.push(run.env.episode().unwrap().pos.distance(p0) / c.forward_step);
        // Turn round (two exact 90° turns) and walk back, staying near the middle.
        run.step(2);
        run.step(2);
    }
    assert_normal("forward share", &steps, 1.0, 0.05);
}

#[test]
fn depth_noise_has_the_configured_mean_and_spread_and_leaves_the_rest() {
    let turning = NoiseConfig {
        turn_sd: 0.05,
        ..Default::default()
    };
    let noisy = NoiseConfig {
        depth_sd: 0.03,
        ..turning.clone()
    };
    let (c, cn) = (
        cfg(ObstaclePreset::Dense, turning),
        cfg(ObstaclePreset::Dense, noisy),
    );
    let (mut clean, mut run) = (Run::new(&c, 8), Run::new(&cn, 8));
    let (lo, hi) = (c.depth_min / (1.0 - 0.2), c.depth_max / (1.0 + 0.2));
    let decode = |v: f32| c.depth_min + v / 65535.0 * (c.depth_max - c.depth_min);
    let mut rel = Vec::new();
    for _ in 0..20 {
        // Its own stream: the depth draws shift neither the turns nor anything else.
        assert_eq!(clean.field("rgb"), run.field("rgb"));
        assert_eq!(clean.field("pose"), run.field("pose"));
        for (t, n) in clean.field("depth").into_iter().zip(run.field("depth")) {
            let (t, n) = (decode(t), decode(n));
            // Away from the clipped ends (more than 6 SD), the ratio is exactly 1 + N(0, sd).
            if t > lo && t < hi {
                rel.push(n / t - 1.0);
            }
        }
        clean.step(3);
        run.step(3);
    }
    assert_normal("depth ratio", &rel, 0.0, 0.03);
}
