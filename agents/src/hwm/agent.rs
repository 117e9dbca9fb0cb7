//! The HWM agent: encoder → {global model + GAT, local model} → safety-aggregated high-level
//! sub-goal choice → low-level actions, with the composite loss of eq. 9.
//!
//! `act_rows` runs one step in the order of the method's figure; each step lives with its
//! component: the encoder and the memory's advance here, the local model's in
//! [`super::local_model`], the graph and the high level's in [`super::high_level`], eq. 7–8's
//! weights in [`super::safety`], the low level's in [`super::policy`]. `evaluate` recomputes
//! them on the stored rows for the update.

use burn::prelude::*;
use hwmrl_envs::{Actions, Buffer, DType, FieldSpec, InfoRead, ObsBatch, ObsSpace};

use super::config::HwmConfig;
use super::consistency::consistency_loss;
use super::directions::NUM_DIRECTIONS;
use super::global_model::{semantic_classes, semantic_loss, GlobalModel};
use super::graph::{node_feature_len, TopoGraph, GOAL_NODE};
use super::high_level::{HighInput, HighStep};
use super::labels::{label_fields, rollout_label_batches, LabelSources};
pub use super::layout::HwmError;
use super::layout::Layout;
use super::local_model::{LocalModel, LocalStep};
use super::memory::{EnvState, HwmMemory};
use super::policy::{HighHead, LowHead};
use super::safety::{feasibility_error, Adapt, AdaptiveWeights, RiskErrors};
use super::trace::TraceStep;
use crate::agent::{
    Act, ActMode, Agent, Evaluation, HeadAct, HeadEval, HeadSpec, Memory, Phase, RolloutView,
    TrainBatch,
};
use crate::distribution::{log_prob_entropy, reborrow};
use crate::encoder::Encoder;
use crate::spaces::Spaces;
use crate::tensor::{device_of, field_tensor, tensor2, to_vec};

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

pub(super) fn f32s(batch: &ObsBatch, i: usize) -> Vec<f32> {
    batch.fields[i].to_f32()
}

impl HwmAgent {
    /// Eq. 8 with `adapt: errors` grades the local model's predictions while acting.
    fn grades_online(&self) -> bool {
        self.cfg.adapt == Adapt::Errors && self.local.is_some()
    }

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
            + match (cfg.local_model, cfg.low_reads_local_state) {
                (true, true) => 2 * NUM_DIRECTIONS + cfg.local_hidden,
                (true, false) => 2 * NUM_DIRECTIONS,
                (false, _) => 0,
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
        if self.cfg.risk_block.is_some() {
            fields.push(f("forward_blocked", 1));
        }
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

    pub(super) fn d_step(&self) -> usize {
        self.dz() + self.layout.d_action
    }

    pub(super) fn d_node(&self) -> usize {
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

    pub(super) fn label(&self, name: &str) -> usize {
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
            blocked_for: 0,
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
        // The low level's action toward the sub-goal, FORWARD masked where the risk blocks it.
        self.forward_mask(local.as_ref(), memory, &mut extras);
        let low = self.low_step(
            &step,
            &high.subgoals,
            obs,
            local.as_ref(),
            &mut extras,
            reborrow(&mut rng),
        );
        // What the local model expects toward each sub-goal; eq. 8's errors grade it later.
        let (risk_pred, feas_pred) = self.toward_subgoals(&high.subgoals, local.as_ref(), memory);
        let pose = f32s(obs, self.encoder.fields().pose);
        memory.trace = finish_trace(
            high.trace,
            &high.subgoals,
            &pose,
            &alpha,
            &beta,
            local.as_ref(),
        );
        let share = |f: fn(&Subgoal) -> bool| -> Vec<f32> {
            high.subgoals
                .iter()
                .map(|s| f32::from(u8::from(f(s))))
                .collect()
        };
        let (switch, at_goal) = (share(|s| s.switched), share(|s| s.node == GOAL_NODE));
        let mut heads: Vec<HeadAct> = high.head.into_iter().collect();
        let action = low.action.clone();
        heads.push(low);
        let mut diagnostics = vec![
            ("alpha".into(), alpha),
            ("beta".into(), beta),
            ("risk_pred".into(), risk_pred),
            ("feasibility_pred".into(), feas_pred),
            ("subgoal_switch".into(), switch),
            // The share of steps the low level steers for the goal itself.
            ("subgoal_is_goal".into(), at_goal),
        ];
        let blocked = self.stored_block(&extras);
        if !blocked.is_empty() {
            diagnostics.push(("forward_blocked".into(), blocked));
        }
        Act {
            env_actions: Actions::Discrete(action),
            heads,
            extras,
            diagnostics,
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

    /// Every label to train; while acting, the ones eq. 8 grades with (`observe`).
    fn info_read(&self, phase: Phase) -> InfoRead {
        match phase {
            Phase::Training => InfoRead::All,
            Phase::Acting if self.grades_online() => {
                InfoRead::Only(vec!["contact_moving", "d_obs", "reach"])
            }
            Phase::Acting => InfoRead::Only(vec![]),
        }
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
        if !self.grades_online() {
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
            aux.extend(self.local_losses(lm, p, batch, &mut metrics));
        }
        if self.global.is_some() {
            heads.push(self.high_eval(batch, h.clone(), local.as_ref()));
        }
        let blocked = self.stored_block(&batch.extras);
        let (logits, value) = self.low_forward(h, subgoal, local.as_ref(), &batch.obs, &blocked);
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
