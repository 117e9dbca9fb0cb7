//! Nothing tunnels: over random scenes and action sequences the robot never overlaps walls,
//! furniture or pedestrians, and pedestrians never overlap static geometry.

use hwmrl_envs::nav::geom::Vec2;
use hwmrl_envs::nav::scene::Family;
use hwmrl_envs::nav::{NavConfig, NavEnv, ObstacleConfig, ObstaclePreset};
use hwmrl_envs::{Action, Env, ObsBatch};
use proptest::prelude::*;

const EPS: f32 = 1e-3;

fn check(env: &NavEnv) -> Result<(), TestCaseError> {
    let (w, ep) = (env.world().unwrap(), env.episode().unwrap());
    let r = env.config().robot_radius;
    let solids = w.scene.solids();
    for s in solids.iter().filter(|s| s.z[0] < env.config().robot_height) {
        let d = s.rect.distance(ep.pos);
        prop_assert!(d >= r - EPS, "robot at {:?} overlaps {:?} ({d})", ep.pos, s);
    }
    prop_assert!(
        w.scene.room_at(ep.pos).is_some(),
        "robot left the floor at {:?}",
        ep.pos
    );
    for p in &ep.pedestrians {
        prop_assert!(
            p.disc.pos.distance(ep.pos) >= r + p.disc.radius - EPS,
            "robot overlaps a pedestrian"
        );
        for s in solids.iter().filter(|s| s.z[0] < p.disc.height) {
            prop_assert!(
                s.rect.distance(p.disc.pos) >= p.disc.radius - EPS,
                "pedestrian at {:?} in {:?}",
                p.disc.pos,
                s
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn nothing_tunnels(seed in any::<u64>(), hm3d in any::<bool>(), turn30 in any::<bool>(), actions in prop::collection::vec(1usize..4, 60..120)) {
        let cfg = NavConfig {
            resolution: 8,
            family: if hm3d { Family::Hm3d } else { Family::Apartment },
            turn_degrees: if turn30 { 30.0 } else { 10.0 },
            obstacles: ObstacleConfig { count: Some(12), ..ObstacleConfig::preset(ObstaclePreset::Dense) },
            ..Default::default()
        };
        let mut env = NavEnv::new(&cfg).unwrap();
        let mut obs = ObsBatch::zeros(env.observation_space(), 1);
        let mut info = ObsBatch::zeros(env.info_space(), 1);
        env.try_reset(Some(seed), &mut obs.row_mut(0)).unwrap();
        check(&env)?;
        // Forward-heavy sequences so the robot keeps running into things.
        for (i, &a) in actions.iter().enumerate() {
            let a = if i % 3 == 0 { a } else { 1 };
            env.step(Action::Discrete(a), &mut obs.row_mut(0), &mut info.row_mut(0));
            check(&env)?;
        }
    }
}

#[test]
fn thousands_of_scenes_keep_the_robot_out_of_walls() {
    // Many scenes, few steps each: straight runs at walls from random starts (2000 scenes in
    // release, 200 in debug; NAV_TUNNEL_SCENES overrides).
    use hwmrl_envs::nav::physics::{Disc, Physics};
    use hwmrl_envs::nav::planner::NavGrid;
    use hwmrl_envs::nav::scene::Scene;
    use rand::{Rng, SeedableRng};
    let n: u64 = std::env::var("NAV_TUNNEL_SCENES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(if cfg!(debug_assertions) { 200 } else { 2000 });
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    for seed in 0..n {
        let scene = Scene::generate(
            if seed % 2 == 0 {
                Family::Apartment
            } else {
                Family::Hm3d
            },
            seed,
        );
        let physics = Physics::new(&scene);
        let grid = NavGrid::new(&scene, 0.18, 0.88, 0.1);
        let free: Vec<u32> = grid.free_cells().collect();
        let solids = scene.solids();
        for _ in 0..5 {
            let mut robot = Disc {
                pos: grid.center(free[rng.random_range(0..free.len())]),
                radius: 0.18,
                height: 0.88,
            };
            let dir = Vec2::from_angle(rng.random_range(0.0..std::f32::consts::TAU));
            for _ in 0..40 {
                robot.pos = physics
                    .sweep(
                        &robot,
                        dir * rng.random_range(0.05..1.5),
                        &[],
                        seed % 3 != 0,
                    )
                    .pos;
                for s in solids.iter().filter(|s| s.z[0] < 0.88) {
                    assert!(
                        s.rect.distance(robot.pos) >= 0.18 - EPS,
                        "scene {seed}: {:?} in {:?}",
                        robot.pos,
                        s
                    );
                }
            }
        }
    }
}

#[test]
fn pedestrians_keep_apart_and_keep_walking() {
    let cfg = NavConfig {
        resolution: 8,
        obstacles: ObstacleConfig::preset(ObstaclePreset::Dense),
        ..Default::default()
    };
    let (mut pairs, mut overlapping) = (0usize, 0usize);
    let (mut walked, mut nominal) = (0.0f32, 0.0f32);
    for seed in 0..6 {
        let mut env = NavEnv::new(&cfg).unwrap();
        let mut obs = ObsBatch::zeros(env.observation_space(), 1);
        let mut info = ObsBatch::zeros(env.info_space(), 1);
        env.try_reset(Some(seed), &mut obs.row_mut(0)).unwrap();
        for _ in 0..150 {
            env.step(
                Action::Discrete(2),
                &mut obs.row_mut(0),
                &mut info.row_mut(0),
            );
            let peds = &env.episode().unwrap().pedestrians;
            walked += peds.iter().map(|p| p.vel.length()).sum::<f32>();
            nominal += peds.iter().map(|p| p.speed).sum::<f32>();
            for (i, a) in peds.iter().enumerate() {
                for b in &peds[i + 1..] {
                    pairs += 1;
                    overlapping += (a.disc.gap(&b.disc) < 0.0) as usize;
                }
            }
        }
    }
    let share = overlapping as f64 / pairs as f64;
    eprintln!("overlapping pedestrian pairs: {overlapping} of {pairs} ({share:.4})");
    eprintln!("walking at {:.2} of their speed", walked / nominal);
    assert_eq!(overlapping, 0);
    assert!(walked > 0.5 * nominal, "{walked} {nominal}");
}
