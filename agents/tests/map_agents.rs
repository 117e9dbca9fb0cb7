//! The map agents drive the env's robot to the goal of an authored two-room scene (round the
//! dividing wall), and the oracle keeps clear of a pedestrian walking at it; every step
//! through the Agent API, as the trainer and evaluation run them.

use burn::prelude::*;
use hwmrl_agents::{ActMode, Agent, AgentConfig, Memory, Spaces, WithAgent};
use hwmrl_envs::nav::geom::Rect;
use hwmrl_envs::nav::scene::{AuthoredEpisode, Wall};
use hwmrl_envs::nav::{NavConfig, NavEnv, ObstacleConfig, ObstaclePreset, Scene};
use hwmrl_envs::{Action, Actions, Env, ObsBatch};

/// 6 × 4 m, a wall at x = 3 from y = 0 to 3: from (1.5, 1) to (4.5, 1) the way is round its
/// end (5.6 m).
fn two_rooms_env(privileged: bool, obstacles: ObstacleConfig) -> NavConfig {
    let mut scene = Scene::single_room("office", 6.0, 4.0);
    scene.walls.push(Wall {
        rect: Rect::new(2.95, 0.0, 3.05, 3.0),
    });
    scene.episode = Some(AuthoredEpisode {
        start: [1.5, 1.0, 0.0],
        goal: [4.5, 1.0],
    });
    // One file per call: the tests run on parallel threads, and a file rewritten while
    // another test reads it reads as empty.
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    let path = std::env::temp_dir().join(format!(
        "hwmrl-map-agents-{}-{call}.json",
        std::process::id()
    ));
    scene.save(&path).expect("scene saved");
    let mut cfg = NavConfig {
        scene_file: Some(path),
        resolution: 32,
        obstacles,
        max_steps: 300,
        ..NavConfig::default()
    };
    cfg.observations.privileged = privileged;
    cfg
}

/// What an episode came to.
#[derive(Debug)]
struct Outcome {
    success: bool,
    steps: usize,
    spl: f64,
}

struct Episode {
    env: NavEnv,
}

impl WithAgent for Episode {
    type Output = Outcome;

    fn run<A: Agent>(mut self, agent: A) -> Outcome {
        let mut memory = agent.new_memory(1);
        memory.set_tracing(true);
        let mut obs = ObsBatch::zeros(self.env.observation_space(), 1);
        let mut info = ObsBatch::zeros(self.env.info_space(), 1);
        self.env
            .try_reset(Some(3), &mut obs.row_mut(0))
            .expect("reset");
        let mut start = true;
        for steps in 1.. {
            let act = agent.act(&obs, &[start], &mut memory, ActMode::Greedy);
            start = false;
            assert_eq!(memory.trace().len(), 1, "one trace record per env");
            let Actions::Discrete(a) = act.env_actions else {
                unreachable!()
            };
            let step = self.env.step(
                Action::Discrete(a[0]),
                &mut obs.row_mut(0),
                &mut info.row_mut(0),
            );
            if step.done() {
                let m = self.env.episode_metrics();
                let get = |k: &str| m.iter().find(|(n, _)| *n == k).unwrap().1;
                let picture = memory.picture(0);
                assert!(picture["path"].is_array() && picture["targets"].is_array());
                return Outcome {
                    success: get("success") > 0.5,
                    steps,
                    spl: get("spl"),
                };
            }
        }
        unreachable!()
    }
}

fn run(agent_yaml: &str, nav: &NavConfig) -> Outcome {
    let mut agent: AgentConfig = agent_config(agent_yaml);
    agent.adopt_env(nav);
    let env = NavEnv::new(nav).expect("env");
    let spaces = Spaces {
        obs: env.observation_space().clone(),
        action: env.action_space().clone(),
        info: env.info_space().clone(),
    };
    agent
        .build(&spaces, &Device::flex(), Some(0), Episode { env })
        .expect("agent fits")
}

/// The agent section from JSON (the agents crate has no YAML parser; the CLI's is tested in
/// the root crate).
fn agent_config(json: &str) -> AgentConfig {
    serde_json::from_str(json).expect("agent config")
}

#[test]
fn semantic_map_astar_goes_round_the_wall_to_the_goal() {
    let nav = two_rooms_env(false, ObstacleConfig::preset(ObstaclePreset::Static));
    let out = run(r#"{"name": "semantic_map_astar"}"#, &nav);
    assert!(out.success, "{out:?}");
    assert!(out.spl > 0.5, "{out:?}");
}

#[test]
fn the_oracle_reaches_the_goal_by_the_shortest_way() {
    let nav = two_rooms_env(true, ObstacleConfig::preset(ObstaclePreset::Static));
    let out = run(r#"{"name": "oracle"}"#, &nav);
    assert!(out.success && out.spl > 0.75, "{out:?}");
}

#[test]
fn the_oracle_needs_the_privileged_observations() {
    let nav = two_rooms_env(false, ObstacleConfig::preset(ObstaclePreset::Static));
    let env = NavEnv::new(&nav).unwrap();
    let spaces = Spaces {
        obs: env.observation_space().clone(),
        action: env.action_space().clone(),
        info: env.info_space().clone(),
    };
    struct Never;
    impl WithAgent for Never {
        type Output = ();
        fn run<A: Agent>(self, _: A) {}
    }
    let err = agent_config(r#"{"name": "oracle"}"#)
        .build(&spaces, &Device::flex(), None, Never)
        .unwrap_err();
    assert!(err.to_string().contains("privileged"), "{err}");
}

/// Two mild pedestrians in the same scene: the oracle still arrives (waiting and detouring
/// round them is not a dead end).
#[test]
fn the_oracle_plans_round_pedestrians() {
    let obstacles = ObstacleConfig {
        count: Some(2),
        ..ObstacleConfig::preset(ObstaclePreset::Mild)
    };
    let nav = NavConfig {
        obstacle_spawn_clearance: 0.5,
        ..two_rooms_env(true, obstacles)
    };
    let out = run(r#"{"name": "oracle"}"#, &nav);
    assert!(out.success, "{out:?}");
    assert!(out.steps < 300, "{out:?}");
}
