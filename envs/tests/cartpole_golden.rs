//! CartPole-v1 replays gymnasium 1.4's own trajectories step for step.

use hwmrl_envs::cartpole::CartPole;
use hwmrl_envs::{Action, Env, ObsBatch};
use serde_json::Value;

fn golden(name: &str) -> Value {
    let dir = std::env::var("HWMRL_GOLDEN")
        .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/golden").into());
    let path = std::path::Path::new(&dir).join(name);
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (set HWMRL_GOLDEN)", path.display()));
    serde_json::from_str(&text).expect("golden file is JSON")
}

#[test]
fn matches_every_gymnasium_trajectory() {
    let data = golden("cartpole_v1_gymnasium.json");
    let trajectories = data["trajectories"].as_array().unwrap();
    assert_eq!(trajectories.len(), 40);
    let mut env = CartPole::default();
    let mut obs = ObsBatch::zeros(env.observation_space(), 1);
    let mut info = ObsBatch::zeros(env.info_space(), 1);
    let mut steps = 0;
    for traj in trajectories {
        let s: Vec<f64> = serde_json::from_value(traj["initial_state"].clone()).unwrap();
        env.set_state([s[0], s[1], s[2], s[3]], &mut obs.row_mut(0));
        for (t, step) in traj["steps"].as_array().unwrap().iter().enumerate() {
            let a = step["action"].as_u64().unwrap() as usize;
            let out = env.step(
                Action::Discrete(a),
                &mut obs.row_mut(0),
                &mut info.row_mut(0),
            );
            let want: Vec<f32> = serde_json::from_value(step["obs"].clone()).unwrap();
            let got = obs.fields[0].to_f32();
            for (g, w) in got.iter().zip(&want) {
                assert!(
                    (g - w).abs() <= 1e-5,
                    "seed {} step {t}: obs {got:?} != {want:?}",
                    traj["seed"]
                );
            }
            assert_eq!(
                out.reward as f64,
                step["reward"].as_f64().unwrap(),
                "seed {} step {t}",
                traj["seed"]
            );
            assert_eq!(
                out.terminated,
                step["terminated"].as_bool().unwrap(),
                "seed {} step {t}",
                traj["seed"]
            );
            assert_eq!(
                out.truncated,
                step["truncated"].as_bool().unwrap(),
                "seed {} step {t}",
                traj["seed"]
            );
            steps += 1;
        }
    }
    assert!(steps > 4000, "replayed {steps} steps");
}
