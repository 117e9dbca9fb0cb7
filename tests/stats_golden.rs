//! Evaluation statistics against scipy.

mod common;

use hwmrl::stats::{summarize, welch_t_test};

#[test]
fn matches_scipy() {
    let data = common::golden("stats_scipy.json");
    for (i, c) in data["cases"].as_array().unwrap().iter().enumerate() {
        let a: Vec<f64> = serde_json::from_value(c["a"].clone()).unwrap();
        let b: Vec<f64> = serde_json::from_value(c["b"].clone()).unwrap();
        let s = summarize(&a);
        let w = welch_t_test(&a, &b);
        let close = |got: f64, key: &str| {
            let want = c[key].as_f64().unwrap();
            assert!(
                (got - want).abs() <= 1e-9 * want.abs().max(1.0),
                "case {i} {key}: {got} != {want}"
            );
        };
        close(s.mean, "a_mean");
        close(s.sd, "a_sd_ddof1");
        close(s.ci95, "a_ci95_halfwidth");
        close(w.t, "welch_t");
        close(w.p_two_sided, "p_two_sided");
    }
}
