//! The results of an experiment gathered from its result folders, and the statistics its
//! report shows: per (method, family) the cells present, and per scenario and metric the
//! summary over seeds and Welch's test against the reference method.

use std::collections::BTreeMap;
use std::path::Path;

use hwmrl_envs::WORLD_VERSION;

use super::results::{read_cell, CellResult, ResultsError, Scores};
use super::spec::{ExperimentSpec, Metric};
use crate::compare::welch_if_testable;
use crate::stats::{summarize, Summary, Welch};

/// Every complete cell of the experiment's methods, families and seeds, in the file's order.
pub struct Collected {
    /// By (method, family): the cells present, in the order of the file's seeds.
    cells: BTreeMap<(String, String), Vec<CellResult>>,
}

/// A number per cell and scenario that a table shows: a metric of the paper's tables, or one
/// of how the episodes went.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Measure {
    Metric(Metric),
    Length,
    Walked,
    ContactsPerMetre,
    FailedStop,
    Timeout,
}

impl From<Metric> for Measure {
    fn from(m: Metric) -> Self {
        Measure::Metric(m)
    }
}

impl Measure {
    /// How the episodes went, in the order of the report's columns.
    pub const EPISODES: [Measure; 5] = [
        Measure::Length,
        Measure::Walked,
        Measure::ContactsPerMetre,
        Measure::FailedStop,
        Measure::Timeout,
    ];

    /// Its value in one evaluation; `None` where the evaluation does not say.
    pub fn of(self, s: &Scores) -> Option<f64> {
        match self {
            Measure::Metric(m) => Some(s.get(m)),
            Measure::Length => s.episodes.map(|e| e.length),
            Measure::Walked => s.episodes.map(|e| e.walked),
            Measure::ContactsPerMetre => s.episodes.and_then(|e| e.contacts_per_metre()),
            Measure::FailedStop => s.episodes.and_then(|e| e.failed_stop),
            Measure::Timeout => s.episodes.and_then(|e| e.timeout),
        }
    }

    /// Decimals in a table: rates to the thousandth, steps to the tenth, metres to the cm.
    pub fn decimals(self) -> usize {
        match self {
            Measure::Metric(_)
            | Measure::ContactsPerMetre
            | Measure::FailedStop
            | Measure::Timeout => 3,
            Measure::Length => 1,
            Measure::Walked => 2,
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            Measure::Metric(m) => m.label(),
            Measure::Length => "episode length (steps)",
            Measure::Walked => "walked (m)",
            Measure::ContactsPerMetre => "contact steps / m",
            Measure::FailedStop => "STOP away from goal",
            Measure::Timeout => "timed out",
        }
    }
}

/// One entry of a table: the summary over seeds and the test against the reference.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    pub summary: Summary,
    /// `None` for the reference itself, or when the test is undefined.
    pub welch: Option<Welch>,
}

impl Collected {
    /// Read `RESULTS/EXPERIMENT/METHOD/FAMILY/seed-S` for every cell `spec` names.
    pub fn read(
        spec: &ExperimentSpec,
        results: &Path,
        experiment: &str,
    ) -> Result<Self, ResultsError> {
        let mut cells = BTreeMap::new();
        for m in &spec.methods {
            for family in spec.families.keys() {
                let parent = results.join(m.folder(experiment)).join(family);
                let mut present = Vec::new();
                for &seed in &spec.seeds {
                    // A result of another world is not comparable: the stale list names it.
                    let cell = read_cell(&parent, seed)?;
                    present.extend(cell.filter(|c| c.info.world == WORLD_VERSION));
                }
                cells.insert((m.name.clone(), family.clone()), present);
            }
        }
        Ok(Self { cells })
    }

    /// The cells present of a method on a family.
    pub fn cells(&self, method: &str, family: &str) -> &[CellResult] {
        self.cells
            .get(&(method.to_string(), family.to_string()))
            .map_or(&[], Vec::as_slice)
    }

    /// Every present cell.
    pub fn all(&self) -> impl Iterator<Item = &CellResult> {
        self.cells.values().flatten()
    }

    /// One value per present seed that evaluated `scenario` (and, for how the episodes went,
    /// recorded it).
    pub fn values(
        &self,
        method: &str,
        family: &str,
        scenario: &str,
        measure: impl Into<Measure>,
    ) -> Vec<f64> {
        let measure = measure.into();
        self.cells(method, family)
            .iter()
            .filter_map(|c| measure.of(c.scenarios.get(scenario)?))
            .collect()
    }

    /// The table entry of `method`, tested against `reference` (none for the reference
    /// itself); `None` when no seed has the scenario.
    pub fn entry(
        &self,
        method: &str,
        reference: &str,
        family: &str,
        scenario: &str,
        measure: impl Into<Measure>,
    ) -> Option<Entry> {
        let measure = measure.into();
        let xs = self.values(method, family, scenario, measure);
        if xs.is_empty() {
            return None;
        }
        let welch = (method != reference)
            .then(|| welch_if_testable(&xs, &self.values(reference, family, scenario, measure)))
            .flatten();
        Some(Entry {
            summary: summarize(&xs),
            welch,
        })
    }
}

/// Mean and SD over seeds at each x of a set of per-seed curves (x, y), for the x values any
/// seed has; the SD is over the seeds that have that x.
pub fn band(curves: &[Vec<(f64, f64)>]) -> Vec<(f64, Summary)> {
    let mut at: BTreeMap<u64, (f64, Vec<f64>)> = BTreeMap::new();
    for curve in curves {
        for &(x, y) in curve {
            at.entry(x.to_bits()).or_insert((x, Vec::new())).1.push(y);
        }
    }
    let mut points: Vec<(f64, Summary)> = at
        .into_values()
        .map(|(x, ys)| (x, summarize(&ys)))
        .collect();
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    points
}

/// A metric of the density sweep of each present seed, as (pedestrians, value) curves.
pub fn sweep_curves(cells: &[CellResult], metric: Metric) -> Vec<Vec<(f64, f64)>> {
    cells
        .iter()
        .map(|c| {
            c.sweep
                .iter()
                .map(|(n, s): &(usize, Scores)| (*n as f64, s.get(metric)))
                .collect()
        })
        .collect()
}

/// The validation SR of each present seed, as (env steps, SR) curves.
pub fn val_curves(cells: &[CellResult]) -> Vec<Vec<(f64, f64)>> {
    cells
        .iter()
        .map(|c| c.val_sr.iter().map(|&(x, y)| (x as f64, y)).collect())
        .collect()
}
