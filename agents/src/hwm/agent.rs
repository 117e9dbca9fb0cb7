//! The HWM agent: encoder → {global model + GAT, local model} → safety-aggregated high-level
//! sub-goal choice → low-level actions, with the composite loss of eq. 9.

use burn::prelude::*;
use burn::tensor::IndexingUpdateOp;
use hwmrl_envs::{Actions, Buffer, DType, FieldSpec, ObsBatch, ObsSpace};

use super::config::HwmConfig;
use super::consistency::consistency_loss;
use super::directions::{self, NUM_DIRECTIONS};
use super::global_model::{semantic_classes, semantic_loss, GlobalModel};
use super::graph::{node_feature_len, TopoGraph, GOAL_NODE};
use super::high_level::{HighInput, HighStep};
use super::labels::{label_fields, rollout_label_batches, LabelSources};
pub use super::layout::HwmError;
use super::layout::Layout;
use super::local_model::{target_features, LocalModel, LocalPrediction, TargetScores};
use super::losses::{latent_loss, reach_loss, risk_loss};
use super::memory::{EnvState, HwmMemory};
use super::policy::{HighHead, LowHead, DIST_SCALE};
use super::safety::{aggregate, feasibility_error, Adapt, AdaptiveWeights, RiskErrors};
use super::trace::TraceStep;
use crate::activation::sigmoid;
use crate::agent::{
    Act, ActMode, Agent, Evaluation, HeadAct, HeadEval, HeadSpec, Memory, RolloutView, TrainBatch,
};
use crate::distribution::{choose, log_prob_entropy};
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
    pub(super) cfg: HwmConfig,
    #[module(skip)]
    pub(super) layout: Layout,
    /// `extras_space()`, built once: its fields are looked up on every step.
    #[module(skip)]
    pub(super) extras: ObsSpace,
}

/// The high level's outputs for `rows` steps.
pub(super) struct HighOut {
    pub q_h: Tensor<2>,
    /// r̂, q̂ at each node (with a local model).
    pub risk: Option<Tensor<2>>,
    pub feasibility: Option<Tensor<2>>,
    pub logits: Tensor<2>,
    pub value: Tensor<1>,
}

/// The padded graphs of `rows` steps as tensors.
struct GraphBatch {
    nodes: Tensor<3>,
    adjacency: Tensor<3>,
    node_mask: Tensor<2>,
    candidates: Tensor<2>,
    /// Each node's place for the local model's heads: `[rows, N, 3]`.
    places: Tensor<3>,
}

/// A shorter-lived handle on the sampling RNG, so `act` can sample twice.
fn reborrow<'a>(rng: &'a mut Option<&mut dyn rand::RngCore>) -> Option<&'a mut dyn rand::RngCore> {
    match rng {
        Some(r) => Some(&mut **r),
        None => None,
    }
}

pub(super) fn f32s(batch: &ObsBatch, i: usize) -> Vec<f32> {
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
                cfg.local_range,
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
            low: LowHead::new(
                d_low,
                cfg.encoder.mlp.min(256),
                layout.num_actions,
                cfg.action_prior.as_ref(),
                device,
            ),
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
            f("alpha", 1),
            f("beta", 1),
        ];
        if self.cfg.global_model {
            fields.extend([
                f("nodes", n * self.d_node()),
                f("adj", n * n),
                f("node_mask", n),
                f("cand_mask", n),
                f("node_rel", 2 * n),
            ]);
        }
        ObsSpace::new(fields)
    }

    pub(super) fn dz(&self) -> usize {
        self.encoder.hidden()
    }

    fn d_step(&self) -> usize {
        self.dz() + self.layout.d_action
    }

    fn d_node(&self) -> usize {
        node_feature_len(self.dz(), self.cfg.num_categories)
    }

    pub(super) fn extra(&self, name: &str) -> usize {
        self.extras
            .index_of(name)
            .expect("extras field of this agent")
    }

    pub(super) fn put(&self, extras: &mut ObsBatch, name: &str, values: Vec<f32>) {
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
            risk_errors: RiskErrors::default(),
            feasibility: Vec::new(),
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

    /// The local model's q̂ and r̂ at the targets of the env's rings (`target_xy` of `info`).
    fn at_targets(&self, lm: &LocalModel, p: &LocalPrediction, info: &ObsBatch) -> TargetScores {
        let xy = f32s(info, self.layout.target_xy);
        let t = xy.len() / 2 / info.batch;
        let range = self.cfg.local_range;
        let places: Vec<f32> = xy
            .chunks(2)
            .flat_map(|p| target_features(p[0].hypot(p[1]), p[1].atan2(p[0]), range))
            .collect();
        let places =
            tensor2(places, info.batch * t, 3, &device_of(self)).reshape([info.batch, t, 3]);
        lm.score(p.state.clone(), places)
    }

    /// The high level on `rows` of a batch: their states, local predictions, goals (from
    /// `obs`), padded graphs and α, β (from `extras`).
    pub(super) fn high_forward(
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
        let at_nodes = self.local.as_ref().zip(local).map(|(lm, p)| {
            let s = lm.score(p.state.clone(), g.places.clone());
            (sigmoid(s.risk), sigmoid(s.feasibility))
        });
        let (risk, feasibility) = at_nodes.unzip();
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
        let range = self.cfg.local_range;
        let places: Vec<f32> = get("node_rel")
            .chunks(2)
            .flat_map(|p| target_features(p[0], p[1], range))
            .collect();
        GraphBatch {
            nodes: tensor2(get("nodes"), rows * n, self.d_node(), device).reshape([
                rows,
                n,
                self.d_node(),
            ]),
            adjacency: tensor2(get("adj"), rows * n, n, device).reshape([rows, n, n]),
            node_mask: tensor2(get("node_mask"), rows, n, device),
            candidates: tensor2(get("cand_mask"), rows, n, device),
            places: tensor2(places, rows * n, 3, device).reshape([rows, n, 3]),
        }
    }

    /// One step of both levels, in the order of the method's figure; `every_row` runs the
    /// high level on every row (for values).
    fn act_rows(
        &self,
        obs: &ObsBatch,
        starts: &[bool],
        memory: &mut HwmMemory,
        mode: ActMode,
        every_row: bool,
    ) -> Act {
        for (env, _) in starts.iter().enumerate().filter(|(_, &s)| s) {
            memory.reset(env);
        }
        let mut rng = match mode {
            ActMode::Sample(rng) => Some(rng),
            ActMode::Greedy => None,
        };
        let mut extras = ObsBatch::zeros(&self.extras, obs.batch);
        // Eq. 3: the encoder's latent z_t.
        let step = self.encode(obs, memory, &mut extras);
        // Eq. 6: the local model over the last L steps; then each env's memory moves on.
        let local = self.local_step(&step, &extras);
        self.advance(&step, local.as_ref(), memory);
        let (alpha, beta) = self.store_weights(memory, &mut extras);
        // Eq. 5 and 7: the graphs and the high level's sub-goals (the goal itself without them).
        let high = match &self.global {
            Some(global) => self.high_step(
                global,
                HighInput {
                    obs,
                    step: &step,
                    local: local.as_ref(),
                    every_row,
                },
                memory,
                &mut extras,
                reborrow(&mut rng),
            ),
            None => HighStep::toward_goal(&self.goal_of(obs), memory.tracing),
        };
        // The low level's action toward the sub-goal.
        let low = self.low_step(
            &step,
            &high.subgoals,
            local.as_ref(),
            &mut extras,
            reborrow(&mut rng),
        );
        let sub_dir: Vec<usize> = high
            .subgoals
            .iter()
            .map(|s| directions::nearest(s.bearing))
            .collect();
        let at_sub = |v: Option<&Vec<f32>>| -> Vec<f32> {
            sub_dir
                .iter()
                .enumerate()
                .map(|(e, &d)| v.map_or(0.0, |v| v[e * NUM_DIRECTIONS + d]))
                .collect()
        };
        let (risk_pred, feas_pred) = (
            at_sub(local.as_ref().map(|l| &l.risk)),
            at_sub(local.as_ref().map(|l| &l.feasibility)),
        );
        if let (Adapt::Errors, Some(l)) = (self.cfg.adapt, &local) {
            for (e, st) in memory.envs.iter_mut().enumerate() {
                st.risk_errors.predict(risk_pred[e]);
                st.feasibility =
                    l.feasibility[e * NUM_DIRECTIONS..(e + 1) * NUM_DIRECTIONS].to_vec();
            }
        }
        let pose = f32s(obs, self.encoder.fields().pose);
        memory.trace = finish_trace(
            high.trace,
            &high.subgoals,
            &pose,
            &alpha,
            &beta,
            local.as_ref(),
        );
        let switch: Vec<f32> = high
            .subgoals
            .iter()
            .map(|s| f32::from(u8::from(s.switched)))
            .collect();
        let mut heads: Vec<HeadAct> = high.head.into_iter().collect();
        let action = low.action.clone();
        heads.push(low);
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

    /// Eq. 3 for one step: z_t from the observation and each env's recurrent state; stores
    /// what the update needs again (h0, the local window, z).
    fn encode(&self, obs: &ObsBatch, memory: &HwmMemory, extras: &mut ObsBatch) -> Step {
        let device = device_of(self);
        let (rows, dz) = (obs.batch, self.dz());
        let h0: Vec<f32> = memory.envs.iter().flat_map(|s| s.hidden.clone()).collect();
        let window: Vec<f32> = memory.envs.iter().flat_map(|s| s.window.clone()).collect();
        self.put(extras, "h0", h0.clone());
        self.put(extras, "window", window);
        let visual = self.encoder.visual(obs, &device);
        let x = self.encoder.step_input(visual.clone(), obs, &device);
        let h = self.encoder.cell.forward(x, tensor2(h0, rows, dz, &device));
        let z = to_vec(h.clone());
        self.put(extras, "z", z.clone());
        let prev_action = field_tensor(obs, self.encoder.fields().prev_action, 1.0, &device);
        Step {
            visual,
            h,
            z,
            prev_actions: to_vec(prev_action.clone()),
            prev_action,
        }
    }

    /// Eq. 6 on the stored windows and this step, with r̂ and q̂ per direction on the host.
    fn local_step(&self, step: &Step, extras: &ObsBatch) -> Option<LocalStep> {
        let lm = self.local.as_ref()?;
        let device = device_of(self);
        let rows = step.z.len() / self.dz();
        let window = field_tensor(extras, self.extra("window"), 1.0, &device)
            .reshape([rows, self.cfg.history * self.d_step()]);
        let prediction = self.predict_local(lm, window, step.h.clone(), step.prev_action.clone());
        Some(LocalStep {
            risk: to_vec(sigmoid(prediction.risk.clone())),
            feasibility: to_vec(sigmoid(prediction.feasibility.clone())),
            latents: to_vec(prediction.latents.clone()),
            prediction,
        })
    }

    /// Each env's memory after this step: the recurrent state, the local window, the latent
    /// prediction of the next step and, for eq. 8's surprise variant, α and β.
    fn advance(&self, step: &Step, local: Option<&LocalStep>, memory: &mut HwmMemory) {
        let (dz, ds, da) = (self.dz(), self.d_step(), self.layout.d_action);
        let k_dz = self.cfg.horizon * dz;
        for (e, st) in memory.envs.iter_mut().enumerate() {
            let ze = &step.z[e * dz..(e + 1) * dz];
            st.hidden = ze.to_vec();
            if let Some(l) = local {
                if let (Some(pred), Adapt::Surprise) = (&st.predicted, self.cfg.adapt) {
                    let err = pred
                        .iter()
                        .zip(ze)
                        .map(|(a, b)| (a - b).powi(2))
                        .sum::<f32>()
                        / dz as f32;
                    st.weights.update(err, &self.cfg);
                }
                st.predicted = Some(l.latents[e * k_dz..e * k_dz + dz].to_vec());
            }
            st.window.drain(..ds);
            st.window.extend_from_slice(ze);
            st.window
                .extend_from_slice(&step.prev_actions[e * da..(e + 1) * da]);
        }
    }

    /// α and β of every env, stored for the update (eq. 7 is recomputed there).
    fn store_weights(&self, memory: &HwmMemory, extras: &mut ObsBatch) -> (Vec<f32>, Vec<f32>) {
        let alpha: Vec<f32> = memory.envs.iter().map(|s| s.weights.alpha).collect();
        let beta: Vec<f32> = memory.envs.iter().map(|s| s.weights.beta).collect();
        self.put(extras, "alpha", alpha.clone());
        self.put(extras, "beta", beta.clone());
        (alpha, beta)
    }

    /// The goal observation per env: (distance, bearing).
    fn goal_of(&self, obs: &ObsBatch) -> Vec<(f32, f32)> {
        let (goal, dg) = (f32s(obs, self.encoder.fields().goal), self.layout.d_goal);
        (0..obs.batch)
            .map(|e| {
                let (d, c, s) = (goal[e * dg], goal[e * dg + 1], goal[e * dg + 2]);
                (d, s.atan2(c))
            })
            .collect()
    }

    /// The low level: its action toward each env's sub-goal, from the state and the local
    /// model's outputs; stores the sub-goal for the update.
    fn low_step(
        &self,
        step: &Step,
        subgoals: &[Subgoal],
        local: Option<&LocalStep>,
        extras: &mut ObsBatch,
        rng: Option<&mut dyn rand::RngCore>,
    ) -> HeadAct {
        let rows = subgoals.len();
        let sub: Vec<f32> = subgoals
            .iter()
            .flat_map(|s| [s.dist, s.bearing.cos(), s.bearing.sin()])
            .collect();
        self.put(extras, "subgoal", sub.clone());
        let low_in = self.low_input(
            step.h.clone(),
            tensor2(sub, rows, 3, &device_of(self)),
            local.map(|l| &l.prediction),
        );
        let (logits, value) = self.low.forward(low_in);
        let (action, log_prob) = choose(&to_vec(logits), self.layout.num_actions, rng);
        HeadAct {
            acted: vec![true; rows],
            action,
            log_prob,
            value: to_vec(value),
        }
    }
}

/// The trace of one step (when tracing): the high level's records completed with where each
/// env is, its sub-goal, α, β and the local model's outputs per direction.
fn finish_trace(
    mut trace: Vec<TraceStep>,
    subgoals: &[Subgoal],
    pose: &[f32],
    alpha: &[f32],
    beta: &[f32],
    local: Option<&LocalStep>,
) -> Vec<TraceStep> {
    let dirs = |v: Option<&Vec<f32>>, e: usize| {
        v.map_or(Vec::new(), |v| {
            v[e * NUM_DIRECTIONS..(e + 1) * NUM_DIRECTIONS].to_vec()
        })
    };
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
        t.risk_dirs = dirs(local.map(|l| &l.risk), e);
        t.feasibility_dirs = dirs(local.map(|l| &l.feasibility), e);
    }
    trace
}

/// One step's encoder output.
pub(super) struct Step {
    /// The visual features (the semantic head reads them too).
    pub visual: Tensor<2>,
    /// z_t as a tensor, and on the host.
    pub h: Tensor<2>,
    pub z: Vec<f32>,
    pub prev_action: Tensor<2>,
    pub prev_actions: Vec<f32>,
}

/// The local model's outputs of one step; r̂, q̂ as probabilities per env and direction.
pub(super) struct LocalStep {
    pub prediction: LocalPrediction,
    pub risk: Vec<f32>,
    pub feasibility: Vec<f32>,
    pub latents: Vec<f32>,
}

/// Where the sub-goal lies for one env at one step.
pub(super) struct Subgoal {
    pub node: usize,
    pub dist: f32,
    pub bearing: f32,
    pub decided: bool,
    pub switched: bool,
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
        // r̂ learns from the env's target rings; eq. 4 along the path taken is not needed.
        ObsSpace::new(label_fields(self.cfg.horizon, self.dz(), false))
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

    /// Eq. 8 with `adapt: errors`: grade the predictions made for the step just taken (q̂) and
    /// the one K steps ago (r̂) against their labels ([`super::safety`]).
    fn observe(&self, info: &ObsBatch, memory: &mut HwmMemory) {
        if self.cfg.adapt != Adapt::Errors || self.local.is_none() {
            return;
        }
        let contact = f32s(info, self.layout.contact_moving);
        let d_obs = f32s(info, self.layout.d_obs);
        let reach = f32s(info, self.layout.reach);
        for (e, st) in memory.envs.iter_mut().enumerate() {
            let risky = contact[e] > 0.5 || d_obs[e] < self.cfg.tau_d;
            let risk_error = st.risk_errors.observe(risky, self.cfg.horizon);
            let labels = &reach[e * NUM_DIRECTIONS..(e + 1) * NUM_DIRECTIONS];
            let feasibility_error = feasibility_error(&st.feasibility, labels);
            st.weights
                .update_errors(risk_error, feasibility_error, &self.cfg);
        }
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
        if let (Some(lm), Some(p)) = (&self.local, &local) {
            // q̂ and r̂ at every target of the env's rings.
            let at = self.at_targets(lm, p, &batch.info);
            let target_reach = f32s(&batch.info, self.layout.target_reach);
            aux.push((
                "reach",
                reach_loss(at.feasibility, &target_reach, &mut metrics),
            ));
            let n = at.risk.dims()[0] * at.risk.dims()[1];
            let y = field_tensor(&batch.info, self.layout.target_risk, 1.0, &device).reshape([n]);
            let all = Tensor::ones([n], &device);
            aux.push((
                "risk",
                risk_loss(at.risk.reshape([n]), y, all, &mut metrics),
            ));
            let lab = |name: &str, cols: usize| {
                field_tensor(&batch.labels, self.label(name), 1.0, &device).reshape([rows, cols])
            };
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
