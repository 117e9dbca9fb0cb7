//! `semantic_map_astar`: the classical map-based baseline. Each step it adds the depth image to
//! an allocentric occupancy / explored / semantic grid at the robot's pose ([`crate::mapping`]),
//! plans with A* from the pose to the goal point of the `goal` observation (inflated by the
//! robot's radius, unknown cells at a cost; the nearest frontier when the goal is cut off),
//! replanned every step, and follows the path over the four actions, STOP within the success
//! radius. Moving obstacles enter the map like any obstacle and fade when seen through; there
//! is no model of their motion.
//!
//! Its one learned part is the per-column semantic head ([`head`], loss `sem`), which labels
//! the map's occupied cells. The policy does not train ([`Agent::trains_policy`] is false): PPO
//! skips its head's terms and only `sem` moves parameters. The planner reads occupancy only, so
//! success does not depend on the head.

pub mod head;

use burn::prelude::*;
use hwmrl_envs::check::{within, Invalid};
use hwmrl_envs::{Actions, Buffer, InfoRead, ObsBatch};
use serde::{Deserialize, Serialize};

use crate::agent::{
    Act, ActMode, Agent, Evaluation, HeadAct, HeadEval, HeadSpec, Memory, Phase, TrainBatch,
};
use crate::encoder::{EncoderConfig, EncoderError, ObsFields};
use crate::mapping::{goal_position, navigate, project, Body, MapConfig, MapMemory, Pose};
use crate::mlp::MAX_WIDTH;
use crate::spaces::Spaces;
use crate::tensor::device_of;
use crate::tracks::TracksConfig;
use head::{column_inputs, ColumnHead};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SemanticMapConfig {
    pub map: MapConfig,
    /// Width of the semantic head's hidden layer.
    pub head_hidden: usize,
    /// Categories of the `semantic` label (ids beyond clamp to the last).
    pub num_categories: usize,
    /// The robot and camera, from the env's config (`AgentConfig::adopt_env`).
    #[serde(skip)]
    pub body: Body,
}

impl Default for SemanticMapConfig {
    fn default() -> Self {
        Self {
            map: MapConfig::default(),
            head_hidden: 64,
            num_categories: hwmrl_envs::nav::scene::CATEGORIES.len(),
            body: Body::default(),
        }
    }
}

impl SemanticMapConfig {
    /// Range checks; keys relative to the `agent` section.
    pub fn validate(&self) -> Result<(), Invalid> {
        self.map.validate().map_err(|e| e.under("map"))?;
        within("head_hidden", self.head_hidden, 1, MAX_WIDTH)?;
        within("num_categories", self.num_categories, 2, 256)
    }
}

/// Row `i` of an f32 field.
pub fn f32_row(obs: &ObsBatch, field: usize, i: usize) -> &[f32] {
    let n = obs.row_lens[field];
    match &obs.fields[field] {
        Buffer::F32(v) => &v[i * n..(i + 1) * n],
        _ => unreachable!("pose and goal are f32 fields (checked when the agent was built)"),
    }
}

/// The act of an agent whose one head does not train: its actions with log-probability and
/// value 0.
pub fn planned_act(actions: Vec<usize>) -> Act {
    let n = actions.len();
    Act {
        env_actions: Actions::Discrete(actions.clone()),
        heads: vec![HeadAct {
            action: actions,
            log_prob: vec![0.0; n],
            value: vec![0.0; n],
            acted: vec![true; n],
        }],
        extras: ObsBatch::zeros(&Default::default(), n),
        diagnostics: Vec::new(),
    }
}

/// Zeros in place of a head's re-evaluation (PPO skips an untrained head's terms).
pub fn untrained_head(rows: usize, device: &Device) -> HeadEval {
    let z = || Tensor::<1>::zeros([rows], device);
    HeadEval {
        log_prob: z(),
        entropy: z(),
        value: z(),
    }
}

#[derive(Module, Debug)]
pub struct SemanticMapAgent {
    head: ColumnHead,
    #[module(skip)]
    fields: ObsFields,
    /// Index of the `semantic` info field (the head's label).
    #[module(skip)]
    semantic: usize,
    #[module(skip)]
    cfg: SemanticMapConfig,
}

impl SemanticMapAgent {
    pub fn new(
        cfg: &SemanticMapConfig,
        spaces: &Spaces,
        device: &Device,
    ) -> Result<Self, EncoderError> {
        // The map agents read images, pose and goal only: no c_t or tracks.
        let images_only = EncoderConfig {
            alert: false,
            tracks: TracksConfig {
                enabled: false,
                ..TracksConfig::default()
            },
            ..EncoderConfig::default()
        };
        let fields = ObsFields::find(&images_only, &spaces.obs)?;
        let semantic = spaces
            .info
            .index_of("semantic")
            .ok_or(EncoderError::Missing("semantic"))?;
        Ok(Self {
            semantic,
            head: ColumnHead::new(fields.height, cfg.head_hidden, cfg.num_categories, device),
            fields,
            cfg: cfg.clone(),
        })
    }

    fn size(&self) -> (usize, usize) {
        (self.fields.height, self.fields.width)
    }
}

impl Agent for SemanticMapAgent {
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

    fn aux_loss_names(&self) -> Vec<&'static str> {
        vec!["sem"]
    }

    /// The semantic head's label, only to train.
    fn info_read(&self, phase: Phase) -> InfoRead {
        match phase {
            Phase::Training => InfoRead::Only(vec!["semantic"]),
            Phase::Acting => InfoRead::Only(vec![]),
        }
    }

    fn new_memory(&self, num_envs: usize) -> MapMemory {
        MapMemory::new(num_envs)
    }

    fn act(&self, obs: &ObsBatch, starts: &[bool], memory: &mut MapMemory, _: ActMode) -> Act {
        let (h, w) = self.size();
        let f = &self.fields;
        let logits = self
            .head
            .logits(column_inputs(obs, f.rgb, f.depth, (h, w)), &device_of(self));
        let semantic = self.head.classify(logits, obs.batch, w);
        let Buffer::U16(depth) = &obs.fields[f.depth] else {
            unreachable!("depth is u16 (checked when the agent was built)")
        };
        let (m, b) = (&self.cfg.map, &self.cfg.body);
        let actions = (0..obs.batch)
            .map(|i| {
                if starts[i] {
                    memory.reset(i);
                }
                let pose = Pose::from_obs(f32_row(obs, f.pose, i));
                let goal = f32_row(obs, f.goal, i);
                let state = &mut memory.envs[i];
                let (map, kept) = state.map_at(pose, goal[0], m, b);
                let img = &depth[i * h * w..(i + 1) * h * w];
                project(map, b, pose, img, (h, w), Some(&semantic[i]));
                let decision = navigate(
                    &map.costs(m.unknown_cost),
                    &map.frame,
                    pose,
                    goal_position(pose, goal),
                    goal[0],
                    b,
                    b.robot_radius + m.clearance,
                    kept,
                );
                let action = decision.action;
                state.decided(pose, decision);
                action
            })
            .collect();
        planned_act(actions)
    }

    fn values(&self, obs: &ObsBatch, envs: &[usize], _: &MapMemory) -> Vec<Vec<f32>> {
        let _ = obs;
        vec![vec![0.0; envs.len()]]
    }

    fn evaluate(&self, batch: &TrainBatch) -> Evaluation {
        let device = device_of(self);
        let (h, w) = self.size();
        let f = &self.fields;
        let rows = batch.len();
        let logits = self
            .head
            .logits(column_inputs(&batch.obs, f.rgb, f.depth, (h, w)), &device);
        let Buffer::U8(sem) = &batch.info.fields[self.semantic] else {
            unreachable!("the semantic label is a u8 image")
        };
        let targets = self.head.targets(sem, rows, w);
        let (loss, acc) = self.head.loss(logits, &targets);
        Evaluation {
            heads: vec![untrained_head(rows, &device)],
            aux_losses: vec![("sem", loss)],
            aux_metrics: vec![("sem_acc", acc)],
        }
    }
}
