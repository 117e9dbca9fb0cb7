//! Cells: one (method, family, seed) of an experiment with its resolved training config, and
//! the evaluation envs derived from it. [`resolve`] checks every cell before anything runs —
//! the method's config with the experiment's overrides through [`preflight`], and each
//! evaluation env (every scenario and sweep count) built once — so that a bad override or a
//! pedestrian count a family's scenes cannot hold is a located error of the experiment file.

use std::path::{Path, PathBuf};

use hwmrl_envs::check::Invalid;
use hwmrl_envs::nav::ObstaclePreset;

use super::results::{self, seed_folder};
use super::spec::{EvalProtocol, LoadedSpec};
use crate::config::{to_yaml, ConfigError, EnvConfig, Experiment, Loaded};
use crate::preflight;

/// One cell and its config, ready to train.
#[derive(Clone, Debug)]
pub struct Cell {
    pub method: String,
    pub family: String,
    pub seed: u64,
    pub config: Experiment,
    /// What the cell is evaluated with: `config` and the method's `eval_set`.
    pub eval_config: Experiment,
    /// `EXPERIMENT/METHOD/FAMILY`, below the results and runs roots: the method's own, or
    /// that of the row it shares its results with.
    pub folder: PathBuf,
    /// The same below the runs root: `folder`, or that of the method whose runs it evaluates.
    pub run_folder: PathBuf,
}

impl Cell {
    /// `METHOD/FAMILY/seed-S`: the cell's folder below the experiment's, and what `--only`
    /// matches.
    pub fn id(&self) -> String {
        cell_path(&self.method, &self.family, self.seed)
    }

    /// The folder that holds the cell's seed folder below `root`.
    pub fn parent(&self, root: &Path) -> PathBuf {
        root.join(&self.folder)
    }

    /// The cell's result folder below the results root `root`.
    pub fn dir(&self, root: &Path) -> PathBuf {
        self.parent(root).join(seed_folder(self.seed))
    }

    /// Whether the cell evaluates another method's runs (`runs_from`).
    pub fn shares_run(&self) -> bool {
        self.run_folder != self.folder
    }

    /// The cell's run directory below the runs root `root`.
    pub fn run_dir(&self, root: &Path) -> PathBuf {
        root.join(&self.run_folder).join(seed_folder(self.seed))
    }

    /// Why the cell's result below `results` is stale (of another config than the cell's, or
    /// not of `eval`); `None` when it is current or there is none.
    pub fn stale_result(&self, results: &Path, eval: &EvalProtocol) -> Option<String> {
        results::is_done(&self.parent(results), self.seed)
            .then(|| results::difference(&self.dir(results), &self.config, &self.eval_config, eval))
            .flatten()
    }
}

/// `METHOD/FAMILY/seed-S`.
pub fn cell_path(method: &str, family: &str, seed: u64) -> String {
    format!("{method}/{family}/seed-{seed}")
}

/// What one evaluation of a cell is: a scenario, or a sweep count of pedestrians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EvalCase {
    Scenario(ObstaclePreset),
    Pedestrians(usize),
}

impl EvalCase {
    /// The experiment-file key that asked for this evaluation.
    fn key(self) -> &'static str {
        match self {
            EvalCase::Scenario(_) => "eval.scenarios",
            EvalCase::Pedestrians(_) => "eval.sweep.counts",
        }
    }
}

/// Every evaluation of the protocol, scenarios first.
pub fn eval_cases(eval: &EvalProtocol) -> Vec<EvalCase> {
    let scenarios = eval.scenarios.iter().map(|&s| EvalCase::Scenario(s));
    let sweep = eval.sweep.counts.iter().map(|&n| EvalCase::Pedestrians(n));
    scenarios.chain(sweep).collect()
}

/// The env a cell is evaluated on: its training env on the protocol's split, with the case's
/// obstacles (the preset's, or the sweep scenario's at a count).
pub fn eval_env(base: &EnvConfig, eval: &EvalProtocol, case: EvalCase) -> EnvConfig {
    let mut env = base.clone();
    if let EnvConfig::Nav(nav) = &mut env {
        nav.nav.split = eval.split;
        let obstacles = &mut nav.nav.obstacles;
        match case {
            EvalCase::Scenario(preset) => obstacles.preset = preset,
            EvalCase::Pedestrians(n) => {
                obstacles.preset = eval.sweep.scenario;
                obstacles.count = Some(n);
            }
        }
    }
    env
}

/// A `--set` argument and the experiment-file key that set it (`None`: the runner's own).
type SetArg = (String, Option<String>);

/// The `--set` arguments of a cell: its family, the experiment's overrides, the family's,
/// then the seed.
fn cell_sets(spec: &LoadedSpec, family: &str, seed: u64) -> Vec<SetArg> {
    let s = spec.spec();
    let mut sets = vec![(format!("env.nav.family={family}"), None)];
    push_sets(&mut sets, "set", &s.set);
    push_sets(
        &mut sets,
        &format!("families.{family}.set"),
        &s.families[family].set,
    );
    sets.push((format!("seed={seed}"), None));
    sets
}

/// `map`'s overrides as `--set` arguments, each blamed on `PREFIX.KEY`.
fn push_sets(sets: &mut Vec<SetArg>, prefix: &str, map: &serde_yaml::Mapping) {
    for (k, v) in map {
        let key = k.as_str().unwrap_or_default();
        sets.push((
            format!("{key}={}", yaml_value(v)),
            Some(format!("{prefix}.{key}")),
        ));
    }
}

/// A value as `--set` parses it (YAML in flow style where it fits).
fn yaml_value(v: &serde_yaml::Value) -> String {
    crate::config::to_yaml(v).trim_end().to_string()
}

/// Every cell of the experiment in table order (method, family, seed), each config loaded
/// and checked, its evaluation envs built once.
pub fn resolve(spec: &LoadedSpec) -> Result<Vec<Cell>, ConfigError> {
    let s = spec.spec();
    let mut cells = Vec::new();
    for (i, method) in s.methods.iter().enumerate() {
        check_nav(spec, i)?;
        for family in s.families.keys() {
            for (k, &seed) in s.seeds.iter().enumerate() {
                let mut sets = cell_sets(spec, family, seed);
                // Envs and agent are built once per (method, family): the seed changes neither.
                let preflight = k == 0;
                let loaded = load_cell(spec, &method.config, &sets, preflight)?;
                if preflight {
                    check_cell(spec, i, &loaded)?;
                }
                let eval_config = if method.eval_set.is_empty() {
                    loaded.config.clone()
                } else {
                    push_sets(
                        &mut sets,
                        &format!("methods.{i}.eval_set"),
                        &method.eval_set,
                    );
                    load_cell(spec, &method.config, &sets, preflight)?.config
                };
                let trains = method.runs_from.as_ref().and_then(|m| s.method(m));
                cells.push(Cell {
                    method: method.name.clone(),
                    family: family.clone(),
                    seed,
                    config: loaded.config,
                    eval_config,
                    folder: method.folder(&spec.name).join(family),
                    run_folder: trains.unwrap_or(method).folder(&spec.name).join(family),
                });
            }
        }
    }
    check_shared_runs(spec, &cells)?;
    Ok(cells)
}

/// A method that evaluates another's runs (`runs_from`) trains as that one does, cell by cell.
fn check_shared_runs(spec: &LoadedSpec, cells: &[Cell]) -> Result<(), ConfigError> {
    for (i, method) in spec.spec().methods.iter().enumerate() {
        let Some(from) = &method.runs_from else {
            continue;
        };
        for cell in cells.iter().filter(|c| c.method == method.name) {
            let source = cells
                .iter()
                .find(|c| &c.method == from && c.family == cell.family && c.seed == cell.seed);
            if source.is_some_and(|c| to_yaml(&c.config) != to_yaml(&cell.config)) {
                return Err(spec.error(
                    &format!("methods.{i}.runs_from"),
                    format!(
                        "`{from}` trains {} with another config than `{}`; one run cannot be both",
                        cell_path(from, &cell.family, cell.seed),
                        cell.method
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// A method's config with a cell's overrides, its envs and agent built too when `preflight`.
fn load_cell(
    spec: &LoadedSpec,
    config: &Path,
    sets: &[SetArg],
    preflight: bool,
) -> Result<Loaded<Experiment>, ConfigError> {
    let args: Vec<String> = sets.iter().map(|(a, _)| a.clone()).collect();
    if preflight {
        preflight::load(config, &args)
    } else {
        crate::config::load(config, &args)
    }
    .map_err(|e| blame_override(spec, sets, e))
}

/// An error the experiment's own override caused is placed at that override's line.
fn blame_override(spec: &LoadedSpec, sets: &[SetArg], e: ConfigError) -> ConfigError {
    let from = sets
        .iter()
        .find_map(|(arg, key)| (e.origin == format!("--set {arg}")).then_some(key.as_ref()));
    match from.flatten() {
        Some(key) => {
            let inner = e
                .key
                .map_or(e.message.clone(), |k| format!("{k}: {}", e.message));
            spec.error(key, inner)
        }
        None => e,
    }
}

/// A method's own config (before any override) is of the navigation world.
fn check_nav(spec: &LoadedSpec, method: usize) -> Result<(), ConfigError> {
    let m = &spec.spec().methods[method];
    let own: Loaded<Experiment> = crate::config::load(&m.config, &[])?;
    if own.config.env.nav().is_some() {
        return Ok(());
    }
    Err(spec.error(
        &format!("methods.{method}.config"),
        format!(
            "`{}`: an experiment needs the navigation env (`nav`), got `{}`",
            m.name,
            own.config.env.id()
        ),
    ))
}

/// Every evaluation env of the cell builds (e.g. the sweep's pedestrians fit its scenes).
fn check_cell(
    spec: &LoadedSpec,
    method: usize,
    loaded: &Loaded<Experiment>,
) -> Result<(), ConfigError> {
    let exp = &loaded.config;
    let name = &spec.spec().methods[method].name;
    let eval = &spec.spec().eval;
    for case in eval_cases(eval) {
        let env = eval_env(&exp.env, eval, case);
        preflight::spaces_of(&env, exp.seed).map_err(|e: Invalid| {
            spec.error(
                case.key(),
                format!("`{name}` ({}): {e}", nav_family_name(&env)),
            )
        })?;
    }
    Ok(())
}

fn nav_family_name(env: &EnvConfig) -> String {
    env.nav()
        .map(|n| crate::config::to_yaml(&n.family).trim_end().to_string())
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn override_values_survive_the_trip_through_a_set_argument() {
        let text = "[750, [128, 128], {a: 1, b: [x]}, '0.5', 'yes', true, null, 'a: b', 2.5e-4]";
        let values: Vec<serde_yaml::Value> = serde_yaml::from_str(text).unwrap();
        for v in values {
            let arg = yaml_value(&v);
            let back: serde_yaml::Value = serde_yaml::from_str(&arg).unwrap();
            assert_eq!(back, v, "{arg}");
        }
    }
}
