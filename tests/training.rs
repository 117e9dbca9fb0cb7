//! Training end to end on CartPole through the library API: it learns, resumes exactly, stops
//! on non-finite losses, and its TensorBoard files read back with TensorBoard's own reader.

mod common;

use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use hwmrl::config::{load_str, Experiment};
use hwmrl::progress::ProgressReporter;
use hwmrl::trainer::{train, TrainError, TrainOptions, TrainSummary};

fn experiment(yaml: &str, sets: &[&str]) -> Experiment {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    load_str("test.yaml", yaml, Path::new("."), &sets)
        .unwrap_or_else(|e| panic!("{e}"))
        .config
}

/// burn's parameter initialisation draws from one process-wide generator, so trainings that
/// must be reproducible run one at a time.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn run(
    exp: &Experiment,
    dir: &Path,
    resume: bool,
    max_updates: Option<usize>,
) -> Result<TrainSummary, TrainError> {
    let _guard = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let opts = TrainOptions {
        run_dir: dir.to_path_buf(),
        resume,
        max_updates,
        stop: Arc::new(AtomicBool::new(false)),
        progress: ProgressReporter::Silent,
    };
    train(exp, &opts)
}

/// metrics.jsonl without the wall-clock scalars (`time/…`).
fn metrics(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            v.as_object_mut()
                .unwrap()
                .retain(|k, _| !k.starts_with("time/"));
            v
        })
        .collect()
}

#[test]
fn ppo_learns_cartpole() {
    let tmp = common::tempdir();
    let exp = experiment(
        &std::fs::read_to_string(common::workspace().join("configs/cartpole_ppo.yaml"))
            .unwrap()
            .replace(
                "include: [envs/cartpole.yaml, trainers/ppo_cartpole_zoo.yaml]",
                "",
            ),
        &[],
    );
    // The rl-zoo settings on a quarter of the budget, from the config files themselves.
    let exp = Experiment {
        env: experiment(
            &std::fs::read_to_string(common::workspace().join("configs/envs/cartpole.yaml"))
                .unwrap(),
            &[],
        )
        .env,
        trainer: experiment(
            &std::fs::read_to_string(
                common::workspace().join("configs/trainers/ppo_cartpole_zoo.yaml"),
            )
            .unwrap(),
            &["trainer.total_steps=30000"],
        )
        .trainer,
        ..exp
    };
    let summary = run(&exp, tmp.path(), false, None).unwrap();
    let ret = summary.last_scalars["rollout/ep_rew_mean"];
    assert!(ret > 150.0, "mean return after 30k steps: {ret}");
}

fn resumes_exactly(agent: &str) {
    let exp = experiment(&common::tiny_cartpole(agent), &[]);
    let (straight, split) = (common::tempdir(), common::tempdir());
    let full = run(&exp, straight.path(), false, None).unwrap();
    assert_eq!(full.updates, 8);
    let half = run(&exp, split.path(), false, Some(4)).unwrap();
    assert_eq!(half.updates, 4);
    let rest = run(&exp, split.path(), true, None).unwrap();
    assert_eq!(rest.updates, 8);
    assert_eq!(
        metrics(straight.path()),
        metrics(split.path()),
        "{agent}: resumed run differs"
    );
}

/// A head's own entropy coefficient stands in for `ent_coef`: the run is the one `ent_coef`
/// alone at that value gives, whatever `ent_coef` says.
#[test]
fn a_heads_entropy_coefficient_replaces_the_shared_one() {
    let yaml = common::tiny_cartpole("{name: mlp, hidden: [32, 32]}");
    let trained = |sets: &[&str]| {
        let dir = common::tempdir();
        run(&experiment(&yaml, sets), dir.path(), false, Some(3)).unwrap();
        metrics(dir.path())
    };
    let shared = trained(&["trainer.ent_coef=0.5"]);
    let own = trained(&["trainer.ent_coef=0", "trainer.head_ent_coef.policy=0.5"]);
    assert_eq!(shared, own);
    let none = trained(&["trainer.ent_coef=0"]);
    assert_ne!(shared, none, "the coefficient changes training");
    assert_eq!(
        none,
        trained(&["trainer.ent_coef=0.5", "trainer.head_ent_coef.policy=0"])
    );
}

/// `ent_schedule: linear` takes every entropy coefficient from its value down to 0 at the end,
/// as `lr_schedule` does the learning rate.
#[test]
fn the_entropy_schedule_scales_every_coefficient() {
    let yaml = common::tiny_cartpole("{name: mlp, hidden: [32, 32]}");
    let trained = |sets: &[&str]| {
        let dir = common::tempdir();
        run(&experiment(&yaml, sets), dir.path(), false, None).unwrap();
        metrics(dir.path())
    };
    let coef = |lines: &[serde_json::Value]| -> Vec<f64> {
        lines
            .iter()
            .map(|l| l["train/ent_coef"].as_f64().unwrap())
            .collect()
    };
    let linear = trained(&["trainer.ent_coef=0.5", "trainer.ent_schedule=linear"]);
    let want: Vec<f64> = (1..=8).map(|k| 0.5 * (1.0 - k as f64 / 8.0)).collect();
    assert_eq!(coef(&linear).len(), 8);
    for (got, want) in coef(&linear).iter().zip(&want) {
        assert!(
            (got - want).abs() < 1e-12,
            "{:?} against {want:?}",
            coef(&linear)
        );
    }
    let constant = trained(&["trainer.ent_coef=0.5"]);
    assert!(coef(&constant).iter().all(|&c| c == 0.5));
    assert_ne!(linear, constant);
    // A head's own coefficient follows the schedule too.
    let own = trained(&[
        "trainer.ent_coef=0",
        "trainer.head_ent_coef.policy=0.5",
        "trainer.ent_schedule=linear",
    ]);
    assert_eq!(own, linear);
}

#[test]
fn resume_is_exact_for_a_feed_forward_agent() {
    resumes_exactly("{name: mlp, hidden: [32, 32]}");
}

#[test]
fn resume_is_exact_for_a_recurrent_agent() {
    resumes_exactly("{name: gru, hidden: 16, head_hidden: [16]}");
}

#[test]
fn a_non_finite_loss_stops_training_and_keeps_the_last_good_checkpoint() {
    let tmp = common::tempdir();
    let good = experiment(
        &common::tiny_cartpole("{name: mlp}"),
        &["trainer.checkpoint_every=1"],
    );
    run(&good, tmp.path(), false, Some(2)).unwrap();
    let bad = experiment(
        &common::tiny_cartpole("{name: mlp}"),
        &[
            "trainer.learning_rate=1e30",
            "trainer.checkpoint_every=1",
            "trainer.max_grad_norm=1e30",
        ],
    );
    let err = run(&bad, tmp.path(), true, None).expect_err("training with lr 1e30 must diverge");
    let message = err.to_string();
    assert!(matches!(err, TrainError::NonFinite { .. }), "{message}");
    assert!(message.contains("non-finite"), "{message}");
    let latest =
        hwmrl::checkpoint::latest(tmp.path()).expect("a checkpoint was written before the failure");
    assert!(
        message.contains(&latest.display().to_string()),
        "{message} names {}",
        latest.display()
    );
    assert!(
        latest.ends_with("update-000002"),
        "the diverged update wrote nothing: {}",
        latest.display()
    );
}

#[test]
fn only_the_newest_checkpoints_are_kept() {
    let tmp = common::tempdir();
    let exp = experiment(
        &common::tiny_cartpole("{name: mlp}"),
        &["trainer.checkpoint_every=1", "trainer.keep_checkpoints=2"],
    );
    run(&exp, tmp.path(), false, Some(5)).unwrap();
    let mut kept: Vec<String> = std::fs::read_dir(tmp.path().join("checkpoints"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    kept.sort();
    assert_eq!(kept, ["latest", "update-000004", "update-000005"]);
    let rest = run(&exp, tmp.path(), true, Some(1)).unwrap();
    assert_eq!(rest.updates, 6);
}

#[test]
fn a_curriculum_advances_and_logs_its_stage() {
    let tmp = common::tempdir();
    let yaml = common::tiny_cartpole("{name: mlp}")
        + "curriculum:\n  stages:\n    - {name: a, until: {env_steps: 256}}\n    - {name: b, env: {threads: 2}}\n";
    run(&experiment(&yaml, &[]), tmp.path(), false, None).unwrap();
    let stages: Vec<f64> = metrics(tmp.path())
        .iter()
        .map(|m| m["curriculum/stage"].as_f64().unwrap())
        .collect();
    assert_eq!(stages.first(), Some(&0.0));
    assert_eq!(stages.last(), Some(&1.0), "{stages:?}");
}

/// The Python that has the `tensorboard` package: `HWMRL_PYTHON`, else the repo's `.venv`.
fn python() -> String {
    std::env::var("HWMRL_PYTHON").unwrap_or_else(|_| {
        common::workspace()
            .join(".venv/bin/python")
            .display()
            .to_string()
    })
}

#[test]
fn tensorboard_reads_every_scalar_back() {
    let tmp = common::tempdir();
    let exp = experiment(&common::tiny_cartpole("{name: mlp}"), &[]);
    run(&exp, tmp.path(), false, None).unwrap();
    let tool = common::workspace().join("../shared/tools/read_tb.py");
    let out = std::process::Command::new(python())
        .arg(&tool)
        .arg(tmp.path())
        .arg("--json")
        .output()
        .unwrap_or_else(|e| {
            panic!(
                "{}: {e}; run the README's test command, which installs it",
                python()
            )
        });
    assert!(
        out.status.success(),
        "read_tb.py: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("read_tb.py --json prints JSON");
    let runs = report["runs"].as_object().expect("runs");
    assert_eq!(runs.len(), 1, "one run: {report}");
    let tags = runs.values().next().unwrap();
    for tag in [
        "rollout/ep_rew_mean",
        "rollout/ep_len_mean",
        "train/policy_gradient_loss",
        "train/value_loss",
        "train/entropy_loss",
        "train/approx_kl",
        "train/clip_fraction",
        "train/explained_variance",
        "train/learning_rate",
        "time/fps",
    ] {
        // 8 updates, each logged once.
        assert_eq!(
            tags[tag]["count"].as_u64(),
            Some(8),
            "tag {tag}: {}",
            tags[tag]
        );
    }
}
