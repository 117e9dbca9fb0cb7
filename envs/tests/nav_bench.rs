//! Throughput report (ignored by default; run with `--ignored --nocapture` in release).

use hwmrl_envs::nav::scene::Family;
use hwmrl_envs::nav::{bench_env, NavConfig, ObstacleConfig, ObstaclePreset};

#[test]
#[ignore]
fn print_bench_reports() {
    let secs: f64 = std::env::var("NAV_BENCH_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3.0);
    for (family, preset, n, threads) in [
        (Family::Apartment, ObstaclePreset::Dense, 128, 1),
        (Family::Apartment, ObstaclePreset::Dense, 128, 2),
        (Family::Apartment, ObstaclePreset::Dense, 64, 1),
        (Family::Apartment, ObstaclePreset::Dense, 32, 1),
        (Family::Hm3d, ObstaclePreset::Dense, 128, 1),
        (Family::Apartment, ObstaclePreset::Static, 128, 1),
    ] {
        let cfg = NavConfig {
            family,
            resolution: n,
            obstacles: ObstacleConfig::preset(preset),
            ..Default::default()
        };
        let r = bench_env(&cfg, threads, secs).unwrap();
        println!(
            "{} {} {}px threads={} envs={}: render {:.0} frames/s, reset {:.0} resets/s, \
             step {:.0} steps/s",
            r.family,
            r.preset,
            r.resolution,
            r.threads,
            r.num_envs,
            r.frames_per_s,
            r.resets_per_s,
            r.steps_per_s
        );
    }
}

/// 1 vs 2 VecEnv threads, alternated so background load hits both alike.
#[test]
#[ignore]
fn print_thread_scaling() {
    let cfg = NavConfig {
        obstacles: ObstacleConfig::preset(ObstaclePreset::Dense),
        ..Default::default()
    };
    for _ in 0..3 {
        for threads in [1, 2] {
            let r = bench_env(&cfg, threads, 2.0).unwrap();
            println!(
                "threads={threads} envs={}: {:.0} steps/s",
                r.num_envs, r.steps_per_s
            );
        }
    }
}
