//! The mapping module on depth images the env's renderer draws of authored scenes: a wall in
//! front lands in the right cells, the floor before it is free, a 360° turn maps a room's
//! walls; and the planner falls back to exploration when walls cut the goal off.

use hwmrl_agents::mapping::{plan, project, Body, MapGrid, PlanKind, Pose};
use hwmrl_envs::nav::geom::Vec2;
use hwmrl_envs::nav::scene::AuthoredEpisode;
use hwmrl_envs::nav::{NavConfig, NavEnv, ObstacleConfig, ObstaclePreset, Scene};
use hwmrl_envs::{Action, Buffer, Env, ObsBatch};

const CELL: f32 = 0.1;
const RES: usize = 32;

/// A static env in a `w` × `h` room starting at `start` (x, y, heading).
fn room_env(name: &str, w: f32, h: f32, start: [f32; 3]) -> (NavEnv, NavConfig) {
    let mut scene = Scene::single_room("office", w, h);
    scene.episode = Some(AuthoredEpisode {
        start,
        goal: [w - 0.5, h - 0.5],
    });
    let path =
        std::env::temp_dir().join(format!("hwmrl-mapping-{name}-{}.json", std::process::id()));
    scene.save(&path).expect("scene saved");
    let cfg = NavConfig {
        scene_file: Some(path),
        resolution: RES,
        obstacles: ObstacleConfig::preset(ObstaclePreset::Static),
        ..NavConfig::default()
    };
    (NavEnv::new(&cfg).expect("env"), cfg)
}

struct View {
    obs: ObsBatch,
    info: ObsBatch,
    depth: usize,
    pose: usize,
}

impl View {
    fn new(env: &mut NavEnv) -> Self {
        let mut obs = ObsBatch::zeros(env.observation_space(), 1);
        let info = ObsBatch::zeros(env.info_space(), 1);
        env.try_reset(Some(0), &mut obs.row_mut(0)).expect("reset");
        let space = env.observation_space();
        Self {
            depth: space.index_of("depth").unwrap(),
            pose: space.index_of("pose").unwrap(),
            obs,
            info,
        }
    }

    fn step(&mut self, env: &mut NavEnv, action: usize) {
        env.step(
            Action::Discrete(action),
            &mut self.obs.row_mut(0),
            &mut self.info.row_mut(0),
        );
    }

    fn project(&self, map: &mut MapGrid, body: &Body) {
        let (Buffer::U16(depth), Buffer::F32(pose)) =
            (&self.obs.fields[self.depth], &self.obs.fields[self.pose])
        else {
            panic!("depth u16, pose f32")
        };
        project(map, body, Pose::from_obs(pose), depth, (RES, RES), None);
    }
}

fn map(half: f32, body: &Body) -> MapGrid {
    let r = body.robot_radius + 0.05;
    MapGrid::new(Vec2::ZERO, half, CELL, r, r + 0.15)
}

fn occupied(m: &MapGrid) -> Vec<Vec2> {
    (0..m.len() as u32)
        .filter(|&c| m.is_occupied(c))
        .map(|c| m.center(c))
        .collect()
}

/// Facing a wall 3 m ahead in a 4 × 4 m room (start frame: the wall's face is x = 3, the side
/// walls' faces y = ±2).
#[test]
fn a_wall_in_front_lands_in_the_right_cells_and_the_floor_before_it_is_free() {
    let (mut env, cfg) = room_env("wall", 4.0, 4.0, [1.0, 2.0, 0.0]);
    let body = Body::from(&cfg);
    let view = View::new(&mut env);
    let mut m = map(6.0, &body);
    view.project(&mut m, &body);
    let occ = occupied(&m);
    assert!(!occ.is_empty());
    // Every surface cell holds a wall face: the cell's centre within a cell of it.
    for p in &occ {
        let front = (p.x - 3.0).abs() <= CELL;
        let side = (p.y.abs() - 2.0).abs() <= CELL && p.x <= 3.0 + CELL;
        assert!(front || side, "occupied cell at {p:?} holds no wall");
    }
    // The front wall is found across its width (columns 19 cm apart at 3 m: every 0.3 m).
    for k in -6..=6 {
        let y = k as f32 * 0.3;
        assert!(
            occ.iter()
                .any(|p| (p.x - 3.0).abs() <= CELL && (p.y - y).abs() <= 0.2),
            "no wall cell near (3, {y})"
        );
    }
    // The floor between is never occupied. Up to 1.6 m the 32 columns' ground lines lie less
    // than a cell apart (x / 16 m at x m, 90° hfov), so every cell there is seen free; beyond,
    // gaps of a cell open between them and most, not all, cells are crossed.
    let (mut seen_far, mut far) = (0, 0);
    for x in 10..28 {
        for y in -3..=3 {
            let c = m
                .cell_of(Vec2::new(x as f32 * 0.1 + 0.05, y as f32 * 0.1 + 0.05))
                .unwrap();
            assert!(!m.is_occupied(c), "cell ({x}, {y}) occupied");
            if x < 16 {
                assert!(m.is_explored(c), "cell ({x}, {y}) not seen free");
            } else {
                seen_far += m.is_explored(c) as usize;
                far += 1;
            }
        }
    }
    assert!(
        seen_far as f64 >= 0.75 * far as f64,
        "{seen_far} of {far} seen free beyond 1.6 m"
    );
    // Nothing behind the wall is seen.
    assert!((0..m.len() as u32).all(|c| !m.is_explored(c) || m.center(c).x <= 3.0 + CELL));
}

/// A full turn on the spot at the centre of a 4 × 4 m room maps all four walls (faces 2 m
/// away) and nothing else.
#[test]
fn a_full_turn_in_an_empty_room_maps_its_walls() {
    let (mut env, cfg) = room_env("turn", 4.0, 4.0, [2.0, 2.0, 0.3]);
    let body = Body::from(&cfg);
    let mut view = View::new(&mut env);
    let mut m = map(4.0, &body);
    let turns = (360.0 / cfg.turn_degrees).ceil() as usize;
    for _ in 0..turns {
        view.project(&mut m, &body);
        view.step(&mut env, 2);
    }
    let occ = occupied(&m);
    // The start frame is rotated by the start heading: compare in the world frame.
    let (s, c) = 0.3f32.sin_cos();
    let world = |p: &Vec2| Vec2::new(2.0 + c * p.x - s * p.y, 2.0 + s * p.x + c * p.y);
    let wall_gap = |q: Vec2| {
        [q.x, 4.0 - q.x, q.y, 4.0 - q.y]
            .into_iter()
            .map(f32::abs)
            .fold(f32::INFINITY, f32::min)
    };
    for p in &occ {
        assert!(
            wall_gap(world(p)) <= 1.5 * CELL,
            "occupied cell at {:?} holds no wall",
            world(p)
        );
    }
    // Along each wall's face, every 0.2 m away from the corners, an occupied cell is near.
    let faces: Vec<Vec2> = (2..19)
        .flat_map(|k| {
            let t = k as f32 * 0.2;
            [
                Vec2::new(0.0, t),
                Vec2::new(4.0, t),
                Vec2::new(t, 0.0),
                Vec2::new(t, 4.0),
            ]
        })
        .collect();
    for f in faces {
        assert!(
            occ.iter().any(|p| world(p).distance(f) <= 0.2),
            "the wall at {f:?} is not mapped"
        );
    }
}

/// A goal walled in by known obstacles: the plan leads to a frontier; with nothing explored,
/// to no path. Neither panics.
#[test]
fn a_goal_behind_walls_falls_back_to_exploration() {
    let body = Body::default();
    let mut m = map(3.0, &body);
    let costs_unknown = 1.5;
    let start = m.cell_of(Vec2::ZERO).unwrap();
    let goal = m.cell_of(Vec2::new(2.0, 0.0)).unwrap();
    // Explored free floor around the start, a closed ring of wall around the goal.
    for c in 0..m.len() as u32 {
        let p = m.center(c);
        if p.length() < 1.0 {
            m.set_free(c);
        }
        let ring = (p - Vec2::new(2.0, 0.0)).length();
        if (0.6..0.7).contains(&ring) {
            m.set_occupied(c);
        }
    }
    let p = plan(&m.costs(costs_unknown), start, goal, 1, 2);
    assert_eq!(p.kind, PlanKind::Frontier);
    let end = m.center(*p.cells.last().unwrap());
    assert!((end.length() - 1.0).abs() < 0.2, "frontier at {end:?}");
    let empty = map(3.0, &body);
    let mut walled = empty;
    for c in 0..walled.len() as u32 {
        if (walled.center(c).length() - 0.6).abs() < 0.06 {
            walled.set_occupied(c);
        }
    }
    assert_eq!(
        plan(&walled.costs(costs_unknown), start, goal, 1, 2).kind,
        PlanKind::None
    );
}
