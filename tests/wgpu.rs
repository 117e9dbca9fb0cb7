//! The `wgpu` device (`--features wgpu`; needs a Vulkan, Metal or DX12 driver, e.g. Debian's
//! `mesa-vulkan-drivers` for a CPU one):
//!
//!     cargo test --release --features wgpu --test wgpu
//!
//! A few CartPole updates train on wgpu; the checkpoint they leave evaluates alike on wgpu and
//! on flex (the same parameters through burn's ops on one device and the hand-written ones on
//! the other); one update of `configs/hwm_nav.yaml`, small, runs on wgpu. Where no adapter
//! comes up the tests say so and pass, unless `HWMRL_REQUIRE_WGPU` is set (CI sets it after
//! installing the driver).

mod common;

use std::path::Path;

use common::hwmrl_ok;
use hwmrl::device::{DeviceError, DeviceName};

/// Whether a wgpu adapter exists; panics without one where it is required.
fn wgpu_here() -> bool {
    match DeviceName::Wgpu.open() {
        Ok(_) => true,
        Err(e @ DeviceError::NoAdapter(_)) if std::env::var_os("HWMRL_REQUIRE_WGPU").is_none() => {
            eprintln!("skipped: {e}");
            false
        }
        Err(e) => panic!("{e}"),
    }
}

/// `hwmrl train --device wgpu` of `config` into `run_dir`, with `more` arguments.
fn train_on_wgpu(config: &str, run_dir: &Path, more: &[&str]) {
    let run = run_dir.to_str().unwrap();
    let args = [
        "train",
        "--config",
        config,
        "--device",
        "wgpu",
        "--run-dir",
        run,
    ];
    hwmrl_ok(&[&args[..], more].concat());
}

/// `metrics.jsonl`'s records that carry `key`.
fn logged(run_dir: &Path, key: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(run_dir.join("metrics.jsonl")).unwrap();
    text.lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()[key].as_f64())
        .collect()
}

fn mean_length(run_dir: &str, device: &str) -> f64 {
    let args = [
        "eval",
        "--run-dir",
        run_dir,
        "--episodes",
        "10",
        "--seed",
        "3",
        "--json",
    ];
    let out = hwmrl_ok(&[&args[..], &["--device", device]].concat());
    let report: serde_json::Value = serde_json::from_str(&out).unwrap();
    report["mean_length"]
        .as_f64()
        .unwrap_or_else(|| panic!("no mean_length in {report}"))
}

#[test]
fn cartpole_trains_on_wgpu_and_its_checkpoint_evaluates_alike_on_flex() {
    if !wgpu_here() {
        return;
    }
    let tmp = common::tempdir();
    let run_dir = tmp.path().join("run");
    let sets = [
        "--set",
        "trainer.total_steps=4096",
        "--set",
        "trainer.n_steps=256",
    ];
    train_on_wgpu(
        "configs/cartpole_ppo.yaml",
        &run_dir,
        &[&sets[..], &["--set", "env.num_envs=4"]].concat(),
    );
    let losses = logged(&run_dir, "train/loss");
    assert_eq!(losses.len(), 4, "one loss per update");
    assert!(losses.iter().all(|l| l.is_finite()), "{losses:?}");
    let run = run_dir.to_str().unwrap();
    let (on_wgpu, on_flex) = (mean_length(run, "wgpu"), mean_length(run, "flex"));
    // Greedy episodes from the same parameters and env seeds: only float rounding differs.
    assert!(
        (on_wgpu - on_flex).abs() <= 0.1 * on_flex,
        "wgpu {on_wgpu} vs flex {on_flex}"
    );
}

#[test]
fn one_hwm_update_runs_on_wgpu() {
    if !wgpu_here() {
        return;
    }
    let tmp = common::tempdir();
    let run_dir = tmp.path().join("run");
    let sets = ["--set", "env.num_envs=2", "--set", "trainer.n_steps=16"];
    train_on_wgpu(
        "configs/hwm_nav.yaml",
        &run_dir,
        &[
            &sets[..],
            &["--set", "trainer.batch_size=32", "--updates", "1"],
        ]
        .concat(),
    );
    let losses = logged(&run_dir, "train/loss");
    assert!(losses.len() == 1 && losses[0].is_finite(), "{losses:?}");
}
