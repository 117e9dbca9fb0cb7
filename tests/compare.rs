//! `compare` over seeds: the statistics against scipy, read from `eval --json`-shaped files.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use hwmrl::compare::compare;

/// One `eval --json`-like file per value: `sr` at the top level, `ep_x` under `metrics`.
fn write_group(dir: &Path, name: &str, values: &[f64]) -> Vec<PathBuf> {
    values
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let path = dir.join(format!("{name}{i}.json"));
            let json = serde_json::json!({"episodes": 10, "sr": v, "metrics": {"ep_x": 2.0 * v}});
            std::fs::write(&path, json.to_string()).unwrap();
            path
        })
        .collect()
}

#[test]
fn matches_scipy_on_files() {
    let golden = common::golden("stats_scipy.json");
    for (i, c) in golden["cases"].as_array().unwrap().iter().enumerate() {
        let tmp = common::tempdir();
        let a: Vec<f64> = serde_json::from_value(c["a"].clone()).unwrap();
        let b: Vec<f64> = serde_json::from_value(c["b"].clone()).unwrap();
        let (fa, fb) = (
            write_group(tmp.path(), "a", &a),
            write_group(tmp.path(), "b", &b),
        );
        let rows = compare(&fa, &fb, &["sr".into(), "ep_x".into()]).unwrap();
        let close = |got: f64, want: f64, what: &str| {
            assert!(
                (got - want).abs() <= 1e-9 * want.abs().max(1.0),
                "case {i} {what}: {got} != {want}"
            );
        };
        let want = |k: &str| c[k].as_f64().unwrap();
        let sr = &rows[0];
        close(sr.a.mean, want("a_mean"), "mean");
        close(sr.a.sd, want("a_sd_ddof1"), "sd");
        close(sr.a.ci95, want("a_ci95_halfwidth"), "ci95");
        let w = sr.welch.as_ref().expect("two groups of several values");
        close(w.t, want("welch_t"), "t");
        close(w.p_two_sided, want("p_two_sided"), "p");
        // Scaling both groups by 2 (the nested metric) keeps t and p.
        let x = rows[1].welch.as_ref().unwrap();
        close(x.t, want("welch_t"), "t of the nested metric");
        close(
            rows[1].a.mean,
            2.0 * want("a_mean"),
            "mean of the nested metric",
        );
    }
}

#[test]
fn no_test_without_spread_or_with_one_seed() {
    let tmp = common::tempdir();
    let same = compare(
        &write_group(tmp.path(), "a", &[0.5, 0.5]),
        &write_group(tmp.path(), "b", &[0.5, 0.5]),
        &["sr".into()],
    )
    .unwrap();
    assert_eq!(same[0].welch, None);
    let one = compare(
        &write_group(tmp.path(), "c", &[0.4]),
        &write_group(tmp.path(), "d", &[0.5, 0.7]),
        &["sr".into()],
    )
    .unwrap();
    assert_eq!(one[0].welch, None);
    assert_eq!(one[0].b.n, 2);
}

#[test]
fn bad_files_and_metrics_exit_with_code_two_naming_the_file() {
    let tmp = common::tempdir();
    let good = write_group(tmp.path(), "a", &[0.1, 0.2]);
    let not_json = tmp.path().join("config.yaml");
    std::fs::write(&not_json, "seed: 1\n").unwrap();
    let g = |p: &PathBuf| p.display().to_string();
    let cases: Vec<(Vec<String>, String)> = vec![
        (
            vec!["--metrics".into(), "sr,bogus".into()],
            format!("{}: bogus: not a number", g(&good[0])),
        ),
        (
            vec!["--b".into(), g(&tmp.path().join("missing.json"))],
            "missing.json".into(),
        ),
        (
            vec!["--b".into(), g(&not_json)],
            format!("{}: not an `eval --json` output", g(&not_json)),
        ),
    ];
    for (extra, expect) in cases {
        let mut args = vec![
            "compare".to_string(),
            "--a".into(),
            g(&good[0]),
            g(&good[1]),
        ];
        if !extra.contains(&"--b".to_string()) {
            args.extend(["--b".into(), g(&good[0]), g(&good[1])]);
        }
        args.extend(extra);
        let out = Command::new(env!("CARGO_BIN_EXE_hwmrl"))
            .args(&args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{args:?}: one message: {stderr}");
        assert!(stderr.contains(&expect), "`{stderr}` lacks `{expect}`");
        assert!(out.stdout.is_empty());
    }
}
