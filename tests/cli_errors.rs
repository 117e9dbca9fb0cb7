//! Bad input: every malformed config or argument fails with one clear message naming the file,
//! the line and the key (or the argument), exit code 2, and nothing written.

mod common;

use std::path::Path;
use std::process::Command;

struct Case {
    name: &'static str,
    /// Files written into the case's directory: (name, text). `exp.yaml` is the config.
    files: &'static [(&'static str, &'static str)],
    /// Arguments after `hwmrl`; `{dir}` is the case's directory.
    args: &'static [&'static str],
    /// What the error line must contain.
    expect: &'static str,
}

const GOOD: &str =
    "env: {id: CartPole-v1, num_envs: 2}\ntrainer: {total_steps: 64, n_steps: 8, batch_size: 16}\n";

const CASES: &[Case] = &[
    Case {
        name: "unknown top-level key",
        files: &[("exp.yaml", "seed: 1\ntrainr:\n  n_steps: 8\n")],
        args: &[],
        expect: "exp.yaml:2: trainr: unknown key",
    },
    Case {
        name: "unknown nested key",
        files: &[("exp.yaml", "trainer:\n  n_steps: 8\n  clip: 0.1\n")],
        args: &[],
        expect: "exp.yaml:3: trainer.clip: unknown key",
    },
    Case {
        name: "wrong type",
        files: &[("exp.yaml", "trainer:\n  total_steps: lots\n")],
        args: &[],
        expect: "exp.yaml:2: trainer.total_steps: invalid type",
    },
    Case {
        name: "negative clip range",
        files: &[("exp.yaml", "seed: 0\ntrainer:\n  clip_range: -0.2\n")],
        args: &[],
        expect: "exp.yaml:3: trainer.clip_range: must be > 0, got -0.2",
    },
    Case {
        name: "zero learning rate",
        files: &[("exp.yaml", "trainer:\n  learning_rate: 0\n")],
        args: &[],
        expect: "exp.yaml:2: trainer.learning_rate: must be > 0",
    },
    Case {
        name: "gamma above one",
        files: &[("exp.yaml", "trainer: {gamma: 1.5}\n")],
        args: &[],
        expect: "exp.yaml:1: trainer.gamma: must be in [0, 1]",
    },
    Case {
        name: "seq_len not dividing n_steps",
        files: &[("exp.yaml", "trainer:\n  n_steps: 32\n  seq_len: 5\n")],
        args: &[],
        expect: "exp.yaml:3: trainer.seq_len: must divide",
    },
    Case {
        name: "loss weight the agent does not have",
        files: &[("exp.yaml", "loss_weights:\n  sem: 1.0\n")],
        args: &[],
        expect: "exp.yaml:2: loss_weights.sem: agent `mlp` has no auxiliary loss",
    },
    Case {
        name: "unknown agent",
        files: &[("exp.yaml", "agent:\n  name: transformer_xl\n")],
        args: &[],
        expect: "exp.yaml:2: agent.name: unknown variant",
    },
    Case {
        name: "unknown env",
        files: &[("exp.yaml", "env:\n  id: Pong-v5\n")],
        args: &[],
        expect: "exp.yaml:2: env.id: unknown env `Pong-v5`",
    },
    Case {
        name: "settings for another env",
        files: &[("exp.yaml", "env:\n  id: CartPole-v1\n  nav: {}\n")],
        args: &[],
        expect: "exp.yaml:3: env.nav: given, but env.id is CartPole-v1",
    },
    Case {
        name: "stage without a rule before the last",
        files: &[(
            "exp.yaml",
            "curriculum:\n  stages:\n    - name: a\n    - name: b\n",
        )],
        args: &[],
        expect: "curriculum.stages.0.until: only the last stage may omit",
    },
    Case {
        name: "missing include",
        files: &[("exp.yaml", "seed: 1\ninclude: [parts/nope.yaml]\n")],
        args: &[],
        expect: "exp.yaml:2: include",
    },
    Case {
        name: "include cycle",
        files: &[
            ("exp.yaml", "include: a.yaml\n"),
            ("a.yaml", "include: b.yaml\n"),
            ("b.yaml", "include: a.yaml\n"),
        ],
        args: &[],
        expect: "include cycle",
    },
    Case {
        name: "error inside an included file",
        files: &[
            ("exp.yaml", "include: part.yaml\nseed: 2\n"),
            ("part.yaml", "env:\n  num_envs: 0\n"),
        ],
        args: &[],
        expect: "part.yaml:2: env.num_envs: must be >= 1",
    },
    Case {
        name: "YAML syntax error",
        files: &[("exp.yaml", "trainer:\n  n_steps: [1, 2\n  gamma: 0.9\n")],
        args: &[],
        expect: "exp.yaml:",
    },
    Case {
        name: "top level is a list",
        files: &[("exp.yaml", "- seed: 1\n")],
        args: &[],
        expect: "exp.yaml:1: the top level must be a map",
    },
    Case {
        name: "--set to an unknown key",
        files: &[("exp.yaml", GOOD)],
        args: &["--set", "trainer.n_step=8"],
        expect: "--set trainer.n_step=8: trainer.n_step: unknown key",
    },
    Case {
        name: "--set without a value",
        files: &[("exp.yaml", GOOD)],
        args: &["--set", "trainer.n_steps"],
        expect: "--set trainer.n_steps: expected KEY=VALUE",
    },
    Case {
        name: "--set out of range",
        files: &[("exp.yaml", GOOD)],
        args: &["--set", "trainer.clip_range=-1"],
        expect: "--set trainer.clip_range=-1: trainer.clip_range: must be > 0, got -1",
    },
    Case {
        name: "--set of the wrong type",
        files: &[("exp.yaml", GOOD)],
        args: &["--set", "seed=[1]"],
        expect: "--set seed=[1]: seed: invalid type",
    },
    Case {
        name: "config file missing",
        files: &[],
        args: &[],
        expect: "exp.yaml",
    },
];

fn hwmrl(args: &[String]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hwmrl"))
        .args(args)
        .output()
        .expect("run hwmrl")
}

fn expand(args: &[&str], dir: &Path) -> Vec<String> {
    args.iter()
        .map(|a| a.replace("{dir}", &dir.display().to_string()))
        .collect()
}

#[test]
fn every_malformed_config_fails_with_one_located_error() {
    assert!(CASES.len() >= 15);
    for case in CASES {
        let tmp = common::tempdir();
        for (name, text) in case.files {
            let path = tmp.path().join(name);
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(path, text).unwrap();
        }
        let run_dir = tmp.path().join("run");
        for command in ["train", "config"] {
            let mut args = vec![
                command.to_string(),
                "--config".into(),
                tmp.path().join("exp.yaml").display().to_string(),
            ];
            if command == "train" {
                args.extend(["--run-dir".into(), run_dir.display().to_string()]);
            }
            args.extend(expand(case.args, tmp.path()));
            let out = hwmrl(&args);
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(
                out.status.code(),
                Some(2),
                "{}: {command}: exit code; stderr: {stderr}",
                case.name
            );
            let lines: Vec<&str> = stderr.lines().collect();
            assert_eq!(lines.len(), 1, "{}: one message, got {stderr}", case.name);
            assert!(
                lines[0].contains(case.expect),
                "{}: `{}` lacks `{}`",
                case.name,
                lines[0],
                case.expect
            );
            assert!(out.stdout.is_empty(), "{}: nothing on stdout", case.name);
            assert!(!run_dir.exists(), "{}: nothing written", case.name);
        }
    }
}

#[test]
fn bad_arguments_exit_with_code_two() {
    let tmp = common::tempdir();
    let missing = tmp.path().join("no-such-run");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["train".into()], "train needs --config"),
        (
            vec![
                "train".into(),
                "--config".into(),
                "x.yaml".into(),
                "--frobnicate".into(),
            ],
            "--frobnicate",
        ),
        (
            vec![
                "train".into(),
                "--resume".into(),
                missing.display().to_string(),
            ],
            "no-such-run",
        ),
        (
            vec![
                "eval".into(),
                "--run-dir".into(),
                missing.display().to_string(),
            ],
            "no-such-run",
        ),
        (
            vec![
                "train".into(),
                "--config".into(),
                "x.yaml".into(),
                "--seed".into(),
                "minus-one".into(),
            ],
            "minus-one",
        ),
    ];
    for (args, expect) in cases {
        let out = hwmrl(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains(expect),
            "{args:?}: `{stderr}` lacks `{expect}`"
        );
    }
    assert!(!missing.exists());
}

#[test]
fn the_shipped_configs_are_valid() {
    for entry in std::fs::read_dir(common::workspace().join("configs")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "yaml") {
            let out = hwmrl(&[
                "config".into(),
                "--config".into(),
                path.display().to_string(),
            ]);
            assert!(
                out.status.success(),
                "{}: {}",
                path.display(),
                String::from_utf8_lossy(&out.stderr)
            );
        }
    }
}
