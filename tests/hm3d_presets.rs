//! The hm3d env presets (`configs/envs/hm3d_*.yaml`) are solvable: on every split, each
//! sampled episode's goal is reachable from its start within the geodesic range (as
//! `envs/tests/nav_env.rs` checks the apartment family with the default config), the
//! navigation curriculum's stages are solvable in the hm3d family, and both families' scenes
//! hold the experiments' density sweep (up to 16 pedestrians).

mod common;

use hwmrl::config::{load, EnvConfig, Experiment, Loaded};
use hwmrl::envs::nav::scene::{Family, Split};
use hwmrl::envs::nav::{NavConfig, NavEnv};
use hwmrl::envs::{Env, ObsBatch};

fn preset(name: &str) -> NavConfig {
    let path = common::workspace().join(format!("configs/envs/{name}.yaml"));
    let loaded: Loaded<Experiment> = load(&path, &[]).unwrap();
    match loaded.config.env {
        EnvConfig::Nav(nav) => nav.nav,
        other => panic!("{name}: not a navigation env: {}", other.id()),
    }
}

/// Reset from each seed and check that each of two episodes per scene is solvable.
fn assert_solvable(mut c: NavConfig, what: &str, seeds: std::ops::Range<u64>) {
    c.resolution = 16;
    c.episodes_per_scene = 2;
    let mut env = NavEnv::new(&c).unwrap_or_else(|e| panic!("{what}: {e}"));
    let mut obs = ObsBatch::zeros(env.observation_space(), 1);
    for seed in seeds {
        env.try_reset(Some(seed), &mut obs.row_mut(0))
            .unwrap_or_else(|e| panic!("{what} {seed}: {e}"));
        for _ in 0..2 {
            assert_eq!(env.episode_problem(), None, "{what} {seed}");
            env.try_reset(None, &mut obs.row_mut(0)).unwrap();
        }
    }
}

#[test]
fn hm3d_presets_are_the_hm3d_family_and_solvable_on_every_split() {
    for name in ["hm3d_static", "hm3d_mild", "hm3d_dense"] {
        let c = preset(name);
        assert_eq!(c.family, Family::Hm3d, "{name}");
        let apartment = preset(&name.replace("hm3d", "nav"));
        assert_eq!(
            c.obstacles, apartment.obstacles,
            "{name}: the same obstacles as nav_*"
        );
        for split in [Split::Train, Split::Val, Split::Test] {
            let what = format!("{name} {split:?}");
            assert_solvable(NavConfig { split, ..c.clone() }, &what, 0..8);
        }
    }
}

#[test]
fn both_families_hold_the_density_sweep_on_the_test_split() {
    for (name, family) in [
        ("nav_dense", Family::Apartment),
        ("hm3d_dense", Family::Hm3d),
    ] {
        let mut c = preset(name);
        assert_eq!(c.family, family);
        c.split = Split::Test;
        c.obstacles.count = Some(16);
        assert_solvable(c, &format!("{name} with 16 pedestrians"), 0..6);
    }
}

#[test]
fn the_navigation_curriculum_is_solvable_in_the_hm3d_family() {
    // What an experiment's `hm3d` family trains on: each stage of hwm_nav.yaml's curriculum
    // (static, mild, dense) merged onto its env with `env.nav.family=hm3d`.
    let path = common::workspace().join("configs/hwm_nav.yaml");
    let exp = load::<Experiment>(&path, &["env.nav.family=hm3d".into()])
        .unwrap()
        .config;
    assert_eq!(exp.curriculum.stages.len(), 3);
    for i in 0..exp.curriculum.stages.len() {
        let env = hwmrl::curriculum::stage_env(&exp.env, &exp.curriculum, i).unwrap();
        let nav = env.nav().unwrap().clone();
        assert_eq!(nav.family, Family::Hm3d);
        let what = format!("stage {}", exp.curriculum.stages[i].name);
        assert_solvable(nav, &what, 0..8);
    }
}
