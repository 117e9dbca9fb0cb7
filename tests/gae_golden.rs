//! GAE against Stable-Baselines3's own RolloutBuffer.compute_returns_and_advantage.

mod common;

use hwmrl::gae::gae;

fn flat<T: serde::de::DeserializeOwned>(v: &serde_json::Value) -> Vec<T> {
    let rows: Vec<Vec<T>> = serde_json::from_value(v.clone()).unwrap();
    rows.into_iter().flatten().collect()
}

#[test]
fn matches_sb3_on_every_case() {
    let data = common::golden("gae_sb3.json");
    let cases = data["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 6);
    for (i, c) in cases.iter().enumerate() {
        let rewards: Vec<f32> = flat(&c["rewards"]);
        let values: Vec<f32> = flat(&c["values"]);
        let starts: Vec<bool> = flat::<f64>(&c["episode_starts"])
            .into_iter()
            .map(|x| x > 0.5)
            .collect();
        let last_values: Vec<f32> = serde_json::from_value(c["last_values"].clone()).unwrap();
        let last_dones: Vec<bool> = serde_json::from_value::<Vec<f64>>(c["last_dones"].clone())
            .unwrap()
            .into_iter()
            .map(|x| x > 0.5)
            .collect();
        let (gamma, lambda) = (
            c["gamma"].as_f64().unwrap() as f32,
            c["gae_lambda"].as_f64().unwrap() as f32,
        );
        let (adv, ret) = gae(
            &rewards,
            &values,
            &vec![true; rewards.len()],
            &starts,
            &last_values,
            &last_dones,
            gamma,
            lambda,
        );
        for (name, got, want) in [
            ("advantages", &adv, flat::<f32>(&c["advantages"])),
            ("returns", &ret, flat::<f32>(&c["returns"])),
        ] {
            assert_eq!(got.len(), want.len());
            for (j, (g, w)) in got.iter().zip(&want).enumerate() {
                assert!(
                    (g - w).abs() <= 1e-5 * w.abs().max(1.0),
                    "case {i} {name}[{j}]: {g} != {w}"
                );
            }
        }
    }
}
