//! `hwmrl replay`: one greedy episode of a run's latest checkpoint in the navigation world,
//! written as the agent's trace (`trace.jsonl`, one line per step) and a top-down picture
//! (`replay.png`): the path coloured by the risk r̂ predicted towards the sub-goal (green → red),
//! the graph's nodes at the end (goal green, explored blue, key magenta, frontier grey), and
//! every high-level decision as a yellow line to the chosen node. A map agent
//! (`semantic_map_astar`, `oracle`) draws its own picture instead ([`Memory::picture`]): the
//! cells of its map at the last step (occupied ones in their predicted category's colour, seen
//! free ones pale), its last planned path (orange dots) and a yellow line to each new target
//! (goal or frontier) from where it was chosen.

use std::path::{Path, PathBuf};

use hwmrl_agents::hwm::graph::NodeKind;
use hwmrl_agents::hwm::trace::{write_jsonl, TraceStep};
use hwmrl_agents::{ActMode, Agent, Memory, Spaces, WithAgent};
use hwmrl_envs::nav::geom::Vec2;
use hwmrl_envs::nav::render::Overlay;
use hwmrl_envs::nav::{NavConfig, NavEnv};
use hwmrl_envs::{Action, Actions, Env, ObsBatch};
use serde::Serialize;

use crate::checkpoint;
use crate::config::Experiment;
use crate::env_factory::EnvBuildError;
use crate::trainer::TrainError;

#[derive(Clone, Debug, Serialize)]
pub struct ReplayReport {
    pub steps: usize,
    pub success: bool,
    pub trace: PathBuf,
    pub image: PathBuf,
}

/// Replay the episode `seed` of `nav` with the latest checkpoint of `run_dir` into `out`.
pub fn replay(
    exp: &Experiment,
    nav: &NavConfig,
    run_dir: &Path,
    seed: u64,
    out: &Path,
) -> Result<ReplayReport, TrainError> {
    let ckpt = checkpoint::latest(run_dir)?;
    replay_from(exp, nav, Some(&ckpt), seed, out)
}

/// Replay with the agent as built from the experiment's seed, untrained (`replay --config`).
pub fn replay_untrained(
    exp: &Experiment,
    nav: &NavConfig,
    seed: u64,
    out: &Path,
) -> Result<ReplayReport, TrainError> {
    replay_from(exp, nav, None, seed, out)
}

fn replay_from(
    exp: &Experiment,
    nav: &NavConfig,
    ckpt: Option<&Path>,
    seed: u64,
    out: &Path,
) -> Result<ReplayReport, TrainError> {
    let env = NavEnv::new(nav).map_err(EnvBuildError::Nav)?;
    let spaces = Spaces {
        obs: env.observation_space().clone(),
        action: env.action_space().clone(),
        info: env.info_space().clone(),
    };
    std::fs::create_dir_all(out).map_err(|e| TrainError::io(out, e))?;
    exp.agent.build(
        &spaces,
        &exp.device.open()?,
        ckpt.is_none().then_some(exp.seed),
        Episode {
            env,
            ckpt,
            seed,
            out,
        },
    )?
}

struct Episode<'a> {
    env: NavEnv,
    ckpt: Option<&'a Path>,
    seed: u64,
    out: &'a Path,
}

impl WithAgent for Episode<'_> {
    type Output = Result<ReplayReport, TrainError>;

    fn run<A: Agent>(mut self, agent: A) -> Self::Output {
        let agent = match self.ckpt {
            Some(c) => checkpoint::load_model(c, agent)?,
            None => agent,
        };
        let mut memory = agent.new_memory(1);
        memory.set_tracing(true);
        let mut obs = ObsBatch::zeros(self.env.observation_space(), 1);
        let mut info = ObsBatch::zeros(self.env.info_space(), 1);
        self.env
            .try_reset(Some(self.seed), &mut obs.row_mut(0))
            .map_err(EnvBuildError::Nav)?;
        let mut records: Vec<serde_json::Value> = Vec::new();
        let mut start = true;
        let success = loop {
            let act = agent.act(&obs, &[start], &mut memory, ActMode::Greedy);
            start = false;
            records.extend(memory.trace().into_iter().next());
            let Actions::Discrete(a) = &act.env_actions else {
                unreachable!("the navigation world has discrete actions")
            };
            let step = self.env.step(
                Action::Discrete(a[0]),
                &mut obs.row_mut(0),
                &mut info.row_mut(0),
            );
            agent.observe(&info, &mut memory);
            if step.done() {
                break self
                    .env
                    .episode_metrics()
                    .iter()
                    .any(|&(k, v)| k == "success" && v > 0.5);
            }
        };
        // The agent's state after its last act (the env's last step does not change it).
        let picture = memory.picture(0);
        let trace_path = self.out.join("trace.jsonl");
        let file =
            std::fs::File::create(&trace_path).map_err(|e| TrainError::io(&trace_path, e))?;
        let out = std::io::BufWriter::new(file);
        let overlay = if picture.is_null() {
            let trace: Vec<TraceStep> = records
                .into_iter()
                .map(|r| serde_json::from_value(r).unwrap_or_default())
                .collect();
            write_jsonl(out, &trace).map_err(|e| TrainError::io(&trace_path, e))?;
            overlay(&self.env, &trace)
        } else {
            write_records(out, &records).map_err(|e| TrainError::io(&trace_path, e))?;
            map_overlay(&self.env, &records, &picture)
        };
        let image = self.out.join("replay.png");
        self.env
            .save_map_with(&image, Some(&overlay))
            .map_err(|e| TrainError::Io(e.to_string()))?;
        Ok(ReplayReport {
            steps: self.env.episode().map_or(0, |ep| ep.t),
            success,
            trace: trace_path,
            image,
        })
    }
}

/// The trace's poses, nodes and sub-goals in world coordinates.
fn overlay(env: &NavEnv, trace: &[TraceStep]) -> Overlay {
    let world = |p: [f32; 2]| env.start_frame_to_world(p).unwrap_or(Vec2::new(0.0, 0.0));
    let risk_at_subgoal = |t: &TraceStep| {
        let d = hwmrl_agents::hwm::directions::nearest(t.subgoal_bearing);
        t.risk_dirs.get(d).copied().unwrap_or(0.0)
    };
    let node_at = |t: &TraceStep| t.nodes.get(t.subgoal).map(|&p| world(p));
    let colour = |k: &NodeKind| match k {
        NodeKind::Goal => [30, 200, 60],
        NodeKind::Explored => [120, 170, 255],
        NodeKind::Key => [255, 120, 255],
        NodeKind::Frontier => [200, 200, 200],
    };
    let last = trace.last();
    Overlay {
        path: trace
            .iter()
            .map(|t| (world([t.pose[0], t.pose[1]]), risk_at_subgoal(t)))
            .collect(),
        nodes: last.map_or(Vec::new(), |t| {
            t.nodes
                .iter()
                .zip(&t.node_kinds)
                .map(|(&p, k)| (world(p), colour(k)))
                .collect()
        }),
        subgoals: trace
            .iter()
            .filter(|t| t.decided)
            .filter_map(|t| Some((world([t.pose[0], t.pose[1]]), node_at(t)?)))
            .collect(),
    }
}

fn write_records(
    mut out: impl std::io::Write,
    records: &[serde_json::Value],
) -> std::io::Result<()> {
    for r in records {
        writeln!(out, "{r}")?;
    }
    out.flush()
}

/// A map agent's picture ([`Memory::picture`]) and poses in world coordinates.
fn map_overlay(
    env: &NavEnv,
    records: &[serde_json::Value],
    picture: &serde_json::Value,
) -> Overlay {
    let world = |p: [f32; 2]| env.start_frame_to_world(p).unwrap_or(Vec2::new(0.0, 0.0));
    let nums = |v: &serde_json::Value| -> Vec<f32> {
        v.as_array().map_or(Vec::new(), |a| {
            a.iter()
                .filter_map(|x| x.as_f64())
                .map(|x| x as f32)
                .collect()
        })
    };
    let rows = |key: &str| -> Vec<Vec<f32>> {
        picture[key]
            .as_array()
            .map_or(Vec::new(), |a| a.iter().map(nums).collect())
    };
    let mut nodes: Vec<(Vec2, [u8; 3])> = rows("cells")
        .into_iter()
        .filter(|c| c.len() == 5)
        .map(|c| (world([c[0], c[1]]), [c[2] as u8, c[3] as u8, c[4] as u8]))
        .collect();
    nodes.extend(
        rows("path")
            .into_iter()
            .filter(|p| p.len() == 2)
            .map(|p| (world([p[0], p[1]]), [255, 140, 0])),
    );
    Overlay {
        path: records
            .iter()
            .map(|r| nums(&r["pose"]))
            .filter(|p| p.len() >= 2)
            .map(|p| (world([p[0], p[1]]), 0.0))
            .collect(),
        nodes,
        subgoals: rows("targets")
            .into_iter()
            .filter(|t| t.len() == 4)
            .map(|t| (world([t[0], t[1]]), world([t[2], t[3]])))
            .collect(),
    }
}
