//! The map agents through the CLI: `semantic_map_astar` trains its semantic head alone (the
//! planner's head is skipped by PPO) and evaluates from its run as it does untrained (its
//! config trains briefly because of that); `neural_slam` trains its two
//! heads and its mapper; the `oracle` evaluates and
//! replays from its config without a run, and refuses to train; `replay` draws a map agent's
//! own map, path and targets.

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hwmrl"))
        .args(args)
        .current_dir(common::workspace())
        .output()
        .expect("run hwmrl")
}

fn ok(args: &[&str]) -> String {
    let out = run(args);
    assert!(
        out.status.success(),
        "hwmrl {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

const SMALL: &[&str] = &[
    "--set",
    "env.num_envs=2",
    "--set",
    "env.threads=1",
    "--set",
    "env.nav.max_steps=40",
];

fn with<'a>(args: &[&'a str]) -> Vec<&'a str> {
    args.iter().copied().chain(SMALL.iter().copied()).collect()
}

#[test]
fn semantic_map_astar_trains_only_its_semantic_head() {
    let tmp = common::tempdir();
    let dir = tmp.path().join("run");
    let lines = train_briefly("configs/baselines/semantic_map_astar.yaml", &dir);
    let sem: Vec<f64> = lines
        .iter()
        .map(|l| l["train/sem_loss"].as_f64().expect("sem loss logged"))
        .collect();
    // From about ln 21 (uniform over the categories) down.
    assert!(sem[0] > 2.0 && sem[4] < 0.8 * sem[0], "sem loss {sem:?}");
    assert!(lines
        .iter()
        .all(|l| l.get("train/policy_gradient_loss").is_none()
            && l.get("train/value_loss").is_none()));
    assert!(lines.iter().all(|l| l["train/sem_acc"].as_f64().is_some()));
    let trained = evaluates_from(&dir);
    // The planner reads occupancy, not the head: training changes no episode.
    let untrained = evaluation(&["--config", "configs/baselines/semantic_map_astar.yaml"]);
    for key in ["sr", "spl", "cr", "mean_length", "mean_return"] {
        assert_eq!(trained[key], untrained[key], "{key}");
    }
}

#[test]
fn neural_slam_trains_its_mapper_and_both_heads() {
    let tmp = common::tempdir();
    let dir = tmp.path().join("run");
    let lines = train_briefly("configs/baselines/neural_slam.yaml", &dir);
    let map: Vec<f64> = lines
        .iter()
        .map(|l| l["train/map_loss"].as_f64().expect("map loss logged"))
        .collect();
    assert!(map[4] < 0.8 * map[0], "map loss {map:?}");
    for l in &lines {
        for key in [
            "train/policy/value_loss",
            "train/map_occupied_acc",
            "train/map_visible_acc",
        ] {
            assert!(l[key].as_f64().is_some(), "{key} missing from {l}");
        }
    }
    // The global policy decides every 25 steps: not in every 16-step rollout.
    assert!(lines
        .iter()
        .any(|l| l["train/global/entropy_loss"].as_f64().is_some()));
    // Graded online once an observation has been acted on and labelled.
    assert!(lines[4]["rollout/map_visible_acc"].as_f64().unwrap() > 0.5);
    evaluates_from(&dir);
}

/// `metrics.jsonl` of 5 small updates of `config` into `dir`.
fn train_briefly(config: &str, dir: &Path) -> Vec<serde_json::Value> {
    let dir_s = dir.to_str().unwrap();
    let mut args = with(&["train", "--config", config]);
    args.extend([
        "--run-dir",
        dir_s,
        "--set",
        "trainer.n_steps=16",
        "--set",
        "trainer.batch_size=32",
        "--set",
        "trainer.n_epochs=4",
        "--set",
        "trainer.learning_rate=0.003",
        "--set",
        "trainer.total_steps=160",
        "--set",
        "logging.progress=lines",
    ]);
    ok(&args);
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(dir.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 5);
    lines
}

/// `eval` of the run in `dir` reports its episodes.
fn evaluates_from(dir: &Path) -> serde_json::Value {
    let report = evaluation(&["--run-dir", dir.to_str().unwrap()]);
    assert_eq!(report["episodes"], 2);
    assert!(report["sr"].as_f64().is_some());
    report
}

/// `eval --json` of two episodes of the agent that `source` names.
fn evaluation(source: &[&str]) -> serde_json::Value {
    let mut args = vec!["eval"];
    args.extend(source);
    args.extend(["--episodes", "2", "--json"]);
    serde_json::from_str(&ok(&with(&args))).unwrap()
}

#[test]
fn the_oracle_evaluates_from_its_config_and_has_nothing_to_train() {
    let report: serde_json::Value = serde_json::from_str(&ok(&with(&[
        "eval",
        "--config",
        "configs/baselines/oracle.yaml",
        "--episodes",
        "2",
        "--split",
        "test",
        "--json",
    ])))
    .unwrap();
    assert_eq!(report["episodes"], 2);
    assert!(report["checkpoint"]
        .as_str()
        .unwrap()
        .starts_with("none (untrained"));
    let tmp = common::tempdir();
    let dir = tmp.path().join("run");
    let out = run(&[
        "train",
        "--config",
        "configs/baselines/oracle.yaml",
        "--run-dir",
        dir.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("oracle.yaml:")
            && err.contains("agent.name: agent `oracle` has nothing to train"),
        "{err}"
    );
    assert!(!dir.exists());
    // --run-dir and --config exclude each other.
    let out = run(&[
        "eval",
        "--config",
        "configs/baselines/oracle.yaml",
        "--run-dir",
        "x",
    ]);
    assert_eq!(out.status.code(), Some(2));
}

fn replay(config: &str, out: &Path) -> Vec<serde_json::Value> {
    let said = ok(&with(&[
        "replay",
        "--config",
        config,
        "--seed",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]));
    let steps: usize = said.split_whitespace().next().unwrap().parse().unwrap();
    let trace: Vec<serde_json::Value> = std::fs::read_to_string(out.join("trace.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(trace.len(), steps);
    trace
}

/// Pixels of `colour` in the replay's picture.
fn pixels(out: &Path, colour: [u8; 3]) -> usize {
    let png = image::open(out.join("replay.png")).unwrap().to_rgb8();
    assert!(png.width() > 100 && png.height() > 100);
    png.pixels().filter(|p| p.0 == colour).count()
}

#[test]
fn replay_draws_a_map_agents_map_path_and_targets() {
    let tmp = common::tempdir();
    for config in [
        "configs/baselines/semantic_map_astar.yaml",
        "configs/baselines/neural_slam.yaml",
        "configs/baselines/oracle.yaml",
    ] {
        let out = tmp.path().join(config.replace('/', "_"));
        let trace = replay(config, &out);
        assert!(trace
            .iter()
            .all(|r| r["pose"].is_array() && r["plan"].is_string()));
        assert!(trace.iter().any(|r| r["plan"] == "goal"), "{config}");
        // The planned path's dots; the semantic map's seen-free cells.
        assert!(pixels(&out, [255, 140, 0]) > 0, "{config}: no path drawn");
        if !config.contains("oracle") {
            assert!(
                pixels(&out, [205, 215, 230]) > 100,
                "{config}: no map drawn"
            );
        }
    }
}
