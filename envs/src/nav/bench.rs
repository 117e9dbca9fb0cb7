//! Throughput measurement: render-only frames per second on one core, and full env steps per
//! second through a `VecEnv`. Rates are medians over short windows.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::config::NavConfig;
use super::error::NavError;
use super::render::Frame;
use super::NavEnv;
use crate::{Actions, Env, ObsBatch, VecEnv, VecEnvError};

/// Why a benchmark could not run.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error(transparent)]
    Nav(#[from] NavError),
    #[error(transparent)]
    VecEnv(#[from] VecEnvError),
}

#[derive(Serialize, Clone, Debug, PartialEq)]
pub struct BenchReport {
    pub preset: String,
    pub family: String,
    pub resolution: usize,
    pub threads: usize,
    pub num_envs: usize,
    /// RGB + depth + semantic renders per second, one core (median over windows).
    pub frames_per_s: f64,
    /// Env steps per second (physics, obstacles, render, labels) through the VecEnv.
    pub steps_per_s: f64,
    /// Episode resets (start, goal, pedestrians and their routes) per second, one core. A
    /// policy that ends episodes early spends much of its rollout here.
    pub resets_per_s: f64,
    pub frames_per_s_windows: Vec<f64>,
    pub steps_per_s_windows: Vec<f64>,
    pub resets_per_s_windows: Vec<f64>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return 0.0;
    }
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

/// Repeat `work` (returning units done) in windows of `window` s for `total` s.
fn windows(total: f64, window: f64, mut work: impl FnMut() -> usize) -> Vec<f64> {
    let start = Instant::now();
    let mut rates = Vec::new();
    while start.elapsed().as_secs_f64() < total || rates.len() < 3 {
        let t0 = Instant::now();
        let mut n = 0;
        while t0.elapsed().as_secs_f64() < window {
            n += work();
        }
        rates.push(n as f64 / t0.elapsed().as_secs_f64());
    }
    rates
}

/// Random actions for benchmarking: mostly forward, some turns, rare STOP.
pub fn random_action(rng: &mut impl Rng) -> usize {
    match rng.random_range(0..100) {
        0 => 0,
        1..=60 => 1,
        61..=80 => 2,
        _ => 3,
    }
}

/// RGB, depth and semantic buffers of an `n` × `n` view, rendered with the heading turned a
/// little more each time (so successive frames differ), for render benchmarks.
pub struct FrameBuffers {
    rgb: Vec<u8>,
    depth: Vec<u16>,
    semantic: Vec<u8>,
    turn: f32,
}

impl FrameBuffers {
    pub fn new(n: usize) -> Self {
        Self {
            rgb: vec![0; 3 * n * n],
            depth: vec![0; n * n],
            semantic: vec![0; n * n],
            turn: 0.0,
        }
    }

    pub fn render_next(&mut self, env: &mut NavEnv) {
        self.turn += 0.17;
        env.render_frame(
            self.turn,
            Frame {
                rgb: Some(&mut self.rgb),
                depth: Some(&mut self.depth),
                semantic: Some(&mut self.semantic),
            },
        );
    }
}

/// Measure render, reset and step throughput for `seconds` in total (20 % render, 20 % resets,
/// 60 % steps).
pub fn bench_env(cfg: &NavConfig, threads: usize, seconds: f64) -> Result<BenchReport, BenchError> {
    let threads = threads.max(1);
    let n = cfg.resolution;
    let mut env = NavEnv::new(cfg)?;
    let mut obs = ObsBatch::zeros(env.observation_space(), 1);
    env.try_reset(Some(1), &mut obs.row_mut(0))?;
    let mut frame = FrameBuffers::new(n);
    let frames = windows(seconds * 0.2, 0.1, || {
        frame.render_next(&mut env);
        1
    });
    let mut reset_err = None;
    let resets = windows(seconds * 0.2, 0.25, || {
        if let Err(e) = env.try_reset(None, &mut obs.row_mut(0)) {
            reset_err = Some(e);
        }
        1
    });
    if let Some(e) = reset_err {
        return Err(e.into());
    }

    let num_envs = (2 * threads).max(8);
    let envs = (0..num_envs)
        .map(|_| NavEnv::new(cfg).map(|e| Box::new(e) as Box<dyn Env>))
        .collect::<Result<Vec<_>, _>>()?;
    let mut venv = VecEnv::new(envs, threads)?;
    venv.reset(7)?;
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut step_err = None;
    let steps = windows(seconds * 0.6, 0.25, || {
        let a = Actions::Discrete((0..num_envs).map(|_| random_action(&mut rng)).collect());
        if let Err(e) = venv.step(&a) {
            // The first error; later steps only report that the VecEnv needs a reset.
            step_err.get_or_insert(e);
        }
        num_envs
    });
    if let Some(e) = step_err {
        return Err(e.into());
    }
    Ok(BenchReport {
        preset: format!("{:?}", cfg.obstacles.preset).to_lowercase(),
        family: format!("{:?}", cfg.family).to_lowercase(),
        resolution: n,
        threads,
        num_envs,
        frames_per_s: median(frames.clone()),
        steps_per_s: median(steps.clone()),
        resets_per_s: median(resets.clone()),
        frames_per_s_windows: frames,
        steps_per_s_windows: steps,
        resets_per_s_windows: resets,
    })
}

impl NavEnv {
    /// Render the current view with the heading turned by `turn` radians (benchmarks, tools).
    pub fn render_frame(&mut self, turn: f32, frame: Frame) {
        let Some(ep) = self.ep.as_ref() else { return };
        let peds: Vec<_> = ep
            .pedestrians
            .iter()
            .map(|p| super::render::PedView {
                pos: p.disc.pos,
                radius: p.disc.radius,
                height: p.disc.height,
                shirt: p.shirt,
            })
            .collect();
        let (pos, heading) = (ep.pos, ep.heading + turn);
        if let Some(w) = self.world.as_mut() {
            w.renderer.render(pos, heading, &peds, frame);
        }
    }
}
