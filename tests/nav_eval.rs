//! The navigation agents through the CLI on a tiny budget: train `hwm` for one update, then
//! `eval --trace` (a JSONL line per step of every counted episode), `eval --sample` and `replay`
//! (trace + PNG).

mod common;

use std::collections::BTreeMap;
use std::path::Path;

use common::hwmrl_ok as hwmrl;
use hwmrl_agents::hwm::trace::{read_jsonl, TraceStep};

/// `configs/hwm_nav.yaml`, one update of 2 envs x 16 steps.
fn train_tiny(config: &str, run_dir: &Path) {
    train_tiny_with(config, run_dir, &[]);
}

/// As `train_tiny`, with more arguments (which may lengthen the run).
fn train_tiny_with(config: &str, run_dir: &Path, more: &[&str]) {
    let run = run_dir.to_str().unwrap();
    let mut args = vec![
        "train",
        "--config",
        config,
        "--run-dir",
        run,
        "--set",
        "env.num_envs=2",
        "--set",
        "env.threads=1",
        "--set",
        "trainer.n_steps=16",
        "--set",
        "trainer.batch_size=32",
        "--set",
        "trainer.total_steps=32",
        "--set",
        "logging.progress=lines",
    ];
    args.extend_from_slice(more);
    hwmrl(&args);
}

/// A run's metrics.jsonl rows, each without the keys that start with one of `drop`.
fn metrics_without(run_dir: &Path, drop: &[&str]) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(run_dir.join("metrics.jsonl")).unwrap();
    text.lines()
        .map(|l| {
            let mut row: serde_json::Value = serde_json::from_str(l).unwrap();
            let row_map = row.as_object_mut().unwrap();
            row_map.retain(|k, _| !drop.iter().any(|d| k.starts_with(d)));
            row
        })
        .collect()
}

#[test]
fn validation_logs_val_metrics_and_leaves_training_unchanged() {
    let tmp = common::tempdir();
    let three_updates = [
        "--set",
        "trainer.total_steps=96",
        "--set",
        "env.nav.max_steps=25",
    ];
    let (plain, validated) = (tmp.path().join("plain"), tmp.path().join("validated"));
    train_tiny_with("configs/hwm_nav.yaml", &plain, &three_updates);
    let mut with_val = three_updates.to_vec();
    with_val.extend([
        "--set",
        "validation.every_steps=64",
        "--set",
        "validation.episodes=3",
    ]);
    train_tiny_with("configs/hwm_nav.yaml", &validated, &with_val);

    let rows = metrics_without(&validated, &["time/"]);
    let val_rows: Vec<_> = rows.iter().filter(|r| r.get("val/sr").is_some()).collect();
    assert_eq!(val_rows.len(), 1, "one validation in 96 steps at every 64");
    assert_eq!(val_rows[0]["env_steps"], 64);
    for key in [
        "val/sr",
        "val/spl",
        "val/cr",
        "val/dense/sr",
        "val/stage/cr",
        "val/stage/length",
    ] {
        assert!(val_rows[0][key].is_f64(), "{key}: {}", val_rows[0]);
    }
    assert_eq!(val_rows[0]["val/sr"], val_rows[0]["val/dense/sr"]);
    assert_eq!(
        metrics_without(&validated, &["time/", "val/"]),
        metrics_without(&plain, &["time/"]),
        "validation must not change training"
    );
}

/// `eval --json --trace TRACE` of `run` on dense episodes of at most 40 steps, with `more`
/// arguments: the report and the trace's lines.
fn eval_traced(
    run: &Path,
    trace: &Path,
    more: &[&str],
) -> (serde_json::Value, Vec<serde_json::Value>) {
    let mut args = vec![
        "eval",
        "--run-dir",
        run.to_str().unwrap(),
        "--scenario",
        "dense",
        "--set",
        "env.nav.max_steps=40",
        "--trace",
        trace.to_str().unwrap(),
        "--json",
    ];
    args.extend(more);
    let report = serde_json::from_str(&hwmrl(&args)).unwrap();
    let lines = std::fs::read_to_string(trace)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    (report, lines)
}

#[test]
fn eval_writes_one_trace_line_per_step_of_every_counted_episode() {
    let tmp = common::tempdir();
    let run = tmp.path().join("hwm");
    train_tiny("configs/hwm_nav.yaml", &run);
    let trace = tmp.path().join("trace.jsonl");
    let (report, lines) = eval_traced(&run, &trace, &["--episodes", "3", "--split", "test"]);
    let (episodes, mean_length) = (
        report["episodes"].as_u64().unwrap() as f64,
        report["mean_length"].as_f64().unwrap(),
    );
    assert_eq!(lines.len() as f64, episodes * mean_length);
    // Steps run 0, 1, 2, … within each (env, episode), and every line is a full HWM record.
    let mut next: BTreeMap<(u64, u64), u64> = BTreeMap::new();
    for l in &lines {
        let key = (l["env"].as_u64().unwrap(), l["episode"].as_u64().unwrap());
        let step = next.entry(key).or_insert(0);
        assert_eq!(l["step"].as_u64().unwrap(), *step, "{key:?}");
        *step += 1;
        assert_eq!(l["q_h"].as_array().unwrap().len(), 24);
        assert_eq!(l["risk_dirs"].as_array().unwrap().len(), 8);
        assert!(l["action"].as_u64().unwrap() < 4, "{}", l["action"]);
    }
    assert_eq!(next.len() as f64, episodes);
    // Each line has its step's events: their moving contacts add up to the episodes' metric.
    let contacts: f64 = lines
        .iter()
        .map(|l| l["contact_moving"].as_f64().unwrap())
        .sum();
    let reported = report["metrics"]["contacts"].as_f64().unwrap() * episodes;
    assert!(
        (contacts - reported).abs() < 1e-6,
        "{contacts} vs {reported}"
    );
    assert!(!tmp.path().join("trace.jsonl.tmp").exists());
    assert_eq!(report["policy"], "greedy");

    // `--sample` draws actions from the policy, reproducibly for a seed.
    let eval = |seed: &str, sample: bool| -> serde_json::Value {
        let mut args = vec![
            "eval",
            "--run-dir",
            run.to_str().unwrap(),
            "--episodes",
            "3",
            "--scenario",
            "dense",
            "--set",
            "env.nav.max_steps=40",
            "--seed",
            seed,
            "--json",
        ];
        if sample {
            args.push("--sample");
        }
        serde_json::from_str(&hwmrl(&args)).unwrap()
    };
    let (a, b) = (eval("5", true), eval("5", true));
    assert_eq!(a["policy"], "sample");
    assert_eq!(a["summary"], b["summary"]);
    assert_ne!(a["summary"], eval("5", false)["summary"]);
}

#[test]
fn eval_traces_the_actions_and_events_of_an_agent_without_a_record() {
    let tmp = common::tempdir();
    let run = tmp.path().join("ppo");
    train_tiny("configs/ppo_nav.yaml", &run);
    let (report, lines) = eval_traced(&run, &tmp.path().join("trace.jsonl"), &["--episodes", "2"]);
    let steps = report["episodes"].as_f64().unwrap() * report["mean_length"].as_f64().unwrap();
    assert_eq!(lines.len() as f64, steps);
    for l in &lines {
        assert!(l["action"].as_u64().unwrap() < 4, "{l}");
        assert!(l["geo_dist"].as_f64().is_some(), "{l}");
        assert!(l.get("q_h").is_none(), "{l}");
    }
}

#[test]
fn replay_writes_a_trace_and_a_top_down_picture() {
    let tmp = common::tempdir();
    let run = tmp.path().join("hwm");
    train_tiny("configs/hwm_nav.yaml", &run);
    let out = tmp.path().join("replay");
    let said = hwmrl(&[
        "replay",
        "--run-dir",
        run.to_str().unwrap(),
        "--seed",
        "4",
        "--scenario",
        "mild",
        "--set",
        "env.nav.max_steps=30",
        "--out",
        out.to_str().unwrap(),
    ]);
    let steps: usize = said.split_whitespace().next().unwrap().parse().unwrap();
    let trace: Vec<TraceStep> = read_jsonl(std::io::BufReader::new(
        std::fs::File::open(out.join("trace.jsonl")).unwrap(),
    ))
    .unwrap();
    assert_eq!(trace.len(), steps);
    assert!(trace
        .iter()
        .all(|t| !t.nodes.is_empty() && t.nodes.len() == t.node_kinds.len()));
    assert!(
        trace[0].decided,
        "the high level decides at the episode's first step"
    );
    let png = image::open(out.join("replay.png")).unwrap();
    assert!(png.width() > 100 && png.height() > 100);
}
