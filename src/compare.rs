//! `compare`: two agents (or configs) over seeds, from one `eval --json` output per seed: for
//! each metric the mean and 95% confidence half-width of each group and Welch's t-test, the
//! statistics a paper reports.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::stats::{summarize, welch_t_test, Summary, Welch};

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MetricComparison {
    pub metric: String,
    pub a: Summary,
    pub b: Summary,
    /// `None` when a group has fewer than two values or neither varies.
    pub welch: Option<Welch>,
}

/// Bad input: a file that cannot be read or is not an evaluation, or a metric it lacks.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct CompareError {
    pub path: String,
    pub message: String,
}

/// Compares group `a` with group `b` (each file one seed's `eval --json` output) on `metrics`:
/// top-level numbers such as `sr`, `spl`, `cr`, `mean_return`, or episode metrics under
/// `metrics`.
pub fn compare(
    a: &[PathBuf],
    b: &[PathBuf],
    metrics: &[String],
) -> Result<Vec<MetricComparison>, CompareError> {
    let (a, b) = (read_all(a)?, read_all(b)?);
    metrics
        .iter()
        .map(|m| {
            let (xa, xb) = (values(&a, m)?, values(&b, m)?);
            Ok(MetricComparison {
                metric: m.clone(),
                a: summarize(&xa),
                b: summarize(&xb),
                welch: welch_if_testable(&xa, &xb),
            })
        })
        .collect()
}

/// Welch's test of `a` against `b`, or `None` when a group has fewer than two values or
/// neither varies (the test is undefined).
pub fn welch_if_testable(a: &[f64], b: &[f64]) -> Option<Welch> {
    let testable = |x: &[f64]| x.len() >= 2;
    let varies = |x: &[f64]| x.iter().any(|&v| v != x[0]);
    (testable(a) && testable(b) && (varies(a) || varies(b))).then(|| welch_t_test(a, b))
}

fn read_all(paths: &[PathBuf]) -> Result<Vec<(PathBuf, serde_json::Value)>, CompareError> {
    paths
        .iter()
        .map(|p| {
            let err = |message: String| CompareError {
                path: p.display().to_string(),
                message,
            };
            let text = std::fs::read_to_string(p).map_err(|e| err(e.to_string()))?;
            let value: serde_json::Value = serde_json::from_str(&text)
                .map_err(|e| err(format!("not an `eval --json` output: {e}")))?;
            Ok((p.clone(), value))
        })
        .collect()
}

fn values(group: &[(PathBuf, serde_json::Value)], metric: &str) -> Result<Vec<f64>, CompareError> {
    group.iter().map(|(p, v)| value(p, v, metric)).collect()
}

fn value(path: &Path, eval: &serde_json::Value, metric: &str) -> Result<f64, CompareError> {
    eval.get(metric)
        .or_else(|| eval.get("metrics").and_then(|m| m.get(metric)))
        .and_then(serde_json::Value::as_f64)
        .ok_or_else(|| CompareError {
            path: path.display().to_string(),
            message: format!("{metric}: not a number in this evaluation"),
        })
}

/// The comparison as an aligned table.
pub fn table(rows: &[MetricComparison]) -> String {
    let group = |s: &Summary| format!("{:.3} ± {:.3} (n={})", s.mean, s.ci95, s.n);
    let mut out = format!(
        "{:<12} {:<24} {:<24} {:>8} {:>6} {:>7}\n",
        "metric", "A", "B", "Welch t", "dof", "p"
    );
    for r in rows {
        let test = r
            .welch
            .as_ref()
            .map_or(format!("{:>8} {:>6} {:>7}", "-", "-", "-"), |w| {
                format!("{:>8.3} {:>6.2} {:>7.4}", w.t, w.dof, w.p_two_sided)
            });
        out += &format!(
            "{:<12} {:<24} {:<24} {test}\n",
            r.metric,
            group(&r.a),
            group(&r.b)
        );
    }
    out
}
