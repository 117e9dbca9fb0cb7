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
