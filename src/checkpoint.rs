//! Checkpoints: model, optimiser and trainer state in one directory per checkpoint, written
//! under a temporary name and renamed into place, so a crash never leaves a half-written one.
//! `checkpoints/latest` names the newest (also replaced atomically).

use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::optim::{ModuleOptimizer, OptimizerRecord};
use burn::store::ModuleRecord;
use serde::{de::DeserializeOwned, Serialize};

#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Format { path: PathBuf, message: String },
    #[error("{0}: no checkpoint found")]
    Missing(PathBuf),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> CheckpointError + '_ {
    move |source| CheckpointError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn format(path: &Path, message: impl ToString) -> CheckpointError {
    CheckpointError::Format {
        path: path.to_path_buf(),
        message: message.to_string(),
    }
}

pub fn checkpoints_dir(run_dir: &Path) -> PathBuf {
    run_dir.join("checkpoints")
}

/// Write checkpoint `name` (e.g. `update-000050`), point `latest` at it, then delete all but
/// the `keep` newest (names sort by update).
pub fn save<M: Module, S: Serialize>(
    run_dir: &Path,
    name: &str,
    model: &M,
    optim: &ModuleOptimizer,
    state: &S,
    keep: usize,
) -> Result<PathBuf, CheckpointError> {
    let dir = checkpoints_dir(run_dir);
    let final_dir = dir.join(name);
    let tmp = dir.join(format!(".{name}.tmp"));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(io(&tmp))?;
    }
    std::fs::create_dir_all(&tmp).map_err(io(&tmp))?;
    let model_path = tmp.join("model.bpk");
    model
        .clone()
        .into_record()
        .save(&model_path)
        .map_err(|e| format(&model_path, e))?;
    let optim_path = tmp.join("optim.bpk");
    optim
        .to_record()
        .save(&optim_path)
        .map_err(|e| format(&optim_path, e))?;
    let state_path = tmp.join("trainer.json");
    let json = serde_json::to_vec(state).map_err(|e| format(&state_path, e))?;
    std::fs::write(&state_path, json).map_err(io(&state_path))?;
    if final_dir.exists() {
        std::fs::remove_dir_all(&final_dir).map_err(io(&final_dir))?;
    }
    std::fs::rename(&tmp, &final_dir).map_err(io(&final_dir))?;
    let latest_tmp = dir.join(".latest.tmp");
    std::fs::write(&latest_tmp, name).map_err(io(&latest_tmp))?;
    let latest = dir.join("latest");
    std::fs::rename(&latest_tmp, &latest).map_err(io(&latest))?;
    prune(&dir, keep.max(1))?;
    Ok(final_dir)
}

fn prune(dir: &Path, keep: usize) -> Result<(), CheckpointError> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map_err(io(dir))?
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.starts_with("update-"))
        .collect();
    names.sort();
    for old in &names[..names.len().saturating_sub(keep)] {
        let path = dir.join(old);
        std::fs::remove_dir_all(&path).map_err(io(&path))?;
    }
    Ok(())
}

/// The directory of the newest checkpoint of a run.
pub fn latest(run_dir: &Path) -> Result<PathBuf, CheckpointError> {
    let dir = checkpoints_dir(run_dir);
    let latest = dir.join("latest");
    let name = std::fs::read_to_string(&latest)
        .map_err(|_| CheckpointError::Missing(run_dir.to_path_buf()))?;
    Ok(dir.join(name.trim()))
}

pub fn load_model<M: Module>(ckpt: &Path, model: M) -> Result<M, CheckpointError> {
    let path = ckpt.join("model.bpk");
    let record = ModuleRecord::load(&path).map_err(|e| format(&path, e))?;
    model.try_load_record(record).map_err(|e| format(&path, e))
}

pub fn load_optim(ckpt: &Path, optim: ModuleOptimizer) -> Result<ModuleOptimizer, CheckpointError> {
    let path = ckpt.join("optim.bpk");
    let record = OptimizerRecord::load(&path).map_err(|e| format(&path, e))?;
    Ok(optim.load_record(record))
}

pub fn load_state<S: DeserializeOwned>(ckpt: &Path) -> Result<S, CheckpointError> {
    let path = ckpt.join("trainer.json");
    let bytes = std::fs::read(&path).map_err(io(&path))?;
    serde_json::from_slice(&bytes).map_err(|e| format(&path, e))
}
