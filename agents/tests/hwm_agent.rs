//! HWM and the end-to-end PPO baseline on a tiny synthetic navigation rollout.

use burn::module::Module;
use burn::optim::GradientsParams;
use burn::prelude::*;
use hwmrl_agents::hwm::safety::Adapt;
use hwmrl_agents::hwm::{read_jsonl, write_jsonl, HwmAgent, HwmConfig};
use hwmrl_agents::init::seeded;
use hwmrl_agents::ppo_e2e::{PpoE2eAgent, PpoE2eConfig};
use hwmrl_agents::tensor::to_vec;
use hwmrl_agents::{ActMode, Agent, AgentConfig, Memory, Phase, Spaces};
use hwmrl_envs::{Buffer, InfoRead};
use rand::SeedableRng;

#[path = "support/grads.rs"]
mod grads;
#[path = "support/info_read.rs"]
mod info_read;
#[path = "support/synthetic.rs"]
mod synthetic;
use grads::{loss, moved};
use info_read::{acting_reads_only_what_it_declares, training_reads_only_what_it_declares};
use synthetic::{rollout, train_batch};

const SIDE: usize = 32;

fn small() -> HwmConfig {
    let mut c = HwmConfig::default();
    c.encoder.hidden = 16;
    c.encoder.mlp = 32;
    c.encoder.embed = 8;
    c.max_nodes = 12;
    c.gat_hidden = 16;
    c.gat_out = 16;
    c.local_hidden = 16;
    c.high_period = 3;
    c
}

/// Initialised from a fixed seed, so no test depends on a lucky draw.
const SEED: u64 = 11;

fn agent(cfg: &HwmConfig, device: &Device) -> (HwmAgent, Spaces) {
    let spaces = synthetic::spaces(SIDE);
    let a = seeded(device, SEED, || HwmAgent::new(cfg, &spaces, device)).expect("agent fits");
    (a, spaces)
}

fn e2e(cfg: &PpoE2eConfig, spaces: &Spaces, device: &Device) -> PpoE2eAgent {
    seeded(device, SEED, || PpoE2eAgent::new(cfg, spaces, device)).expect("agent fits")
}

#[test]
fn act_build_labels_evaluate_end_to_end() {
    let device = Device::flex();
    let (a, spaces) = agent(&small(), &device);
    let (steps, envs) = (6, 2);
    let batch = train_batch(&a, &spaces, steps, envs, 4);
    assert_eq!(batch.actions.len(), 2);
    assert_eq!(batch.labels.batch, steps * envs);
    let eval = a.evaluate(&batch);
    assert_eq!(eval.heads.len(), 2);
    for h in &eval.heads {
        assert_eq!(h.log_prob.dims(), [steps * envs]);
        assert_eq!(h.value.dims(), [steps * envs]);
        assert!(to_vec(h.log_prob.clone())
            .iter()
            .all(|v| v.is_finite() && *v <= 0.0));
    }
    let names: Vec<&str> = eval.aux_losses.iter().map(|(n, _)| *n).collect();
    assert_eq!(names, ["sem", "reach", "risk", "cons", "latent"]);
    assert_eq!(names, a.aux_loss_names());
    for (n, l) in &eval.aux_losses {
        assert_eq!(l.dims(), [1], "{n}");
        assert!(to_vec(l.clone())[0].is_finite(), "{n}");
    }
    let metrics: Vec<&str> = eval.aux_metrics.iter().map(|(n, _)| *n).collect();
    assert_eq!(
        metrics,
        ["reach_auc", "reach_base_loss", "risk_acc", "risk_auc"]
    );
}

fn assert_close(a: &[f32], b: &[f32], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() < 1e-3,
            "{what} row {i}: act {x} vs evaluate {y}"
        );
    }
}

#[test]
fn evaluate_reproduces_act_log_probs_across_resets() {
    let device = Device::flex();
    let (a, spaces) = agent(&small(), &device);
    // 24 steps with resets every 10: the GRUs, windows and graphs restart mid-sequence.
    let (batch, stored) = rollout(&a, &spaces, 24, 2, 10);
    let eval = a.evaluate(&batch);
    for (h, (head, lp)) in eval.heads.iter().zip(&stored).enumerate() {
        // Only the rows where a head acted enter its loss; evaluate may skip the others.
        let acted = &batch.acted[h];
        let only = |v: &[f32]| -> Vec<f32> {
            v.iter()
                .zip(acted)
                .filter(|(_, &a)| a)
                .map(|(x, _)| *x)
                .collect()
        };
        let evaluated = to_vec(head.log_prob.clone());
        assert!(acted.iter().filter(|&&a| a).count() >= 4, "head {h} acted");
        assert_close(&only(lp), &only(&evaluated), &format!("head {h}"));
    }
    let e2e_cfg = PpoE2eConfig {
        encoder: small().encoder,
        ..PpoE2eConfig::default()
    };
    let e2e = e2e(&e2e_cfg, &spaces, &device);
    let (batch, stored) = rollout(&e2e, &spaces, 12, 2, 5);
    let eval = e2e.evaluate(&batch);
    assert_close(
        &stored[0],
        &to_vec(eval.heads[0].log_prob.clone()),
        "ppo_e2e",
    );
}

/// With the STOP gate (and `hwm`'s relative shield), `evaluate` sees the policy that acted,
/// and it never STOPs where its goal sensor reads beyond the success distance: the synthetic
/// goal reads 5.0 − 0.1 t m, so with a distance of 4 m rows t ≤ 10 are gated.
#[test]
fn the_stop_gate_is_the_policy_act_and_evaluate_share() {
    let device = Device::flex();
    let mut cfg = small();
    cfg.risk_shield = 2.0;
    cfg.risk_shield_relative = true;
    cfg.stop_gate = true;
    cfg.success_distance = 4.0;
    let (hwm, spaces) = agent(&cfg, &device);
    assert_gated(&hwm, &spaces, 1);
    let e2e_cfg = PpoE2eConfig {
        encoder: small().encoder,
        stop_gate: true,
        success_distance: 4.0,
        ..PpoE2eConfig::default()
    };
    assert_gated(&e2e(&e2e_cfg, &spaces, &device), &spaces, 0);
}

/// With the risk block, `evaluate` applies the FORWARD mask `act` stored (not one recomputed
/// from the update's weights), and no blocked row walked forward. At τ = 0.5 a fresh risk
/// head blocks some rows and not others, some envs on consecutive steps; with a patience of 1
/// step none is blocked twice in a row, and the update still sees the mask that acted.
#[test]
fn the_risk_block_is_the_mask_act_stored() {
    use hwmrl_agents::hwm::consistency::FORWARD;
    let device = Device::flex();
    let envs = 2;
    for patience in [None, Some(1)] {
        let mut cfg = small();
        cfg.risk_block = Some(0.5);
        cfg.risk_patience = patience;
        let (a, spaces) = agent(&cfg, &device);
        let (mut batch, stored) = rollout(&a, &spaces, 24, envs, 10);
        let field = a.extras_space().index_of("forward_blocked").unwrap();
        let Buffer::F32(blocked) = batch.extras.fields[field].clone() else {
            panic!("forward_blocked is f32")
        };
        let n = blocked.iter().filter(|&&b| b == 1.0).count();
        assert!(
            n > 0 && n < blocked.len(),
            "{n} of {} blocked",
            blocked.len()
        );
        // Rows are time-major; episodes restart every 10 steps, and with them the count.
        let twice = (envs..blocked.len())
            .filter(|row| row / envs % 10 != 0)
            .any(|row| blocked[row] == 1.0 && blocked[row - envs] == 1.0);
        assert_eq!(twice, patience.is_none(), "{patience:?}: {blocked:?}");
        let low = &batch.actions[1];
        assert!(blocked
            .iter()
            .zip(low)
            .all(|(&b, &action)| b == 0.0 || action != FORWARD));
        let evaluated = to_vec(a.evaluate(&batch).heads[1].log_prob.clone());
        assert_close(&stored[1], &evaluated, "low level");
        // Cleared, the update's policy is another one in the blocked rows only.
        batch.extras.fields[field] = Buffer::F32(vec![0.0; blocked.len()]);
        let cleared = to_vec(a.evaluate(&batch).heads[1].log_prob.clone());
        for ((&b, x), y) in blocked.iter().zip(&evaluated).zip(&cleared) {
            assert_eq!(b == 1.0, (x - y).abs() > 1e-6, "blocked {b}: {x} vs {y}");
        }
    }
}

/// `agent`'s head `head` (its low level) over a sampled rollout: `evaluate`'s log-probs are
/// `act`'s, no STOP in a gated row, some STOP in the others.
fn assert_gated<A: Agent>(agent: &A, spaces: &Spaces, head: usize) {
    let envs = 2;
    let (batch, stored) = rollout(agent, spaces, 24, envs, 10);
    let eval = agent.evaluate(&batch);
    assert_close(
        &stored[head],
        &to_vec(eval.heads[head].log_prob.clone()),
        "low level",
    );
    let stops: Vec<(usize, bool)> = batch.actions[head]
        .iter()
        .enumerate()
        .map(|(row, &action)| (row / envs, action == 0))
        .collect();
    assert!(stops.iter().all(|&(t, stop)| t > 10 || !stop), "{stops:?}");
    assert!(
        stops.iter().any(|&(_, stop)| stop),
        "STOP is open near the goal"
    );
}

/// The high level runs where it decides: there `act`'s value is the one `values` (which runs
/// it on every row, for bootstraps) gives; elsewhere `act` stores none.
#[test]
fn the_high_level_runs_on_deciding_rows_and_values_on_all() {
    let device = Device::flex();
    let (a, spaces) = agent(&small(), &device);
    let envs = 4;
    let mut memory = a.new_memory(envs);
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let (mut decided, mut skipped) = (0, 0);
    for t in 0..8 {
        let (obs, _) = synthetic::step(&spaces, envs, t);
        let starts = vec![t == 0; envs];
        if t > 0 {
            let all: Vec<usize> = (0..envs).collect();
            let bootstrap = a.values(&obs, &all, &memory);
            let mut m = memory.clone();
            let act = a.act(&obs, &starts, &mut m, ActMode::Greedy);
            let high = &act.heads[0];
            assert_eq!(bootstrap[0].len(), envs);
            for (e, &y) in bootstrap[0].iter().enumerate() {
                if high.acted[e] {
                    decided += 1;
                    let x = high.value[e];
                    assert!((x - y).abs() < 1e-4, "step {t} env {e}: {x} vs {y}");
                } else {
                    skipped += 1;
                    assert_eq!(high.value[e], 0.0);
                    assert_eq!(high.log_prob[e], 0.0);
                    assert!(y != 0.0, "values runs every row");
                }
            }
        }
        a.act(&obs, &starts, &mut memory, ActMode::Sample(&mut rng));
    }
    assert!(
        decided > 0 && skipped > 0,
        "{decided} decided, {skipped} skipped"
    );
}

#[test]
fn risk_learns_from_every_target_and_latents_from_the_rollout() {
    let device = Device::flex();
    let (a, spaces) = agent(&small(), &device);
    // One episode of 10 steps, K = 5.
    let mut batch = train_batch(&a, &spaces, 10, 1, 100);
    let space = a.label_space();
    assert_eq!(
        space.index_of("risk"),
        None,
        "r̂ reads the env's target_risk"
    );
    let risk = |batch: &hwmrl_agents::agent::TrainBatch| {
        let eval = a.evaluate(batch);
        let m = |n| eval.aux_metrics.iter().find(|(k, _)| *k == n).unwrap().1;
        (to_vec(loss(&eval, "risk").clone())[0], m("risk_acc"))
    };
    let before = risk(&batch);
    // The contacts eq. 4 would read along the path do not enter; every target's label does.
    let contact = spaces.info.index_of("contact_moving").unwrap();
    batch.info.fields[contact] = Buffer::F32(vec![1.0; batch.len()]);
    assert_eq!(risk(&batch), before);
    let target_risk = spaces.info.index_of("target_risk").unwrap();
    let n = batch.len() * synthetic::TARGETS;
    let mut accuracy = Vec::new();
    for label in [0.0, 1.0] {
        batch.info.fields[target_risk] = Buffer::F32(vec![label; n]);
        let (l, acc) = risk(&batch);
        assert_ne!(l, before.0);
        accuracy.push(acc);
    }
    // Each r̂ is right under one of the two labellings: all targets of all rows are scored.
    assert!(
        (accuracy[0] + accuracy[1] - 1.0).abs() < 1e-9,
        "{accuracy:?}"
    );
    let lm = batch.labels.fields[space.index_of("latent_mask").unwrap()].to_f32();
    // Step 6 has targets 7, 8, 9 and nothing past the rollout's end.
    assert_eq!(&lm[6 * 5..7 * 5], &[1., 1., 1., 0., 0.]);
}

#[test]
fn each_loss_moves_only_its_parameters() {
    let device = Device::flex().autodiff();
    let (a, spaces) = agent(&small(), &device);
    // 12 steps: the high level decides several times, also once the graph offers a choice (its
    // loss uses only its decision steps, and a lone candidate has no gradient).
    let mut batch = train_batch(&a, &spaces, 12, 2, 100);
    let grads = |t: &Tensor<1>| GradientsParams::from_grads(t.clone().sum().backward(), &a);
    let (g, l, high, low) = (
        a.global.as_ref().unwrap(),
        a.local.as_ref().unwrap(),
        a.high.as_ref().unwrap(),
        &a.low,
    );

    let eval = a.evaluate(&batch);
    let gr = grads(loss(&eval, "sem"));
    assert!(moved(&g.semantic, &gr) && moved(&a.encoder, &gr));
    assert!(!moved(high, &gr) && !moved(l, &gr) && !moved(low, &gr) && !moved(&g.gat, &gr));

    for name in ["risk", "reach", "latent"] {
        let eval = a.evaluate(&batch);
        let gr = grads(loss(&eval, name));
        assert!(moved(l, &gr) && moved(&a.encoder, &gr), "{name}");
        assert!(
            !moved(high, &gr) && !moved(g, &gr) && !moved(low, &gr),
            "{name}"
        );
    }

    // The high-level PPO term trains Q_h and the GAT, not the local model (r̂, q̂ detached).
    let eval = a.evaluate(&batch);
    let gr = grads(&eval.heads[0].log_prob);
    assert!(moved(high, &gr) && moved(&g.gat, &gr));
    assert!(!moved(l, &gr) && !moved(low, &gr));

    // L_cons counts only rows whose sub-goal is an intermediate node, far and reachable. Which
    // nodes the untrained high level drew depends on the (unseeded) initialisation, so every
    // row gets one: node 1, 2 m straight ahead, all directions reachable (last: edits the batch).
    batch.actions[0].fill(1);
    let sub = a.extras_space().index_of("subgoal").unwrap();
    batch.extras.fields[sub] = Buffer::F32([2.0, 1.0, 0.0].repeat(batch.len()));
    let reach = spaces.info.index_of("reach").unwrap();
    batch.info.fields[reach] = Buffer::F32(vec![1.0; batch.len() * 8]);
    let eval = a.evaluate(&batch);
    let gr = grads(loss(&eval, "cons"));
    assert!(moved(low, &gr) && moved(&a.encoder, &gr));
    assert!(!moved(high, &gr) && !moved(l, &gr) && !moved(g, &gr));
}

/// An agent of `cfg` and the gradients of the sum of `pick` over one training batch.
fn head_grads(
    cfg: &HwmConfig,
    pick: impl Fn(&hwmrl_agents::Evaluation) -> Tensor<1>,
) -> (HwmAgent, GradientsParams) {
    let device = Device::flex().autodiff();
    let (a, spaces) = agent(cfg, &device);
    let eval = a.evaluate(&train_batch(&a, &spaces, 6, 2, 100));
    let gr = GradientsParams::from_grads(pick(&eval).sum().backward(), &a);
    (a, gr)
}

#[test]
fn the_low_level_shapes_the_local_model_only_when_it_reads_its_state() {
    for reads in [false, true] {
        let cfg = HwmConfig {
            low_reads_local_state: reads,
            ..small()
        };
        let (a, gr) = head_grads(&cfg, |e| e.heads[1].log_prob.clone());
        assert!(moved(&a.low, &gr) && moved(&a.encoder, &gr));
        assert_eq!(moved(a.local.as_ref().unwrap(), &gr), reads);
    }
    let invalid = HwmConfig {
        local_model: false,
        low_reads_local_state: true,
        ..small()
    };
    assert!(invalid.validate().is_err());
}

#[test]
fn the_high_value_shapes_the_encoder_unless_detached() {
    for detach in [false, true] {
        let cfg = HwmConfig {
            high_detach: detach,
            ..small()
        };
        let (a, gr) = head_grads(&cfg, |e| e.heads[0].value.clone());
        assert!(moved(a.high.as_ref().unwrap(), &gr));
        assert_eq!(moved(&a.encoder, &gr), !detach);
    }
}

#[test]
fn every_ablation_changes_the_computation() {
    let device = Device::flex();
    let full_cfg = small();
    let (full, spaces) = agent(&full_cfg, &device);

    let no_global = HwmConfig {
        global_model: false,
        ..small()
    };
    let (g, _) = agent(&no_global, &device);
    assert!(g.global.is_none() && g.high.is_none());
    assert_eq!(g.heads().len(), 1);
    assert!(!g.aux_loss_names().contains(&"sem"));
    assert!(g.num_params() < full.num_params());
    let eval = g.evaluate(&train_batch(&g, &spaces, 4, 2, 100));
    assert_eq!(eval.heads.len(), 1);

    let no_local = HwmConfig {
        local_model: false,
        ..small()
    };
    let (l, _) = agent(&no_local, &device);
    assert!(l.local.is_none());
    assert_eq!(l.aux_loss_names(), ["sem", "cons"]);
    assert!(l.num_params() < full.num_params());
    let eval = l.evaluate(&train_batch(&l, &spaces, 4, 2, 100));
    assert_eq!(eval.aux_losses.len(), 2);
    assert!(eval.aux_metrics.is_empty());

    // Same weights, eq. 7 off: the high-level logits (hence log-probs) change.
    // Ten steps (2.7 m) leave several explored nodes to choose among.
    let batch = train_batch(&full, &spaces, 10, 2, 100);
    let plain = full.clone().without_safety_aggregation();
    let a = to_vec(full.evaluate(&batch).heads[0].log_prob.clone());
    let b = to_vec(plain.evaluate(&batch).heads[0].log_prob.clone());
    assert!(a.iter().zip(&b).any(|(x, y)| (x - y).abs() > 1e-6));
    let low_a = to_vec(full.evaluate(&batch).heads[1].log_prob.clone());
    let low_b = to_vec(plain.evaluate(&batch).heads[1].log_prob.clone());
    assert_eq!(low_a, low_b);
}

#[test]
fn trace_and_diagnostics_round_trip() {
    let device = Device::flex();
    let (a, spaces) = agent(&small(), &device);
    let mut memory = a.new_memory(2);
    memory.set_tracing(true);
    let mut trace = Vec::new();
    let mut prev: Vec<usize> = Vec::new();
    for t in 0..4 {
        let (obs, _) = synthetic::step(&spaces, 2, t);
        let act = a.act(&obs, &[t == 0; 2], &mut memory, ActMode::Greedy);
        let names: Vec<&str> = act.diagnostics.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "alpha",
                "beta",
                "risk_pred",
                "feasibility_pred",
                "subgoal_switch",
                "subgoal_is_goal"
            ]
        );
        let high = &act.heads[0];
        if t == 0 {
            assert_eq!(high.acted, [true, true]);
        }
        for (e, &p) in prev.iter().enumerate() {
            if !high.acted[e] {
                assert_eq!(high.action[e], p, "keeps the previous sub-goal");
            }
        }
        prev = high.action.clone();
        trace.extend_from_slice(memory.last_trace());
    }
    assert_eq!(trace.len(), 8);
    assert_eq!(trace[0].q_h.len(), 12);
    assert_eq!(trace[0].risk_dirs.len(), 8);
    let path = std::env::temp_dir().join(format!("hwm_trace_{}.jsonl", std::process::id()));
    write_jsonl(std::fs::File::create(&path).unwrap(), &trace).unwrap();
    let back = read_jsonl(std::io::BufReader::new(std::fs::File::open(&path).unwrap())).unwrap();
    std::fs::remove_file(&path).ok();
    assert_eq!(back, trace);
    // Memory snapshots restore exactly.
    let snap = hwmrl_agents::Memory::snapshot(&memory);
    let mut other = a.new_memory(2);
    hwmrl_agents::Memory::restore(&mut other, &snap).unwrap();
    assert_eq!(other.envs, memory.envs);
}

#[test]
fn ppo_e2e_runs_end_to_end_without_aux_losses() {
    let device = Device::flex();
    let spaces = synthetic::spaces(SIDE);
    let mut cfg = PpoE2eConfig::default();
    cfg.encoder.hidden = 16;
    cfg.encoder.mlp = 32;
    let a = e2e(&cfg, &spaces, &device);
    let batch = train_batch(&a, &spaces, 4, 2, 100);
    let eval = a.evaluate(&batch);
    assert_eq!(eval.heads.len(), 1);
    assert_eq!(eval.heads[0].log_prob.dims(), [8]);
    assert!(eval.aux_losses.is_empty());
    let v = a.values(&synthetic::step(&spaces, 2, 0).0, &[1], &a.new_memory(2));
    assert_eq!(v[0].len(), 1);
}

#[test]
fn configs_parse_by_name() {
    let hwm: AgentConfig =
        serde_json::from_str(r#"{"name": "hwm", "local_model": false}"#).unwrap();
    assert_eq!(hwm.name(), "hwm");
    assert_eq!(hwm.aux_loss_names(), ["sem", "cons"]);
    let e2e: AgentConfig =
        serde_json::from_str(r#"{"name": "ppo_e2e", "encoder": {"backbone": "resnet18_trunc"}}"#)
            .unwrap();
    assert_eq!(e2e.name(), "ppo_e2e");
    assert!(e2e.aux_loss_names().is_empty());
    assert!(serde_json::from_str::<AgentConfig>(r#"{"name": "hwm", "typo": 1}"#).is_err());
    let cfg = HwmConfig::default();
    let back: HwmConfig = serde_json::from_str(&serde_json::to_string(&cfg).unwrap()).unwrap();
    assert_eq!(back, cfg);
}

#[test]
fn resnet_backbone_builds_and_acts() {
    let device = Device::flex();
    let spaces = synthetic::spaces(16);
    let mut cfg = PpoE2eConfig::default();
    cfg.encoder.backbone = hwmrl_agents::encoder::Backbone::Resnet18Trunc;
    cfg.encoder.hidden = 8;
    cfg.encoder.mlp = 16;
    let a = e2e(&cfg, &spaces, &device);
    let (obs, _) = synthetic::step(&spaces, 1, 0);
    let act = a.act(&obs, &[true], &mut a.new_memory(1), ActMode::Greedy);
    assert_eq!(act.heads[0].action.len(), 1);
}

#[test]
fn goal_bias_raises_only_the_goal_nodes_score() {
    let device = Device::flex();
    let scores = |goal_bias: f32| {
        let (a, spaces) = agent(
            &HwmConfig {
                goal_bias,
                ..small()
            },
            &device,
        );
        let mut memory = a.new_memory(2);
        memory.set_tracing(true);
        let (obs, _) = synthetic::step(&spaces, 2, 0);
        a.act(&obs, &[true; 2], &mut memory, ActMode::Greedy);
        memory.last_trace()[0].score.clone()
    };
    let (plain, biased) = (scores(0.0), scores(3.0));
    assert!(
        (biased[0] - plain[0] - 3.0).abs() < 1e-4,
        "{plain:?} vs {biased:?}"
    );
    assert_eq!(plain[1..], biased[1..]);
}

/// Eq. 8's `errors` grades with `reach` while acting; with `surprise` nothing is read.
/// `ppo_e2e` reads no info at all.
#[test]
fn agents_read_no_info_beyond_what_they_declare() {
    let device = Device::flex();
    let mut cfg = small();
    cfg.adapt = Adapt::Errors;
    let (errors, spaces) = agent(&cfg, &device);
    acting_reads_only_what_it_declares(&errors, &spaces);
    let acting = errors.info_read(Phase::Acting);
    assert!(acting.reads("reach") && !acting.reads("target_risk"));
    cfg.adapt = Adapt::Surprise;
    let (surprise, _) = agent(&cfg, &device);
    assert_eq!(surprise.info_read(Phase::Acting), InfoRead::Only(vec![]));
    acting_reads_only_what_it_declares(&surprise, &spaces);

    let e2e_cfg = PpoE2eConfig {
        encoder: small().encoder,
        ..PpoE2eConfig::default()
    };
    let e2e = e2e(&e2e_cfg, &spaces, &device);
    assert_eq!(e2e.info_read(Phase::Training), InfoRead::Only(vec![]));
    training_reads_only_what_it_declares(&e2e, &spaces);
    acting_reads_only_what_it_declares(&e2e, &spaces);
}
