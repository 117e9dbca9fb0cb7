//! Malformed experiment files: one located error line `file:line: key: message`, exit code 2,
//! nothing trained, evaluated or written — for `experiment run` and (for what the file alone
//! shows) `experiment report`.

mod common;

use std::path::Path;
use std::process::Command;

struct Case {
    name: &'static str,
    /// The experiment file; `{ws}` is the workspace, `{dir}` the case's folder.
    text: &'static str,
    /// What the error line must contain (after the file's path).
    expect: &'static str,
    /// The file alone shows the problem, so `report` finds it too (else only `run`, which
    /// loads every cell's config).
    in_report: bool,
}

/// A valid experiment's parts, to be combined with one broken key each.
const METHODS: &str = "methods:\n  - {name: a, config: '{ws}/configs/ppo_nav.yaml'}\n";
const REST: &str = "seeds: [0]\nfamilies: {apartment: {}}\n";

const CASES: &[Case] = &[
    Case {
        name: "unknown method config",
        text: "methods:\n  - {name: a, config: '{dir}/nope.yaml'}\nseeds: [0]\nfamilies: {apartment: {}}\n",
        expect: ":2: methods.0.config: unknown method config",
        in_report: true,
    },
    Case {
        name: "empty seed list",
        text: "methods:\n  - {name: a, config: '{ws}/configs/ppo_nav.yaml'}\nseeds: []\nfamilies: {apartment: {}}\n",
        expect: ":3: seeds: must list at least one seed",
        in_report: true,
    },
    Case {
        name: "no seeds at all",
        text: "methods:\n  - {name: a, config: '{ws}/configs/ppo_nav.yaml'}\nfamilies: {apartment: {}}\n",
        expect: ":1: seeds: must list at least one seed",
        in_report: true,
    },
    Case {
        name: "unknown family",
        text: "methods:\n  - {name: a, config: '{ws}/configs/ppo_nav.yaml'}\nseeds: [0]\nfamilies:\n  apartment: {}\n  hm4d: {}\n",
        expect: ":6: families.hm4d: unknown family `hm4d`, expected one of `apartment`, `hm3d`",
        in_report: true,
    },
    Case {
        name: "duplicated method name",
        text: "methods:\n  - {name: a, config: '{ws}/configs/ppo_nav.yaml'}\n  - {name: a, config: '{ws}/configs/hwm_nav.yaml'}\nseeds: [0]\nfamilies: {apartment: {}}\n",
        expect: ":3: methods.1.name: duplicate method name `a` (also methods.0)",
        in_report: true,
    },
    Case {
        name: "no methods",
        text: "seeds: [0]\nfamilies: {apartment: {}}\n",
        expect: ":1: methods: must list at least one method",
        in_report: true,
    },
    Case {
        name: "unknown key",
        text: "methods:\n  - {name: a, config: '{ws}/configs/ppo_nav.yaml'}\nseeds: [0]\nfamilies: {apartment: {}}\nevaluation: {episodes: 3}\n",
        expect: ":5: evaluation: unknown key",
        in_report: true,
    },
    Case {
        name: "reference that is no method",
        text: "methods:\n  - {name: a, config: '{ws}/configs/ppo_nav.yaml'}\nseeds: [0]\nfamilies: {apartment: {}}\nreference: b\n",
        expect: ":5: reference: names no method (methods: a)",
        in_report: true,
    },
    Case {
        name: "results_from that is no EXPERIMENT/METHOD",
        text: "methods:\n  - {name: a, config: '{ws}/configs/ppo_nav.yaml', results_from: table1}\nseeds: [0]\nfamilies: {apartment: {}}\n",
        expect: ":2: methods.0.results_from: `table1`: must be EXPERIMENT/METHOD, e.g. `table1/hwm`",
        in_report: true,
    },
    Case {
        name: "an evaluation-only override of the env",
        text: "methods:\n  - name: a\n    config: '{ws}/configs/ppo_nav.yaml'\n    eval_set: {env.nav.max_steps: 5}\nseeds: [0]\nfamilies: {apartment: {}}\n",
        expect: ":4: methods.0.eval_set.env.nav.max_steps: evaluation-only overrides may set `agent.` keys only",
        in_report: true,
    },
    Case {
        name: "an evaluation-only override the method's agent does not have",
        text: "methods:\n  - name: a\n    config: '{ws}/configs/ppo_nav.yaml'\n    eval_set: {agent.risk_patience: 12}\nseeds: [0]\nfamilies: {apartment: {}}\n",
        expect: ":4: methods.0.eval_set.agent.risk_patience: agent.risk_patience: unknown key",
        in_report: false,
    },
    Case {
        name: "runs_from naming no other method",
        text: "methods:\n  - {name: a, config: '{ws}/configs/ppo_nav.yaml', runs_from: a}\nseeds: [0]\nfamilies: {apartment: {}}\n",
        expect: ":2: methods.0.runs_from: `a`: must name another method of this file (methods: a)",
        in_report: true,
    },
    Case {
        name: "runs_from of a method trained with another config",
        text: "methods:\n  - {name: a, config: '{ws}/configs/ppo_nav.yaml'}\n  - {name: b, config: '{ws}/configs/hwm_nav.yaml', runs_from: a}\nseeds: [0]\nfamilies: {apartment: {}}\n",
        expect: ":3: methods.1.runs_from: `a` trains a/apartment/seed-0 with another config than `b`",
        in_report: false,
    },
    Case {
        name: "a method name that is no folder name",
        text: "methods:\n  - {name: 'a/b', config: '{ws}/configs/ppo_nav.yaml'}\nseeds: [0]\nfamilies: {apartment: {}}\n",
        expect: ":2: methods.0.name: `a/b`: must be a folder name",
        in_report: true,
    },
    Case {
        name: "unknown scenario",
        text: "methods:\n  - {name: a, config: '{ws}/configs/ppo_nav.yaml'}\nseeds: [0]\nfamilies: {apartment: {}}\neval:\n  scenarios: [static, crowded]\n",
        expect: ":6: eval.scenarios.1: unknown variant `crowded`",
        in_report: true,
    },
    Case {
        name: "headline not evaluated",
        text: "methods:\n  - {name: a, config: '{ws}/configs/ppo_nav.yaml'}\nseeds: [0]\nfamilies: {apartment: {}}\neval:\n  scenarios: [static]\n  headline: dense\n",
        expect: ":7: eval.headline: must be one of the scenarios",
        in_report: true,
    },
    Case {
        name: "paper numbers for an unknown family",
        text: "methods:\n  - name: a\n    config: '{ws}/configs/ppo_nav.yaml'\n    paper: {igibson: {sr: {mean: 0.7, sd: 0.1}}}\nseeds: [0]\nfamilies: {apartment: {}}\n",
        expect: ":4: methods.0.paper.igibson: unknown family `igibson`",
        in_report: true,
    },
    Case {
        name: "override of an unknown key",
        text: "methods:\n  - {name: a, config: '{ws}/configs/ppo_nav.yaml'}\nseeds: [0]\nfamilies: {apartment: {}}\nset:\n  trainer.total_stepz: 5\n",
        expect: ":6: set.trainer.total_stepz: trainer.total_stepz: unknown key",
        in_report: false,
    },
    Case {
        name: "family override out of range",
        text: "methods:\n  - {name: a, config: '{ws}/configs/ppo_nav.yaml'}\nseeds: [0]\nfamilies:\n  hm3d:\n    set: {env.nav.resolution: 2}\n",
        expect: ":6: families.hm3d.set.env.nav.resolution: env.nav.resolution: must be in 8..=512",
        in_report: false,
    },
    Case {
        name: "more pedestrians than a scene holds",
        text: "methods:\n  - {name: a, config: '{ws}/configs/ppo_nav.yaml'}\nseeds: [0]\nfamilies: {apartment: {}}\neval:\n  sweep: {counts: [0, 400]}\n",
        expect: ":6: eval.sweep.counts: `a` (apartment): nav.obstacles.count:",
        in_report: false,
    },
    Case {
        name: "a method that is not a navigation config",
        text: "methods:\n  - {name: a, config: '{ws}/configs/cartpole_ppo.yaml'}\nseeds: [0]\nfamilies: {apartment: {}}\n",
        expect: ":2: methods.0.config: `a`: an experiment needs the navigation env (`nav`), got `CartPole-v1`",
        in_report: false,
    },
    Case {
        name: "an error inside a method's own config names that file",
        text: "methods:\n  - {name: a, config: '{dir}/bad.yaml'}\nseeds: [0]\nfamilies: {apartment: {}}\n",
        expect: "bad.yaml:2: env.nav.resolutio: unknown key",
        in_report: false,
    },
];

fn expand(text: &str, dir: &Path) -> String {
    text.replace("{ws}", &common::workspace().display().to_string())
        .replace("{dir}", &dir.display().to_string())
}

#[test]
fn every_malformed_experiment_fails_with_one_located_error() {
    // The pieces above are what a valid file is made of.
    assert!(CASES
        .iter()
        .any(|c| c.text.starts_with(METHODS) && c.text.contains(REST)));
    for case in CASES {
        let tmp = common::tempdir();
        let dir = tmp.path();
        std::fs::write(
            dir.join("bad.yaml"),
            "include: '{ws}/configs/ppo_nav.yaml'\nenv: {nav: {resolutio: 8}}\n"
                .replace("{ws}", &common::workspace().display().to_string()),
        )
        .unwrap();
        let file = dir.join("exp.yaml");
        std::fs::write(&file, expand(case.text, dir)).unwrap();
        let (runs, results, out) = (dir.join("runs"), dir.join("results"), dir.join("out"));
        let mut commands = vec![vec![
            "run".to_string(),
            file.display().to_string(),
            "--runs".into(),
            runs.display().to_string(),
            "--results".into(),
            results.display().to_string(),
        ]];
        if case.in_report {
            commands.push(vec![
                "report".into(),
                file.display().to_string(),
                "--results".into(),
                results.display().to_string(),
                "--out".into(),
                out.display().to_string(),
            ]);
        }
        for args in commands {
            let output = Command::new(env!("CARGO_BIN_EXE_hwmrl"))
                .arg("experiment")
                .args(&args)
                .output()
                .expect("run hwmrl");
            let stderr = String::from_utf8_lossy(&output.stderr);
            let what = format!("{}: {}", case.name, args[0]);
            assert_eq!(output.status.code(), Some(2), "{what}: exit code; {stderr}");
            let lines: Vec<&str> = stderr.lines().collect();
            assert_eq!(lines.len(), 1, "{what}: one line, got {stderr}");
            assert!(
                lines[0].contains(case.expect),
                "{what}: `{}` lacks `{}`",
                lines[0],
                case.expect
            );
            assert!(output.stdout.is_empty(), "{what}: nothing on stdout");
            for path in [&runs, &results, &out] {
                assert!(!path.exists(), "{what}: {} written", path.display());
            }
        }
    }
}

#[test]
fn bad_arguments_exit_with_code_two() {
    let smoke = common::workspace().join("configs/experiments/smoke.yaml");
    let smoke = smoke.to_str().unwrap();
    for (args, expect) in [
        (vec!["run", smoke, "--jobs", "0"], "--jobs: must be >= 1"),
        (vec!["run", smoke, "--only", "a[b"], "--only a[b:"),
    ] {
        let output = Command::new(env!("CARGO_BIN_EXE_hwmrl"))
            .arg("experiment")
            .args(&args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(expect), "{args:?}: {stderr}");
    }
}
