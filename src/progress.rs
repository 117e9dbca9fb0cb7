//! Progress reporting: an indicatif bar on a terminal, plain log lines otherwise.

use std::collections::BTreeMap;
use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressStyle};

use crate::config::Progress;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProgressReporter {
    Bar,
    Lines,
    Silent,
}

impl ProgressReporter {
    pub fn from_config(p: Progress) -> Self {
        match p {
            Progress::Bar => Self::Bar,
            Progress::Lines => Self::Lines,
            Progress::Auto if std::io::stdout().is_terminal() => Self::Bar,
            Progress::Auto => Self::Lines,
        }
    }

    pub fn start(&self, total_steps: u64, done: u64) -> ProgressHandle {
        let bar = (*self == Self::Bar).then(|| {
            let bar = ProgressBar::new(total_steps);
            bar.set_style(
                ProgressStyle::with_template("{bar:30} {pos}/{len} steps  {msg}  eta {eta}")
                    .expect("valid template"),
            );
            bar.set_position(done);
            bar
        });
        ProgressHandle {
            reporter: *self,
            bar,
            last_line: std::time::Instant::now(),
        }
    }

    pub fn message(&self, text: &str) {
        if *self != Self::Silent {
            eprintln!("{text}");
        }
    }
}

pub struct ProgressHandle {
    reporter: ProgressReporter,
    bar: Option<ProgressBar>,
    last_line: std::time::Instant,
}

impl ProgressHandle {
    pub fn update(&mut self, steps: u64, scalars: &BTreeMap<String, f64>) {
        let fps = scalars.get("time/fps").copied().unwrap_or(0.0);
        let ret = scalars
            .get("rollout/ep_rew_mean")
            .map_or("-".to_string(), |r| format!("{r:.2}"));
        match (&self.bar, self.reporter) {
            (Some(bar), _) => {
                bar.set_position(steps);
                bar.set_message(format!("{fps:.0} fps  return {ret}"));
            }
            (None, ProgressReporter::Lines) if self.last_line.elapsed().as_secs_f64() >= 2.0 => {
                self.last_line = std::time::Instant::now();
                println!("steps {steps}  fps {fps:.0}  mean return {ret}");
            }
            _ => {}
        }
    }

    pub fn finish(self) {
        if let Some(bar) = self.bar {
            bar.finish();
        }
    }
}
