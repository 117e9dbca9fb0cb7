//! Drive hwmrl from Rust without the CLI: load a config, override a key, train, evaluate.
//!
//!     cargo run --release --example train_cartpole

use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use hwmrl::config::{self, Experiment};
use hwmrl::progress::ProgressReporter;
use hwmrl::trainer::{train, TrainOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let sets = ["trainer.total_steps=50000".to_string()];
    let exp: Experiment = config::load(Path::new("configs/cartpole_ppo.yaml"), &sets)?.config;
    let run_dir = std::env::temp_dir().join("hwmrl-example-cartpole");
    let _ = std::fs::remove_dir_all(&run_dir);
    let opts = TrainOptions {
        run_dir: run_dir.clone(),
        resume: false,
        max_updates: None,
        stop: Arc::new(AtomicBool::new(false)),
        progress: ProgressReporter::Lines,
    };
    let summary = train(&exp, &opts)?;
    let report = hwmrl::eval::evaluate(
        &exp,
        &exp.env,
        &run_dir,
        hwmrl::eval::EvalOptions::greedy(10, 0),
    )?;
    println!(
        "{} env steps; eval return {:.1} ± {:.1}",
        summary.env_steps, report.mean_return, report.std_return
    );
    Ok(())
}
