//! The experiment file: methods, seeds, scene families with overrides, the evaluation protocol
//! and the paper's numbers. Loaded with the config loader (includes, located errors); every
//! key is below.
//!
//! ```yaml
//! methods:                       # each a training config; the name is the row and folder
//!   - {name: hwm, config: configs/hwm_nav.yaml,
//!      paper: {apartment: {sr: {mean: 0.752, sd: 0.023}}}}
//!   - {name: ppo_e2e, config: configs/ppo_nav.yaml}
//!   - {name: full, config: configs/hwm_nav.yaml,
//!      results_from: table1/hwm} # the same training as another experiment's row: its
//!                                # cells are shared, not trained twice
//!   - {name: hwm_filter, config: configs/hwm_nav.yaml, runs_from: hwm,
//!      eval_set: {agent.risk_block: 0.98}}   # hwm's trained runs (trained once), evaluated
//!                                # with these agent keys; part of the cells' protocol
//! reference: hwm                 # Welch's p of every other method is against this one
//! seeds: [0, 1, 2, 3, 4]
//! set: {trainer.total_steps: 3000000}    # overrides of every cell (`--set` key paths)
//! families:                      # apartment, hm3d; each sets env.nav.family itself
//!   apartment: {}
//!   hm3d: {set: {env.nav.max_steps: 750}}
//! eval:
//!   split: test
//!   scenarios: [static, mild, dense]
//!   episodes: 200
//!   policy: greedy               # or sample
//!   seed: 1000                   # the same episodes for every method and seed
//!   headline: dense              # the paper's "dynamic scenes": its numbers and Fig. 3
//!   sweep: {scenario: dense, counts: [0, 2, 4, 6, 8, 10, 12, 14, 16], episodes: 50}
//! ```
//!
//! Method config paths are relative to the working directory, as `--config` is.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use hwmrl_envs::check::{at_least_one, check, Invalid};
use hwmrl_envs::nav::scene::{Family, Split};
use hwmrl_envs::nav::ObstaclePreset;
use serde::{Deserialize, Serialize};

use crate::config::{self, ConfigError, Loaded, Validate};
use crate::eval::EvalPolicy;

/// A whole experiment file.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExperimentSpec {
    pub methods: Vec<Method>,
    /// The method every other one is tested against (default: the first).
    pub reference: Option<String>,
    pub seeds: Vec<u64>,
    /// Overrides of every cell's config, `--set` key paths to values, applied in order.
    pub set: serde_yaml::Mapping,
    /// Scene families by name (`apartment`, `hm3d`) with their own overrides.
    pub families: BTreeMap<String, FamilySpec>,
    pub eval: EvalProtocol,
}

/// One row of the tables: a training config.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Method {
    /// The row's label and the results folder's name.
    pub name: String,
    pub config: PathBuf,
    /// The paper's numbers for this method, by family.
    #[serde(default)]
    pub paper: BTreeMap<String, PaperNumbers>,
    /// `EXPERIMENT/METHOD`: this row is that row of another experiment (the same config and
    /// evaluation protocol), so its cells live in that row's folders: trained once, counted
    /// in both reports. `experiment run` checks that a shared result matches this row.
    #[serde(default)]
    pub results_from: Option<String>,
    /// Another method of this file whose trained runs this one evaluates (with its own
    /// `eval_set`): the same training config, trained once. Its cells run after all others and
    /// train nothing. A run not on disk, not trained to the end, or not the one that method's
    /// result came from (another validation curve) fails the cell.
    #[serde(default)]
    pub runs_from: Option<String>,
    /// Overrides of the agent for evaluation only (`agent.` key paths, applied after the
    /// cell's own): how the trained policy acts, e.g. a filter on its own risk predictions.
    /// They are part of the cells' protocol, so a result evaluated otherwise is stale.
    #[serde(default)]
    pub eval_set: serde_yaml::Mapping,
}

impl Method {
    /// `EXPERIMENT/METHOD`: where this method's result folders (and run directories) are,
    /// below the results (runs) root.
    pub fn folder(&self, experiment: &str) -> PathBuf {
        match &self.results_from {
            Some(from) => PathBuf::from(from),
            None => Path::new(experiment).join(&self.name),
        }
    }
}

/// The paper's mean ± SD of each metric it reports (on the headline scenario).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PaperNumbers {
    pub sr: Option<MeanSd>,
    pub spl: Option<MeanSd>,
    pub cr: Option<MeanSd>,
}

impl PaperNumbers {
    pub fn get(&self, metric: Metric) -> Option<MeanSd> {
        match metric {
            Metric::Sr => self.sr,
            Metric::Spl => self.spl,
            Metric::Cr => self.cr,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeanSd {
    pub mean: f64,
    pub sd: f64,
}

/// The three metrics of the paper's tables.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Metric {
    Sr,
    Spl,
    Cr,
}

impl Metric {
    pub const ALL: [Metric; 3] = [Metric::Sr, Metric::Spl, Metric::Cr];

    /// The key of `eval --json` that holds it.
    pub fn key(self) -> &'static str {
        match self {
            Metric::Sr => "sr",
            Metric::Spl => "spl",
            Metric::Cr => "cr",
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            Metric::Sr => "SR",
            Metric::Spl => "SPL",
            Metric::Cr => "CR",
        }
    }
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FamilySpec {
    /// Overrides of this family's cells, after the experiment's own `set`.
    pub set: serde_yaml::Mapping,
}

/// How every cell is evaluated, the same for all methods.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvalProtocol {
    pub split: Split,
    /// Obstacle presets, one evaluation each.
    pub scenarios: Vec<ObstaclePreset>,
    /// Episodes per scenario and seed.
    pub episodes: usize,
    pub policy: EvalPolicy,
    /// Seed of the evaluation envs (and of sampling): the same episodes for every cell.
    pub seed: u64,
    /// The scenario of the paper's numbers and of the CR figure.
    pub headline: ObstaclePreset,
    pub sweep: Sweep,
}

impl Default for EvalProtocol {
    fn default() -> Self {
        Self {
            split: Split::Test,
            scenarios: vec![
                ObstaclePreset::Static,
                ObstaclePreset::Mild,
                ObstaclePreset::Dense,
            ],
            episodes: 200,
            policy: EvalPolicy::Greedy,
            seed: 1000,
            headline: ObstaclePreset::Dense,
            sweep: Sweep::default(),
        }
    }
}

/// The density sweep: the scenario's obstacles at each count of pedestrians.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Sweep {
    pub scenario: ObstaclePreset,
    /// Numbers of pedestrians; empty: no sweep.
    pub counts: Vec<usize>,
    pub episodes: usize,
}

impl Default for Sweep {
    fn default() -> Self {
        Self {
            scenario: ObstaclePreset::Dense,
            counts: (0..=16).step_by(2).collect(),
            episodes: 50,
        }
    }
}

/// Families an experiment may name, as `env.nav.family` spells them.
pub const FAMILIES: [&str; 2] = ["apartment", "hm3d"];

/// The family's `env.nav.family` value.
pub fn family_of(name: &str) -> Option<Family> {
    match name {
        "apartment" => Some(Family::Apartment),
        "hm3d" => Some(Family::Hm3d),
        _ => None,
    }
}

impl Validate for ExperimentSpec {
    fn validate(&self) -> Result<(), Invalid> {
        check(!self.methods.is_empty(), "methods", || {
            "must list at least one method".into()
        })?;
        self.check_methods()?;
        check(!self.seeds.is_empty(), "seeds", || {
            "must list at least one seed".into()
        })?;
        if let Some(i) = first_repeat(&self.seeds) {
            return Err(Invalid::new(
                format!("seeds.{i}"),
                format!("seed {} is listed twice", self.seeds[i]),
            ));
        }
        check(!self.families.is_empty(), "families", || {
            format!("must name at least one family ({})", FAMILIES.join(", "))
        })?;
        for name in self.families.keys() {
            known_family(&format!("families.{name}"), name)?;
        }
        check_sets("set", &self.set)?;
        for (name, family) in &self.families {
            check_sets(&format!("families.{name}.set"), &family.set)?;
        }
        if let Some(r) = &self.reference {
            check(
                self.methods.iter().any(|m| &m.name == r),
                "reference",
                || format!("names no method (methods: {})", self.method_names()),
            )?;
        }
        self.eval.check().map_err(|e| e.under("eval"))
    }
}

impl ExperimentSpec {
    fn check_methods(&self) -> Result<(), Invalid> {
        for (i, m) in self.methods.iter().enumerate() {
            let key = format!("methods.{i}.name");
            check(folder_safe(&m.name), &key, || {
                format!(
                    "`{}`: must be a folder name (letters, digits, `_`, `-`, `.`; not starting with `.`)",
                    m.name
                )
            })?;
            if let Some(j) = self.methods[..i].iter().position(|o| o.name == m.name) {
                return Err(Invalid::new(
                    key,
                    format!("duplicate method name `{}` (also methods.{j})", m.name),
                ));
            }
            for family in m.paper.keys() {
                known_family(&format!("methods.{i}.paper.{family}"), family)?;
            }
            if let Some(from) = &m.results_from {
                let parts: Vec<&str> = from.split('/').collect();
                check(
                    parts.len() == 2 && parts.iter().all(|p| folder_safe(p)),
                    &format!("methods.{i}.results_from"),
                    || format!("`{from}`: must be EXPERIMENT/METHOD, e.g. `table1/hwm`"),
                )?;
            }
            self.check_runs_from(i)?;
            check_eval_sets(&format!("methods.{i}.eval_set"), &m.eval_set)?;
        }
        Ok(())
    }

    /// `runs_from` names another method of the file that trains its own runs.
    fn check_runs_from(&self, i: usize) -> Result<(), Invalid> {
        let m = &self.methods[i];
        let Some(from) = &m.runs_from else {
            return Ok(());
        };
        let key = format!("methods.{i}.runs_from");
        let source = self.method(from);
        check(source.is_some() && from != &m.name, &key, || {
            format!(
                "`{from}`: must name another method of this file (methods: {})",
                self.method_names()
            )
        })?;
        check(source.is_some_and(|s| s.runs_from.is_none()), &key, || {
            format!("`{from}` evaluates another method's runs itself; name that method")
        })?;
        check(m.results_from.is_none(), &key, || {
            "a method with `results_from` has no runs of its own to share; give one of the two"
                .into()
        })
    }

    /// The method named `name`.
    pub fn method(&self, name: &str) -> Option<&Method> {
        self.methods.iter().find(|m| m.name == name)
    }

    fn method_names(&self) -> String {
        let names: Vec<&str> = self.methods.iter().map(|m| m.name.as_str()).collect();
        names.join(", ")
    }

    /// The reference method's name.
    pub fn reference(&self) -> &str {
        self.reference
            .as_deref()
            .unwrap_or_else(|| &self.methods[0].name)
    }
}

impl EvalProtocol {
    fn check(&self) -> Result<(), Invalid> {
        check(!self.scenarios.is_empty(), "scenarios", || {
            "must list at least one scenario (static, mild, dense)".into()
        })?;
        if let Some(i) = first_repeat(&self.scenarios) {
            return Err(Invalid::new(
                format!("scenarios.{i}"),
                "scenario listed twice",
            ));
        }
        at_least_one("episodes", self.episodes)?;
        check(self.scenarios.contains(&self.headline), "headline", || {
            "must be one of the scenarios".into()
        })?;
        if !self.sweep.counts.is_empty() {
            at_least_one("sweep.episodes", self.sweep.episodes)?;
        }
        if let Some(i) = first_repeat(&self.sweep.counts) {
            return Err(Invalid::new(
                format!("sweep.counts.{i}"),
                "count listed twice",
            ));
        }
        Ok(())
    }
}

fn known_family(key: &str, name: &str) -> Result<(), Invalid> {
    check(family_of(name).is_some(), key, || {
        format!(
            "unknown family `{name}`, expected one of {}",
            FAMILIES.map(|f| format!("`{f}`")).join(", ")
        )
    })
}

/// Override keys must be dotted key paths (strings).
fn check_sets(key: &str, sets: &serde_yaml::Mapping) -> Result<(), Invalid> {
    for (k, _) in sets {
        let ok = k
            .as_str()
            .is_some_and(|k| !k.is_empty() && !k.split('.').any(str::is_empty));
        check(ok, key, || {
            format!("keys must be dotted key paths such as `trainer.total_steps`, got {k:?}")
        })?;
    }
    Ok(())
}

/// Evaluation-only overrides set the agent alone: the env, the task and the protocol are the
/// experiment's, the same for every method.
fn check_eval_sets(key: &str, sets: &serde_yaml::Mapping) -> Result<(), Invalid> {
    check_sets(key, sets)?;
    for (k, _) in sets {
        let k = k.as_str().unwrap_or_default();
        check(k.starts_with("agent."), &format!("{key}.{k}"), || {
            "evaluation-only overrides may set `agent.` keys only (how the trained policy acts); \
             the env and the protocol are the experiment's"
                .into()
        })?;
    }
    Ok(())
}

/// A name usable as a folder: letters, digits, `_`, `-`, `.`, not starting with `.`.
fn folder_safe(name: &str) -> bool {
    !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c))
        && !name.starts_with('.')
}

/// The index of the first item that equals an earlier one.
fn first_repeat<T: PartialEq>(items: &[T]) -> Option<usize> {
    (1..items.len()).find(|&i| items[..i].contains(&items[i]))
}

/// A loaded experiment: its name (the file's stem), the spec, and where each key was set.
pub struct LoadedSpec {
    pub name: String,
    pub path: PathBuf,
    pub loaded: Loaded<ExperimentSpec>,
}

impl LoadedSpec {
    pub fn spec(&self) -> &ExperimentSpec {
        &self.loaded.config
    }

    /// A problem with the key `key` of the experiment file, placed at its line.
    pub fn error(&self, key: &str, message: impl Into<String>) -> ConfigError {
        self.loaded.locate(Invalid::new(key, message))
    }
}

/// Load and check an experiment file; each method's config must exist (its contents are
/// checked when the cells are resolved, [`super::cell::resolve`]).
pub fn load(path: &Path) -> Result<LoadedSpec, ConfigError> {
    let loaded: Loaded<ExperimentSpec> = config::load(path, &[])?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let spec = LoadedSpec {
        name,
        path: path.to_path_buf(),
        loaded,
    };
    for (i, m) in spec.spec().methods.iter().enumerate() {
        if !m.config.is_file() {
            return Err(spec.error(
                &format!("methods.{i}.config"),
                format!(
                    "unknown method config `{}`: no such file (paths are relative to the working directory)",
                    m.config.display()
                ),
            ));
        }
    }
    Ok(spec)
}
