//! Scenes: determinism, splits, JSON round trips, and authored scenes that must fail validation
//! with the right error.

use hwmrl_envs::nav::geom::Rect;
use hwmrl_envs::nav::scene::{
    split_of, AuthoredEpisode, Family, Furniture, Room, Scene, Split, Wall,
};
use hwmrl_envs::nav::{NavConfig, NavEnv, NavError, ObstacleConfig, ObstaclePreset};

/// Two 4 × 4 m rooms side by side, joined by a door gap at y ∈ [1.5, 2.5].
fn authored() -> Scene {
    let room = |x0: f32, kind: &str| Room {
        kind: kind.into(),
        rect: Rect::new(x0, 0.0, x0 + 4.0, 4.0),
        floor_color: [150, 110, 70],
        wall_color: [220, 220, 200],
    };
    let wall = |x0, y0, x1, y1| Wall {
        rect: Rect::new(x0, y0, x1, y1),
    };
    Scene {
        family: Family::Apartment,
        seed: 0,
        ceiling_height: 2.5,
        door_height: 2.05,
        rooms: vec![room(0.0, "bedroom"), room(4.0, "living_room")],
        walls: vec![
            wall(-0.06, -0.06, 8.06, 0.06),
            wall(-0.06, 3.94, 8.06, 4.06),
            wall(-0.06, 0.06, 0.06, 3.94),
            wall(7.94, 0.06, 8.06, 3.94),
            wall(3.94, 0.06, 4.06, 1.5),
            wall(3.94, 2.5, 4.06, 3.94),
        ],
        doors: vec![hwmrl_envs::nav::scene::Door {
            rect: Rect::new(3.94, 1.5, 4.06, 2.5),
            open: false,
        }],
        furniture: vec![Furniture {
            category: "bed".into(),
            rect: Rect::new(0.2, 0.2, 1.8, 2.2),
            z: [0.0, 0.5],
        }],
        episode: Some(AuthoredEpisode {
            start: [2.5, 3.0, 0.0],
            goal: [6.0, 1.0],
        }),
    }
}

fn load_with(scene: &Scene, name: &str) -> Result<NavEnv, NavError> {
    let dir = std::env::temp_dir().join(format!("hwmrl-nav-scene-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.json"));
    scene.save(&path)?;
    NavEnv::new(&NavConfig {
        scene_file: Some(path),
        obstacles: ObstacleConfig::preset(ObstaclePreset::Static),
        ..Default::default()
    })
}

#[test]
fn generated_scenes_are_a_function_of_the_seed() {
    for family in [Family::Apartment, Family::Hm3d] {
        assert_eq!(Scene::generate(family, 11), Scene::generate(family, 11));
        assert_ne!(Scene::generate(family, 11), Scene::generate(family, 12));
    }
}

#[test]
fn generated_scenes_pass_validation_and_round_trip_json() {
    for seed in 0..30 {
        for family in [Family::Apartment, Family::Hm3d] {
            let s = Scene::generate(family, seed);
            s.validate(0.18, 0.1)
                .unwrap_or_else(|e| panic!("{family:?} {seed}: {e}"));
            let back: Scene = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
            assert_eq!(back, s);
        }
    }
}

#[test]
fn hm3d_is_larger_and_more_cluttered() {
    let (mut a, mut h) = ((0.0, 0), (0.0, 0));
    for seed in 0..20 {
        let sa = Scene::generate(Family::Apartment, seed);
        let sh = Scene::generate(Family::Hm3d, seed);
        a = (a.0 + sa.bounds().area(), a.1 + sa.furniture.len());
        h = (h.0 + sh.bounds().area(), h.1 + sh.furniture.len());
    }
    assert!(h.0 > a.0 * 1.3 && h.1 > a.1, "{a:?} {h:?}");
}

#[test]
fn envs_draw_scenes_only_from_their_split() {
    for split in [Split::Train, Split::Val, Split::Test] {
        let mut env = NavEnv::new(&NavConfig {
            split,
            resolution: 32,
            episodes_per_scene: 1,
            ..Default::default()
        })
        .unwrap();
        let space = hwmrl_envs::Env::observation_space(&env).clone();
        let mut obs = hwmrl_envs::ObsBatch::zeros(&space, 1);
        for k in 0..5 {
            env.try_reset(Some(k), &mut obs.row_mut(0)).unwrap();
            assert_eq!(split_of(env.scene_seed()), split);
        }
    }
}

#[test]
fn a_valid_authored_scene_loads() {
    load_with(&authored(), "ok").unwrap();
}

#[test]
fn overlapping_walls_fail() {
    let mut s = authored();
    s.walls.push(Wall {
        rect: Rect::new(1.0, -0.04, 6.0, 0.08),
    });
    assert!(matches!(
        load_with(&s, "overlap"),
        Err(NavError::OverlappingWalls { a: 0, b: 6 })
    ));
}

#[test]
fn start_inside_geometry_fails() {
    let mut s = authored();
    s.episode.as_mut().unwrap().start = [1.0, 1.0, 0.0];
    let err = load_with(&s, "inside").err().unwrap();
    assert!(
        matches!(&err, NavError::InsideGeometry { what, hit } if what.starts_with("start") && hit.starts_with("bed")),
        "{err}"
    );
}

#[test]
fn unreachable_goal_fails() {
    let mut s = authored();
    s.walls.push(Wall {
        rect: Rect::new(3.94, 1.5, 4.06, 2.5),
    });
    s.doors.clear();
    assert!(matches!(
        load_with(&s, "unreachable"),
        Err(NavError::UnreachableGoal { .. })
    ));
}

#[test]
fn unknown_category_fails_naming_it() {
    let mut s = authored();
    s.furniture[0].category = "spaceship".into();
    let err = load_with(&s, "category").err().unwrap();
    assert!(
        matches!(&err, NavError::UnknownCategory { index: 0, name, .. } if name == "spaceship")
    );
    assert!(err.to_string().contains("spaceship") && err.to_string().contains("sofa"));
}

#[test]
fn unknown_json_keys_and_bad_json_fail() {
    let dir = std::env::temp_dir().join(format!("hwmrl-nav-json-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.json");
    std::fs::write(
        &path,
        r#"{"family": "apartment", "rooms": [], "walls": [], "colour": 1}"#,
    )
    .unwrap();
    assert!(matches!(Scene::load(&path), Err(NavError::Json { .. })));
}

#[test]
fn impossible_obstacle_count_fails() {
    let mut cfg = NavConfig {
        obstacles: ObstacleConfig {
            count: Some(150),
            ..ObstacleConfig::preset(ObstaclePreset::Dense)
        },
        ..Default::default()
    };
    let err = NavEnv::new(&cfg).err().expect("150 pedestrians do not fit");
    assert!(
        matches!(err, NavError::ObstacleCountImpossible { count: 150, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("do not fit"));
    // On the small authored scene even 30 are too many.
    let dir = std::env::temp_dir().join(format!("hwmrl-nav-count-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("s.json");
    authored().save(&path).unwrap();
    cfg.scene_file = Some(path);
    cfg.obstacles.count = Some(30);
    assert!(matches!(
        NavEnv::new(&cfg),
        Err(NavError::ObstacleCountImpossible { count: 30, .. })
    ));
}

#[test]
fn bad_config_names_the_key() {
    let cfg = NavConfig {
        turn_degrees: 0.0,
        ..Default::default()
    };
    assert!(
        matches!(NavEnv::new(&cfg), Err(NavError::Config { key, .. }) if key == "turn_degrees")
    );
}
