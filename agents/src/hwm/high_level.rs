//! The high level's step at act time: each env's graph takes the step's sighting (eq. 5's
//! inputs), the envs that must decide score their candidates (eq. 7) and sample a sub-goal,
//! and the padded graphs are stored for the update, where the same networks run again on the
//! rows that decided ([`HwmAgent::high_forward`], [`HwmAgent::high_eval`]).

use hwmrl_envs::ObsBatch;

use burn::prelude::*;
use burn::tensor::IndexingUpdateOp;

use super::agent::{f32s, HwmAgent, Step, Subgoal};
use super::config::HwmConfig;
use super::directions::{self, NUM_DIRECTIONS};
use super::global_model::GlobalModel;
use super::graph::{Padded, Sighting, GOAL_NODE};
use super::local_model::{LocalPrediction, LocalStep};
use super::memory::HwmMemory;
use super::policy::needs_decision;
use super::safety::aggregate;
use super::trace::TraceStep;
use crate::activation::sigmoid;
use crate::agent::HeadAct;
use crate::agent::{HeadEval, TrainBatch};
use crate::distribution::{choose, log_normaliser, log_prob_entropy, MASKED};
use crate::tensor::{device_of, field_tensor, int_tensor};
use crate::tensor::{tensor2, to_vec};

/// What the high level reads at one step.
pub(super) struct HighInput<'a> {
    pub obs: &'a ObsBatch,
    pub step: &'a Step,
    pub local: Option<&'a LocalStep>,
    /// Run the graph, GAT and Q_h on every row (a bootstrap value), not only where it decides.
    pub every_row: bool,
}

/// The high level's outcome of one step.
pub(super) struct HighStep {
    /// The high head's act (none without a global model).
    pub head: Option<HeadAct>,
    pub subgoals: Vec<Subgoal>,
    /// Per env when tracing, the graph and the scores; completed by the caller.
    pub trace: Vec<TraceStep>,
}

impl HighStep {
    /// Without a global model the sub-goal is the goal itself (`goals`: distance, bearing).
    pub fn toward_goal(goals: &[(f32, f32)], tracing: bool) -> Self {
        Self {
            head: None,
            subgoals: goals
                .iter()
                .map(|&(dist, bearing)| Subgoal {
                    node: GOAL_NODE,
                    dist,
                    bearing,
                    decided: false,
                    switched: false,
                })
                .collect(),
            trace: if tracing {
                goals.iter().map(|_| TraceStep::default()).collect()
            } else {
                Vec::new()
            },
        }
    }
}

/// The high level's scores of the rows it ran on, on the host.
struct Scores {
    logits: Vec<f32>,
    q_h: Option<Vec<f32>>,
    risk: Option<Vec<f32>>,
    feasibility: Option<Vec<f32>>,
    values: Vec<f32>,
}

impl HwmAgent {
    pub(super) fn high_step(
        &self,
        global: &GlobalModel,
        input: HighInput,
        memory: &mut HwmMemory,
        extras: &mut ObsBatch,
        rng: Option<&mut dyn rand::RngCore>,
    ) -> HighStep {
        let rows = input.obs.batch;
        let need = self.update_graphs(global, &input, memory);
        // The graph, GAT and Q_h run only where the high level decides (its advantages are
        // semi-Markov, `hwmrl::gae`), and on every row for a bootstrap value or a trace.
        let high_rows: Vec<usize> = (0..rows)
            .filter(|&e| input.every_row || memory.tracing || need[e])
            .collect();
        let mut row_of = vec![None; rows];
        for (k, &e) in high_rows.iter().enumerate() {
            row_of[e] = Some(k);
        }
        self.store_graphs(&high_rows, input.obs, memory, extras);
        let mut scores = self.score(&high_rows, &input, extras);
        self.prune_candidates(&need, &row_of, &mut scores, extras);
        self.pick_subgoals(&need, &row_of, &scores, memory, input.obs, rng)
    }

    /// Each env's graph takes this step's sighting; returns which envs must decide anew.
    fn update_graphs(
        &self,
        global: &GlobalModel,
        input: &HighInput,
        memory: &mut HwmMemory,
    ) -> Vec<bool> {
        let (dz, c, dg) = (self.dz(), self.cfg.num_categories, self.layout.d_goal);
        let fields = self.encoder.fields();
        let (pose, goal) = (f32s(input.obs, fields.pose), f32s(input.obs, fields.goal));
        let alert = self.layout.alert.map(|i| f32s(input.obs, i));
        let conf = to_vec(global.confidence(global.semantic_logits(input.step.visual.clone())));
        let risk = input.local.map(|l| &l.risk);
        // q̂ steers the graph (frontiers, edges) and the blocked trigger only with safety
        // aggregation; without it the high level ignores the local model.
        let steering = input
            .local
            .map(|l| &l.feasibility)
            .filter(|_| self.cfg.safety_aggregation);
        let dir_at =
            |v: Option<&Vec<f32>>, e: usize, d: usize| v.map_or(0.0, |v| v[e * NUM_DIRECTIONS + d]);
        let mut need = Vec::with_capacity(memory.envs.len());
        for (e, st) in memory.envs.iter_mut().enumerate() {
            let (pos, heading) = ([pose[e * 3], pose[e * 3 + 1]], pose[e * 3 + 2]);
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
                embedding: &input.step.z[e * dz..(e + 1) * dz],
                semantic: &conf[e * c..(e + 1) * c],
                risk: dir_at(risk, e, 0),
                feasibility: steering.map(|f| &f[e * NUM_DIRECTIONS..(e + 1) * NUM_DIRECTIONS]),
                key: alert.as_ref().is_some_and(|a| a[e] > 0.5),
            });
            let (d, b) = graph.relative(st.subgoal.min(graph.nodes.len() - 1), pos, heading);
            need.push(needs_decision(
                &self.cfg,
                st.since_high,
                graph.is_candidate(st.subgoal),
                d,
                steering.map(|_| dir_at(steering, e, directions::nearest(b))),
            ));
        }
        need
    }

    /// The padded graphs of `high_rows`, stored per row for the update (which reads the rows
    /// that decided); the other rows stay zeros.
    fn store_graphs(
        &self,
        high_rows: &[usize],
        obs: &ObsBatch,
        memory: &HwmMemory,
        extras: &mut ObsBatch,
    ) {
        let pose = f32s(obs, self.encoder.fields().pose);
        let padded: Vec<Padded> = high_rows
            .iter()
            .map(|&e| {
                let graph = memory.envs[e].graph.as_ref().expect("graph");
                let (pos, heading) = ([pose[e * 3], pose[e * 3 + 1]], pose[e * 3 + 2]);
                graph.padded(pos, heading, self.dz(), self.cfg.num_categories)
            })
            .collect();
        let rows = obs.batch;
        let mut spread = |name: &str, f: fn(&Padded) -> &Vec<f32>| {
            let len = self.extras.fields[self.extra(name)].len();
            let mut out = vec![0.0; rows * len];
            for (p, &e) in padded.iter().zip(high_rows) {
                out[e * len..(e + 1) * len].copy_from_slice(f(p));
            }
            self.put(extras, name, out);
        };
        spread("nodes", |p| &p.features);
        spread("adj", |p| &p.adjacency);
        spread("node_mask", |p| &p.node_mask);
        spread("cand_mask", |p| &p.candidate_mask);
        spread("node_rel", |p| &p.relative);
    }

    /// The GAT, Q_h and eq. 7 on `high_rows`.
    fn score(&self, high_rows: &[usize], input: &HighInput, extras: &ObsBatch) -> Scores {
        let out = (!high_rows.is_empty()).then(|| {
            self.high_forward(
                high_rows,
                input.step.h.clone(),
                input.local.map(|l| &l.prediction),
                input.obs,
                extras,
            )
            .expect("global model and high head")
        });
        Scores {
            logits: out
                .as_ref()
                .map_or(Vec::new(), |o| to_vec(o.logits.clone())),
            q_h: out.as_ref().map(|o| to_vec(o.q_h.clone())),
            risk: out.as_ref().and_then(|o| o.risk.clone().map(to_vec)),
            feasibility: out.as_ref().and_then(|o| o.feasibility.clone().map(to_vec)),
            values: out.map_or(Vec::new(), |o| to_vec(o.value)),
        }
    }

    /// `prune_candidates`: where an env decides, its reached candidates (the goal excepted)
    /// and, with safety aggregation, those whose q̂ is below `blocked_below` leave the choice
    /// (their logits and their `cand_mask` entries, which the update reads), unless no
    /// candidate would remain.
    fn prune_candidates(
        &self,
        need: &[bool],
        row_of: &[Option<usize>],
        scores: &mut Scores,
        extras: &mut ObsBatch,
    ) {
        let cfg = &self.cfg;
        if !cfg.prune_candidates {
            return;
        }
        let n = cfg.max_nodes;
        let feasibility = scores
            .feasibility
            .as_ref()
            .filter(|_| cfg.safety_aggregation);
        let relative = f32s(extras, self.extra("node_rel"));
        let mut cand = f32s(extras, self.extra("cand_mask"));
        for (e, k) in (0..need.len())
            .filter(|&e| need[e])
            .filter_map(|e| Some((e, row_of[e]?)))
        {
            let row = e * n..(e + 1) * n;
            let f = feasibility.map(|f| &f[k * n..(k + 1) * n]);
            for i in pruned(
                &cand[row.clone()],
                &relative[2 * e * n..2 * (e + 1) * n],
                f,
                cfg,
            ) {
                cand[e * n + i] = 0.0;
                scores.logits[k * n + i] = MASKED;
            }
        }
        self.put(extras, "cand_mask", cand);
    }

    /// Sample the deciding envs' sub-goals (only theirs, so a trace does not change the
    /// draws); every env's sub-goal, the head's act and, when tracing, the scores.
    fn pick_subgoals(
        &self,
        need: &[bool],
        row_of: &[Option<usize>],
        scores: &Scores,
        memory: &mut HwmMemory,
        obs: &ObsBatch,
        rng: Option<&mut dyn rand::RngCore>,
    ) -> HighStep {
        let n = self.cfg.max_nodes;
        let pose = f32s(obs, self.encoder.fields().pose);
        let row = |k: usize| &scores.logits[k * n..(k + 1) * n];
        let deciding: Vec<f32> = (0..need.len())
            .filter(|&e| need[e])
            .flat_map(|e| row(row_of[e].expect("a deciding row runs the high level")))
            .copied()
            .collect();
        let (picked, picked_log_prob) = choose(&deciding, n, rng);
        let mut picks = picked.into_iter().zip(picked_log_prob);
        let (mut act, mut subgoals, mut trace) = (HeadAct::default(), Vec::new(), Vec::new());
        let tracing = memory.tracing;
        for (e, st) in memory.envs.iter_mut().enumerate() {
            let graph = st.graph.as_ref().expect("global model keeps a graph");
            let (pos, heading) = ([pose[e * 3], pose[e * 3 + 1]], pose[e * 3 + 2]);
            let old = st.subgoal;
            let mut log_prob = 0.0;
            if need[e] {
                let (pick, pick_log_prob) = picks.next().expect("one pick per deciding row");
                // Sampling's last-bucket fallback could land on a padded node; the goal node
                // is always a candidate.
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
            act.value.push(row_of[e].map_or(0.0, |k| scores.values[k]));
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
                q_h: slice(&scores.q_h),
                risk: slice(&scores.risk),
                feasibility: slice(&scores.feasibility),
                score: row(k).to_vec(),
                ..TraceStep::default()
            });
        }
        HighStep {
            head: Some(act),
            subgoals,
            trace,
        }
    }
}

/// The candidates `prune_candidates` removes from one row's choice: `candidates` (1 for a
/// candidate), `relative` (distance, bearing per node), `feasibility` (q̂ per node, with
/// safety aggregation). None when every candidate would go.
fn pruned(
    candidates: &[f32],
    relative: &[f32],
    feasibility: Option<&[f32]>,
    cfg: &HwmConfig,
) -> Vec<usize> {
    let unfit = |i: usize| {
        let reached = i != GOAL_NODE && relative[2 * i] < cfg.reach_radius;
        reached || feasibility.is_some_and(|f| f[i] < cfg.blocked_below)
    };
    let all: Vec<usize> = (0..candidates.len())
        .filter(|&i| candidates[i] > 0.5)
        .collect();
    let out: Vec<usize> = all.iter().copied().filter(|&i| unfit(i)).collect();
    if out.len() < all.len() {
        out
    } else {
        Vec::new()
    }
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
pub(super) struct GraphBatch {
    nodes: Tensor<3>,
    adjacency: Tensor<3>,
    node_mask: Tensor<2>,
    candidates: Tensor<2>,
    /// Each node's (distance, bearing) from the robot: `[rows * N * 2]`.
    relative: Vec<f32>,
}

/// The high level's networks on stored rows: eq. 5's GAT, Q_h and eq. 7.
impl HwmAgent {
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
        let state = match self.cfg.high_detach {
            true => pick(state).detach(),
            false => pick(state),
        };
        let goal = pick(field_tensor(obs, self.encoder.fields().goal, 1.0, &device));
        let weight =
            |name| pick(field_tensor(extras, self.extra(name), 1.0, &device)).squeeze_dim::<1>(1);
        let (alpha, beta) = (weight("alpha"), weight("beta"));
        let g = self.graph_batch(&extras.select_rows(rows), rows.len(), &device);
        let local = local.map(|p| p.rows(idx.clone()));
        let local = local.as_ref();
        let h = global.embed(g.nodes, g.adjacency);
        let q_h = high.q_values(h.clone(), goal);
        let at_nodes = self.local.as_ref().zip(local).map(|(lm, p)| {
            let nodes = g.relative.chunks(2).map(|r| (r[0], r[1]));
            let s = lm.score(p.state.clone(), lm.places(nodes, rows.len(), &device));
            (sigmoid(s.risk), sigmoid(s.feasibility))
        });
        let (risk, feasibility) = at_nodes.unzip();
        let score = match (&risk, &feasibility) {
            (Some(r), Some(f)) if self.cfg.safety_aggregation => {
                aggregate(q_h.clone(), r.clone(), f.clone(), alpha, beta)
            }
            _ => q_h.clone(),
        };
        let score = match self.cfg.goal_bias {
            0.0 => score,
            _ => score + self.goal_bias(rows.len(), &device),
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

    /// The high head's PPO terms. It decided on few steps (every M, or on an event) and only
    /// those enter its loss, so its graph, GAT and Q_h run on those rows alone; the other rows
    /// are zeros.
    pub(super) fn high_eval(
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

    /// `[rows, N]`: the config's `goal_bias` at the goal node, zero elsewhere.
    fn goal_bias(&self, rows: usize, device: &Device) -> Tensor<2> {
        let n = self.cfg.max_nodes;
        let mut bias = vec![0.0; rows * n];
        for row in bias.chunks_mut(n) {
            row[GOAL_NODE] = self.cfg.goal_bias;
        }
        tensor2(bias, rows, n, device)
    }

    pub(super) fn graph_batch(
        &self,
        extras: &ObsBatch,
        rows: usize,
        device: &Device,
    ) -> GraphBatch {
        let n = self.cfg.max_nodes;
        let get = |name: &str| f32s(extras, self.extra(name));
        GraphBatch {
            nodes: tensor2(get("nodes"), rows * n, self.d_node(), device).reshape([
                rows,
                n,
                self.d_node(),
            ]),
            adjacency: tensor2(get("adj"), rows * n, n, device).reshape([rows, n, n]),
            node_mask: tensor2(get("node_mask"), rows, n, device),
            candidates: tensor2(get("cand_mask"), rows, n, device),
            relative: get("node_rel"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pruning_drops_reached_and_blocked_candidates_but_never_all() {
        let cfg = HwmConfig::default(); // reach_radius 0.5, blocked_below 0.2
                                        // Node 0 is the goal (0.3 m away: kept), 1 reached, 2 blocked, 3 fine, 4 no candidate.
        let cand = [1.0, 1.0, 1.0, 1.0, 0.0];
        let rel = [0.3, 0.0, 0.4, 0.0, 2.0, 0.0, 1.5, 0.0, 0.1, 0.0];
        let feas = [0.9, 0.9, 0.1, 0.8, 0.0];
        assert_eq!(pruned(&cand, &rel, Some(&feas), &cfg), vec![1, 2]);
        // Without safety aggregation q̂ does not prune.
        assert_eq!(pruned(&cand, &rel, None, &cfg), vec![1]);
        // When every candidate is unfit, none is pruned.
        let blocked = [0.1; 5];
        assert!(pruned(&cand, &rel, Some(&blocked), &cfg).is_empty());
    }
}
