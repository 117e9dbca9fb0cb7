//! Interpretable per-step records: the sub-goal and the parts of S(v_i), written as JSONL.

use std::io::{BufRead, Write};

use serde::{Deserialize, Serialize};

use super::graph::NodeKind;

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TraceStep {
    pub env: usize,
    /// The robot's pose (x, y, heading) in the episode's start frame, as observed.
    pub pose: [f32; 3],
    /// Graph node positions in the start frame (node 0 is the goal; empty without a global
    /// model).
    pub nodes: Vec<[f32; 2]>,
    pub node_kinds: Vec<NodeKind>,
    /// Chosen sub-goal node (0 = the goal) and its position relative to the robot.
    pub subgoal: usize,
    pub subgoal_dist: f32,
    pub subgoal_bearing: f32,
    /// The high level decided this step (every M steps, or the sub-goal was reached or
    /// blocked); `switched`: and picked another node.
    pub decided: bool,
    pub switched: bool,
    pub alpha: f32,
    pub beta: f32,
    /// Per node (padded; empty without a global model): Q_h, r̂, q̂ at its direction, S.
    pub q_h: Vec<f32>,
    pub risk: Vec<f32>,
    pub feasibility: Vec<f32>,
    pub score: Vec<f32>,
    /// Per direction (empty without a local model): r̂ and q̂.
    pub risk_dirs: Vec<f32>,
    pub feasibility_dirs: Vec<f32>,
}

#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    #[error("trace i/o: {0}")]
    Io(#[from] std::io::Error),
    #[error("trace line {line}: {source}")]
    Parse {
        line: usize,
        source: serde_json::Error,
    },
}

pub fn write_jsonl<W: Write>(mut w: W, steps: &[TraceStep]) -> Result<(), TraceError> {
    for s in steps {
        let line =
            serde_json::to_string(s).map_err(|e| TraceError::Parse { line: 0, source: e })?;
        writeln!(w, "{line}")?;
    }
    Ok(())
}

pub fn read_jsonl<R: BufRead>(r: R) -> Result<Vec<TraceStep>, TraceError> {
    let mut out = Vec::new();
    for (i, line) in r.lines().enumerate() {
        let line = line?;
        if line.trim().is_empty() {
            continue;
        }
        out.push(serde_json::from_str(&line).map_err(|e| TraceError::Parse {
            line: i + 1,
            source: e,
        })?);
    }
    Ok(out)
}
