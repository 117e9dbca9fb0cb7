//! The single-level world-model agent: `ppo_e2e`'s encoder and flat actor-critic, with the
//! auxiliary predictions read off the same GRU state, trained by `hwm`'s losses on `hwm`'s labels.

use burn::prelude::*;
use hwmrl_envs::{Buffer, DType, FieldSpec, InfoRead, ObsBatch, ObsSpace};

use super::config::SingleWmConfig;
use super::predictions::Predictions;
use crate::agent::{Act, ActMode, Agent, Evaluation, HeadSpec, Phase, RolloutView, TrainBatch};
use crate::distribution::log_prob_entropy;
use crate::encoder::EncoderError;
use crate::gru::Hidden;
use crate::hwm::global_model::{semantic_classes, semantic_loss};
use crate::hwm::labels::{label_fields, rollout_label_batches, LabelSources};
use crate::hwm::losses::{latent_loss, reach_loss, risk_loss, Metrics};
use crate::ppo_e2e::{PpoE2eAgent, PpoE2eConfig};
use crate::spaces::Spaces;
use crate::tensor::{device_of, field_tensor};

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SingleWmError {
    #[error(transparent)]
    Encoder(#[from] EncoderError),
    #[error("info field `{0}` is missing (needed by the `{1}` loss)")]
    Missing(&'static str, &'static str),
    #[error("info field `semantic` has shape {0:?}, expected [H, W] like the image")]
    Semantic(Vec<usize>),
}

/// Where the info fields the labels come from sit.
#[derive(Clone, Debug, PartialEq)]
struct InfoFields {
    semantic: usize,
    reach: usize,
    contact_moving: usize,
    d_obs: usize,
}

impl InfoFields {
    fn find(info: &ObsSpace) -> Result<Self, SingleWmError> {
        let idx = |n, by| info.index_of(n).ok_or(SingleWmError::Missing(n, by));
        Ok(Self {
            semantic: idx("semantic", "sem")?,
            reach: idx("reach", "reach")?,
            contact_moving: idx("contact_moving", "risk")?,
            d_obs: idx("d_obs", "risk")?,
        })
    }
}

#[derive(Module, Debug)]
pub struct SingleWmAgent {
    /// The encoder and the flat actor-critic.
    pub base: PpoE2eAgent,
    pub world: Predictions,
    #[module(skip)]
    cfg: SingleWmConfig,
    #[module(skip)]
    info: InfoFields,
}

/// The extras field holding z_t, after `ppo_e2e`'s `h0`.
const Z: usize = 1;

impl SingleWmAgent {
    pub fn new(
        cfg: &SingleWmConfig,
        spaces: &Spaces,
        device: &Device,
    ) -> Result<Self, SingleWmError> {
        let info = InfoFields::find(&spaces.info)?;
        let base_cfg = PpoE2eConfig {
            encoder: cfg.encoder.clone(),
            action_prior: cfg.action_prior.clone(),
            stop_gate: cfg.stop_gate,
            success_distance: cfg.success_distance,
        };
        let base = PpoE2eAgent::new(&base_cfg, spaces, device)?;
        let f = base.encoder.fields();
        let shape = &spaces.info.fields[info.semantic].shape;
        if shape[..] != [f.height, f.width] {
            return Err(SingleWmError::Semantic(shape.clone()));
        }
        let world = Predictions::new(
            base.encoder.hidden(),
            cfg.horizon,
            spaces.info.fields[info.reach].len(),
            (cfg.sem_grid, cfg.num_categories),
            cfg.head_hidden,
            device,
        );
        Ok(Self {
            base,
            world,
            cfg: cfg.clone(),
            info,
        })
    }

    fn dz(&self) -> usize {
        self.base.encoder.hidden()
    }

    /// The auxiliary losses (in `aux_loss_names` order) and their metrics, from the states `h`.
    fn aux_losses(
        &self,
        h: Tensor<2>,
        batch: &TrainBatch,
    ) -> (Vec<(&'static str, Tensor<1>)>, Metrics) {
        let device = device_of(self);
        let (rows, k) = (batch.len(), self.cfg.horizon);
        let p = self.world.forward(h);
        let f = self.base.encoder.fields();
        let classes = semantic_classes(
            &batch.info.fields[self.info.semantic].to_f32(),
            f.height,
            f.width,
            self.cfg.sem_grid,
            self.cfg.num_categories,
        );
        let label = |name: &str| {
            let i = self.label_space().index_of(name).expect("a label field");
            field_tensor(&batch.labels, i, 1.0, &device)
        };
        let column = |name| label(name).reshape([rows]);
        let mut metrics = Metrics::new();
        let reach = batch.info.fields[self.info.reach].to_f32();
        let losses = vec![
            ("sem", semantic_loss(p.semantic, &classes)),
            ("reach", reach_loss(p.feasibility, &reach, &mut metrics)),
            (
                "risk",
                risk_loss(p.risk, column("risk"), column("risk_mask"), &mut metrics),
            ),
            (
                "latent",
                latent_loss(
                    p.latents,
                    label("latent_target"),
                    label("latent_mask").reshape([rows, k]),
                ),
            ),
        ];
        (losses, metrics)
    }
}

impl Agent for SingleWmAgent {
    type Memory = Hidden;

    fn heads(&self) -> Vec<HeadSpec> {
        self.base.heads()
    }

    fn recurrent(&self) -> bool {
        true
    }

    fn aux_loss_names(&self) -> Vec<&'static str> {
        self.cfg.aux_loss_names()
    }

    /// The fields its losses' labels come from, only to train.
    fn info_read(&self, phase: Phase) -> InfoRead {
        match phase {
            Phase::Training => InfoRead::Only(vec!["semantic", "reach", "contact_moving", "d_obs"]),
            Phase::Acting => InfoRead::Only(vec![]),
        }
    }

    /// `ppo_e2e`'s `h0` and z_t, the state after the step (the future-latent targets).
    fn extras_space(&self) -> ObsSpace {
        let mut space = self.base.extras_space();
        space
            .fields
            .push(FieldSpec::new("z", &[self.dz()], DType::F32));
        space
    }

    fn label_space(&self) -> ObsSpace {
        ObsSpace::new(label_fields(self.cfg.horizon, self.dz(), true))
    }

    fn new_memory(&self, num_envs: usize) -> Hidden {
        self.base.new_memory(num_envs)
    }

    fn act(&self, obs: &ObsBatch, starts: &[bool], memory: &mut Hidden, mode: ActMode) -> Act {
        let mut act = self.base.act(obs, starts, memory, mode);
        // The memory now holds the states after this step.
        act.extras.fields.push(Buffer::F32(memory.values.clone()));
        act.extras.row_lens.push(self.dz());
        act
    }

    fn values(&self, obs: &ObsBatch, envs: &[usize], memory: &Hidden) -> Vec<Vec<f32>> {
        self.base.values(obs, envs, memory)
    }

    fn build_labels(&self, rollout: &RolloutView) -> Vec<ObsBatch> {
        let sources = LabelSources {
            contact_moving: self.info.contact_moving,
            d_obs: self.info.d_obs,
            tau_d: self.cfg.tau_d,
            z: Z,
            d: self.dz(),
            horizon: self.cfg.horizon,
        };
        rollout_label_batches(rollout, &sources, &self.label_space())
    }

    fn evaluate(&self, batch: &TrainBatch) -> Evaluation {
        let h = self.base.states(batch);
        let (logits, value) = self.base.heads_of(h.clone());
        let logits = self.base.gated(logits, &batch.obs);
        let (log_prob, entropy) = log_prob_entropy(logits, &batch.actions[0]);
        let (aux_losses, aux_metrics) = self.aux_losses(h, batch);
        Evaluation {
            aux_losses,
            aux_metrics,
            ..Evaluation::single_head(log_prob, entropy, value)
        }
    }
}
