//! Per-env state of a map agent across steps, its trace records and its picture for replays.
//!
//! Maps are not snapshotted: the navigation world restarts its episodes when a run resumes, so
//! `restore` starts every env afresh.

use hwmrl_envs::nav::geom::{from_heading, Vec2};
use hwmrl_envs::nav::Category;
use serde_json::{json, Value};

use super::body::Body;
use super::config::MapConfig;
use super::follower::{Pose, FORWARD};
use super::grid::MapGrid;
use super::navigate::{Decision, KeptPlan};
use crate::agent::Memory;

/// One env's state.
#[derive(Default)]
pub struct EnvState {
    /// Built at the episode's first step, when the goal's distance sizes it.
    pub map: Option<MapGrid>,
    /// The pose and action of the previous step.
    pub last: Option<(Pose, usize)>,
    pub decision: Decision,
    /// The path to the goal followed on while it stays passable.
    pub kept: KeptPlan,
    /// The last non-empty plan (what a replay draws; STOP plans nothing).
    pub drawn_path: Vec<Vec2>,
    /// The targets (goal or frontier) the plan led to, each when it changed: (pose, target).
    pub targets: Vec<(Vec2, Vec2)>,
    /// The oracle's turn while it yields to a pedestrian: kept until a forward step is safe.
    pub yield_turn: Option<usize>,
    /// The oracle's static cost grid of the episode (its privileged map, costed once).
    pub static_costs: Vec<u32>,
    /// Extra fields of this step's trace record.
    pub notes: serde_json::Map<String, Value>,
}

impl EnvState {
    /// Whether the last step was a forward move that went (almost) nowhere: a bump.
    pub fn bumped(&self, now: Pose, forward_step: f32) -> bool {
        matches!(self.last, Some((p, FORWARD)) if p.pos.distance(now.pos) < 0.3 * forward_step)
    }

    /// The episode's map, built at its first step from `cfg` and the goal's distance then;
    /// after a bump (a forward step that went nowhere) the cell ahead is marked occupied:
    /// something the camera missed stopped the robot. With it, the path kept on the map.
    pub fn map_at(
        &mut self,
        pose: Pose,
        goal_distance: f32,
        cfg: &MapConfig,
        body: &Body,
    ) -> (&mut MapGrid, &mut KeptPlan) {
        let bumped = self.bumped(pose, body.forward_step);
        let map = self
            .map
            .get_or_insert_with(|| cfg.grid(body, goal_distance));
        if bumped {
            let ahead = pose.pos + from_heading(pose.heading) * (body.robot_radius + map.cell);
            if let Some(c) = map.cell_of(ahead) {
                map.set_occupied(c);
            }
        }
        (map, &mut self.kept)
    }

    /// Keep `decision` taken at `pose` as this step's.
    pub fn decided(&mut self, pose: Pose, decision: Decision) {
        if let Some(&t) = decision.path.last() {
            let moved = self
                .targets
                .last()
                .is_none_or(|&(_, old)| old.distance(t) > 0.3);
            if moved {
                self.targets.push((pose.pos, t));
            }
        }
        if !decision.path.is_empty() {
            self.drawn_path.clone_from(&decision.path);
        }
        self.last = Some((pose, decision.action));
        self.decision = decision;
    }
}

pub struct MapMemory {
    pub envs: Vec<EnvState>,
    tracing: bool,
}

impl MapMemory {
    pub fn new(num_envs: usize) -> Self {
        Self {
            envs: (0..num_envs).map(|_| EnvState::default()).collect(),
            tracing: false,
        }
    }

    pub fn tracing(&self) -> bool {
        self.tracing
    }
}

fn xy(p: Vec2) -> [f32; 2] {
    [p.x, p.y]
}

/// The map's cells worth drawing: occupied ones in their category's colour (grey when the
/// category is floor or unknown), seen-free ones pale.
fn map_cells(map: &MapGrid) -> Vec<Value> {
    (0..map.len() as u32)
        .filter(|&c| map.is_explored(c))
        .map(|c| {
            let colour = if map.is_occupied(c) {
                match hwmrl_envs::nav::scene::CATEGORIES.get(map.semantic(c) as usize) {
                    Some(Category::Void | Category::Floor | Category::Ceiling) | None => {
                        [90, 90, 90]
                    }
                    Some(k) => k.color(),
                }
            } else {
                [205, 215, 230]
            };
            let p = map.center(c);
            json!([p.x, p.y, colour[0], colour[1], colour[2]])
        })
        .collect()
}

impl Memory for MapMemory {
    fn reset(&mut self, env: usize) {
        self.envs[env] = EnvState::default();
    }

    fn snapshot(&self) -> Value {
        Value::Null
    }

    fn restore(&mut self, _state: &Value) -> Result<(), String> {
        for env in 0..self.envs.len() {
            self.reset(env);
        }
        Ok(())
    }

    fn set_tracing(&mut self, on: bool) {
        self.tracing = on;
    }

    /// Per env: `pose`, `action`, `plan` (goal, frontier or none), `path_len` (points),
    /// `target` (the path's end, or null) and the agent's notes.
    fn trace(&self) -> Vec<Value> {
        if !self.tracing {
            return Vec::new();
        }
        self.envs
            .iter()
            .map(|s| {
                let d = &s.decision;
                let pose = s
                    .last
                    .map_or([0.0; 3], |(p, _)| [p.pos.x, p.pos.y, p.heading]);
                let mut r = json!({
                    "pose": pose,
                    "action": d.action,
                    "plan": d.kind,
                    "path_len": d.path.len(),
                    "target": d.path.last().map(|&p| xy(p)),
                });
                if let Value::Object(m) = &mut r {
                    m.extend(s.notes.clone());
                }
                r
            })
            .collect()
    }

    /// `cells` ([x, y, r, g, b] of the explored cells), `path` (the last non-empty plan) and `targets`
    /// ([from x, from y, target x, target y] each time the plan's end moved), in the start
    /// frame.
    fn picture(&self, env: usize) -> Value {
        let s = &self.envs[env];
        json!({
            "cells": s.map.as_ref().map_or(Vec::new(), map_cells),
            "path": s.drawn_path.iter().map(|&p| xy(p)).collect::<Vec<_>>(),
            "targets": s.targets.iter().map(|&(a, b)| [a.x, a.y, b.x, b.y]).collect::<Vec<_>>(),
        })
    }
}
