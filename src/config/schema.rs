//! The experiment schema: every key a config file may hold, with its default and its checks.
//! This file is the one place the schema is documented (README links here).

use std::collections::BTreeMap;

use hwmrl_agents::AgentConfig;
use hwmrl_envs::nav::NavConfig;
use serde::{Deserialize, Serialize};

use hwmrl_envs::check::{at_least_one, check, non_negative, positive, tagged, unit, within};

use super::loader::{Invalid, Validate};
use crate::device::DeviceName;

/// A whole experiment.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Experiment {
    /// Seeds envs, network initialisation and action sampling.
    pub seed: u64,
    pub env: EnvConfig,
    /// `name` picks the agent (`mlp`, `gru`, …); other keys configure it.
    pub agent: AgentConfig,
    pub trainer: TrainerConfig,
    pub curriculum: Curriculum,
    /// Weight of each auxiliary loss the agent defines (λ1–λ4 for the navigation agent). A
    /// null weight drops one that an included file set (`cons: null`), a null map all of them.
    #[serde(deserialize_with = "weights")]
    pub loss_weights: BTreeMap<String, f64>,
    pub logging: LoggingConfig,
    /// Greedy episodes on the validation split during training (off by default).
    pub validation: ValidationConfig,
    /// Where the networks run: `flex` (burn's CPU backend) or `wgpu` ([`crate::device`]).
    /// Not written when `flex`, so stored configs from before the key read the same.
    #[serde(skip_serializing_if = "is_flex")]
    pub device: DeviceName,
}

fn is_flex(d: &DeviceName) -> bool {
    *d == DeviceName::Flex
}

/// `loss_weights` without its null entries: an agent without one of the losses of the config it
/// includes drops that weight, as a null map drops every weight.
fn weights<'de, D: serde::Deserializer<'de>>(d: D) -> Result<BTreeMap<String, f64>, D::Error> {
    let written: Option<BTreeMap<String, Option<f64>>> = Option::deserialize(d)?;
    Ok(written
        .unwrap_or_default()
        .into_iter()
        .filter_map(|(name, w)| Some((name, w?)))
        .collect())
}

/// Which environment, how many copies, on how many threads. `id` picks the env, as `name`
/// picks the agent; each env's own settings sit under a key of their own (`cartpole`, `nav`).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "id")]
#[allow(clippy::large_enum_variant)] // read once per run; boxing would only add noise
pub enum EnvConfig {
    #[serde(rename = "CartPole-v1")]
    CartPole(CartPoleEnv),
    /// The navigation world.
    #[serde(rename = "nav")]
    Nav(NavEnv),
}

impl<'de> Deserialize<'de> for EnvConfig {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let (id, rest) = tagged::split(deserializer, "id", &["CartPole-v1", "nav"])?;
        match id.as_str() {
            "CartPole-v1" => tagged::variant(rest).map(EnvConfig::CartPole),
            _ => tagged::variant(rest).map(EnvConfig::Nav),
        }
    }
}

impl Default for EnvConfig {
    fn default() -> Self {
        EnvConfig::CartPole(CartPoleEnv::default())
    }
}

/// Most env copies a config may ask for (each holds a world and its buffers).
pub const MAX_ENVS: usize = 1024;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CartPoleEnv {
    pub num_envs: usize,
    /// Worker threads stepping the envs; 0 = one per core.
    pub threads: usize,
    pub cartpole: CartPoleConfig,
}

impl Default for CartPoleEnv {
    fn default() -> Self {
        Self {
            num_envs: 8,
            threads: 1,
            cartpole: CartPoleConfig::default(),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NavEnv {
    pub num_envs: usize,
    /// Worker threads stepping the envs; 0 = one per core.
    pub threads: usize,
    /// `hwmrl_envs::nav::NavConfig` documents every key (scene family and split, resolution,
    /// obstacles, rewards, labels).
    pub nav: NavConfig,
}

impl Default for NavEnv {
    fn default() -> Self {
        Self {
            num_envs: 8,
            threads: 1,
            nav: NavConfig::default(),
        }
    }
}

impl EnvConfig {
    /// The `id` this env is picked by.
    pub fn id(&self) -> &'static str {
        match self {
            EnvConfig::CartPole(_) => "CartPole-v1",
            EnvConfig::Nav(_) => "nav",
        }
    }

    pub fn num_envs(&self) -> usize {
        match self {
            EnvConfig::CartPole(c) => c.num_envs,
            EnvConfig::Nav(c) => c.num_envs,
        }
    }

    pub fn threads(&self) -> usize {
        match self {
            EnvConfig::CartPole(c) => c.threads,
            EnvConfig::Nav(c) => c.threads,
        }
    }

    /// The navigation world's settings, when this is the navigation env.
    pub fn nav(&self) -> Option<&NavConfig> {
        match self {
            EnvConfig::Nav(c) => Some(&c.nav),
            EnvConfig::CartPole(_) => None,
        }
    }
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CartPoleConfig {
    /// Hide the velocities (x_dot, θ_dot), so that a policy needs memory.
    pub mask_velocity: bool,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Schedule {
    Constant,
    /// From the initial value down to 0 at the end of training (SB3's `lin_`).
    #[default]
    Linear,
}

impl Schedule {
    /// The value at `progress` ∈ [0, 1] of training.
    pub fn at(self, initial: f64, progress: f64) -> f64 {
        match self {
            Schedule::Constant => initial,
            Schedule::Linear => initial * (1.0 - progress),
        }
    }
}

/// PPO's hyper-parameters (names as Stable-Baselines3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainerConfig {
    pub total_steps: u64,
    /// Rollout length per env.
    pub n_steps: usize,
    /// Samples per minibatch.
    pub batch_size: usize,
    pub n_epochs: usize,
    pub gamma: f64,
    pub gae_lambda: f64,
    pub learning_rate: f64,
    pub lr_schedule: Schedule,
    pub clip_range: f64,
    pub clip_schedule: Schedule,
    /// Clip the value change per update (None: no value clipping).
    pub clip_range_vf: Option<f64>,
    pub ent_coef: f64,
    /// Per-head entropy coefficients in place of `ent_coef`, by head name (`hwm`: `high`,
    /// `low`; `neural_slam`: `policy`, `global`; the flat agents' one head: `policy`), e.g. a
    /// head deciding rarely whose weak signal the entropy bonus would drown.
    pub head_ent_coef: BTreeMap<String, f64>,
    /// Every entropy coefficient (`ent_coef` and `head_ent_coef`) over training: `linear`
    /// ends with near-deterministic heads, so that greedy evaluation takes the actions that
    /// training sampled rather than breaking near-ties into loops.
    pub ent_schedule: Schedule,
    pub vf_coef: f64,
    /// Global gradient-norm clipping over all parameters.
    pub max_grad_norm: f64,
    /// Stop an update's epochs early when the approximate KL passes 1.5 × this.
    pub target_kl: Option<f64>,
    pub normalize_advantage: bool,
    pub adam_eps: f64,
    /// Recurrent agents: train on chunks of this many steps (None: whole rollouts).
    pub seq_len: Option<usize>,
    /// Write a checkpoint every this many updates (and at the end).
    pub checkpoint_every: usize,
    /// Keep only the newest this many checkpoints (the latest is always kept).
    pub keep_checkpoints: usize,
    /// Episodes averaged in `rollout/ep_rew_mean` and the curriculum's windows.
    pub stats_window: usize,
}

impl Default for TrainerConfig {
    fn default() -> Self {
        Self {
            total_steps: 100_000,
            n_steps: 2048,
            batch_size: 64,
            n_epochs: 10,
            gamma: 0.99,
            gae_lambda: 0.95,
            learning_rate: 3e-4,
            lr_schedule: Schedule::Constant,
            clip_range: 0.2,
            clip_schedule: Schedule::Constant,
            clip_range_vf: None,
            ent_coef: 0.0,
            head_ent_coef: BTreeMap::new(),
            ent_schedule: Schedule::Constant,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            target_kl: None,
            normalize_advantage: true,
            adam_eps: 1e-5,
            seq_len: None,
            checkpoint_every: 50,
            keep_checkpoints: 3,
            stats_window: 100,
        }
    }
}

/// A list of stages; each overrides env settings until its rule says to advance.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Curriculum {
    pub stages: Vec<Stage>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stage {
    pub name: String,
    /// Merged onto the `env` section while the stage lasts (e.g. `{nav: {obstacles: {preset: mild}}}`).
    #[serde(default)]
    pub env: serde_yaml::Value,
    /// When to move to the next stage; the last stage may omit it.
    #[serde(default)]
    pub until: Option<Advance>,
}

/// An advance rule: exactly one of `env_steps`, `success_rate` or `mean_return`, e.g.
/// `{env_steps: 100000}` or `{success_rate: 0.6, window: 100}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Advance {
    /// After this many env steps spent in the stage.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub env_steps: Option<u64>,
    /// When the success rate over the last `window` episodes of the stage reaches this.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub success_rate: Option<f64>,
    /// When the mean return over the last `window` episodes of the stage reaches this.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean_return: Option<f64>,
    #[serde(default = "default_window")]
    pub window: usize,
}

fn default_window() -> usize {
    100
}

/// The one rule an `Advance` holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rule {
    EnvSteps(u64),
    SuccessRate(f64),
    MeanReturn(f64),
}

impl Advance {
    pub fn rule(&self) -> Option<Rule> {
        match (self.env_steps, self.success_rate, self.mean_return) {
            (Some(n), None, None) => Some(Rule::EnvSteps(n)),
            (None, Some(t), None) => Some(Rule::SuccessRate(t)),
            (None, None, Some(t)) => Some(Rule::MeanReturn(t)),
            _ => None,
        }
    }
}

/// Validation during training ([`crate::validation`]): every `every_steps` env steps, the
/// current policy plays `episodes` greedy episodes of each scenario on the validation split,
/// from `seed` (so every run sees the same episodes), in envs of its own.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ValidationConfig {
    /// Env steps between validations; 0 switches validation off.
    pub every_steps: u64,
    pub episodes: usize,
    pub seed: u64,
    /// `stage` (the current curriculum stage's env) or a navigation obstacle preset
    /// (`static`, `mild`, `dense`: the base env with that preset). The first is the headline
    /// scenario, logged as `val/sr`, `val/spl`, `val/cr`; each is also logged as
    /// `val/NAME/sr` etc.
    pub scenarios: Vec<String>,
}

impl Default for ValidationConfig {
    fn default() -> Self {
        Self {
            every_steps: 0,
            episodes: 100,
            seed: 0,
            scenarios: vec!["dense".into(), "stage".into()],
        }
    }
}

/// The scenario names `validation.scenarios` takes besides `stage`.
pub const PRESET_SCENARIOS: [&str; 3] = ["static", "mild", "dense"];

impl ValidationConfig {
    pub fn enabled(&self) -> bool {
        self.every_steps > 0
    }

    /// Range checks; keys relative to the `validation` section.
    fn check(&self, env: &EnvConfig) -> Result<(), Invalid> {
        if !self.enabled() {
            return Ok(());
        }
        within("episodes", self.episodes, 1, 1 << 20)?;
        check(!self.scenarios.is_empty(), "scenarios", || {
            "must name at least one scenario".into()
        })?;
        for (i, name) in self.scenarios.iter().enumerate() {
            let preset = PRESET_SCENARIOS.contains(&name.as_str());
            check(name == "stage" || preset, &format!("scenarios.{i}"), || {
                format!("unknown scenario `{name}` (stage, static, mild, dense)")
            })?;
            check(
                !preset || env.nav().is_some(),
                &format!("scenarios.{i}"),
                || {
                    format!(
                        "`{name}` is a navigation preset; env `{}` takes `stage` only",
                        env.id()
                    )
                },
            )?;
            check(
                !self.scenarios[..i].contains(name),
                &format!("scenarios.{i}"),
                || format!("`{name}` is listed twice"),
            )?;
        }
        Ok(())
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoggingConfig {
    /// Write TensorBoard event files into the run directory.
    pub tensorboard: bool,
    /// Log every this many updates.
    pub log_every: usize,
    /// `auto` (a progress bar on a terminal, log lines otherwise), `bar` or `lines`.
    pub progress: Progress,
}

impl Default for LoggingConfig {
    fn default() -> Self {
        Self {
            tensorboard: true,
            log_every: 1,
            progress: Progress::Auto,
        }
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Progress {
    #[default]
    Auto,
    Bar,
    Lines,
}

impl Validate for TrainerConfig {
    fn validate(&self) -> Result<(), Invalid> {
        self.check().map_err(|e| e.under("trainer"))
    }
}

impl TrainerConfig {
    /// Range checks; keys relative to the `trainer` section.
    fn check(&self) -> Result<(), Invalid> {
        check(self.total_steps >= 1, "total_steps", || {
            "must be >= 1, got 0".into()
        })?;
        within("n_steps", self.n_steps, 1, 1 << 20)?;
        within("batch_size", self.batch_size, 1, 1 << 20)?;
        within("n_epochs", self.n_epochs, 1, 1000)?;
        unit("gamma", self.gamma)?;
        unit("gae_lambda", self.gae_lambda)?;
        positive("learning_rate", self.learning_rate)?;
        positive("clip_range", self.clip_range)?;
        if let Some(c) = self.clip_range_vf {
            positive("clip_range_vf", c)?;
        }
        non_negative("ent_coef", self.ent_coef)?;
        // The names are checked against the built agent's heads (`preflight`).
        for (name, &c) in &self.head_ent_coef {
            non_negative(&format!("head_ent_coef.{name}"), c)?;
        }
        non_negative("vf_coef", self.vf_coef)?;
        positive("max_grad_norm", self.max_grad_norm)?;
        if let Some(k) = self.target_kl {
            positive("target_kl", k)?;
        }
        positive("adam_eps", self.adam_eps)?;
        if let Some(l) = self.seq_len {
            at_least_one("seq_len", l)?;
            check(self.n_steps.is_multiple_of(l), "seq_len", || {
                format!("must divide trainer.n_steps ({}), got {l}", self.n_steps)
            })?;
        }
        at_least_one("checkpoint_every", self.checkpoint_every)?;
        at_least_one("keep_checkpoints", self.keep_checkpoints)?;
        within("stats_window", self.stats_window, 1, 1 << 20)
    }
}

impl EnvConfig {
    /// Range checks; keys relative to the `env` section.
    pub fn check(&self) -> Result<(), Invalid> {
        within("num_envs", self.num_envs(), 1, MAX_ENVS)?;
        within("threads", self.threads(), 0, 256)?;
        match self {
            EnvConfig::CartPole(_) => Ok(()),
            EnvConfig::Nav(c) => c.nav.validate().map_err(|e| e.under("nav")),
        }
    }
}

impl Validate for Experiment {
    fn validate(&self) -> Result<(), Invalid> {
        self.env.check().map_err(|e| e.under("env"))?;
        self.agent.validate().map_err(|e| e.under("agent"))?;
        self.trainer.validate()?;
        check(self.logging.log_every >= 1, "logging.log_every", || {
            "must be >= 1, got 0".into()
        })?;
        self.check_loss_weights()?;
        check(self.device.built(), "device", || {
            "this hwmrl was built without `wgpu` (cargo build --release --features wgpu)".into()
        })?;
        self.validation
            .check(&self.env)
            .map_err(|e| e.under("validation"))?;
        for (i, stage) in self.curriculum.stages.iter().enumerate() {
            stage.check(i, self.curriculum.stages.len())?;
            crate::curriculum::stage_env(&self.env, &self.curriculum, i)?;
        }
        Ok(())
    }
}

impl Experiment {
    fn check_loss_weights(&self) -> Result<(), Invalid> {
        let known = self.agent.aux_loss_names();
        for (name, &w) in &self.loss_weights {
            let key = format!("loss_weights.{name}");
            check(known.contains(&name.as_str()), &key, || {
                format!(
                    "agent `{}` has no auxiliary loss `{name}` (it has: {})",
                    self.agent.name(),
                    list(&known)
                )
            })?;
            non_negative(&key, w)?;
        }
        Ok(())
    }
}

impl Stage {
    /// The stage's own keys: what it may override and its rule (stage `index` of `count`).
    fn check(&self, index: usize, count: usize) -> Result<(), Invalid> {
        let at = format!("curriculum.stages.{index}");
        for fixed in ["id", "num_envs"] {
            check(
                self.env.get(fixed).is_none(),
                &format!("{at}.env.{fixed}"),
                || "is fixed for the whole run; a stage may change env settings only".into(),
            )?;
        }
        let key = format!("{at}.until");
        let Some(until) = &self.until else {
            return check(index + 1 == count, &key, || {
                "only the last stage may omit `until`".into()
            });
        };
        let rule = until.rule().ok_or_else(|| {
            Invalid::new(
                &key,
                "give exactly one of env_steps, success_rate, mean_return",
            )
        })?;
        match rule {
            Rule::EnvSteps(n) => check(n >= 1, &format!("{key}.env_steps"), || {
                "must be >= 1, got 0".into()
            })?,
            Rule::SuccessRate(t) => unit(&format!("{key}.success_rate"), t)?,
            Rule::MeanReturn(t) => check(t.is_finite(), &format!("{key}.mean_return"), || {
                format!("must be finite, got {t}")
            })?,
        }
        within(&format!("{key}.window"), until.window, 1, 1 << 20)
    }
}

fn list(names: &[&str]) -> String {
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}
