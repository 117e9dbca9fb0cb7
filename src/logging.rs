//! Where training scalars go: TensorBoard event files (behind this one module, since
//! tensorboard-rs's text and hparams calls panic) and `metrics.jsonl`, one JSON object per
//! logged update with the same scalars.
//!
//! On resume, `metrics.jsonl` is cut back to the checkpoint's update, so a run killed at any
//! point has one line per logged update. The event files are left alone: a resume re-logs the
//! same values at the same steps (resume is exact), which TensorBoard shows as one curve.

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use tensorboard_rs::summary_writer::SummaryWriter;

#[derive(Debug, thiserror::Error)]
#[error("{path}: {source}")]
pub struct LogError {
    path: PathBuf,
    source: std::io::Error,
}

fn at(path: &Path) -> impl FnOnce(std::io::Error) -> LogError + '_ {
    move |source| LogError {
        path: path.to_path_buf(),
        source,
    }
}

pub struct Logger {
    tensorboard: Option<SummaryWriter>,
    jsonl: BufWriter<File>,
    jsonl_path: PathBuf,
}

impl Logger {
    /// Append to `run_dir/metrics.jsonl` after the lines of updates up to `update` (the
    /// checkpoint resumed from, 0 for a fresh run); with `tensorboard`, write event files
    /// under `run_dir/tensorboard/`.
    pub fn open(run_dir: &Path, tensorboard: bool, update: usize) -> Result<Self, LogError> {
        let jsonl_path = run_dir.join("metrics.jsonl");
        truncate_after(&jsonl_path, update)?;
        let jsonl = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&jsonl_path)
            .map_err(at(&jsonl_path))?;
        let tensorboard = if tensorboard {
            let dir = run_dir.join("tensorboard");
            std::fs::create_dir_all(&dir).map_err(at(&dir))?;
            Some(SummaryWriter::new(dir))
        } else {
            None
        };
        Ok(Self {
            tensorboard,
            jsonl: BufWriter::new(jsonl),
            jsonl_path,
        })
    }

    /// Log scalars at `step` (env steps, as SB3's x-axis). Non-finite values go to the JSONL
    /// file as `null` and are left out of TensorBoard.
    pub fn log(
        &mut self,
        step: u64,
        update: usize,
        scalars: &BTreeMap<String, f64>,
    ) -> Result<(), LogError> {
        let mut row = serde_json::Map::new();
        row.insert("update".into(), update.into());
        row.insert("env_steps".into(), step.into());
        for (k, &v) in scalars {
            row.insert(
                k.clone(),
                serde_json::Number::from_f64(v).map_or(serde_json::Value::Null, Into::into),
            );
            if let (Some(tb), true) = (self.tensorboard.as_mut(), v.is_finite()) {
                tb.add_scalar(k, v as f32, step as usize);
            }
        }
        writeln!(self.jsonl, "{}", serde_json::Value::Object(row)).map_err(at(&self.jsonl_path))?;
        self.flush()
    }

    pub fn flush(&mut self) -> Result<(), LogError> {
        if let Some(tb) = self.tensorboard.as_mut() {
            tb.flush();
        }
        self.jsonl.flush().map_err(at(&self.jsonl_path))
    }

    /// Flush `metrics.jsonl` to disk, so that after a power loss it still reaches the
    /// checkpoint written next.
    pub fn sync(&mut self) -> Result<(), LogError> {
        self.flush()?;
        self.jsonl
            .get_ref()
            .sync_data()
            .map_err(at(&self.jsonl_path))
    }
}

/// Keep only the whole lines of updates up to `update`, rewriting the file atomically: a run
/// killed after its last checkpoint logged updates its resume logs again, and a kill mid-write
/// leaves a torn last line.
fn truncate_after(path: &Path, update: usize) -> Result<(), LogError> {
    let text = match std::fs::read(path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(at(path)(e)),
    };
    let kept: Vec<u8> = text
        .split_inclusive(|&b| b == b'\n')
        .filter(|line| logged_update(line).is_some_and(|u| u <= update))
        .flatten()
        .copied()
        .collect();
    if kept.len() == text.len() {
        return Ok(());
    }
    crate::checkpoint::write_atomic(path, &kept).map_err(at(path))
}

/// The `update` of a whole line of `metrics.jsonl` (`None` for a torn one).
fn logged_update(line: &[u8]) -> Option<usize> {
    let row: serde_json::Value = serde_json::from_slice(line.strip_suffix(b"\n")?).ok()?;
    row.get("update")?.as_u64()?.try_into().ok()
}
