//! Where training scalars go: TensorBoard event files (behind this one module, since
//! tensorboard-rs's text and hparams calls panic) and `metrics.jsonl`, one JSON object per
//! logged update with the same scalars.

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::Path;

use tensorboard_rs::summary_writer::SummaryWriter;

pub struct Logger {
    tensorboard: Option<SummaryWriter>,
    jsonl: BufWriter<File>,
}

impl Logger {
    /// Append to `run_dir/metrics.jsonl`; with `tensorboard`, write event files under
    /// `run_dir/tensorboard/`.
    pub fn open(run_dir: &Path, tensorboard: bool) -> std::io::Result<Self> {
        let jsonl = OpenOptions::new()
            .create(true)
            .append(true)
            .open(run_dir.join("metrics.jsonl"))?;
        let tensorboard = if tensorboard {
            let dir = run_dir.join("tensorboard");
            std::fs::create_dir_all(&dir)?;
            Some(SummaryWriter::new(dir))
        } else {
            None
        };
        Ok(Self {
            tensorboard,
            jsonl: BufWriter::new(jsonl),
        })
    }

    /// Log scalars at `step` (env steps, as SB3's x-axis). Non-finite values go to the JSONL
    /// file as `null` and are left out of TensorBoard.
    pub fn log(
        &mut self,
        step: u64,
        update: usize,
        scalars: &BTreeMap<String, f64>,
    ) -> std::io::Result<()> {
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
        writeln!(self.jsonl, "{}", serde_json::Value::Object(row))?;
        self.flush()
    }

    pub fn flush(&mut self) -> std::io::Result<()> {
        if let Some(tb) = self.tensorboard.as_mut() {
            tb.flush();
        }
        self.jsonl.flush()
    }
}
