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

/// A small navigation experiment: static, then a stage with pedestrians.
const NAV_STAGES: &str = "env: {id: nav, num_envs: 1, nav: {resolution: 16}}
curriculum:
  stages:
    - {name: static, env: {nav: {obstacles: {preset: static}}}, until: {env_steps: 100}}
    - {name: mild, env: {nav: {obstacles: {preset: mild}}}}
";

const NAV_DENSE_150: &str =
    "env:\n  id: nav\n  nav: {resolution: 16, obstacles: {preset: dense, count: 150}}\n";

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
        expect: "exp.yaml:2: env.id: unknown variant `Pong-v5`, expected `CartPole-v1` or `nav`",
    },
    Case {
        name: "settings for another env",
        files: &[("exp.yaml", "env:\n  id: CartPole-v1\n  nav: {}\n")],
        args: &[],
        expect: "exp.yaml:3: env.nav: unknown key, expected one of `num_envs`, `threads`, `cartpole`",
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
            ("part.yaml", "env:\n  id: CartPole-v1\n  num_envs: 0\n"),
        ],
        args: &[],
        expect: "part.yaml:3: env.num_envs: must be in 1..=1024, got 0",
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
        name: "nav value out of range",
        files: &[("exp.yaml", "env:\n  id: nav\n  nav: {resolution: 0}\n")],
        args: &[],
        expect: "exp.yaml:3: env.nav.resolution: must be in 8..=512",
    },
    Case {
        name: "misspelt nav key",
        files: &[("exp.yaml", "env:\n  id: nav\n  nav:\n    resolutoin: 64\n")],
        args: &[],
        expect: "exp.yaml:4: env.nav.resolutoin: unknown key",
    },
    Case {
        name: "unknown obstacle preset",
        files: &[(
            "exp.yaml",
            "env:\n  id: nav\n  nav:\n    obstacles: {preset: crowded}\n",
        )],
        args: &[],
        expect: "exp.yaml:4: env.nav.obstacles.preset: unknown variant `crowded`",
    },
    Case {
        name: "nav value of the wrong type",
        files: &[("exp.yaml", "env:\n  id: nav\n  nav:\n    max_steps: many\n")],
        args: &[],
        expect: "exp.yaml:4: env.nav.max_steps: invalid type",
    },
    Case {
        name: "nav values inconsistent with each other",
        files: &[(
            "exp.yaml",
            "env:\n  id: nav\n  nav:\n    geodesic_min: 5\n    geodesic_max: 2\n",
        )],
        args: &[],
        expect: "exp.yaml:5: env.nav.geodesic_max: must be > geodesic_min",
    },
    Case {
        name: "more pedestrians than the scene holds (found by building the env)",
        files: &[("exp.yaml", NAV_DENSE_150)],
        args: &[],
        expect: "exp.yaml:3: env.nav",
    },
    Case {
        name: "graph too small for its own nodes",
        files: &[("exp.yaml", "agent:\n  name: hwm\n  max_nodes: 1\n")],
        args: &[],
        expect: "exp.yaml:3: agent.max_nodes: must be in 2..=1024, got 1",
    },
    Case {
        name: "initial alpha outside its range",
        files: &[(
            "exp.yaml",
            "agent:\n  name: hwm\n  alpha_range: [0.5, 2.0]\n  alpha0: 3.0\n",
        )],
        args: &[],
        expect: "agent.alpha0: must be in [0.5, 2], got 3",
    },
    Case {
        name: "risk block threshold outside (0, 1)",
        files: &[("exp.yaml", "agent:\n  name: hwm\n  risk_block: 1.0\n")],
        args: &[],
        expect: "exp.yaml:3: agent.risk_block: must be in (0, 1), got 1",
    },
    Case {
        name: "risk patience without the risk block",
        files: &[("exp.yaml", "agent:\n  name: hwm\n  risk_patience: 6\n")],
        args: &[],
        expect: "exp.yaml:3: agent.risk_patience: needs risk_block",
    },
    Case {
        name: "zero-width hidden layer",
        files: &[("exp.yaml", "agent: {name: mlp, hidden: [64, 0]}\n")],
        args: &[],
        expect: "exp.yaml:1: agent.hidden.1: must be in 1..=8192, got 0",
    },
    Case {
        name: "zero GRU state",
        files: &[("exp.yaml", "agent:\n  name: gru\n  hidden: 0\n")],
        args: &[],
        expect: "exp.yaml:3: agent.hidden: must be in 1..=8192, got 0",
    },
    Case {
        name: "zero encoder state",
        files: &[(
            "exp.yaml",
            "agent:\n  name: ppo_e2e\n  encoder:\n    hidden: 0\n",
        )],
        args: &[],
        expect: "exp.yaml:4: agent.encoder.hidden: must be in 1..=8192, got 0",
    },
    Case {
        name: "unknown backbone",
        files: &[(
            "exp.yaml",
            "agent:\n  name: ppo_e2e\n  encoder: {backbone: resnet50}\n",
        )],
        args: &[],
        expect: "exp.yaml:3: agent.encoder.backbone: unknown variant `resnet50`",
    },
    Case {
        name: "single_wm with a key of hwm's",
        files: &[("exp.yaml", "agent:\n  name: single_wm\n  max_nodes: 12\n")],
        args: &[],
        expect: "exp.yaml:3: agent.max_nodes: unknown key",
    },
    Case {
        name: "single_wm with no horizon",
        files: &[("exp.yaml", "agent:\n  name: single_wm\n  horizon: 0\n")],
        args: &[],
        expect: "exp.yaml:3: agent.horizon: must be in 1..=64, got 0",
    },
    Case {
        name: "obstacle tracks read from an env that has none",
        files: &[(
            "exp.yaml",
            "env: {id: nav, num_envs: 1, nav: {resolution: 16, observations: {obstacles: false}}}\nagent:\n  name: ppo_e2e\n  encoder:\n    tracks: {hidden: 16}\n",
        )],
        args: &[],
        expect: "exp.yaml:5: agent.encoder.tracks.enabled: agent `ppo_e2e` does not fit this env: observation field `obstacles` is missing",
    },
    Case {
        name: "map cell outside its range (semantic_map_astar)",
        files: &[(
            "exp.yaml",
            "agent:\n  name: semantic_map_astar\n  map:\n    cell: 0.5\n",
        )],
        args: &[],
        expect: "exp.yaml:4: agent.map.cell: must be in [0.05, 0.25], got 0.5",
    },
    Case {
        name: "oracle horizon too long",
        files: &[("exp.yaml", "agent:\n  name: oracle\n  horizon: 500\n")],
        args: &[],
        expect: "exp.yaml:3: agent.horizon: must be in 0..=100, got 500",
    },
    Case {
        name: "oracle without the privileged observations",
        files: &[(
            "exp.yaml",
            "env: {id: nav, num_envs: 1, nav: {resolution: 16}}\nagent:\n  name: oracle\n",
        )],
        args: &[],
        expect: "exp.yaml:3: agent.name: agent `oracle` does not fit this env: observation field `privileged_map` is missing",
    },
    Case {
        name: "agent that does not fit the env",
        files: &[("exp.yaml", "env: {id: CartPole-v1}\nagent:\n  name: hwm\n")],
        args: &[],
        expect: "exp.yaml:3: agent.name: agent `hwm` does not fit this env",
    },
    Case {
        name: "misspelt key in a curriculum stage",
        files: &[("exp.yaml", NAV_STAGES)],
        args: &["--set", "curriculum.stages.1.env.nav.resolutoin=64"],
        expect: "--set curriculum.stages.1.env.nav.resolutoin=64: curriculum.stages.1.env.nav.resolutoin: unknown key",
    },
    Case {
        name: "misspelt key in a curriculum stage of the file",
        files: &[(
            "exp.yaml",
            "env: {id: nav, num_envs: 1, nav: {resolution: 16}}\ncurriculum:\n  stages:\n    - {name: static, until: {env_steps: 100}}\n    - name: dense\n      env: {nav: {obstacles: {preset: dense, sped_max: 2}}}\n",
        )],
        args: &[],
        expect: "exp.yaml:6: curriculum.stages.1.env.nav.obstacles.sped_max: unknown key",
    },
    Case {
        name: "out-of-range value in a curriculum stage",
        files: &[("exp.yaml", NAV_STAGES)],
        args: &["--set", "curriculum.stages.1.env.nav.obstacles.count=500"],
        expect: "curriculum.stages.1.env.nav.obstacles.count: must be <= 200",
    },
    Case {
        name: "a stage that makes the base invalid",
        files: &[("exp.yaml", NAV_STAGES)],
        args: &["--set", "curriculum.stages.1.env.nav.geodesic_min=30"],
        expect: "exp.yaml:5: curriculum.stages.1.env.nav: makes env.nav.geodesic_max invalid: must be > geodesic_min",
    },
    Case {
        name: "a stage that changes the observations",
        files: &[("exp.yaml", NAV_STAGES)],
        args: &["--set", "curriculum.stages.1.env.nav.resolution=32"],
        expect: "curriculum.stages.1.env: changes the observation",
    },
    Case {
        name: "a stage that changes the number of envs",
        files: &[("exp.yaml", NAV_STAGES)],
        args: &["--set", "curriculum.stages.1.env.num_envs=2"],
        expect: "curriculum.stages.1.env.num_envs: is fixed for the whole run",
    },
    Case {
        name: "a stage rule with two conditions",
        files: &[(
            "exp.yaml",
            "curriculum:\n  stages:\n    - {name: a, until: {env_steps: 5, success_rate: 0.5}}\n    - {name: b}\n",
        )],
        args: &[],
        expect: "exp.yaml:3: curriculum.stages.0.until: give exactly one of",
    },
    Case {
        name: "a stage with settings of another env",
        files: &[(
            "exp.yaml",
            "curriculum:\n  stages:\n    - name: a\n      env: {nav: {resolution: 32}}\n",
        )],
        args: &[],
        expect: "exp.yaml:4: curriculum.stages.0.env.nav: unknown key",
    },
    Case {
        name: "an agent too large to train (each key in range, the product not)",
        files: &[(
            "exp.yaml",
            "env: {id: nav, num_envs: 1, nav: {resolution: 512}}\nagent:\n  name: ppo_e2e\n  encoder: {mlp: 8192}\n",
        )],
        args: &[],
        expect: "exp.yaml:2: agent: has 1147.4M parameters, more than the 50M",
    },
    Case {
        name: "a map as a map key (found by the fuzz test: it panicked)",
        files: &[("exp.yaml", "? ? nav:\n")],
        args: &[],
        expect: "exp.yaml:1: ",
    },
    Case {
        name: "--set through a number",
        files: &[("exp.yaml", GOOD)],
        args: &["--set", "trainer.n_steps.x=1"],
        expect: "--set trainer.n_steps.x=1: trainer.n_steps.x: cannot set: `trainer.n_steps` is a number",
    },
    Case {
        name: "--set of a negative count",
        files: &[("exp.yaml", GOOD)],
        args: &["--set", "env.num_envs=-3"],
        expect: "--set env.num_envs=-3: env.num_envs: invalid value",
    },
    Case {
        name: "an unknown device",
        files: &[("exp.yaml", "seed: 0\ndevice: cuda\n")],
        args: &[],
        expect: "exp.yaml:2: device: unknown variant `cuda`, expected `flex` or `wgpu`",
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
    assert!(CASES.len() >= 30);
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
fn eval_overrides_are_checked_like_a_config() {
    let tmp = common::tempdir();
    let run = tmp.path().join("run");
    std::fs::create_dir_all(&run).unwrap();
    std::fs::write(run.join("config.yaml"), NAV_STAGES).unwrap();
    let run_dir = run.display().to_string();
    let cases: [(&[&str], &str); 3] = [
        (
            &["--set", "env.nav.resolution=0"],
            "--set env.nav.resolution=0: env.nav.resolution: must be in 8..=512",
        ),
        (
            &["--scenario", "crowded"],
            "env.nav.obstacles.preset: unknown variant `crowded`",
        ),
        (
            &["--split", "validation"],
            "env.nav.split: unknown variant `validation`",
        ),
    ];
    for (extra, expect) in cases {
        let mut args: Vec<String> = vec!["eval".into(), "--run-dir".into(), run_dir.clone()];
        args.extend(extra.iter().map(|a| a.to_string()));
        let out = hwmrl(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{extra:?}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{extra:?}: {stderr}");
        assert!(
            stderr.contains(expect),
            "{extra:?}: `{stderr}` lacks `{expect}`"
        );
    }
    let names: Vec<_> = std::fs::read_dir(&run)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["config.yaml"], "eval wrote nothing");
}

#[test]
fn the_shipped_configs_are_valid() {
    for path in common::shipped_configs() {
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

#[cfg(not(feature = "wgpu"))]
#[test]
fn the_wgpu_device_needs_its_feature() {
    let tmp = common::tempdir();
    let config = tmp.path().join("exp.yaml");
    std::fs::write(&config, GOOD).unwrap();
    let run_dir = tmp.path().join("run");
    let args = [
        "train",
        "--config",
        config.to_str().unwrap(),
        "--device",
        "wgpu",
    ];
    let mut args: Vec<String> = args.iter().map(|a| a.to_string()).collect();
    args.extend(["--run-dir".into(), run_dir.display().to_string()]);
    let out = hwmrl(&args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("--set device=wgpu: device: this hwmrl was built without `wgpu`"),
        "{stderr}"
    );
    assert!(!run_dir.exists());
}
