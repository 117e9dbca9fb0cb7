//! Where training scalars go: TensorBoard event files and `metrics.jsonl`, one JSON object per
//! logged update with the same scalars. The event files are written here from tensorboard-rs's
//! parts (its record framing, its scalar summary, tensorboard-proto's `Event`), not by its
//! `SummaryWriter`: that panics on a write error (a full disk) in a background thread, and its
//! text and hparams calls panic.
//!
//! On resume, `metrics.jsonl` is cut back to the checkpoint's update, so a run killed at any
//! point has one line per logged update. The event files are left alone: a resume re-logs the
//! same values at the same steps (resume is exact), which TensorBoard shows as one curve.

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use protobuf::Message;
use tensorboard_proto::event::Event;
use tensorboard_rs::record_writer::RecordWriter;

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
    tensorboard: Option<EventFile>,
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
            Some(EventFile::create(&dir)?)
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
                tb.scalar(k, v as f32, step)?;
            }
        }
        writeln!(self.jsonl, "{}", serde_json::Value::Object(row)).map_err(at(&self.jsonl_path))?;
        self.flush()
    }

    pub fn flush(&mut self) -> Result<(), LogError> {
        if let Some(tb) = self.tensorboard.as_mut() {
            tb.flush()?;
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

/// A TensorBoard event file: TFRecords of `Event` protobufs.
struct EventFile {
    records: RecordWriter<BufWriter<File>>,
    path: PathBuf,
}

impl EventFile {
    /// A new file in `dir`, named as TensorBoard's writers name theirs.
    fn create(dir: &Path) -> Result<Self, LogError> {
        let secs = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        let name = format!(
            "events.out.tfevents.{secs:010}.hwmrl.{}.0",
            std::process::id()
        );
        let path = dir.join(name);
        let file = File::create(&path).map_err(at(&path))?;
        let mut events = Self {
            records: RecordWriter::new(BufWriter::new(file)),
            path,
        };
        let mut first = event(0);
        first.set_file_version("brain.Event:2".into());
        events.write(&first)?;
        Ok(events)
    }

    fn scalar(&mut self, tag: &str, value: f32, step: u64) -> Result<(), LogError> {
        let mut e = event(step);
        e.set_summary(tensorboard_rs::summary::scalar(tag, value));
        self.write(&e)
    }

    fn write(&mut self, event: &Event) -> Result<(), LogError> {
        let bytes = event
            .write_to_bytes()
            .map_err(|e| at(&self.path)(std::io::Error::other(e)))?;
        self.records.write(&bytes).map_err(at(&self.path))
    }

    fn flush(&mut self) -> Result<(), LogError> {
        self.records.flush().map_err(at(&self.path))
    }
}

/// An `Event` at `step`, stamped with the wall time.
fn event(step: u64) -> Event {
    let mut e = Event::new();
    e.set_wall_time(
        SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64()),
    );
    e.set_step(step as i64);
    e
}

#[cfg(test)]
mod tests {
    use super::*;
    use tensorboard_rs::summary_writer::SummaryWriter;

    /// The events of a file, their wall times zeroed.
    fn events(dir: &Path) -> Vec<Vec<u8>> {
        let entry = std::fs::read_dir(dir).unwrap().next().unwrap().unwrap();
        let bytes = std::fs::read(entry.path()).unwrap();
        let mut rest = &bytes[..];
        let mut out = Vec::new();
        while !rest.is_empty() {
            let len = u64::from_le_bytes(rest[..8].try_into().unwrap()) as usize;
            let mut event = rest[12..12 + len].to_vec();
            assert_eq!(event[0], 1 << 3 | 1, "wall_time first");
            event[1..9].fill(0);
            out.push(event);
            rest = &rest[16 + len..];
        }
        out
    }

    #[test]
    fn event_files_match_tensorboard_rs() {
        let (ours, theirs) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        let scalars = [("train/loss", 0.25, 32), ("rollout/ep_rew_mean", 0.0, 300)];
        let mut writer = SummaryWriter::new(theirs.path());
        let mut file = EventFile::create(ours.path()).unwrap();
        for &(tag, value, step) in &scalars {
            writer.add_scalar(tag, value, step as usize);
            file.scalar(tag, value, step).unwrap();
        }
        drop(writer);
        file.flush().unwrap();
        assert_eq!(events(ours.path()), events(theirs.path()));
    }
}
