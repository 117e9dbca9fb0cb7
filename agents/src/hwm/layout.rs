//! Where the env fields HWM reads sit, looked up by name once when the agent is built.

use super::config::HwmConfig;
use crate::encoder::EncoderError;
use crate::spaces::Spaces;

const RINGS: &str = "the local model's heads; set env.nav.target_rings";

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HwmError {
    #[error(transparent)]
    Encoder(#[from] EncoderError),
    #[error("field `{0}` is missing (needed by {1})")]
    Missing(&'static str, &'static str),
}

/// Where the fields HWM reads sit in the env's spaces. Info indices are `usize::MAX` when the
/// component that reads them is switched off (`reach` is always read: L_cons masks with it).
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    pub alert: Option<usize>,
    pub semantic: usize,
    pub reach: usize,
    /// The env's target rings (`env.nav.target_rings`): the local model's labels.
    pub target_reach: usize,
    pub target_risk: usize,
    pub target_xy: usize,
    pub contact_moving: usize,
    pub d_obs: usize,
    pub num_actions: usize,
    pub d_action: usize,
    pub d_goal: usize,
}

impl Layout {
    pub fn find(cfg: &HwmConfig, spaces: &Spaces) -> Result<Self, HwmError> {
        let info =
            |name: &'static str, needed: bool, by: &'static str| match spaces.info.index_of(name) {
                Some(i) => Ok(i),
                None if !needed => Ok(usize::MAX),
                None => Err(HwmError::Missing(name, by)),
            };
        let obs_len = |name: &'static str| {
            spaces
                .obs
                .field(name)
                .map(|f| f.len())
                .ok_or(HwmError::Missing(name, "the encoder"))
        };
        Ok(Self {
            alert: spaces.obs.index_of("alert"),
            semantic: info("semantic", cfg.global_model, "the semantic head")?,
            reach: info("reach", true, "L_cons and eq. 8")?,
            target_reach: info("target_reach", cfg.local_model, RINGS)?,
            target_risk: info("target_risk", cfg.local_model, RINGS)?,
            target_xy: info("target_xy", cfg.local_model, RINGS)?,
            contact_moving: info("contact_moving", cfg.local_model, "the risk label")?,
            d_obs: info("d_obs", cfg.local_model, "the risk label")?,
            num_actions: spaces.num_actions(),
            d_action: obs_len("prev_action")?,
            d_goal: obs_len("goal")?,
        })
    }
}
