//! The HWM agent: encoder → {global model + GAT, local model} → safety-aggregated high-level
//! sub-goal choice → low-level actions, with the composite loss of eq. 9.

use burn::prelude::*;
use burn::tensor::IndexingUpdateOp;
use hwmrl_envs::{Actions, Buffer, DType, FieldSpec, ObsBatch, ObsSpace};

use super::config::HwmConfig;
use super::consistency::consistency_loss;
use super::directions::{self, NUM_DIRECTIONS};
use super::global_model::{semantic_classes, semantic_loss, GlobalModel};
use super::graph::{node_feature_len, Sighting, TopoGraph, GOAL_NODE};
use super::labels::{label_fields, rollout_label_batches, LabelSources};
pub use super::layout::HwmError;
use super::layout::Layout;
use super::local_model::{LocalModel, LocalPrediction};
use super::losses::{latent_loss, reach_loss, risk_loss};
use super::memory::{EnvState, HwmMemory};
use super::policy::{needs_decision, HighHead, LowHead, DIST_SCALE};
use super::safety::{aggregate, at_directions, AdaptiveWeights};
use super::trace::TraceStep;
use crate::activation::sigmoid;
use crate::agent::{
    Act, ActMode, Agent, Evaluation, HeadAct, HeadEval, HeadSpec, Memory, RolloutView, TrainBatch,
};
use crate::distribution::{choose, log_normaliser, log_prob_entropy};
use crate::encoder::Encoder;
use crate::spaces::Spaces;
use crate::tensor::{device_of, field_tensor, int_tensor, to_vec};

/// Logit of a padded or non-candidate node.
const MASKED: f32 = -1e9;

#[derive(Module, Debug)]
pub struct HwmAgent {
    pub encoder: Encoder,
    pub global: Option<GlobalModel>,
    pub local: Option<LocalModel>,
    pub high: Option<HighHead>,
    pub low: LowHead,
    #[module(skip)]
    cfg: HwmConfig,
    #[module(skip)]
    layout: Layout,
    /// `extras_space()`, built once: its fields are looked up on every step.
    #[module(skip)]
    extras: ObsSpace,
}

/// The high level's outputs for `rows` steps.
struct HighOut {
    q_h: Tensor<2>,
    /// r̂, q̂ at each node's direction (with a local model).
    risk: Option<Tensor<2>>,
    feasibility: Option<Tensor<2>>,
    logits: Tensor<2>,
    value: Tensor<1>,
}

/// The padded graphs of `rows` steps as tensors.
struct GraphBatch {
    nodes: Tensor<3>,
    adjacency: Tensor<3>,
    node_mask: Tensor<2>,
    candidates: Tensor<2>,
    direction: Tensor<2, Int>,
}

/// A shorter-lived handle on the sampling RNG, so `act` can sample twice.
fn reborrow<'a>(rng: &'a mut Option<&mut dyn rand::RngCore>) -> Option<&'a mut dyn rand::RngCore> {
    match rng {
        Some(r) => Some(&mut **r),
        None => None,
    }
}

fn f32s(batch: &ObsBatch, i: usize) -> Vec<f32> {
    batch.fields[i].to_f32()
}

fn tensor2(values: Vec<f32>, rows: usize, cols: usize, device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(values, [rows, cols]), device)
}

impl HwmAgent {
    pub fn new(cfg: &HwmConfig, spaces: &Spaces, device: &Device) -> Result<Self, HwmError> {
        let layout = Layout::find(cfg, spaces)?;
        let encoder = Encoder::new(&cfg.encoder, &spaces.obs, device)?;
        let dz = encoder.hidden();
        let d_node = node_feature_len(dz, cfg.num_categories);
        let global = cfg.global_model.then(|| {
            GlobalModel::new(
                cfg.encoder.mlp,
                cfg.num_categories,
                cfg.sem_grid,
                d_node,
                cfg.gat_hidden,
                cfg.gat_out,
                device,
            )
        });
        let high = cfg
            .global_model
            .then(|| HighHead::new(dz, cfg.gat_out, layout.d_goal, cfg.gat_hidden, device));
        let local = cfg.local_model.then(|| {
            LocalModel::new(
                dz + layout.d_action,
                dz,
                cfg.local_hidden,
                cfg.horizon,
                device,
            )
        });
        let d_low = dz
            + 3
            + if cfg.local_model {
                2 * NUM_DIRECTIONS
            } else {
                0
            };
        let mut agent = Self {
            low: LowHead::new(d_low, cfg.encoder.mlp.min(256), layout.num_actions, device),
            encoder,
            global,
            local,
            high,
            cfg: cfg.clone(),
            layout,
            extras: ObsSpace::default(),
        };
        agent.extras = agent.build_extras_space();
        Ok(agent)
    }

    pub fn config(&self) -> &HwmConfig {
        &self.cfg
    }

    /// The same weights with eq. 7 switched off (S = Q_h), for ablation comparisons.
    pub fn without_safety_aggregation(mut self) -> Self {
        self.cfg.safety_aggregation = false;
        self
    }

    /// What the rollout stores per step for the update (see `extras_space`).
    fn build_extras_space(&self) -> ObsSpace {
        let f = |name: &str, len: usize| FieldSpec::new(name, &[len], DType::F32);
        let (dz, n) = (self.dz(), self.cfg.max_nodes);
        let mut fields = vec![
            f("h0", dz),
            f("z", dz),
            f("window", self.cfg.history * self.d_step()),
            f("subgoal", 3),
            f("sub_dir", 1),
            f("alpha", 1),
            f("beta", 1),
        ];
        if self.cfg.global_model {
            fields.extend([
                f("nodes", n * self.d_node()),
                f("adj", n * n),
                f("node_mask", n),
                f("cand_mask", n),
                f("node_dir", n),
            ]);
        }
        ObsSpace::new(fields)
    }

    fn dz(&self) -> usize {
        self.encoder.hidden()
    }

    fn d_step(&self) -> usize {
        self.dz() + self.layout.d_action
    }

    fn d_node(&self) -> usize {
        node_feature_len(self.dz(), self.cfg.num_categories)
    }

    fn extra(&self, name: &str) -> usize {
        self.extras
            .index_of(name)
            .expect("extras field of this agent")
    }

    fn put(&self, extras: &mut ObsBatch, name: &str, values: Vec<f32>) {
        extras.fields[self.extra(name)] = Buffer::F32(values);
    }

    fn label(&self, name: &str) -> usize {
        self.label_space()
            .index_of(name)
            .expect("label field of this agent")
    }

    fn fresh_state(&self) -> EnvState {
        EnvState {
            hidden: vec![0.0; self.dz()],
            window: vec![0.0; self.cfg.history * self.d_step()],
            predicted: None,
            graph: self
                .cfg
                .global_model
                .then(|| TopoGraph::new(self.cfg.max_nodes, self.cfg.d_node)),
            subgoal: GOAL_NODE,
            since_high: self.cfg.high_period,
            weights: AdaptiveWeights::new(&self.cfg),
        }
    }

    /// The local model over the stored window `[rows, L * d_step]` and the current step.
    fn predict_local(
        &self,
        lm: &LocalModel,
        window: Tensor<2>,
        z: Tensor<2>,
        prev_action: Tensor<2>,
    ) -> LocalPrediction {
        let w = self.d_step();
        let mut steps: Vec<Tensor<2>> = (0..self.cfg.history)
            .map(|i| window.clone().narrow(1, i * w, w))
            .collect();
        steps.push(Tensor::cat(vec![z, prev_action], 1));
        lm.forward(steps)
    }

    /// The high level on `rows` of a batch: their states, local predictions, goals (from
    /// `obs`), padded graphs and α, β (from `extras`).
    fn high_forward(
        &self,
        rows: &[usize],
        state: Tensor<2>,
        local: Option<&LocalPrediction>,
        obs: &ObsBatch,
        extras: &ObsBatch,
    ) -> Option<HighOut> {
        let (global, high) = (self.global.as_ref()?, self.high.as_ref()?);
        let device = device_of(self);
        let idx = int_tensor(rows, &device);
        let pick = |x: Tensor<2>| x.select(0, idx.clone());
        let (state, goal) = (
            pick(state),
            pick(field_tensor(obs, self.encoder.fields().goal, 1.0, &device)),
        );
        let weight =
            |name| pick(field_tensor(extras, self.extra(name), 1.0, &device)).squeeze_dim::<1>(1);
        let (alpha, beta) = (weight("alpha"), weight("beta"));
        let g = self.graph_batch(&extras.select_rows(rows), rows.len(), &device);
        let local = local.map(|p| p.rows(idx.clone()));
        let local = local.as_ref();
        let h = global.embed(g.nodes, g.adjacency);
        let q_h = high.q_values(h.clone(), goal);
        let risk = local.map(|p| at_directions(p.risk.clone(), g.direction.clone()));
        let feasibility = local.map(|p| at_directions(p.feasibility.clone(), g.direction.clone()));
        let score = match (&risk, &feasibility) {
            (Some(r), Some(f)) if self.cfg.safety_aggregation => {
                aggregate(q_h.clone(), r.clone(), f.clone(), alpha, beta)
            }
            _ => q_h.clone(),
        };
        let logits = score + (g.candidates.neg() + 1.0) * MASKED;
        let value = high.value(state, h, g.node_mask);
        Some(HighOut {
            q_h,
            risk,
            feasibility,
            logits,
            value,
        })
    }

    /// The low level's input: state, sub-goal (dist, cos, sin; raw) and detached local outputs.
    fn low_input(
        &self,
        state: Tensor<2>,
        subgoal: Tensor<2>,
        local: Option<&LocalPrediction>,
    ) -> Tensor<2> {
        let dist = subgoal.clone().narrow(1, 0, 1) / DIST_SCALE;
        let mut parts = vec![state, dist, subgoal.narrow(1, 1, 2)];
        if let Some(p) = local {
            parts.push(sigmoid(p.feasibility.clone().detach()));
            parts.push(sigmoid(p.risk.clone().detach()));
        }
        Tensor::cat(parts, 1)
    }

    /// The high head's PPO terms. It decided on few steps (every M, or on an event) and only
    /// those enter its loss, so its graph, GAT and Q_h run on those rows alone; the other rows
    /// are zeros.
    fn high_eval(
        &self,
        batch: &TrainBatch,
        h: Tensor<2>,
        local: Option<&LocalPrediction>,
    ) -> HeadEval {
        let (device, rows) = (device_of(self), batch.len());
        let acted: Vec<usize> = (0..rows).filter(|&i| batch.acted[0][i]).collect();
        let idx = int_tensor(&acted, &device);
        let spread = |x: Option<Tensor<1>>| {
            let zeros = Tensor::zeros([rows], &device);
            match x {
                Some(x) => zeros.select_assign(0, idx.clone(), x, IndexingUpdateOp::Add),
                None => zeros,
            }
        };
        if acted.is_empty() {
            return HeadEval {
                log_prob: spread(None),
                entropy: spread(None),
                value: spread(None),
            };
        }
        let out = self
            .high_forward(&acted, h, local, &batch.obs, &batch.extras)
            .expect("global model and high head");
        let chosen: Vec<usize> = acted.iter().map(|&i| batch.actions[0][i]).collect();
        let (log_prob, entropy) = log_prob_entropy(out.logits, &chosen);
        HeadEval {
            log_prob: spread(Some(log_prob)),
            entropy: spread(Some(entropy)),
            value: spread(Some(out.value)),
        }
    }

    fn graph_batch(&self, extras: &ObsBatch, rows: usize, device: &Device) -> GraphBatch {
        let n = self.cfg.max_nodes;
        let get = |name: &str| f32s(extras, self.extra(name));
        let dir: Vec<usize> = get("node_dir").iter().map(|&d| d as usize).collect();
        GraphBatch {
            nodes: tensor2(get("nodes"), rows * n, self.d_node(), device).reshape([
                rows,
                n,
                self.d_node(),
            ]),
            adjacency: tensor2(get("adj"), rows * n, n, device).reshape([rows, n, n]),
            node_mask: tensor2(get("node_mask"), rows, n, device),
            candidates: tensor2(get("cand_mask"), rows, n, device),
            direction: int_tensor(&dir, device).reshape([rows, n]),
        }
    }

    /// One step of both levels; `every_row` runs the high level on every row (for values).
    fn act_rows(
        &self,
        obs: &ObsBatch,
        starts: &[bool],
        memory: &mut HwmMemory,
        mode: ActMode,
        every_row: bool,
    ) -> Act {
        let device = device_of(self);
        let (rows, dz, ds, n) = (obs.batch, self.dz(), self.d_step(), self.cfg.max_nodes);
        for (env, _) in starts.iter().enumerate().filter(|(_, &s)| s) {
            memory.reset(env);
        }
        let mut rng = match mode {
            ActMode::Sample(rng) => Some(rng),
            ActMode::Greedy => None,
        };
        let fields = self.encoder.fields().clone();
        let mut extras = ObsBatch::zeros(&self.extras_space(), rows);
        let h0: Vec<f32> = memory.envs.iter().flat_map(|s| s.hidden.clone()).collect();
        let window: Vec<f32> = memory.envs.iter().flat_map(|s| s.window.clone()).collect();
        self.put(&mut extras, "h0", h0.clone());
        self.put(&mut extras, "window", window.clone());

        let visual = self.encoder.visual(obs, &device);
        let x = self.encoder.step_input(visual.clone(), obs, &device);
        let h = self.encoder.cell.forward(x, tensor2(h0, rows, dz, &device));
        let z = to_vec(h.clone());
        self.put(&mut extras, "z", z.clone());
        let prev_action = field_tensor(obs, fields.prev_action, 1.0, &device);
        let prev_v = to_vec(prev_action.clone());
        let local = self.local.as_ref().map(|lm| {
            self.predict_local(
                lm,
                tensor2(window, rows, self.cfg.history * ds, &device),
                h.clone(),
                prev_action,
            )
        });
        let risk_dirs = local.as_ref().map(|p| to_vec(sigmoid(p.risk.clone())));
        let feas_dirs = local
            .as_ref()
            .map(|p| to_vec(sigmoid(p.feasibility.clone())));
        let latents = local.as_ref().map(|p| to_vec(p.latents.clone()));
        let k_dz = self.cfg.horizon * dz;
        for (e, st) in memory.envs.iter_mut().enumerate() {
            let ze = &z[e * dz..(e + 1) * dz];
            st.hidden = ze.to_vec();
            if let Some(lat) = &latents {
                if let Some(pred) = &st.predicted {
                    let err = pred
                        .iter()
                        .zip(ze)
                        .map(|(a, b)| (a - b).powi(2))
                        .sum::<f32>()
                        / dz as f32;
                    st.weights.update(err, &self.cfg);
                }
                st.predicted = Some(lat[e * k_dz..e * k_dz + dz].to_vec());
            }
            st.window.drain(..ds);
            st.window.extend_from_slice(ze);
            st.window.extend_from_slice(
                &prev_v[e * self.layout.d_action..(e + 1) * self.layout.d_action],
            );
        }
        let alpha: Vec<f32> = memory.envs.iter().map(|s| s.weights.alpha).collect();
        let beta: Vec<f32> = memory.envs.iter().map(|s| s.weights.beta).collect();
        self.put(&mut extras, "alpha", alpha.clone());
        self.put(&mut extras, "beta", beta.clone());

        let pose = f32s(obs, fields.pose);
        let goal = f32s(obs, fields.goal);
        let dg = self.layout.d_goal;
        let alert = self.layout.alert.map(|i| f32s(obs, i));
        let dir_at = |v: &Option<Vec<f32>>, e: usize, d: usize| {
            v.as_ref().map_or(0.0, |v| v[e * NUM_DIRECTIONS + d])
        };

        let mut heads = Vec::new();
        // The trace is built only for evaluation (`Memory::set_tracing`), not while training.
        let tracing = memory.tracing;
        let mut trace: Vec<TraceStep> = Vec::new();
        let mut subgoals: Vec<Subgoal> = Vec::with_capacity(rows);
        if let (Some(global), Some(_)) = (&self.global, &self.high) {
            let c = self.cfg.num_categories;
            let conf = to_vec(global.confidence(global.semantic_logits(visual)));
            let at = |e: usize| ([pose[e * 3], pose[e * 3 + 1]], pose[e * 3 + 2]);
            let mut need = Vec::with_capacity(rows);
            for (e, st) in memory.envs.iter_mut().enumerate() {
                let (pos, heading) = at(e);
                let (gd, gb) = (goal[e * dg], goal[e * dg + 2].atan2(goal[e * dg + 1]));
                let g = [
                    pos[0] + gd * (heading + gb).cos(),
                    pos[1] + gd * (heading + gb).sin(),
                ];
                let graph = st.graph.as_mut().expect("global model keeps a graph");
                graph.update(&Sighting {
                    pos,
                    heading,
                    goal: g,
                    embedding: &z[e * dz..(e + 1) * dz],
                    semantic: &conf[e * c..(e + 1) * c],
                    risk: dir_at(&risk_dirs, e, 0),
                    feasibility: feas_dirs
                        .as_ref()
                        .map(|f| &f[e * NUM_DIRECTIONS..(e + 1) * NUM_DIRECTIONS]),
                    key: alert.as_ref().is_some_and(|a| a[e] > 0.5),
                });
                let (d, b) = graph.relative(st.subgoal.min(graph.nodes.len() - 1), pos, heading);
                need.push(needs_decision(
                    &self.cfg,
                    st.since_high,
                    graph.is_candidate(st.subgoal),
                    d,
                    feas_dirs
                        .as_ref()
                        .map(|_| dir_at(&feas_dirs, e, directions::nearest(b))),
                ));
            }
            // The graph, GAT and Q_h run only where the high level decides (its advantages are
            // semi-Markov, `hwmrl::gae`), and on every row for a bootstrap value or a trace.
            let high_rows: Vec<usize> = (0..rows)
                .filter(|&e| every_row || tracing || need[e])
                .collect();
            let mut row_of = vec![None; rows];
            for (k, &e) in high_rows.iter().enumerate() {
                row_of[e] = Some(k);
            }
            let padded: Vec<_> = high_rows
                .iter()
                .map(|&e| {
                    let (pos, heading) = at(e);
                    let graph = memory.envs[e].graph.as_ref().expect("graph");
                    graph.padded(pos, heading, dz, c)
                })
                .collect();
            // Stored per row for the update, which reads the rows that decided.
            let mut spread = |name: &str, f: fn(&super::graph::Padded) -> &Vec<f32>| {
                let len = self.extras.fields[self.extra(name)].len();
                let mut out = vec![0.0; rows * len];
                for (p, &e) in padded.iter().zip(&high_rows) {
                    out[e * len..(e + 1) * len].copy_from_slice(f(p));
                }
                self.put(&mut extras, name, out);
            };
            spread("nodes", |p| &p.features);
            spread("adj", |p| &p.adjacency);
            spread("node_mask", |p| &p.node_mask);
            spread("cand_mask", |p| &p.candidate_mask);
            spread("node_dir", |p| &p.direction);
            let out = (!high_rows.is_empty()).then(|| {
                self.high_forward(&high_rows, h.clone(), local.as_ref(), obs, &extras)
                    .expect("global model and high head")
            });
            let logits = out
                .as_ref()
                .map_or(Vec::new(), |o| to_vec(o.logits.clone()));
            let row = |k: usize| &logits[k * n..(k + 1) * n];
            // Sampled for the deciding rows alone, so a trace does not change the draws.
            let deciding: Vec<f32> = (0..rows)
                .filter(|&e| need[e])
                .flat_map(|e| row(row_of[e].expect("a deciding row runs the high level")))
                .copied()
                .collect();
            let (picked, picked_log_prob) = choose(&deciding, n, reborrow(&mut rng));
            let mut picks = picked.into_iter().zip(picked_log_prob);
            let q_h = out.as_ref().map(|o| to_vec(o.q_h.clone()));
            let node_risk = out.as_ref().and_then(|o| o.risk.clone().map(to_vec));
            let node_feas = out.as_ref().and_then(|o| o.feasibility.clone().map(to_vec));
            let values = out.map_or(Vec::new(), |o| to_vec(o.value));
            let mut act = HeadAct::default();
            for (e, st) in memory.envs.iter_mut().enumerate() {
                let graph = st.graph.as_ref().expect("global model keeps a graph");
                let (pos, heading) = at(e);
                let old = st.subgoal;
                let mut log_prob = 0.0;
                if need[e] {
                    let (pick, pick_log_prob) = picks.next().expect("one pick per deciding row");
                    // Sampling's last-bucket fallback could land on a padded node; the goal
                    // node is always a candidate.
                    (st.subgoal, log_prob) = if graph.is_candidate(pick) {
                        (pick, pick_log_prob)
                    } else {
                        let l = row(row_of[e].expect("deciding row"));
                        (GOAL_NODE, l[GOAL_NODE] - log_normaliser(l))
                    };
                    st.since_high = 0;
                }
                st.since_high += 1;
                let (dist, bearing) = graph.relative(st.subgoal, pos, heading);
                act.action.push(st.subgoal);
                act.log_prob.push(log_prob);
                act.acted.push(need[e]);
                act.value.push(row_of[e].map_or(0.0, |k| values[k]));
                subgoals.push(Subgoal {
                    node: st.subgoal,
                    dist,
                    bearing,
                    decided: need[e],
                    switched: need[e] && old != st.subgoal,
                });
                let Some(k) = row_of[e].filter(|_| tracing) else {
                    continue;
                };
                let slice = |v: &Option<Vec<f32>>| {
                    v.as_ref()
                        .map_or(Vec::new(), |v| v[k * n..(k + 1) * n].to_vec())
                };
                trace.push(TraceStep {
                    nodes: graph.nodes.iter().map(|node| node.pos).collect(),
                    node_kinds: graph.nodes.iter().map(|node| node.kind).collect(),
                    q_h: slice(&q_h),
                    risk: slice(&node_risk),
                    feasibility: slice(&node_feas),
                    score: row(k).to_vec(),
                    ..TraceStep::default()
                });
            }
            heads.push(act);
        } else {
            for e in 0..rows {
                let (d, c, s) = (goal[e * dg], goal[e * dg + 1], goal[e * dg + 2]);
                subgoals.push(Subgoal {
                    node: GOAL_NODE,
                    dist: d,
                    bearing: s.atan2(c),
                    decided: false,
                    switched: false,
                });
                if tracing {
                    trace.push(TraceStep::default());
                }
            }
        }

        let sub: Vec<f32> = subgoals
            .iter()
            .flat_map(|s| [s.dist, s.bearing.cos(), s.bearing.sin()])
            .collect();
        let sub_dir: Vec<f32> = subgoals
            .iter()
            .map(|s| directions::nearest(s.bearing) as f32)
            .collect();
        extras.fields[self.extra("subgoal")] = Buffer::F32(sub.clone());
        extras.fields[self.extra("sub_dir")] = Buffer::F32(sub_dir.clone());
        let low_in = self.low_input(h, tensor2(sub, rows, 3, &device), local.as_ref());
        let (logits, value) = self.low.forward(low_in);
        let (action, log_prob) =
            choose(&to_vec(logits), self.layout.num_actions, reborrow(&mut rng));
        heads.push(HeadAct {
            acted: vec![true; rows],
            action: action.clone(),
            log_prob,
            value: to_vec(value),
        });

        let at_sub = |v: &Option<Vec<f32>>| -> Vec<f32> {
            (0..rows)
                .map(|e| dir_at(v, e, sub_dir[e] as usize))
                .collect()
        };
        let (risk_pred, feas_pred) = (at_sub(&risk_dirs), at_sub(&feas_dirs));
        for (e, t) in trace.iter_mut().enumerate() {
            let s = &subgoals[e];
            t.env = e;
            t.pose = [pose[e * 3], pose[e * 3 + 1], pose[e * 3 + 2]];
            t.subgoal = s.node;
            t.subgoal_dist = s.dist;
            t.subgoal_bearing = s.bearing;
            t.decided = s.decided;
            t.switched = s.switched;
            t.alpha = alpha[e];
            t.beta = beta[e];
            let dirs = |v: &Option<Vec<f32>>| {
                v.as_ref().map_or(Vec::new(), |v| {
                    v[e * NUM_DIRECTIONS..(e + 1) * NUM_DIRECTIONS].to_vec()
                })
            };
            t.risk_dirs = dirs(&risk_dirs);
            t.feasibility_dirs = dirs(&feas_dirs);
        }
        memory.trace = trace;
        let switch: Vec<f32> = subgoals.iter().map(|s| (s.switched as u8) as f32).collect();
        Act {
            env_actions: Actions::Discrete(action),
            heads,
            extras,
            diagnostics: vec![
                ("alpha".into(), alpha),
                ("beta".into(), beta),
                ("risk_pred".into(), risk_pred),
                ("feasibility_pred".into(), feas_pred),
                ("subgoal_switch".into(), switch),
            ],
        }
    }
}

/// Where the sub-goal lies for one env at one step.
struct Subgoal {
    node: usize,
    dist: f32,
    bearing: f32,
    decided: bool,
    switched: bool,
}

impl Agent for HwmAgent {
    type Memory = HwmMemory;

    fn heads(&self) -> Vec<HeadSpec> {
        let low = HeadSpec {
            name: "low",
            num_actions: self.layout.num_actions,
        };
        match self.global {
            Some(_) => vec![
                HeadSpec {
                    name: "high",
                    num_actions: self.cfg.max_nodes,
                },
                low,
            ],
            None => vec![low],
        }
    }

    fn recurrent(&self) -> bool {
        true
    }

    fn aux_loss_names(&self) -> Vec<&'static str> {
        self.cfg.aux_loss_names()
    }

    fn extras_space(&self) -> ObsSpace {
        self.extras.clone()
    }

    fn label_space(&self) -> ObsSpace {
        if !self.cfg.local_model {
            return ObsSpace::default();
        }
        ObsSpace::new(label_fields(self.cfg.horizon, self.dz()))
    }

    fn new_memory(&self, num_envs: usize) -> HwmMemory {
        HwmMemory::new(self.fresh_state(), num_envs)
    }

    fn act(&self, obs: &ObsBatch, starts: &[bool], memory: &mut HwmMemory, mode: ActMode) -> Act {
        self.act_rows(obs, starts, memory, mode, false)
    }

    fn values(&self, obs: &ObsBatch, envs: &[usize], memory: &HwmMemory) -> Vec<Vec<f32>> {
        let mut m = memory.select(envs);
        let starts = vec![false; envs.len()];
        let act = self.act_rows(
            &obs.select_rows(envs),
            &starts,
            &mut m,
            ActMode::Greedy,
            true,
        );
        act.heads.into_iter().map(|h| h.value).collect()
    }

    fn build_labels(&self, r: &RolloutView) -> Vec<ObsBatch> {
        let space = self.label_space();
        if !self.cfg.local_model {
            return (0..r.steps)
                .map(|_| ObsBatch::zeros(&space, r.envs))
                .collect();
        }
        let sources = LabelSources {
            contact_moving: self.layout.contact_moving,
            d_obs: self.layout.d_obs,
            tau_d: self.cfg.tau_d,
            z: self.extra("z"),
            d: self.dz(),
            horizon: self.cfg.horizon,
        };
        rollout_label_batches(r, &sources, &space)
    }

    fn evaluate(&self, batch: &TrainBatch) -> Evaluation {
        let device = device_of(self);
        let (rows, dz) = (batch.len(), self.dz());
        let fields = self.encoder.fields().clone();
        let ex = |name: &str, cols: usize| {
            field_tensor(&batch.extras, self.extra(name), 1.0, &device).reshape([rows, cols])
        };
        let visual = self.encoder.visual(&batch.obs, &device);
        let x = self.encoder.step_input(visual.clone(), &batch.obs, &device);
        let h0 = ex("h0", dz).narrow(0, 0, batch.batch);
        let h = self
            .encoder
            .cell
            .sequence(x, h0, &batch.episode_start, batch.seq_len, batch.batch);
        let sub_dir: Vec<usize> = f32s(&batch.extras, self.extra("sub_dir"))
            .iter()
            .map(|&d| d as usize)
            .collect();
        let subgoal = ex("subgoal", 3);
        let mut aux: Vec<(&'static str, Tensor<1>)> = Vec::new();
        let mut metrics = Vec::new();
        let mut heads = Vec::new();

        if let (Some(global), Some(_)) = (&self.global, &self.high) {
            // The env's `semantic` info of the step supervises the step's observation.
            let classes = semantic_classes(
                &f32s(&batch.info, self.layout.semantic),
                fields.height,
                fields.width,
                self.cfg.sem_grid,
                self.cfg.num_categories,
            );
            aux.push((
                "sem",
                semantic_loss(global.semantic_logits(visual), &classes),
            ));
        }
        let local = self.local.as_ref().map(|lm| {
            let prev_action = field_tensor(&batch.obs, fields.prev_action, 1.0, &device);
            self.predict_local(
                lm,
                ex("window", self.cfg.history * self.d_step()),
                h.clone(),
                prev_action,
            )
        });
        // The reach labels on the host, for the metrics and L_cons.
        let reach = f32s(&batch.info, self.layout.reach);
        if let Some(p) = &local {
            aux.push((
                "reach",
                reach_loss(p.feasibility.clone(), &reach, &mut metrics),
            ));
            let idx = int_tensor(&sub_dir, &device).unsqueeze_dim::<2>(1);
            let risk_logit = p.risk.clone().gather(1, idx).squeeze_dim::<1>(1);
            let lab = |name: &str, cols: usize| {
                field_tensor(&batch.labels, self.label(name), 1.0, &device).reshape([rows, cols])
            };
            let (y, m) = (
                lab("risk", 1).squeeze_dim::<1>(1),
                lab("risk_mask", 1).squeeze_dim::<1>(1),
            );
            aux.push(("risk", risk_loss(risk_logit, y, m, &mut metrics)));
            let k = self.cfg.horizon;
            let target = lab("latent_target", k * dz);
            aux.push((
                "latent",
                latent_loss(p.latents.clone(), target, lab("latent_mask", k)),
            ));
        }
        if self.global.is_some() {
            heads.push(self.high_eval(batch, h.clone(), local.as_ref()));
        }
        let (logits, value) = self.low.forward(self.low_input(h, subgoal, local.as_ref()));
        if self.global.is_some() {
            let sub = f32s(&batch.extras, self.extra("subgoal"));
            // The high head's action is the current sub-goal node.
            let is_goal: Vec<bool> = batch.actions[0].iter().map(|&n| n == GOAL_NODE).collect();
            aux.push((
                "cons",
                consistency_loss(
                    logits.clone(),
                    &sub,
                    &is_goal,
                    &reach,
                    self.cfg.reach_radius,
                ),
            ));
        }
        let (log_prob, entropy) = log_prob_entropy(logits, &batch.actions[heads.len()]);
        heads.push(HeadEval {
            log_prob,
            entropy,
            value,
        });
        // The order of `aux_loss_names`.
        let order = self.aux_loss_names();
        aux.sort_by_key(|(name, _)| order.iter().position(|n| n == name));
        Evaluation {
            heads,
            aux_losses: aux,
            aux_metrics: metrics,
        }
    }
}
