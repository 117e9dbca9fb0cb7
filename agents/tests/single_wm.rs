//! The single-level world model on the synthetic rollout: it is `ppo_e2e` plus prediction
//! heads and nothing else, it learns from `hwm`'s labels, and each loss trains what it should.

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::GradientsParams;
use burn::prelude::*;
use hwmrl_agents::hwm::{HwmAgent, HwmConfig};
use hwmrl_agents::init::seeded;
use hwmrl_agents::ppo_e2e::{PpoE2eAgent, PpoE2eConfig};
use hwmrl_agents::single_wm::{SingleWmAgent, SingleWmConfig};
use hwmrl_agents::tensor::to_vec;
use hwmrl_agents::{Agent, AgentConfig, Evaluation, Phase, Spaces};
use hwmrl_envs::InfoRead;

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
const SEED: u64 = 11;

fn small() -> SingleWmConfig {
    let mut c = SingleWmConfig::default();
    c.encoder.hidden = 16;
    c.encoder.mlp = 32;
    c.encoder.embed = 8;
    c.encoder.tracks.hidden = 8;
    c.head_hidden = 12;
    c
}

fn agent(cfg: &SingleWmConfig, device: &Device) -> (SingleWmAgent, Spaces) {
    let spaces = synthetic::spaces(SIDE);
    let a = seeded(device, SEED, || SingleWmAgent::new(cfg, &spaces, device)).expect("fits");
    (a, spaces)
}

/// Every float parameter's path and size.
#[derive(Default)]
struct Names {
    path: Vec<String>,
    params: Vec<(String, usize)>,
}

impl ModuleVisitor for Names {
    fn enter_module(&mut self, name: &str, _container: &str) {
        self.path.push(name.to_owned());
    }
    fn exit_module(&mut self, _name: &str, _container: &str) {
        self.path.pop();
    }
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let n = param.val().shape().num_elements();
        self.params.push((self.path.join("."), n));
    }
}

fn names<M: Module>(m: &M) -> Vec<(String, usize)> {
    let mut v = Names::default();
    m.visit(&mut v);
    v.params
}

#[test]
fn it_is_ppo_e2e_plus_the_prediction_heads_and_nothing_else() {
    let device = Device::flex();
    let cfg = small();
    let (a, spaces) = agent(&cfg, &device);
    let params = names(&a);
    let under = |prefix: &str| -> Vec<&(String, usize)> {
        params
            .iter()
            .filter(|(p, _)| p.starts_with(prefix))
            .collect()
    };
    assert_eq!(under("base.").len() + under("world.").len(), params.len());
    for (path, _) in &params {
        for part in ["gat", "graph", "high", "low", "local", "global"] {
            assert!(!path.contains(part), "{path}");
        }
    }
    // The heads, layer by layer: K·d latents, 8 feasibilities, one risk, 4×4 cells × 16 classes.
    let (d, k, h) = (16, cfg.horizon, cfg.head_hidden);
    let linear = |i: usize, o: usize| i * o + o;
    let heads = [
        ("world.latent", linear(d, k * d)),
        ("world.reach", linear(d, h) + linear(h, 8)),
        ("world.risk", linear(d, h) + linear(h, 1)),
        ("world.semantic", linear(d, 4 * 4 * 16)),
    ];
    for (head, count) in heads {
        let got: usize = under(&format!("{head}.")).iter().map(|(_, n)| n).sum();
        assert_eq!(got, count, "{head}");
    }
    let world: usize = heads.iter().map(|(_, n)| n).sum();
    assert_eq!(under("world.").len(), 2 + 4 + 4 + 2);
    // The rest is ppo_e2e's, drawn identically from the same seed.
    let e2e_cfg = PpoE2eConfig {
        encoder: cfg.encoder.clone(),
        ..PpoE2eConfig::default()
    };
    let e2e = seeded(&device, SEED, || {
        PpoE2eAgent::new(&e2e_cfg, &spaces, &device)
    })
    .unwrap();
    assert_eq!(a.num_params(), e2e.num_params() + world);
    let flat = |m: &PpoE2eAgent| -> Vec<f32> {
        let mut v = Values(Vec::new());
        m.visit(&mut v);
        v.0
    };
    assert_eq!(flat(&a.base), flat(&e2e));
}

struct Values(Vec<f32>);

impl ModuleVisitor for Values {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        self.0.extend(to_vec(param.val().flatten::<1>(0, D - 1)));
    }
}

#[test]
fn each_loss_moves_only_its_head_and_the_shared_state() {
    let device = Device::flex().autodiff();
    let (a, spaces) = agent(&small(), &device);
    let batch = train_batch(&a, &spaces, 12, 2, 100);
    // One backward per evaluation: burn keeps no graph for a second one.
    let grads = |pick: &dyn Fn(&Evaluation) -> Tensor<1>| {
        let t = pick(&a.evaluate(&batch));
        GradientsParams::from_grads(t.sum().backward(), &a)
    };
    let w = &a.world;
    type Moved<'a> = &'a dyn Fn(&GradientsParams) -> bool;
    let heads: [(&str, Moved); 4] = [
        ("latent", &|g| moved(&w.latent, g)),
        ("reach", &|g| moved(&w.reach, g)),
        ("risk", &|g| moved(&w.risk, g)),
        ("sem", &|g| moved(&w.semantic, g)),
    ];
    for (name, _) in &heads {
        let g = grads(&|e| loss(e, name).clone());
        assert!(moved(&a.base.encoder, &g), "{name} trains the state");
        assert!(
            !moved(&a.base.policy, &g) && !moved(&a.base.value, &g),
            "{name}"
        );
        for (other, moves) in &heads {
            assert_eq!(moves(&g), other == name, "{name} and the {other} head");
        }
    }
    // The PPO terms train the actor-critic and the state, and no prediction head.
    let policy = grads(&|e| e.heads[0].log_prob.clone());
    assert!(moved(&a.base.policy, &policy) && moved(&a.base.encoder, &policy));
    assert!(!moved(&a.base.value, &policy) && !moved(w, &policy));
    let value = grads(&|e| e.heads[0].value.clone());
    assert!(moved(&a.base.value, &value) && !moved(&a.base.policy, &value));
    assert!(!moved(w, &value));
}

#[test]
fn evaluate_reproduces_act_and_the_labels_follow_eq_4() {
    let device = Device::flex();
    let (a, spaces) = agent(&small(), &device);
    // Resets every 5 steps restart the GRU inside the sequences.
    let (batch, stored) = rollout(&a, &spaces, 12, 2, 5);
    let eval = a.evaluate(&batch);
    let evaluated = to_vec(eval.heads[0].log_prob.clone());
    for (x, y) in stored[0].iter().zip(&evaluated) {
        assert!((x - y).abs() < 1e-4, "act {x} vs evaluate {y}");
    }
    let names: Vec<&str> = eval.aux_losses.iter().map(|(n, _)| *n).collect();
    assert_eq!(names, a.aux_loss_names());
    assert_eq!(names, ["sem", "reach", "risk", "latent"]);
    for (n, l) in &eval.aux_losses {
        assert!(
            to_vec(l.clone())[0].is_finite() && to_vec(l.clone())[0] > 0.0,
            "{n}"
        );
    }
    let metrics: Vec<&str> = eval.aux_metrics.iter().map(|(n, _)| *n).collect();
    assert_eq!(
        metrics,
        ["reach_auc", "reach_base_loss", "risk_acc", "risk_auc"]
    );

    let field = |b: &hwmrl_agents::TrainBatch, space: &hwmrl_envs::ObsSpace, n: &str| {
        b.labels.fields[space.index_of(n).unwrap()].to_f32()
    };
    // Eq. 4 along the path: env 0 touches a moving obstacle at step 6 only; K = 5; one
    // episode of 10 steps.
    let one = train_batch(&a, &spaces, 10, 1, 100);
    assert_eq!(
        field(&one, &a.label_space(), "risk"),
        [0., 0., 1., 1., 1., 1., 1., 0., 0., 0.]
    );
    assert_eq!(
        field(&one, &a.label_space(), "risk_mask"),
        [1., 1., 1., 1., 1., 1., 1., 0., 0., 0.]
    );
    // The same rollout's latent masks under hwm (same K).
    let hcfg = HwmConfig {
        encoder: small().encoder,
        ..HwmConfig::default()
    };
    let h = seeded(&device, SEED, || HwmAgent::new(&hcfg, &spaces, &device)).unwrap();
    let hb = train_batch(&h, &spaces, 12, 2, 5);
    let ours = field(&batch, &a.label_space(), "latent_mask");
    assert_eq!(ours, field(&hb, &h.label_space(), "latent_mask"));
    assert!(ours.iter().any(|&v| v > 0.5), "latent_mask has positives");
    // The latent targets are the states act reached: step t's first target is z_{t+1}.
    let (z, target) = (
        batch.extras.fields[a.extras_space().index_of("z").unwrap()].to_f32(),
        field(&batch, &a.label_space(), "latent_target"),
    );
    let (d, k, envs) = (16, 5, 2);
    for e in 0..envs {
        let row = |t: usize| t * envs + e;
        assert_eq!(
            &target[row(2) * k * d..row(2) * k * d + d],
            &z[row(3) * d..row(3) * d + d]
        );
    }
}

#[test]
fn configs_parse_by_name_and_check_their_keys() {
    let c: AgentConfig = serde_json::from_str(r#"{"name": "single_wm", "horizon": 3}"#).unwrap();
    assert_eq!(c.name(), "single_wm");
    assert_eq!(c.aux_loss_names(), ["sem", "reach", "risk", "latent"]);
    assert!(serde_json::from_str::<AgentConfig>(r#"{"name": "single_wm", "gat_out": 8}"#).is_err());
    let bad: AgentConfig = serde_json::from_str(r#"{"name": "single_wm", "horizon": 0}"#).unwrap();
    assert_eq!(bad.validate().unwrap_err().key, "horizon");
    let bad: AgentConfig =
        serde_json::from_str(r#"{"name": "single_wm", "encoder": {"tracks": {"hidden": 0}}}"#)
            .unwrap();
    assert_eq!(bad.validate().unwrap_err().key, "encoder.tracks.hidden");
}

/// Its labels are read only to train, and nothing else (the target rings are `hwm`'s).
#[test]
fn it_reads_its_labels_only_to_train() {
    let (a, spaces) = agent(&small(), &Device::flex());
    assert!(!a.info_read(Phase::Training).reads("target_risk"));
    training_reads_only_what_it_declares(&a, &spaces);
    assert_eq!(a.info_read(Phase::Acting), InfoRead::Only(vec![]));
    acting_reads_only_what_it_declares(&a, &spaces);
}
