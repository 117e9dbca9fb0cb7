//! Checkpoints: model, optimiser and trainer state in one directory per checkpoint, written
//! under a temporary name and renamed into place, so a crash never leaves a half-written one.
//! `checkpoints/latest` names the newest (also replaced atomically) and only ever names a
//! complete checkpoint: a kill at any point of [`save`] leaves it naming the old or the new one.
//! Files and renames are synced, so this also holds across a power loss.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::optim::{ModuleOptimizer, OptimizerRecord};
use burn::store::{ModuleRecord, RecordError};
use burn::tensor::Bytes;
use serde::{de::DeserializeOwned, Serialize};

#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {source}")]
    Record { path: PathBuf, source: RecordError },
    #[error("{path}: {source}")]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error("{0}: no checkpoint found")]
    Missing(PathBuf),
    #[error("{0}: empty; it should name the newest checkpoint directory beside it")]
    EmptyLatest(PathBuf),
    #[error("{path}: names `{name}`, which is not a checkpoint directory beside it")]
    Dangling { path: PathBuf, name: String },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> CheckpointError + '_ {
    move |source| CheckpointError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn bad_record(path: &Path) -> impl FnOnce(RecordError) -> CheckpointError + '_ {
    move |source| CheckpointError::Record {
        path: path.to_path_buf(),
        source,
    }
}

pub fn checkpoints_dir(run_dir: &Path) -> PathBuf {
    run_dir.join("checkpoints")
}

/// Whether the run directory has a checkpoint to resume from (complete or not).
pub fn exists(run_dir: &Path) -> bool {
    checkpoints_dir(run_dir).join("latest").exists()
}

/// Write `bytes` to `path` and flush them to disk.
pub fn write_synced(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut file = File::create(path)?;
    file.write_all(bytes)?;
    file.sync_all()
}

/// Replace `path` with `bytes` all at once: a sibling temporary file renamed over it, synced so
/// that a power loss leaves the old or the new contents.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut name = std::ffi::OsString::from(".");
    name.push(path.file_name().unwrap_or_default());
    name.push(".tmp");
    let tmp = path.with_file_name(name);
    write_synced(&tmp, bytes)?;
    std::fs::rename(&tmp, path)?;
    sync_dir(path.parent().unwrap_or(Path::new(".")))
}

/// Make the entries of `dir` (new files, renames) durable.
fn sync_dir(dir: &Path) -> std::io::Result<()> {
    File::open(dir)?.sync_all()
}

/// Write checkpoint `name` (`update-NNNNNN`), point `latest` at it, then delete all but the
/// `keep` newest and those newer than `name` (which a resume from an older one abandoned).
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
    remove(&tmp)?;
    std::fs::create_dir_all(&tmp).map_err(io(&tmp))?;
    let state_path = tmp.join("trainer.json");
    let json = serde_json::to_vec(state).map_err(|source| CheckpointError::Json {
        path: state_path.clone(),
        source,
    })?;
    write_synced(&state_path, &json).map_err(io(&state_path))?;
    // burn-pack syncs each file and the directory it lands in (so trainer.json's entry too).
    let model_path = tmp.join("model.bpk");
    model
        .clone()
        .into_record()
        .save(&model_path)
        .map_err(bad_record(&model_path))?;
    let optim_path = tmp.join("optim.bpk");
    optim
        .to_record()
        .save(&optim_path)
        .map_err(bad_record(&optim_path))?;
    // A leftover of this name is from a run that was killed before pointing `latest` at it:
    // saves always come after the checkpoint a run resumed from, so `latest` does not name it.
    remove(&final_dir)?;
    std::fs::rename(&tmp, &final_dir).map_err(io(&final_dir))?;
    sync_dir(&dir).map_err(io(&dir))?;
    let latest = dir.join("latest");
    write_atomic(&latest, name.as_bytes()).map_err(io(&latest))?;
    prune(&dir, name, keep)?;
    Ok(final_dir)
}

/// The update number of a checkpoint directory's name.
fn update_of(name: &str) -> Option<u64> {
    name.strip_prefix("update-")?.parse().ok()
}

fn prune(dir: &Path, current: &str, keep: usize) -> Result<(), CheckpointError> {
    let keep = keep.max(1);
    let current = update_of(current).unwrap_or(u64::MAX);
    let mut kept = Vec::new();
    for name in entries(dir)? {
        match update_of(&name) {
            Some(update) if update <= current => kept.push((update, name)),
            Some(_) => discard(dir, &name)?,
            None => {}
        }
    }
    kept.sort();
    for (_, old) in &kept[..kept.len().saturating_sub(keep)] {
        discard(dir, old)?;
    }
    Ok(())
}

/// Finish what a killed run left undone: remove its `.NAME.tmp` files and directories, and
/// prune around `latest` as its last save would have (a finished run that is resumed saves
/// nothing that would). A broken `latest` is left for loading to report.
pub fn tidy(run_dir: &Path, keep: usize) -> Result<(), CheckpointError> {
    let dir = checkpoints_dir(run_dir);
    for d in [run_dir, &dir] {
        for name in entries(d)? {
            if name.starts_with('.') && name.ends_with(".tmp") {
                remove(&d.join(name))?;
            }
        }
    }
    match latest(run_dir) {
        Ok(ckpt) => prune(
            &dir,
            &ckpt.file_name().unwrap_or_default().to_string_lossy(),
            keep,
        ),
        Err(_) => Ok(()),
    }
}

/// The names in `dir`; none if it does not exist.
fn entries(dir: &Path) -> Result<Vec<String>, CheckpointError> {
    let mut names = Vec::new();
    let read = match std::fs::read_dir(dir) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(names),
        read => read.map_err(io(dir))?,
    };
    for entry in read {
        names.push(
            entry
                .map_err(io(dir))?
                .file_name()
                .to_string_lossy()
                .into_owned(),
        );
    }
    Ok(names)
}

/// Delete checkpoint `name`, renaming it out of the way first so a kill midway leaves no
/// partial directory under a checkpoint's name.
fn discard(dir: &Path, name: &str) -> Result<(), CheckpointError> {
    let trash = dir.join(format!(".{name}.tmp"));
    remove(&trash)?;
    std::fs::rename(dir.join(name), &trash).map_err(io(&trash))?;
    remove(&trash)
}

/// Remove a file or directory tree if it is there.
fn remove(path: &Path) -> Result<(), CheckpointError> {
    let result = match std::fs::symlink_metadata(path) {
        Ok(meta) if meta.is_dir() => std::fs::remove_dir_all(path),
        Ok(_) => std::fs::remove_file(path),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(e),
    };
    result.map_err(io(path))
}

/// The directory of the newest checkpoint of a run.
pub fn latest(run_dir: &Path) -> Result<PathBuf, CheckpointError> {
    let dir = checkpoints_dir(run_dir);
    let latest = dir.join("latest");
    let name = match std::fs::read_to_string(&latest) {
        Ok(name) => name.trim().to_string(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(CheckpointError::Missing(run_dir.to_path_buf()))
        }
        Err(e) => return Err(io(&latest)(e)),
    };
    if name.is_empty() {
        return Err(CheckpointError::EmptyLatest(latest));
    }
    let ckpt = dir.join(&name);
    if update_of(&name).is_none() || !ckpt.is_dir() {
        return Err(CheckpointError::Dangling { path: latest, name });
    }
    Ok(ckpt)
}

/// The whole file in memory: burn's file reader maps tensor data lazily and panics if the
/// file cannot be read when a tensor is first used.
fn read_record(path: &Path) -> Result<Bytes, CheckpointError> {
    Ok(Bytes::from_bytes_vec(
        std::fs::read(path).map_err(io(path))?,
    ))
}

pub fn load_model<M: Module>(ckpt: &Path, model: M) -> Result<M, CheckpointError> {
    let path = ckpt.join("model.bpk");
    let record = ModuleRecord::from_bytes(read_record(&path)?).map_err(bad_record(&path))?;
    model.try_load_record(record).map_err(bad_record(&path))
}

pub fn load_optim(ckpt: &Path, optim: ModuleOptimizer) -> Result<ModuleOptimizer, CheckpointError> {
    let path = ckpt.join("optim.bpk");
    let record = OptimizerRecord::from_bytes(read_record(&path)?).map_err(bad_record(&path))?;
    Ok(optim.load_record(record))
}

pub fn load_state<S: DeserializeOwned>(ckpt: &Path) -> Result<S, CheckpointError> {
    let path = ckpt.join("trainer.json");
    let bytes = std::fs::read(&path).map_err(io(&path))?;
    serde_json::from_slice(&bytes).map_err(|source| CheckpointError::Json { path, source })
}
