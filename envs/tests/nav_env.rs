//! The navigation env through the public API: spaces, episodes, determinism over thread
//! counts, success / failure, curriculum changes.

use hwmrl_envs::nav::scene::Family;
use hwmrl_envs::nav::{NavConfig, NavEnv, ObstacleConfig, ObstaclePreset};
use hwmrl_envs::{Action, Actions, Buffer, DType, Env, ObsBatch, VecEnv};
use rand::{Rng, SeedableRng};

fn cfg(preset: ObstaclePreset, family: Family) -> NavConfig {
    NavConfig {
        resolution: 32,
        family,
        obstacles: ObstacleConfig::preset(preset),
        ..Default::default()
    }
}

#[test]
fn spaces_have_the_documented_fields() {
    let env = NavEnv::new(&NavConfig::default()).unwrap();
    let o = env.observation_space();
    let shape = |n: &str| (o.field(n).unwrap().shape.clone(), o.field(n).unwrap().dtype);
    assert_eq!(shape("rgb"), (vec![3, 128, 128], DType::U8));
    assert_eq!(shape("depth"), (vec![1, 128, 128], DType::U16));
    assert_eq!(shape("pose"), (vec![3], DType::F32));
    assert_eq!(shape("prev_action"), (vec![4], DType::F32));
    assert_eq!(shape("goal"), (vec![3], DType::F32));
    assert_eq!(shape("alert"), (vec![1], DType::F32));
    assert_eq!(shape("obstacles"), (vec![4, 5], DType::F32));
    let names: Vec<_> = env
        .info_space()
        .fields
        .iter()
        .map(|f| (f.name.as_str(), f.shape.clone()))
        .collect();
    assert_eq!(
        names,
        vec![
            ("semantic", vec![128, 128]),
            ("contact_moving", vec![1]),
            ("contact_static", vec![1]),
            ("d_obs", vec![1]),
            ("reach", vec![8]),
            ("geo_dist", vec![1])
        ]
    );
    let mut c = NavConfig::default();
    c.observations.rgb = false;
    c.observations.obstacles = false;
    let env = NavEnv::new(&c).unwrap();
    assert!(
        env.observation_space().field("rgb").is_none()
            && env.observation_space().field("depth").is_some()
    );
}

#[test]
fn every_sampled_episode_is_reachable_within_range() {
    for family in [Family::Apartment, Family::Hm3d] {
        let c = NavConfig {
            episodes_per_scene: 2,
            ..cfg(ObstaclePreset::Mild, family)
        };
        let mut env = NavEnv::new(&c).unwrap();
        let mut obs = ObsBatch::zeros(env.observation_space(), 1);
        for seed in 0..15 {
            env.try_reset(Some(seed), &mut obs.row_mut(0)).unwrap();
            for _ in 0..2 {
                assert_eq!(env.episode_problem(), None, "{family:?} {seed}");
                env.try_reset(None, &mut obs.row_mut(0)).unwrap();
            }
        }
    }
}

fn run(threads: usize, steps: usize) -> (Vec<ObsBatch>, Vec<ObsBatch>, Vec<Vec<f32>>) {
    let c = cfg(ObstaclePreset::Dense, Family::Apartment);
    let envs: Vec<Box<dyn Env>> = (0..4)
        .map(|_| Box::new(NavEnv::new(&c).unwrap()) as Box<dyn Env>)
        .collect();
    let mut venv = VecEnv::new(envs, threads).unwrap();
    venv.reset(99).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let (mut obs, mut info, mut rew) = (vec![venv.obs().clone()], Vec::new(), Vec::new());
    for _ in 0..steps {
        let a = Actions::Discrete(
            (0..4)
                .map(|_| {
                    if rng.random_bool(0.03) {
                        0
                    } else {
                        rng.random_range(1..4)
                    }
                })
                .collect(),
        );
        venv.step(&a).unwrap();
        obs.push(venv.obs().clone());
        info.push(venv.info().clone());
        rew.push(venv.rewards().to_vec());
    }
    (obs, info, rew)
}

#[test]
fn same_seed_same_episode_frames_and_labels_whatever_the_thread_count() {
    let one = run(1, 60);
    let two = run(2, 60);
    let four = run(4, 60);
    assert!(one == two && two == four);
}

#[test]
fn reaching_the_goal_and_stopping_succeeds() {
    let c = cfg(ObstaclePreset::Static, Family::Apartment);
    let mut env = NavEnv::new(&c).unwrap();
    let mut obs = ObsBatch::zeros(env.observation_space(), 1);
    let mut info = ObsBatch::zeros(env.info_space(), 1);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut successes = 0;
    for seed in 0..5 {
        env.try_reset(Some(seed), &mut obs.row_mut(0)).unwrap();
        let mut total = 0.0;
        loop {
            let a = env.goal_seeking_action(&mut rng, 0.0);
            let s = env.step(
                Action::Discrete(a),
                &mut obs.row_mut(0),
                &mut info.row_mut(0),
            );
            total += s.reward;
            if s.done() {
                let m = env.episode_metrics();
                let get = |k: &str| m.iter().find(|(n, _)| *n == k).unwrap().1;
                if get("success") == 1.0 {
                    successes += 1;
                    assert!(get("spl") > 0.5 && get("spl") <= 1.0);
                    assert!(s.reward > 2.0 && total > 2.0, "{} {total}", s.reward);
                    assert_eq!(get("psc"), 1.0);
                    assert_eq!(get("collision"), 0.0);
                } else {
                    eprintln!("seed {seed}: {m:?}");
                }
                break;
            }
        }
    }
    assert!(successes >= 4, "{successes}");
}

#[test]
fn stop_away_from_the_goal_ends_the_episode_as_failure() {
    let c = cfg(ObstaclePreset::Static, Family::Apartment);
    let mut env = NavEnv::new(&c).unwrap();
    let mut obs = ObsBatch::zeros(env.observation_space(), 1);
    let mut info = ObsBatch::zeros(env.info_space(), 1);
    env.try_reset(Some(1), &mut obs.row_mut(0)).unwrap();
    let s = env.step(
        Action::Discrete(0),
        &mut obs.row_mut(0),
        &mut info.row_mut(0),
    );
    assert!(s.terminated && !s.truncated);
    let m = env.episode_metrics();
    assert_eq!(m.iter().find(|(n, _)| *n == "success").unwrap().1, 0.0);
    assert_eq!(m.iter().find(|(n, _)| *n == "spl").unwrap().1, 0.0);
}

#[test]
fn turning_in_place_truncates_at_the_step_limit() {
    let c = NavConfig {
        max_steps: 40,
        ..cfg(ObstaclePreset::Mild, Family::Apartment)
    };
    let mut env = NavEnv::new(&c).unwrap();
    let mut obs = ObsBatch::zeros(env.observation_space(), 1);
    let mut info = ObsBatch::zeros(env.info_space(), 1);
    env.try_reset(Some(2), &mut obs.row_mut(0)).unwrap();
    for t in 1..=40 {
        let s = env.step(
            Action::Discrete(2),
            &mut obs.row_mut(0),
            &mut info.row_mut(0),
        );
        assert_eq!(s.truncated, t == 40);
        assert!(!s.terminated);
        // Slack only (no progress while turning), minus a contact penalty if a pedestrian bumps in.
        assert!(s.reward <= -0.0099, "{}", s.reward);
    }
    let Buffer::F32(pose) = &obs.fields[2] else {
        panic!()
    };
    // 40 turns of 10° = 400° ≡ 40°.
    assert!(
        (pose[2] - 40f32.to_radians()).abs() < 1e-4 && pose[0] == 0.0,
        "{pose:?}"
    );
}

#[test]
fn curriculum_changes_apply_at_the_next_reset() {
    let mut env = NavEnv::new(&cfg(ObstaclePreset::Static, Family::Apartment)).unwrap();
    let mut obs = ObsBatch::zeros(env.observation_space(), 1);
    env.try_reset(Some(0), &mut obs.row_mut(0)).unwrap();
    assert!(env.episode().unwrap().pedestrians.is_empty());
    env.set_obstacles(ObstacleConfig {
        count: Some(5),
        ..ObstacleConfig::preset(ObstaclePreset::Dense)
    })
    .unwrap();
    assert!(env.episode().unwrap().pedestrians.is_empty());
    env.try_reset(None, &mut obs.row_mut(0)).unwrap();
    assert_eq!(env.episode().unwrap().pedestrians.len(), 5);
    let bigger = NavConfig {
        resolution: 64,
        ..env.config().clone()
    };
    assert!(env.apply_config(&bigger).is_err());
}

#[test]
fn labels_are_consistent() {
    let mut env = NavEnv::new(&cfg(ObstaclePreset::Dense, Family::Apartment)).unwrap();
    let mut obs = ObsBatch::zeros(env.observation_space(), 1);
    let mut info = ObsBatch::zeros(env.info_space(), 1);
    env.try_reset(Some(4), &mut obs.row_mut(0)).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut saw_reach = false;
    for _ in 0..200 {
        let a = rng.random_range(1..4);
        let s = env.step(
            Action::Discrete(a),
            &mut obs.row_mut(0),
            &mut info.row_mut(0),
        );
        let f = |i: usize| match &info.fields[i] {
            Buffer::F32(v) => v.clone(),
            _ => panic!(),
        };
        let (cm, d, reach, geo) = (f(1)[0], f(3)[0], f(4), f(5)[0]);
        assert!((0.0..=3.0).contains(&d));
        assert!(
            cm == 1.0 || d > 0.02,
            "contact_moving must be set within contact distance"
        );
        assert!(geo.is_finite());
        saw_reach |= reach.contains(&1.0);
        let Buffer::F32(o) = &obs.fields[5] else {
            panic!()
        };
        assert_eq!(o[0] == 1.0, d <= 1.0, "alert iff d_obs <= alert radius");
        let Buffer::F32(tracks) = &obs.fields[6] else {
            panic!()
        };
        for row in tracks.chunks(5) {
            assert!(
                row[4] == -1.0 && row[..4] == [0.0; 4] || row[4] >= 0.0 && row[4] <= 0.25 + 1e-6
            );
        }
        if s.done() {
            break;
        }
    }
    assert!(saw_reach);
}

/// The semantic label of step t describes observation t (the view the action was chosen from),
/// so that a rollout row pairs an image with its own semantics.
#[test]
fn the_semantic_label_describes_the_observation_acted_on() {
    let c = cfg(ObstaclePreset::Static, Family::Apartment);
    let after = |action: usize| {
        let mut env = NavEnv::new(&c).unwrap();
        let mut obs = ObsBatch::zeros(env.observation_space(), 1);
        let mut info = ObsBatch::zeros(env.info_space(), 1);
        env.reset(Some(7), &mut obs.row_mut(0)).unwrap();
        env.step(
            Action::Discrete(action),
            &mut obs.row_mut(0),
            &mut info.row_mut(0),
        );
        let sem = info.fields[env.info_space().index_of("semantic").unwrap()].clone();
        let rgb = obs.fields[env.observation_space().index_of("rgb").unwrap()].clone();
        (sem, rgb)
    };
    let (sem_left, rgb_left) = after(2);
    let (sem_right, rgb_right) = after(3);
    assert_ne!(
        rgb_left, rgb_right,
        "turning left and right give different views"
    );
    assert_eq!(sem_left, sem_right, "both label the same starting view");
}

#[test]
fn the_start_frame_maps_the_pose_back_to_the_world() {
    let mut env = NavEnv::new(&cfg(ObstaclePreset::Static, Family::Apartment)).unwrap();
    let mut obs = ObsBatch::zeros(env.observation_space(), 1);
    let mut info = ObsBatch::zeros(env.info_space(), 1);
    env.reset(Some(11), &mut obs.row_mut(0)).unwrap();
    let pose = env.observation_space().index_of("pose").unwrap();
    for a in [1, 1, 2, 1, 1, 3, 3, 1, 1] {
        env.step(
            Action::Discrete(a),
            &mut obs.row_mut(0),
            &mut info.row_mut(0),
        );
        let p = obs.fields[pose].to_f32();
        let world = env.start_frame_to_world([p[0], p[1]]).unwrap();
        let robot = env.episode().unwrap().pos;
        assert!(world.distance(robot) < 1e-4, "{world:?} vs {robot:?}");
    }
}
