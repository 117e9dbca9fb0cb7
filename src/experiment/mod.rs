//! Experiments as code: a YAML file names methods (each a config), seeds, scene families with
//! their overrides and the evaluation protocol ([`spec`]); `hwmrl experiment run` trains and
//! evaluates every (method, family, seed) cell that has no result yet and writes one small
//! result folder per cell ([`run`], [`results`]); `hwmrl experiment report` turns the result
//! folders alone into a Markdown report with tables ([`report`]), the paper's claims tested
//! ([`claims`]) and SVG figures ([`figures`]).
//!
//! Layout: run directories (checkpoints) under `RUNS/EXPERIMENT/METHOD/FAMILY/seed-S/`, outside
//! git; results under `RESULTS/EXPERIMENT/METHOD/FAMILY/seed-S/`, small enough to commit; the
//! report at `OUT/EXPERIMENT.md` with its figures in `OUT/EXPERIMENT/`.

pub mod cell;
pub mod claims;
pub mod figures;
pub mod provenance;
pub mod report;
pub mod results;
pub mod run;
pub mod spec;
pub mod table;

pub use cell::Cell;
pub use spec::{load, ExperimentSpec, LoadedSpec};
