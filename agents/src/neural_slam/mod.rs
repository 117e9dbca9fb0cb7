//! `neural_slam`: the structure of Active Neural SLAM (Chaplot et al., ICLR 2020) for
//! PointNav, over the four actions.
//!
//! 1. The **mapper** ([`mapper`]) predicts the egocentric top-down patch in front of the robot
//!    from the encoder's visual features of the RGB-D frame (loss `map` against the env's
//!    `local_map` label); the patch is registered into the allocentric map at the `pose`
//!    observation ([`crate::mapping`]).
//! 2. The **global policy** ([`global_policy`], head `global`) picks a long-term goal every
//!    `global_every` steps, or when the last one is reached.
//! 3. The **planner** (A* on the map, as `semantic_map_astar`'s) finds a path to it; the
//!    waypoint a little ahead on the path is the short-term goal.
//! 4. The **local policy** (head `policy`, an actor-critic on the encoder's GRU state and the
//!    waypoint's distance and bearing) takes the action.
//!
//! Both heads train with PPO and the mapper with `map` through the auxiliary-loss API. As in
//! ANS the episode's STOP is not learned: within the success radius (by the `goal`
//! observation) the agent stops and no head acts. ANS trains its local policy by imitation;
//! here it is an RL head, as the issue asks.
//!
//! Bootstrap values (`values`) read the last step's waypoint and map summary: computing this
//! step's would advance the map.

pub mod config;
pub mod global_policy;
pub mod mapper;
pub mod memory;

use burn::nn::Linear;
use burn::prelude::*;
use hwmrl_envs::{Actions, Buffer, DType, FieldSpec, ObsBatch, ObsSpace};
use serde_json::json;

use crate::activation::Nonlinearity;
use crate::agent::{Act, ActMode, Agent, Evaluation, HeadAct, HeadEval, HeadSpec, TrainBatch};
use crate::dense::dense_layer;
use crate::distribution::{choose, log_prob_entropy, reborrow};
use crate::encoder::{Encoder, EncoderError};
use crate::init::{linear, POLICY_GAIN, VALUE_GAIN};
use crate::mapping::follower::{waypoint, STOP};
use crate::mapping::navigate::STOP_FRACTION;
use crate::mapping::{goal_position, navigate, Decision, KeptPlan, Pose};
use crate::prior::with_prior;
use crate::semantic_map::f32_row;
use crate::spaces::Spaces;
use crate::tensor::{device_of, field_tensor, tensor2, to_vec};
pub use config::NeuralSlamConfig;
use global_policy::{long_term_goal, summary, GlobalPolicy, CHOICES};
use mapper::{register, Hits, PatchMapper};
use memory::SlamMemory;

/// The waypoint's distance is fed divided by this, and capped at 1 (m).
const WAYPOINT_SCALE: f32 = 2.0;

#[derive(Debug, thiserror::Error)]
pub enum NeuralSlamError {
    #[error(transparent)]
    Encoder(#[from] EncoderError),
    #[error("info field `local_map` is missing (the mapper's label; set env.nav.local_map.cells)")]
    NoLocalMap,
}

#[derive(Module, Debug)]
pub struct NeuralSlamAgent {
    encoder: Encoder,
    /// (Not `mapper`: burn's derive names its own argument so.)
    map_net: PatchMapper,
    global: GlobalPolicy,
    policy: Linear,
    value: Linear,
    /// Index of the `local_map` info field.
    #[module(skip)]
    local_map: usize,
    #[module(skip)]
    cfg: NeuralSlamConfig,
}

/// Extras: the GRU state before the step, the local policy's waypoint input, the global
/// policy's input (zeros where it did not act).
const H0: usize = 0;
const WAYPOINT: usize = 1;
const GLOBAL_IN: usize = 2;

/// One env's decision of the step, before the local policy's action is known.
struct Planned {
    pose: Pose,
    /// Within the success radius: STOP, no head acts.
    at_goal: bool,
    decision: Decision,
}

impl NeuralSlamAgent {
    pub fn new(
        cfg: &NeuralSlamConfig,
        spaces: &Spaces,
        device: &Device,
    ) -> Result<Self, NeuralSlamError> {
        let local_map = spaces
            .info
            .index_of("local_map")
            .ok_or(NeuralSlamError::NoLocalMap)?;
        let p = spaces.info.fields[local_map].shape[1];
        let mut cfg = cfg.clone();
        cfg.patch.cells = p;
        let encoder = Encoder::new(&cfg.encoder, &spaces.obs, device)?;
        let (h, n) = (encoder.hidden(), spaces.num_actions());
        Ok(Self {
            map_net: PatchMapper::new(cfg.encoder.mlp, cfg.mapper_hidden, p, device),
            global: GlobalPolicy::new(cfg.global_cells, cfg.global_hidden, cfg.goal_prior, device),
            policy: with_prior(
                linear(h + 3, n, POLICY_GAIN, device),
                cfg.action_prior.as_ref(),
            ),
            value: linear(h + 3, 1, VALUE_GAIN, device),
            encoder,
            local_map,
            cfg,
        })
    }

    /// The local head's logits and values of GRU states `h` and waypoint inputs `wp` [rows, 3].
    fn local(&self, h: Tensor<2>, wp: Tensor<2>) -> (Tensor<2>, Tensor<1>) {
        let x = Tensor::cat(vec![h, wp], 1);
        (
            dense_layer(&self.policy, x.clone(), Nonlinearity::Identity),
            dense_layer(&self.value, x, Nonlinearity::Identity).squeeze_dim::<1>(1),
        )
    }

    /// Within the success radius by the `goal` observation: the agent stops.
    fn at_goal(&self, goal: &[f32]) -> bool {
        goal[0] <= self.cfg.body.success_distance * STOP_FRACTION
    }

    /// Register each env's predicted patch, and choose where its global policy is due.
    /// Returns per env whether the global policy chose, and its input.
    fn update_maps(
        &self,
        obs: &ObsBatch,
        patches: &[f32],
        memory: &mut SlamMemory,
    ) -> (Vec<bool>, Vec<f32>) {
        let (f, b, cfg) = (self.encoder.fields(), &self.cfg.body, &self.cfg);
        let width = global_policy::input_len(cfg.global_cells);
        let per = patches.len() / obs.batch.max(1);
        let mut due = vec![false; obs.batch];
        let mut inputs = vec![0.0; obs.batch * width];
        for i in 0..obs.batch {
            let pose = Pose::from_obs(f32_row(obs, f.pose, i));
            let goal = f32_row(obs, f.goal, i);
            let patch = &patches[i * per..(i + 1) * per];
            let (map, _) = memory.maps.envs[i].map_at(pose, goal[0], &cfg.map, b);
            register(map, pose, patch, &cfg.patch, b);
            let env = &mut memory.envs[i];
            env.predicted.clear();
            env.predicted.extend_from_slice(patch);
            let reached = env
                .long_term_goal
                .is_none_or(|g| g.distance(pose.pos) <= b.success_distance);
            due[i] = !self.at_goal(goal) && (reached || env.since_global >= cfg.global_every);
            if due[i] {
                let goal = goal_position(pose, goal);
                env.global_in = summary(map, pose.pos, goal, cfg.global_cells, cfg.global_cell);
                inputs[i * width..(i + 1) * width].copy_from_slice(&env.global_in);
            }
        }
        (due, inputs)
    }

    /// Plan each env's path to its long-term goal (`choices` where the global policy was
    /// `due`) and return the plans with the local policy's waypoint inputs.
    fn plan(
        &self,
        obs: &ObsBatch,
        due: &[bool],
        choices: &[usize],
        memory: &mut SlamMemory,
    ) -> (Vec<Planned>, Vec<f32>) {
        let (f, b, cfg) = (self.encoder.fields(), &self.cfg.body, &self.cfg);
        let clearance = b.robot_radius + cfg.map.clearance;
        let mut waypoints = Vec::with_capacity(3 * obs.batch);
        let planned = (0..obs.batch)
            .map(|i| {
                let pose = Pose::from_obs(f32_row(obs, f.pose, i));
                let goal = f32_row(obs, f.goal, i);
                let (env, state) = (&mut memory.envs[i], &mut memory.maps.envs[i]);
                let at_goal = self.at_goal(goal);
                if due[i] {
                    let g = goal_position(pose, goal);
                    let ltg = long_term_goal(choices[i], pose.pos, g, cfg.long_term_distance);
                    env.long_term_goal = Some(ltg);
                    env.since_global = 0;
                    state.kept = KeptPlan::default();
                }
                env.since_global += 1;
                let decision = match (at_goal, env.long_term_goal) {
                    (false, Some(ltg)) => {
                        let map = state.map.as_ref().expect("registered this step");
                        navigate(
                            &map.costs(cfg.map.unknown_cost),
                            &map.frame,
                            pose,
                            ltg,
                            ltg.distance(pose.pos),
                            b,
                            clearance,
                            &mut state.kept,
                        )
                    }
                    _ => Decision {
                        action: STOP,
                        ..Decision::default()
                    },
                };
                env.waypoint =
                    match waypoint(pose, &decision.path, crate::mapping::navigate::LOOKAHEAD) {
                        Some(w) => {
                            let b = pose.bearing(w);
                            let d = (w.distance(pose.pos) / WAYPOINT_SCALE).min(1.0);
                            [d, b.cos(), b.sin()]
                        }
                        None => [0.0; 3],
                    };
                waypoints.extend(env.waypoint);
                Planned {
                    pose,
                    at_goal,
                    decision,
                }
            })
            .collect();
        (planned, waypoints)
    }

    /// The mapper's accuracy on the previous step's observations, once `observe` graded them.
    fn accuracy(memory: &SlamMemory) -> Vec<(String, Vec<f32>)> {
        let hits: Option<Vec<Hits>> = memory.envs.iter().map(|e| e.hits).collect();
        let Some(hits) = hits else {
            return Vec::new();
        };
        vec![
            (
                "map_occupied_acc".into(),
                hits.iter().map(|h| h.occupied_accuracy() as f32).collect(),
            ),
            (
                "map_visible_acc".into(),
                hits.iter().map(|h| h.visible_accuracy() as f32).collect(),
            ),
        ]
    }
}

impl Agent for NeuralSlamAgent {
    type Memory = SlamMemory;

    fn heads(&self) -> Vec<HeadSpec> {
        vec![
            HeadSpec {
                name: "policy",
                num_actions: self.policy.weight.dims()[1],
            },
            HeadSpec {
                name: "global",
                num_actions: CHOICES,
            },
        ]
    }

    fn recurrent(&self) -> bool {
        true
    }

    fn aux_loss_names(&self) -> Vec<&'static str> {
        vec!["map"]
    }

    fn extras_space(&self) -> ObsSpace {
        ObsSpace::new(vec![
            FieldSpec::new("h0", &[self.encoder.hidden()], DType::F32),
            FieldSpec::new("waypoint", &[3], DType::F32),
            FieldSpec::new(
                "global_in",
                &[global_policy::input_len(self.cfg.global_cells)],
                DType::F32,
            ),
        ])
    }

    fn new_memory(&self, num_envs: usize) -> SlamMemory {
        SlamMemory::new(num_envs, self.encoder.hidden())
    }

    fn act(&self, obs: &ObsBatch, starts: &[bool], memory: &mut SlamMemory, mode: ActMode) -> Act {
        use crate::agent::Memory as _;
        let device = device_of(self);
        for (env, _) in starts.iter().enumerate().filter(|(_, &s)| s) {
            memory.reset(env);
        }
        let diagnostics = Self::accuracy(memory);
        let mut extras = ObsBatch::zeros(&self.extras_space(), obs.batch);
        extras.fields[H0] = Buffer::F32(memory.hidden.values.clone());
        let all: Vec<usize> = (0..obs.batch).collect();
        let v = self.encoder.visual(obs, &device);
        let x = self.encoder.step_input(v.clone(), obs, &device);
        let h = self
            .encoder
            .cell
            .forward(x, memory.hidden.rows(&all, &device));
        let patches = to_vec(self.map_net.logits(v));
        let (due, inputs) = self.update_maps(obs, &patches, memory);

        let mut rng = match mode {
            ActMode::Sample(rng) => Some(rng),
            ActMode::Greedy => None,
        };
        let width = global_policy::input_len(self.cfg.global_cells);
        let (g_logits, g_value) =
            self.global
                .forward(tensor2(inputs.clone(), obs.batch, width, &device));
        let (g_action, g_log_prob) = choose(&to_vec(g_logits), CHOICES, reborrow(&mut rng));
        let (planned, waypoints) = self.plan(obs, &due, &g_action, memory);

        let (logits, value) =
            self.local(h.clone(), tensor2(waypoints.clone(), obs.batch, 3, &device));
        let n = logits.dims()[1];
        let (mut action, log_prob) = choose(&to_vec(logits), n, reborrow(&mut rng));
        memory.hidden.values = to_vec(h);
        let mut acted = vec![true; obs.batch];
        let tracing = memory.maps.tracing();
        for (i, p) in planned.into_iter().enumerate() {
            if p.at_goal {
                action[i] = STOP;
                acted[i] = false;
            }
            let state = &mut memory.maps.envs[i];
            state.decided(
                p.pose,
                Decision {
                    action: action[i],
                    ..p.decision
                },
            );
            if tracing {
                let env = &memory.envs[i];
                state.notes = serde_json::Map::from_iter([
                    (
                        "long_term_goal".into(),
                        json!(env.long_term_goal.map(|g| [g.x, g.y])),
                    ),
                    ("global".into(), json!(due[i])),
                    ("waypoint".into(), json!(env.waypoint)),
                    (
                        "map_occupied_acc".into(),
                        json!(env.hits.map(|h| h.occupied_accuracy())),
                    ),
                    (
                        "map_visible_acc".into(),
                        json!(env.hits.map(|h| h.visible_accuracy())),
                    ),
                ]);
            }
        }
        extras.fields[WAYPOINT] = Buffer::F32(waypoints);
        extras.fields[GLOBAL_IN] = Buffer::F32(inputs);
        Act {
            env_actions: Actions::Discrete(action.clone()),
            heads: vec![
                HeadAct {
                    action,
                    log_prob,
                    value: to_vec(value),
                    acted,
                },
                HeadAct {
                    action: g_action,
                    log_prob: g_log_prob,
                    value: to_vec(g_value),
                    acted: due,
                },
            ],
            extras,
            diagnostics,
        }
    }

    fn values(&self, obs: &ObsBatch, envs: &[usize], memory: &SlamMemory) -> Vec<Vec<f32>> {
        let device = device_of(self);
        let rows = obs.select_rows(envs);
        let v = self.encoder.visual(&rows, &device);
        let x = self.encoder.step_input(v, &rows, &device);
        let h = self
            .encoder
            .cell
            .forward(x, memory.hidden.rows(envs, &device));
        let width = global_policy::input_len(self.cfg.global_cells);
        let (mut wp, mut g) = (Vec::new(), Vec::new());
        for &e in envs {
            let env = &memory.envs[e];
            wp.extend(env.waypoint);
            match env.global_in.len() == width {
                true => g.extend_from_slice(&env.global_in),
                false => g.extend(std::iter::repeat_n(0.0, width)),
            }
        }
        let (_, local) = self.local(h, tensor2(wp, envs.len(), 3, &device));
        let (_, global) = self.global.forward(tensor2(g, envs.len(), width, &device));
        vec![to_vec(local), to_vec(global)]
    }

    /// Grade the mapper's prediction of the observation just acted on against its label.
    fn observe(&self, info: &ObsBatch, memory: &mut SlamMemory) {
        let Buffer::U8(label) = &info.fields[self.local_map] else {
            unreachable!("local_map is a u8 field (checked when the agent was built)")
        };
        let n = info.row_lens[self.local_map];
        for (i, env) in memory.envs.iter_mut().enumerate() {
            if env.predicted.len() == n {
                env.hits = Some(Hits::of(&env.predicted, &label[i * n..(i + 1) * n], n / 2));
            }
        }
    }

    fn evaluate(&self, batch: &TrainBatch) -> Evaluation {
        let device = device_of(self);
        let h0 = field_tensor(&batch.extras, H0, 1.0, &device).narrow(0, 0, batch.batch);
        let v = self.encoder.visual(&batch.obs, &device);
        let x = self.encoder.step_input(v.clone(), &batch.obs, &device);
        let h = self
            .encoder
            .cell
            .sequence(x, h0, &batch.episode_start, batch.seq_len, batch.batch);
        let (logits, value) = self.local(h, field_tensor(&batch.extras, WAYPOINT, 1.0, &device));
        let (log_prob, entropy) = log_prob_entropy(logits, &batch.actions[0]);
        let (g_logits, g_value) =
            self.global
                .forward(field_tensor(&batch.extras, GLOBAL_IN, 1.0, &device));
        let (g_log_prob, g_entropy) = log_prob_entropy(g_logits, &batch.actions[1]);
        let Buffer::U8(label) = &batch.info.fields[self.local_map] else {
            unreachable!("local_map is a u8 field (checked when the agent was built)")
        };
        let (loss, hits) = self.map_net.loss(self.map_net.logits(v), label);
        Evaluation {
            heads: vec![
                HeadEval {
                    log_prob,
                    entropy,
                    value,
                },
                HeadEval {
                    log_prob: g_log_prob,
                    entropy: g_entropy,
                    value: g_value,
                },
            ],
            aux_losses: vec![("map", loss)],
            aux_metrics: vec![
                ("map_occupied_acc", hits.occupied_accuracy()),
                ("map_visible_acc", hits.visible_accuracy()),
            ],
        }
    }
}
