//! A cell's result folder, `RESULTS/EXPERIMENT/METHOD/FAMILY/seed-S/`:
//!
//! ```text
//! cell.json        method, family, seed, commit (+ dirty), wall times, env steps and env steps/s
//! config.yaml      the resolved training config
//! eval_config.yaml the config evaluated, where the method's `eval_set` makes it another one
//! eval/P.json      the `eval --json` report of each scenario P (static, mild, dense)
//! sweep.json       [{pedestrians, eval}] on the sweep scenario, one per count
//! curve.json       the run's `val/*` rows of metrics.jsonl (with update and env_steps)
//! ```
//!
//! A folder is written whole under a temporary name beside it (`.seed-S.tmp`) and renamed
//! into place, so a cell killed at any point is either complete or absent; a temporary folder
//! left by a kill is never read and is replaced by the next attempt. A result of another config
//! or protocol ([`difference`]) is replaced the same way once its rerun finishes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use hwmrl_envs::WORLD_VERSION;

use super::provenance::Commit;
use super::report::preset_name;
use super::spec::{EvalProtocol, Metric};
use crate::checkpoint::write_synced;
use crate::config::{load_str, to_yaml, Experiment};

/// `cell.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CellInfo {
    pub experiment: String,
    pub method: String,
    pub family: String,
    pub seed: u64,
    /// The [`WORLD_VERSION`] the cell ran in (1 for folders from before it was recorded).
    #[serde(default = "first_world")]
    pub world: u32,
    #[serde(flatten)]
    pub commit: Commit,
    /// Training wall time of the invocation that finished the run (s).
    pub train_wall_s: f64,
    pub eval_wall_s: f64,
    /// Env steps of the whole run.
    pub env_steps: u64,
    /// Env steps trained by the invocation that finished the run (all of them unless it
    /// resumed a killed one).
    pub env_steps_trained: u64,
    /// `env_steps_trained / train_wall_s`.
    pub env_steps_per_s: f64,
    /// Whether the run was resumed from a checkpoint of an earlier, interrupted invocation.
    pub resumed: bool,
}

fn first_world() -> u32 {
    1
}

/// The world version the result in `dir` ran in.
pub fn world_of(dir: &Path) -> u32 {
    read_json(&dir.join("cell.json"))
        .ok()
        .and_then(|v| serde_json::from_value::<CellInfo>(v).ok())
        .map_or(first_world(), |info| info.world)
}

/// One density-sweep point.
#[derive(Clone, Debug, Serialize)]
pub struct SweepPoint<E> {
    pub pedestrians: usize,
    pub eval: E,
}

/// The files of one result folder, by path relative to it.
pub type Files = BTreeMap<PathBuf, Vec<u8>>;

/// `seed-S`.
pub fn seed_folder(seed: u64) -> String {
    format!("seed-{seed}")
}

/// Write `files` as the folder `parent/seed-S`, all at once.
pub fn write_cell(parent: &Path, seed: u64, files: &Files) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(parent)?;
    let dest = parent.join(seed_folder(seed));
    let tmp = parent.join(format!(".{}.tmp", seed_folder(seed)));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp)?;
    }
    for (rel, bytes) in files {
        let path = tmp.join(rel);
        std::fs::create_dir_all(path.parent().unwrap_or(tmp.as_path()))?;
        write_synced(&path, bytes)?;
    }
    for dir in dirs_of(&tmp, files) {
        std::fs::File::open(dir)?.sync_all()?;
    }
    replace_dir(
        &tmp,
        &dest,
        &parent.join(format!(".{}.old", seed_folder(seed))),
    )?;
    std::fs::File::open(parent)?.sync_all()?;
    Ok(dest)
}

/// Rename `from` to `to`; an existing `to` is first moved to `aside` and removed after, so at
/// every moment `to` is the old folder, the new one, or (between the renames) absent.
fn replace_dir(from: &Path, to: &Path, aside: &Path) -> std::io::Result<()> {
    if !to.exists() {
        return std::fs::rename(from, to);
    }
    if aside.exists() {
        std::fs::remove_dir_all(aside)?;
    }
    std::fs::rename(to, aside)?;
    std::fs::rename(from, to)?;
    std::fs::remove_dir_all(aside)
}

/// The folders of `files` below `root`, deepest first, `root` last.
fn dirs_of(root: &Path, files: &Files) -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = files
        .keys()
        .filter_map(|rel| rel.parent())
        .filter(|p| !p.as_os_str().is_empty())
        .map(|p| root.join(p))
        .collect();
    dirs.sort();
    dirs.dedup();
    dirs.reverse();
    dirs.push(root.to_path_buf());
    dirs
}

/// Whether the cell has a complete result.
pub fn is_done(parent: &Path, seed: u64) -> bool {
    parent.join(seed_folder(seed)).join("cell.json").is_file()
}

/// Whether `stored`, the text of a `config.yaml` a run or a result folder holds, is `config`.
/// It is read as this build reads configs and written again, so a key added since, at its
/// default, compares equal (and what is derived at run time, never written, is left out); a
/// stored config this build cannot read is another config.
pub fn same_config(stored: &str, config: &Experiment) -> bool {
    load_str::<Experiment>("config.yaml", stored, Path::new(""), &[])
        .is_ok_and(|loaded| to_yaml(&loaded.config) == to_yaml(config))
}

/// Why the result in `dir` is not one of `config` evaluated as `eval_config` under the protocol
/// `eval`, or `None` when it is.
pub fn difference(
    dir: &Path,
    config: &Experiment,
    eval_config: &Experiment,
    eval: &EvalProtocol,
) -> Option<String> {
    let world = world_of(dir);
    if world != WORLD_VERSION {
        return Some(format!(
            "ran in world version {world}, not this build's {WORLD_VERSION}"
        ));
    }
    let stored = std::fs::read_to_string(dir.join("config.yaml")).unwrap_or_default();
    if !same_config(&stored, config) {
        return Some("was trained with another config".into());
    }
    let evaluated = std::fs::read_to_string(dir.join(EVAL_CONFIG)).unwrap_or(stored);
    if !same_config(&evaluated, eval_config) {
        return Some("was evaluated with other agent settings (`eval_set`)".into());
    }
    protocol_difference(dir, eval)
}

/// The file of a result folder that holds the config evaluated, where it is not `config.yaml`.
pub const EVAL_CONFIG: &str = "eval_config.yaml";

/// A result folder that cannot be read.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct ResultsError {
    pub path: String,
    pub message: String,
}

fn bad(path: &Path, message: impl ToString) -> ResultsError {
    ResultsError {
        path: path.display().to_string(),
        message: message.to_string(),
    }
}

/// SR, SPL and CR of one evaluation, and how its episodes went where the evaluation says.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Scores {
    pub sr: f64,
    pub spl: f64,
    pub cr: f64,
    pub episodes: Option<Episodes>,
}

/// How an evaluation's episodes went (`eval --json`'s `mean_length` and its `metrics`'
/// `path_length`, `contacts`, `failed_stop` and `timeout`): what tells a policy that reaches
/// its goals from one that stops early or turns in place, which has a low CR too.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Episodes {
    /// Mean episode length (steps).
    pub length: f64,
    /// Mean path walked (m).
    pub walked: f64,
    /// Mean steps in contact with a pedestrian per episode.
    pub contacts: f64,
    /// Shares of episodes ended by a STOP away from the goal and by the time limit (`None` in
    /// evaluations from before the env recorded them).
    pub failed_stop: Option<f64>,
    pub timeout: Option<f64>,
}

impl Episodes {
    /// Steps in contact with a pedestrian per metre walked (the mean contact steps over the
    /// mean path); `None` where no episode moved.
    pub fn contacts_per_metre(&self) -> Option<f64> {
        (self.walked > 0.0).then(|| self.contacts / self.walked)
    }

    fn from_eval(eval: &serde_json::Value) -> Option<Self> {
        let metric = |key| eval.get("metrics")?.get(key)?.as_f64();
        Some(Episodes {
            length: eval.get("mean_length")?.as_f64()?,
            walked: metric("path_length")?,
            contacts: metric("contacts")?,
            failed_stop: metric("failed_stop"),
            timeout: metric("timeout"),
        })
    }
}

impl Scores {
    pub fn get(&self, metric: Metric) -> f64 {
        match metric {
            Metric::Sr => self.sr,
            Metric::Spl => self.spl,
            Metric::Cr => self.cr,
        }
    }

    fn from_eval(path: &Path, eval: &serde_json::Value) -> Result<Self, ResultsError> {
        let get = |m: Metric| {
            eval.get(m.key())
                .and_then(serde_json::Value::as_f64)
                .ok_or_else(|| {
                    bad(
                        path,
                        format!("{}: not a number in this evaluation", m.key()),
                    )
                })
        };
        Ok(Scores {
            sr: get(Metric::Sr)?,
            spl: get(Metric::Spl)?,
            cr: get(Metric::Cr)?,
            episodes: Episodes::from_eval(eval),
        })
    }
}

/// What the report reads of one cell.
#[derive(Clone, Debug, PartialEq)]
pub struct CellResult {
    pub info: CellInfo,
    /// By scenario name.
    pub scenarios: BTreeMap<String, Scores>,
    /// (pedestrians, scores), in the file's order.
    pub sweep: Vec<(usize, Scores)>,
    /// (env steps, val/sr) of each validation row that has `val/sr`.
    pub val_sr: Vec<(u64, f64)>,
}

/// Read the complete result of a cell, or `None` when it has none.
pub fn read_cell(parent: &Path, seed: u64) -> Result<Option<CellResult>, ResultsError> {
    if !is_done(parent, seed) {
        return Ok(None);
    }
    let dir = parent.join(seed_folder(seed));
    let info: CellInfo = serde_json::from_value(read_json(&dir.join("cell.json"))?)
        .map_err(|e| bad(&dir.join("cell.json"), e))?;
    let mut scenarios = BTreeMap::new();
    let eval_dir = dir.join("eval");
    for path in json_files(&eval_dir)? {
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        scenarios.insert(name, Scores::from_eval(&path, &read_json(&path)?)?);
    }
    let sweep_path = dir.join("sweep.json");
    let sweep = match read_json(&sweep_path)? {
        serde_json::Value::Array(points) => points
            .iter()
            .map(|p| {
                let n = p.get("pedestrians").and_then(serde_json::Value::as_u64);
                let n = n.ok_or_else(|| bad(&sweep_path, "a point without `pedestrians`"))?;
                let eval = p.get("eval").unwrap_or(&serde_json::Value::Null);
                Ok((n as usize, Scores::from_eval(&sweep_path, eval)?))
            })
            .collect::<Result<_, ResultsError>>()?,
        _ => return Err(bad(&sweep_path, "must be a list of sweep points")),
    };
    let curve_path = dir.join("curve.json");
    let val_sr = match read_json(&curve_path)? {
        serde_json::Value::Array(rows) => rows
            .iter()
            .filter_map(|r| Some((r.get("env_steps")?.as_u64()?, r.get("val/sr")?.as_f64()?)))
            .collect(),
        _ => return Err(bad(&curve_path, "must be a list of metrics rows")),
    };
    Ok(Some(CellResult {
        info,
        scenarios,
        sweep,
        val_sr,
    }))
}

/// How a cell's stored evaluations differ from `eval` (scenarios, episodes, seed, policy,
/// sweep), or `None` when they are its protocol.
pub fn protocol_difference(dir: &Path, eval: &EvalProtocol) -> Option<String> {
    let same = |v: &serde_json::Value, episodes: usize| {
        v["episodes"] == episodes
            && v["seed"] == eval.seed
            && v["policy"] == serde_json::to_value(eval.policy).unwrap_or_default()
    };
    for scenario in &eval.scenarios {
        let name = preset_name(scenario);
        let path = dir.join("eval").join(format!("{name}.json"));
        if !read_json(&path).is_ok_and(|v| same(&v, eval.episodes)) {
            return Some(format!("has no `{name}` evaluation of the same protocol"));
        }
    }
    let sweep = read_json(&dir.join("sweep.json")).unwrap_or_default();
    let points = sweep.as_array().map_or(&[][..], Vec::as_slice);
    let counts: Vec<u64> = points
        .iter()
        .filter(|p| same(&p["eval"], eval.sweep.episodes))
        .filter_map(|p| p["pedestrians"].as_u64())
        .collect();
    let wanted: Vec<u64> = eval.sweep.counts.iter().map(|&c| c as u64).collect();
    (counts != wanted).then(|| "has another density sweep".to_string())
}

fn read_json(path: &Path) -> Result<serde_json::Value, ResultsError> {
    let text = std::fs::read_to_string(path).map_err(|e| bad(path, e))?;
    serde_json::from_str(&text).map_err(|e| bad(path, format!("not JSON: {e}")))
}

/// The `.json` files of `dir`, sorted.
fn json_files(dir: &Path) -> Result<Vec<PathBuf>, ResultsError> {
    let entries = std::fs::read_dir(dir).map_err(|e| bad(dir, e))?;
    let mut paths = Vec::new();
    for entry in entries {
        let path = entry.map_err(|e| bad(dir, e))?.path();
        if path.extension().is_some_and(|e| e == "json") {
            paths.push(path);
        }
    }
    paths.sort();
    Ok(paths)
}

/// The `val/*` rows of a run's metrics.jsonl (with `update` and `env_steps`); none when the
/// run logged no validation or has no log.
pub fn validation_rows(metrics_jsonl: &Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(metrics_jsonl).unwrap_or_default();
    text.lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Map<String, serde_json::Value>>(l).ok())
        .filter(|row| row.keys().any(|k| k.starts_with("val/")))
        .map(|row| {
            let kept = row
                .into_iter()
                .filter(|(k, _)| k == "update" || k == "env_steps" || k.starts_with("val/"));
            serde_json::Value::Object(kept.collect())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stored_config_is_the_same_one_when_it_lacks_keys_at_their_defaults() {
        let config = Experiment::default();
        assert!(same_config(&to_yaml(&config), &config));
        assert!(same_config("{}", &config), "every key at its default");
        let mut other = config.clone();
        other.seed += 1;
        assert!(!same_config(&to_yaml(&other), &config));
        assert!(!same_config("seed: [", &config), "not YAML");
        assert!(!same_config("no_such_key: 1", &config), "not this build's");
    }
}
