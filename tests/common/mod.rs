//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// The reference data folder: `HWMRL_GOLDEN`, or `../shared/golden` beside the checkout.
pub fn golden(name: &str) -> serde_json::Value {
    let dir = std::env::var("HWMRL_GOLDEN")
        .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/golden").into());
    let path = Path::new(&dir).join(name);
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (set HWMRL_GOLDEN)", path.display()));
    serde_json::from_str(&text).expect("golden file is JSON")
}

pub fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `hwmrl ARGS` run in the workspace, which must succeed; its stdout.
pub fn hwmrl_ok(args: &[&str]) -> String {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_hwmrl"))
        .args(args)
        .current_dir(workspace())
        .output()
        .expect("run hwmrl");
    assert!(
        out.status.success(),
        "hwmrl {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Every shipped config that is a whole experiment: `configs/*.yaml`, the env presets in
/// `configs/envs/`, the ablations, the baselines and the paper's setting (the other folders
/// hold parts to include).
pub fn shipped_configs() -> Vec<PathBuf> {
    let mut paths = Vec::new();
    for dir in [
        "configs",
        "configs/envs",
        "configs/ablations",
        "configs/baselines",
        "configs/paper",
    ] {
        for entry in std::fs::read_dir(workspace().join(dir)).expect("configs folder") {
            let path = entry.expect("configs entry").path();
            if path.extension().is_some_and(|e| e == "yaml") {
                paths.push(path);
            }
        }
    }
    paths.sort();
    paths
}

/// The environment variable `name` parsed as a `T`, or `default` when unset or unparsable
/// (the knobs of the longer runs of some tests).
pub fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// A fresh temporary directory, removed when dropped.
pub fn tempdir() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

/// A small CartPole experiment that trains in well under a second.
pub fn tiny_cartpole(agent: &str) -> String {
    format!(
        "seed: 3
env: {{id: CartPole-v1, num_envs: 4, threads: 1}}
agent: {agent}
trainer: {{total_steps: 1024, n_steps: 32, batch_size: 64, n_epochs: 2, learning_rate: 0.001, checkpoint_every: 2}}
logging: {{progress: lines}}
"
    )
}
