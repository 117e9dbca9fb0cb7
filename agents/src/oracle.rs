//! `oracle`: the upper bound of a preset, not a method of the paper. It reads privileged state
//! from the env: the true occupancy of the robot's configuration space and every pedestrian's
//! position and velocity, as the observation fields that `env.nav.observations.privileged: true`
//! adds (`hwmrl_envs::nav::privileged`; `act` sees observations only, and no other agent's
//! config turns them on). Every step it replans A* on that map with each pedestrian within
//! `ped_range` blocked along its constant-velocity prediction over the next `horizon` steps
//! (a disc of pedestrian radius + robot radius + `margin` at each predicted position), follows
//! the path, and does not step forward into a pedestrian's next position: it yields, turning
//! away from it, and keeps turning the same way until a forward step is safe, which it then
//! takes (turning back and forth in front of a pedestrian that presses on would pin it). When
//! pedestrians cut every path it plans round their current discs only, and failing that on the
//! static map alone. STOP within the success radius. It has no parameters and does not train: evaluate it with
//! `hwmrl eval --config configs/baselines/oracle.yaml`.

use burn::prelude::*;
use hwmrl_envs::check::{in_range, within, Invalid};
use hwmrl_envs::nav::geom::{from_heading, Vec2};
use hwmrl_envs::{Buffer, InfoRead, ObsBatch};
use serde::{Deserialize, Serialize};

use crate::agent::{Act, ActMode, Agent, Evaluation, HeadSpec, Memory, Phase, TrainBatch};
use crate::mapping::follower::{FORWARD, LEFT, RIGHT};
use crate::mapping::planner::FREE;
use crate::mapping::{
    goal_position, navigate, Body, Cell, CostGrid, Decision, GridFrame, MapMemory, Pose,
};
use crate::semantic_map::{f32_row, planned_act, untrained_head};
use crate::spaces::Spaces;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OracleConfig {
    /// Steps of each pedestrian's predicted motion treated as obstacles.
    pub horizon: usize,
    /// Clearance kept from pedestrians beyond the two radii (m).
    pub margin: f32,
    /// Pedestrians farther than this from the robot are not planned around (m).
    pub ped_range: f32,
    /// The robot and camera, from the env's config (`AgentConfig::adopt_env`).
    #[serde(skip)]
    pub body: Body,
}

impl Default for OracleConfig {
    fn default() -> Self {
        Self {
            horizon: 4,
            margin: 0.1,
            ped_range: 3.0,
            body: Body::default(),
        }
    }
}

impl OracleConfig {
    pub fn validate(&self) -> Result<(), Invalid> {
        within("horizon", self.horizon, 0, 100)?;
        in_range("margin", self.margin as f64, 0.0, 2.0)?;
        in_range("ped_range", self.ped_range as f64, 0.0, 50.0)
    }
}

/// Why the env does not give the oracle what it reads.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("observation field `{0}` is missing (the oracle needs `env.nav.observations.privileged: true`, and `pose` and `goal`)")]
pub struct OracleError(pub &'static str);

#[derive(Clone, Debug, PartialEq)]
struct Fields {
    pose: usize,
    goal: usize,
    map: usize,
    frame: usize,
    peds: usize,
}

/// The oracle has no parameters; `Module` is derived for the Agent API alone.
#[derive(Module, Debug)]
pub struct OracleAgent {
    #[module(skip)]
    fields: Fields,
    #[module(skip)]
    cfg: OracleConfig,
}

/// The static map of an episode with predicted pedestrians stamped on.
struct Costs<'a> {
    side: usize,
    fixed: &'a [u32],
    blocked: Vec<bool>,
}

impl CostGrid for Costs<'_> {
    fn side(&self) -> usize {
        self.side
    }
    fn cost(&self, c: Cell) -> Option<u32> {
        let k = self.fixed[c as usize];
        (k > 0 && !self.blocked[c as usize]).then_some(k)
    }
}

/// Per cell of the privileged map: 0 occupied, twice the free cost next to an occupied cell
/// (paths keep off the walls), else free.
fn static_costs(map: &[u8], side: usize) -> Vec<u32> {
    let occupied = |x: i64, y: i64| {
        x < 0
            || y < 0
            || x >= side as i64
            || y >= side as i64
            || map[y as usize * side + x as usize] != 0
    };
    (0..side * side)
        .map(|i| {
            let (x, y) = ((i % side) as i64, (i / side) as i64);
            if occupied(x, y) {
                0
            } else if (-1..=1).any(|dy| (-1..=1).any(|dx| occupied(x + dx, y + dy))) {
                2 * FREE
            } else {
                FREE
            }
        })
        .collect()
}

/// A pedestrian: world position, velocity, radius.
#[derive(Clone, Copy, Debug)]
struct Ped {
    pos: Vec2,
    vel: Vec2,
    radius: f32,
}

fn peds(row: &[f32]) -> Vec<Ped> {
    row.chunks_exact(5)
        .filter(|r| r[4] > 0.0)
        .map(|r| Ped {
            pos: Vec2::new(r[0], r[1]),
            vel: Vec2::new(r[2], r[3]),
            radius: r[4],
        })
        .collect()
}

impl OracleAgent {
    pub fn new(cfg: &OracleConfig, spaces: &Spaces) -> Result<Self, OracleError> {
        let idx = |n: &'static str| spaces.obs.index_of(n).ok_or(OracleError(n));
        Ok(Self {
            fields: Fields {
                pose: idx("pose")?,
                goal: idx("goal")?,
                map: idx("privileged_map")?,
                frame: idx("privileged_frame")?,
                peds: idx("privileged_peds")?,
            },
            cfg: cfg.clone(),
        })
    }

    /// Block the cells near each pedestrian's predicted positions over `horizon` steps.
    fn stamp_pedestrians(
        &self,
        frame: &GridFrame,
        robot: Vec2,
        peds: &[Ped],
        horizon: usize,
        blocked: &mut [bool],
    ) {
        let (c, b) = (&self.cfg, &self.cfg.body);
        for p in peds.iter().filter(|p| p.pos.distance(robot) <= c.ped_range) {
            let r = p.radius + b.robot_radius + c.margin;
            for k in 0..=horizon {
                let q = p.pos + p.vel * (k as f32 * b.step_seconds);
                frame.cells_within(q, r, |cell| blocked[cell as usize] = true);
            }
        }
    }

    /// The turn away from the nearest pedestrian a forward step would bring within `margin`
    /// of its next position; `None` when a forward step is safe.
    fn threat(&self, pose: Pose, peds: &[Ped]) -> Option<usize> {
        let b = &self.cfg.body;
        let next = pose.pos + from_heading(pose.heading) * b.forward_step;
        let threat = peds
            .iter()
            .map(|p| (p, p.pos + p.vel * b.step_seconds))
            .filter(|(p, q)| next.distance(*q) - p.radius - b.robot_radius < self.cfg.margin)
            .min_by(|a, b| next.distance(a.1).total_cmp(&next.distance(b.1)));
        threat.map(|(_, q)| if pose.bearing(q) > 0.0 { RIGHT } else { LEFT })
    }

    /// The planner's `action`, unless it steps towards a pedestrian (yield: turn away) or the
    /// robot is yielding already (keep turning until a forward step is safe, then take it).
    fn guard(
        &self,
        pose: Pose,
        action: usize,
        peds: &[Ped],
        yield_turn: &mut Option<usize>,
    ) -> usize {
        let threat = self.threat(pose, peds);
        match (*yield_turn, threat) {
            (Some(_), None) => {
                *yield_turn = None;
                FORWARD
            }
            (Some(turn), Some(_)) => turn,
            (None, Some(turn)) if action == FORWARD => *yield_turn.insert(turn),
            (None, _) => action,
        }
    }

    fn step(&self, obs: &ObsBatch, i: usize, memory: &mut MapMemory) -> usize {
        let f = &self.fields;
        let b = &self.cfg.body;
        let fr = f32_row(obs, f.frame, i);
        let start = Vec2::new(fr[3], fr[4]);
        let p = Pose::from_obs(f32_row(obs, f.pose, i));
        let (s, co) = fr[5].sin_cos();
        let pose = Pose {
            pos: start + Vec2::new(co * p.pos.x - s * p.pos.y, s * p.pos.x + co * p.pos.y),
            heading: fr[5] + p.heading,
        };
        let side = (obs.row_lens[f.map] as f64).sqrt() as usize;
        let frame = GridFrame {
            origin: Vec2::new(fr[0], fr[1]),
            cell: fr[2],
            side,
        };
        let state = &mut memory.envs[i];
        if state.static_costs.is_empty() {
            let Buffer::U8(map) = &obs.fields[f.map] else {
                unreachable!("privileged_map is u8")
            };
            state.static_costs = static_costs(&map[i * side * side..(i + 1) * side * side], side);
        }
        let goal = f32_row(obs, f.goal, i);
        let goal_w = goal_position(pose, goal);
        let peds = peds(f32_row(obs, f.peds, i));
        let mut kept = std::mem::take(&mut state.kept);
        let mut costs = Costs {
            side,
            fixed: &state.static_costs,
            blocked: vec![false; side * side],
        };
        let escape =
            b.robot_radius + self.cfg.margin + peds.iter().map(|p| p.radius).fold(0.0, f32::max);
        // Round the predicted paths; when they cut the goal off, round the current discs;
        // when those do, on the static map.
        let mut decision = Decision::default();
        let mut cut_off = false;
        for horizon in [Some(self.cfg.horizon), Some(0), None] {
            costs.blocked.fill(false);
            if let Some(h) = horizon {
                self.stamp_pedestrians(&frame, pose.pos, &peds, h, &mut costs.blocked);
            }
            decision = navigate(&costs, &frame, pose, goal_w, goal[0], b, escape, &mut kept);
            if decision.kind == crate::mapping::PlanKind::Goal {
                break;
            }
            cut_off = true;
        }
        memory.envs[i].kept = kept;
        let mut turn = memory.envs[i].yield_turn;
        let action = self.guard(pose, decision.action, &peds, &mut turn);
        memory.envs[i].yield_turn = turn;
        let yielded = turn.is_some();
        decision.action = action;
        let nearest = peds
            .iter()
            .map(|q| q.pos.distance(pose.pos) - q.radius - b.robot_radius)
            .fold(f32::INFINITY, f32::min);
        if memory.tracing() {
            let notes = &mut memory.envs[i].notes;
            notes.insert("goal_dist".into(), goal[0].into());
            notes.insert("cut_off".into(), cut_off.into());
            notes.insert("yielded".into(), yielded.into());
            notes.insert(
                "ped_gap".into(),
                if nearest.is_finite() {
                    nearest.into()
                } else {
                    serde_json::Value::Null
                },
            );
        }
        // Trace and picture in the start frame, like every agent's pose.
        let to_start = |q: Vec2| {
            let d = q - start;
            Vec2::new(co * d.x + s * d.y, -s * d.x + co * d.y)
        };
        decision.path = decision.path.into_iter().map(to_start).collect();
        memory.envs[i].decided(p, decision);
        action
    }
}

impl Agent for OracleAgent {
    type Memory = MapMemory;

    fn heads(&self) -> Vec<HeadSpec> {
        HeadSpec::single(4)
    }

    fn trains_policy(&self) -> bool {
        false
    }

    fn recurrent(&self) -> bool {
        false
    }

    /// It plans on privileged observations and learns nothing.
    fn info_read(&self, _: Phase) -> InfoRead {
        InfoRead::Only(vec![])
    }

    fn new_memory(&self, num_envs: usize) -> MapMemory {
        MapMemory::new(num_envs)
    }

    fn act(&self, obs: &ObsBatch, starts: &[bool], memory: &mut MapMemory, _: ActMode) -> Act {
        let actions = (0..obs.batch)
            .map(|i| {
                if starts[i] {
                    memory.reset(i);
                }
                self.step(obs, i, memory)
            })
            .collect();
        planned_act(actions)
    }

    fn values(&self, _: &ObsBatch, envs: &[usize], _: &MapMemory) -> Vec<Vec<f32>> {
        vec![vec![0.0; envs.len()]]
    }

    fn evaluate(&self, batch: &TrainBatch) -> Evaluation {
        let device = Device::flex();
        Evaluation {
            heads: vec![untrained_head(batch.len(), &device)],
            aux_losses: Vec::new(),
            aux_metrics: Vec::new(),
        }
    }
}
