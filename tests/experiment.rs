//! `hwmrl experiment`: the shipped smoke experiment runs and reports end to end; a run killed
//! mid-cell completes on the rerun without losing or duplicating a cell; a cell whose method
//! changed runs again; the report of a committed fixture of result folders regenerates byte
//! for byte.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn hwmrl(args: &[&str]) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_hwmrl"));
    cmd.arg("experiment")
        .args(args)
        .current_dir(common::workspace())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    cmd
}

fn succeed(cmd: &mut Command) -> Output {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `experiment run FILE` into `dir/runs` and `dir/results`.
fn run(file: &Path, dir: &Path) -> Command {
    let (runs, results) = (dir.join("runs"), dir.join("results"));
    hwmrl(&["run", s(file), "--runs", s(&runs), "--results", s(&results)])
}

fn report(file: &Path, results: &Path, out: &Path) -> Command {
    hwmrl(&["report", s(file), "--results", s(results), "--out", s(out)])
}

/// The `seed-*` folders (complete or temporary) below `parent`.
fn seed_folders(parent: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(parent)
        .map(|d| {
            d.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

#[test]
fn the_smoke_experiment_runs_and_reports_every_cell() {
    let tmp = common::tempdir();
    let file = common::workspace().join("configs/experiments/smoke.yaml");
    // Two cells side by side (the result is the same folders as one at a time).
    let out = succeed(run(&file, tmp.path()).args(["--jobs", "2"]));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("4 cells finished, 0 already had a result"),
        "{stdout}"
    );

    let results = tmp.path().join("results");
    let head = Command::new("git")
        .args(["rev-parse", "HEAD"])
        .current_dir(common::workspace())
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    for method in ["hwm", "ppo_e2e"] {
        for family in ["apartment", "hm3d"] {
            let cell = results
                .join("smoke")
                .join(method)
                .join(family)
                .join("seed-0");
            let info: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(cell.join("cell.json")).unwrap())
                    .unwrap();
            assert_eq!(info["method"], method);
            assert_eq!(info["family"], family);
            assert_eq!(info["env_steps"], 64, "two updates of 2 envs x 16 steps");
            assert_eq!(info["resumed"], false);
            assert_eq!(info["commit"].as_str().map(str::to_string), head);
            let config = std::fs::read_to_string(cell.join("config.yaml")).unwrap();
            assert!(config.contains(&format!("family: {family}")), "{config}");
            for scenario in ["static", "dense"] {
                let eval: serde_json::Value = serde_json::from_str(
                    &std::fs::read_to_string(cell.join(format!("eval/{scenario}.json"))).unwrap(),
                )
                .unwrap();
                assert_eq!(eval["episodes"], 2);
                assert!(eval["sr"].is_number() && eval["cr"].is_number(), "{eval}");
            }
            let sweep: Vec<serde_json::Value> =
                serde_json::from_str(&std::fs::read_to_string(cell.join("sweep.json")).unwrap())
                    .unwrap();
            let counts: Vec<u64> = sweep
                .iter()
                .map(|p| p["pedestrians"].as_u64().unwrap())
                .collect();
            assert_eq!(counts, [0, 8, 16]);
            assert!(cell.join("curve.json").is_file());
        }
    }

    // A second run finds every cell done and trains nothing.
    let out = succeed(&mut run(&file, tmp.path()));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("0 cells finished, 4 already had a result"),
        "{stdout}"
    );

    let docs = tmp.path().join("docs");
    succeed(&mut report(&file, &results, &docs));
    let text = std::fs::read_to_string(docs.join("smoke.md")).unwrap();
    for family in ["## apartment", "## hm3d"] {
        assert!(text.contains(family), "{text}");
    }
    // Every method has its seed in every (family, scenario) table and in the table beneath it
    // of how the episodes went.
    assert_eq!(
        text.matches("| hwm (reference) | 1/1 | ").count(),
        8,
        "{text}"
    );
    assert_eq!(text.matches("| ppo_e2e | 1/1 | ").count(), 8, "{text}");
    assert_eq!(text.matches("| contact steps / m |").count(), 4, "{text}");
    assert!(
        text.contains("0.752 ± 0.023"),
        "the paper's numbers: {text}"
    );
    assert!(!text.contains("Stale results"), "{text}");
    for fig in [
        "val_sr_apartment.svg",
        "val_sr_hm3d.svg",
        "cr.svg",
        "sweep_apartment.svg",
        "sweep_hm3d.svg",
    ] {
        let svg = std::fs::read_to_string(docs.join("smoke").join(fig)).unwrap();
        assert!(svg.starts_with("<svg") && svg.len() > 1000, "{fig}: {svg}");
        assert!(text.contains(&format!("(smoke/{fig})")), "{fig} linked");
    }
}

/// An experiment file of tiny ppo_nav cells (16² images, updates of 32 env steps,
/// checkpointed every update) on one family; `methods` are YAML list items of that config.
fn tiny_experiment(methods: &[&str], seeds: &str, total_steps: u32, episodes: u32) -> String {
    let ppo = common::workspace().join("configs/ppo_nav.yaml");
    let methods: String = methods
        .iter()
        .map(|m| format!("  - {{config: '{}', {m}}}\n", ppo.display()))
        .collect();
    format!(
        "methods:\n{methods}seeds: {seeds}\nfamilies: {{apartment: {{}}}}
set:
  env.num_envs: 2
  env.threads: 1
  env.nav.resolution: 16
  env.nav.max_steps: 20
  trainer.n_steps: 16
  trainer.batch_size: 32
  trainer.total_steps: {total_steps}
  trainer.checkpoint_every: 1
  logging.tensorboard: false
  logging.progress: lines
eval: {{scenarios: [dense], episodes: {episodes}, sweep: {{counts: [2], episodes: 1}}}}
"
    )
}

/// One method, one family, two seeds of twenty short updates.
fn killable_experiment(dir: &Path) -> PathBuf {
    let path = dir.join("kill.yaml");
    std::fs::write(&path, tiny_experiment(&["name: ppo"], "[0, 1]", 640, 2)).unwrap();
    path
}

#[test]
fn a_run_killed_mid_cell_completes_on_the_rerun_without_losing_or_duplicating_a_cell() {
    let tmp = common::tempdir();
    let file = killable_experiment(tmp.path());
    let parent = tmp.path().join("results/kill/ppo/apartment");
    let second_run = tmp.path().join("runs/kill/ppo/apartment/seed-1");
    let mut child = run(&file, tmp.path()).spawn().unwrap();
    // Kill once the second cell's training has checkpointed: the first cell is complete.
    let deadline = Instant::now() + Duration::from_secs(300);
    while !second_run.join("checkpoints/latest").exists() {
        assert!(
            Instant::now() < deadline,
            "no checkpoint of the second cell"
        );
        assert!(
            child.try_wait().unwrap().is_none(),
            "finished before the kill"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert_eq!(seed_folders(&parent), ["seed-0"]);
    let first = std::fs::read(parent.join("seed-0/cell.json")).unwrap();
    // What a kill while the result folder was being written leaves: not counted, replaced.
    std::fs::create_dir_all(parent.join(".seed-1.tmp/eval")).unwrap();
    std::fs::write(parent.join(".seed-1.tmp/eval/dense.json"), "{\"sr\": 0.").unwrap();
    assert!(succeed(&mut report(
        &file,
        &tmp.path().join("results"),
        &tmp.path().join("docs")
    ))
    .status
    .success());
    let text = std::fs::read_to_string(tmp.path().join("docs/kill.md")).unwrap();
    assert!(text.contains("| ppo (reference) | 1/2 |"), "{text}");

    let out = succeed(&mut run(&file, tmp.path()));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("1 cells finished, 1 already had a result"),
        "{stdout}"
    );
    assert_eq!(seed_folders(&parent), ["seed-0", "seed-1"]);
    assert_eq!(
        std::fs::read(parent.join("seed-0/cell.json")).unwrap(),
        first,
        "not redone"
    );
    let second: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(parent.join("seed-1/cell.json")).unwrap())
            .unwrap();
    assert_eq!(second["resumed"], true, "{second}");
    assert_eq!(second["env_steps"], 640);
    assert!(
        second["env_steps_trained"].as_u64().unwrap() < 640,
        "{second}"
    );
    // The resumed run logged every update once.
    let log = std::fs::read_to_string(second_run.join("metrics.jsonl")).unwrap();
    let updates: Vec<u64> = log
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["update"]
                .as_u64()
                .unwrap()
        })
        .collect();
    assert_eq!(updates, (1..=20).collect::<Vec<_>>());

    let docs = tmp.path().join("docs");
    succeed(&mut report(&file, &tmp.path().join("results"), &docs));
    let text = std::fs::read_to_string(docs.join("kill.md")).unwrap();
    assert!(text.contains("| ppo (reference) | 2/2 |"), "{text}");
}

#[test]
fn a_cell_whose_method_changed_runs_again_and_its_result_replaces_the_old_one() {
    let tmp = common::tempdir();
    let file = tmp.path().join("change.yaml");
    let write = |steps| std::fs::write(&file, tiny_experiment(&["name: ppo"], "[0]", steps, 2));
    let parent = tmp.path().join("results/change/ppo/apartment");
    let env_steps = || {
        let text = std::fs::read_to_string(parent.join("seed-0/cell.json")).unwrap();
        serde_json::from_str::<serde_json::Value>(&text).unwrap()["env_steps"].clone()
    };
    let stdout = |out: Output| String::from_utf8_lossy(&out.stdout).into_owned();
    write(64).unwrap();
    succeed(&mut run(&file, tmp.path()));
    assert_eq!(env_steps(), 64);
    let again = stdout(succeed(&mut run(&file, tmp.path())));
    assert!(
        again.contains("0 cells finished, 1 already had a result"),
        "{again}"
    );

    // Another budget is another config: a dry run says so and runs nothing.
    write(96).unwrap();
    let out = succeed(run(&file, tmp.path()).arg("--dry-run"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(
            "ppo/apartment/seed-0: its result was trained with another config; running it again"
        ),
        "{stderr}"
    );
    assert!(stderr.contains("1 to run"), "{stderr}");
    assert!(stdout(out).is_empty());
    assert_eq!(env_steps(), 64);
    // The report counts it and says it is stale.
    let (results, docs) = (tmp.path().join("results"), tmp.path().join("docs"));
    let report_text = || {
        succeed(&mut report(&file, &results, &docs));
        std::fs::read_to_string(docs.join("change.md")).unwrap()
    };
    let text = report_text();
    assert!(
        text.contains("- `ppo/apartment/seed-0`: was trained with another config"),
        "{text}"
    );

    let rerun = stdout(succeed(&mut run(&file, tmp.path())));
    assert!(
        rerun.contains("1 cells finished, 0 already had a result"),
        "{rerun}"
    );
    assert_eq!(env_steps(), 96);
    assert_eq!(
        seed_folders(&parent),
        ["seed-0"],
        "nothing set aside is left"
    );
    let text = report_text();
    assert!(!text.contains("Stale results"), "{text}");
}

#[test]
fn a_result_of_another_world_version_is_not_counted_and_runs_again_from_scratch() {
    let tmp = common::tempdir();
    let file = tmp.path().join("world.yaml");
    std::fs::write(&file, tiny_experiment(&["name: ppo"], "[0]", 64, 2)).unwrap();
    succeed(&mut run(&file, tmp.path()));
    // A folder and a run from before the world version was recorded.
    let cell = tmp.path().join("results/world/ppo/apartment/seed-0");
    let mut info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(cell.join("cell.json")).unwrap()).unwrap();
    assert_eq!(info["world"], hwmrl_envs::WORLD_VERSION);
    info.as_object_mut().unwrap().remove("world");
    std::fs::write(cell.join("cell.json"), info.to_string()).unwrap();
    std::fs::remove_file(tmp.path().join("runs/world/ppo/apartment/seed-0/world")).unwrap();

    let why = format!(
        "ran in world version 1, not this build's {}",
        hwmrl_envs::WORLD_VERSION
    );
    let out = succeed(run(&file, tmp.path()).arg("--dry-run"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains(&why), "{stderr}");
    // A row sharing it is not refused: the cell is only stale, and runs again for both.
    let shared = tmp.path().join("shared.yaml");
    let methods = &["name: again, results_from: world/ppo"];
    std::fs::write(&shared, tiny_experiment(methods, "[0]", 64, 2)).unwrap();
    let out = succeed(run(&shared, tmp.path()).arg("--dry-run"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains(&why), "{stderr}");
    let (results, docs) = (tmp.path().join("results"), tmp.path().join("docs"));
    succeed(&mut report(&file, &results, &docs));
    let text = std::fs::read_to_string(docs.join("world.md")).unwrap();
    assert!(
        text.contains(&format!("- `ppo/apartment/seed-0`: {why}")),
        "{text}"
    );
    assert!(
        text.contains("| ppo (reference) | 0/1 |"),
        "not counted: {text}"
    );

    let out = succeed(&mut run(&file, tmp.path()));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("holds a run of another world; starting it over"),
        "{stderr}"
    );
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(cell.join("cell.json")).unwrap()).unwrap();
    assert_eq!(info["world"], hwmrl_envs::WORLD_VERSION);
    assert_eq!(info["resumed"], false);
    assert_eq!(info["env_steps_trained"], 64);
}

#[test]
fn a_method_with_results_from_shares_the_cells_of_another_experiments_row() {
    let tmp = common::tempdir();
    let write = |name: &str, methods: &[&str], steps: u32, episodes: u32| {
        let path = tmp.path().join(format!("{name}.yaml"));
        let text = tiny_experiment(methods, "[0]", steps, episodes);
        std::fs::write(&path, text).unwrap();
        path
    };
    let first = write("first", &["name: ppo"], 64, 2);
    succeed(&mut run(&first, tmp.path()));
    let cell = tmp.path().join("results/first/ppo/apartment/seed-0");
    let before = std::fs::read(cell.join("cell.json")).unwrap();

    let shared = &["name: again, results_from: first/ppo"];
    let second = write("second", shared, 64, 2);
    let out = succeed(&mut run(&second, tmp.path()));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("0 cells finished, 1 already had a result"),
        "{stdout}"
    );
    assert!(!tmp.path().join("results/second").exists());
    assert_eq!(std::fs::read(cell.join("cell.json")).unwrap(), before);
    let docs = tmp.path().join("docs");
    succeed(&mut report(&second, &tmp.path().join("results"), &docs));
    let text = std::fs::read_to_string(docs.join("second.md")).unwrap();
    assert!(
        text.contains("| again (= first/ppo) | apartment | 1/1 (0) |"),
        "{text}"
    );

    // Another budget, or another protocol, is another row: a located error, nothing run.
    for (name, steps, episodes, why) in [
        ("budget", 96, 2, "was trained with another config"),
        (
            "protocol",
            64,
            3,
            "has no `dense` evaluation of the same protocol",
        ),
    ] {
        let file = write(name, shared, steps, episodes);
        let out = run(&file, tmp.path()).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains(&format!("{name}.yaml")), "{stderr}");
        assert!(stderr.contains("methods.0.results_from"), "{stderr}");
        assert!(stderr.contains(why), "{stderr}");
        assert!(!tmp.path().join("runs").join(name).exists());
    }
    assert_eq!(std::fs::read(cell.join("cell.json")).unwrap(), before);
}

#[test]
fn a_method_evaluating_anothers_runs_with_its_eval_set_trains_nothing_and_is_stale_when_it_changes(
) -> std::io::Result<()> {
    let tmp = common::tempdir();
    let file = tmp.path().join("blocked.yaml");
    // hwm's risk block at a threshold an untrained model's risk exceeds everywhere: FORWARD is
    // never taken.
    let write = |blocked: &str| {
        let methods = ["name: hwm", blocked];
        let text = tiny_experiment(&methods, "[0]", 64, 4)
            .replace("ppo_nav.yaml", "hwm_nav.yaml")
            .replace("eval: {", "eval: {policy: sample, ")
            .replace(
                "set:\n",
                "set:\n  validation.every_steps: 32\n  validation.episodes: 1\n",
            );
        std::fs::write(&file, text)
    };
    let results = tmp.path().join("results/blocked");
    let cell = |method: &str| results.join(method).join("apartment/seed-0");
    let read = |method: &str, rel: &str| std::fs::read_to_string(cell(method).join(rel));
    let json = |method: &str, rel: &str| {
        serde_json::from_str::<serde_json::Value>(&read(method, rel).unwrap()).unwrap()
    };
    let dense = |method: &str| json(method, "eval/dense.json");
    let walked = |method: &str| dense(method)["metrics"]["path_length"].as_f64().unwrap();

    write("name: blocked, runs_from: hwm, eval_set: {agent.risk_block: 0.001}").unwrap();
    succeed(run(&file, tmp.path()).args(["--jobs", "2"]));
    assert!(!tmp.path().join("runs/blocked/blocked").exists(), "one run");
    let info = json("blocked", "cell.json");
    assert_eq!(info["env_steps_trained"], 0, "not trained again: {info}");
    assert_eq!(read("blocked", "config.yaml")?, read("hwm", "config.yaml")?);
    assert!(read("hwm", "eval_config.yaml").is_err());
    assert!(read("blocked", "eval_config.yaml")?.contains("risk_block: 0.001"));
    assert_eq!(walked("blocked"), 0.0);
    assert!(walked("hwm") > 0.0);
    let docs = tmp.path().join("docs");
    succeed(&mut report(&file, &tmp.path().join("results"), &docs));
    let text = std::fs::read_to_string(docs.join("blocked.md"))?;
    assert!(
        text.contains("hwm_nav.yaml`, `hwm`'s runs, evaluated with `agent.risk_block: 0.001`)"),
        "{text}"
    );

    // Without the block its result is stale; the rerun evaluates the same run as hwm's.
    write("name: blocked, runs_from: hwm").unwrap();
    let out = succeed(run(&file, tmp.path()).arg("--dry-run"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(
            "blocked/apartment/seed-0: its result was evaluated with other agent settings (`eval_set`)"
        ),
        "{stderr}"
    );
    assert!(stderr.contains("1 with a result, 1 to run"), "{stderr}");
    succeed(&mut run(&file, tmp.path()));
    assert!(read("blocked", "eval_config.yaml").is_err());
    assert_eq!(
        dense("blocked"),
        dense("hwm"),
        "the same run, the same episodes"
    );

    // A run that is not the one hwm's result came from (another validation curve) is refused.
    assert_eq!(json("hwm", "curve.json").as_array().map(Vec::len), Some(2));
    let curve = cell("hwm").join("curve.json");
    let recorded = std::fs::read_to_string(&curve)?;
    std::fs::write(&curve, "[]")?;
    write("name: blocked, runs_from: hwm, eval_set: {agent.risk_block: 0.001}").unwrap();
    let out = run(&file, tmp.path()).output()?;
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(
        stderr.contains("not the run") && stderr.contains("their validation curves differ"),
        "{stderr}"
    );
    std::fs::write(&curve, recorded)?;

    // hwm's result stays current without its run; the one to evaluate is not trained anew.
    std::fs::remove_dir_all(tmp.path().join("runs/blocked/hwm"))?;
    write("name: blocked, runs_from: hwm, eval_set: {agent.risk_block: 0.001}").unwrap();
    let out = run(&file, tmp.path()).output()?;
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    let why = "holds no run of this config and world; a method with `runs_from` evaluates a \
               trained run and trains none";
    assert!(stderr.contains(why), "{stderr}");
    assert!(!tmp.path().join("runs/blocked/hwm").exists());
    assert!(
        read("blocked", "eval_config.yaml").is_err(),
        "the old result stays"
    );
    Ok(())
}

/// The fixture: hand-made result folders of two methods on two families, three seeds (one
/// missing), with validation curves; its report and figures are committed beside it.
fn fixture() -> PathBuf {
    common::workspace().join("tests/fixtures/experiment")
}

#[test]
fn the_report_of_committed_results_regenerates_byte_for_byte() {
    let tmp = common::tempdir();
    let fixture = fixture();
    succeed(&mut report(
        &fixture.join("fixture.yaml"),
        &fixture.join("results"),
        tmp.path(),
    ));
    let expected = fixture.join("expected");
    let mut files = vec![PathBuf::from("fixture.md")];
    for entry in std::fs::read_dir(expected.join("fixture")).unwrap() {
        files.push(Path::new("fixture").join(entry.unwrap().file_name()));
    }
    files.sort();
    let written: Vec<PathBuf> = std::fs::read_dir(tmp.path().join("fixture"))
        .unwrap()
        .map(|e| Path::new("fixture").join(e.unwrap().file_name()))
        .collect();
    assert_eq!(
        written.len() + 1,
        files.len(),
        "{written:?} against {files:?}"
    );
    for f in files {
        let (got, want) = (tmp.path().join(&f), expected.join(&f));
        assert!(
            std::fs::read(&got).unwrap() == std::fs::read(&want).unwrap(),
            "{} differs from {}; regenerate with `hwmrl experiment report \
             tests/fixtures/experiment/fixture.yaml --results tests/fixtures/experiment/results \
             --out tests/fixtures/experiment/expected` if the change is meant",
            got.display(),
            want.display()
        );
    }
}

#[test]
fn the_fixture_report_holds_the_statistics_scipy_gives() {
    // hwm apartment dense SR over seeds 0, 1, 2: 0.70, 0.74, 0.78; ppo: 0.60, 0.66 (seed 2
    // missing). statistics.stdev and scipy.stats.ttest_ind(ppo, hwm, equal_var=False):
    // hwm 0.740 ± 0.040, CI half-width t(0.975, 2)·0.04/√3 = 0.0994; ppo 0.630 ± 0.0424, CI
    // 0.381; Welch p = 0.0923 (t = −2.905, dof = 2.158) of ppo against hwm (scipy 1.17.1).
    let text = std::fs::read_to_string(fixture().join("expected/fixture.md")).unwrap();
    let table = text
        .split("### dense (headline)")
        .nth(1)
        .unwrap()
        .split("###")
        .next()
        .unwrap();
    assert!(
        table.contains("| hwm (reference) | 3/3 | 0.740 ± 0.040 [±0.099]"),
        "{table}"
    );
    assert!(
        table.contains("| ppo_e2e | 2/3 | 0.630 ± 0.042 [±0.381, p 0.092]"),
        "{table}"
    );
}

#[test]
fn the_fixture_report_says_how_the_episodes_went_where_the_evaluations_record_it() {
    // Apartment dense (mean_length, path_length, contacts): hwm (150, 5, 2), (160, 4, 2),
    // (170, 6, 3) → contact steps per metre 0.4, 0.5, 0.5; ppo (120, 6, 6), (130, 8, 4) → 1.0,
    // 0.5. Welch's p of ppo's lengths against hwm's: t = −35/√(50/2 + 100/3) = −4.583 on
    // 2.88 dof, p = 0.021. STOPs away from the goal are the SRs / 10 (Welch's t is the same, so
    // p 0.092 as for SR); timeouts hwm 0.230, 0.186, 0.142 → 0.186 ± 0.044, CI 4.303 · 0.044/√3
    // = 0.109; ppo's evaluations do not record them. The static evaluations record none, so
    // static has no such table.
    let text = std::fs::read_to_string(fixture().join("expected/fixture.md")).unwrap();
    let apartment = text.split("## hm3d").next().unwrap();
    let (dense, stat) = apartment.split_once("### static").unwrap();
    let header = "| method | seeds | episode length (steps) | walked (m) | contact steps / m | STOP away from goal | timed out |";
    assert!(dense.contains(header), "{dense}");
    assert!(
        dense.contains("| hwm (reference) | 3/3 | 160.0 ± 10.0 [±24.8] | 5.00 ± 1.00 [±2.48] | 0.467 ± 0.058 [±0.143] | 0.074 ± 0.004 [±0.010] | 0.186 ± 0.044 [±0.109] |"),
        "{dense}"
    );
    assert!(
        dense.contains("| ppo_e2e | 2/3 | 125.0 ± 7.1 [±63.5, p 0.021] | 7.00 ± 1.41 [±12.71, p 0.248] | 0.750 ± 0.354 [±3.177, p 0.458] | 0.063 ± 0.004 [±0.038, p 0.092] | – |"),
        "{dense}"
    );
    assert!(!stat.contains(header), "{stat}");
}

#[test]
fn the_fixture_report_tests_the_papers_claims_it_has_numbers_for() {
    // The file gives the paper's SPL and CR for hwm alone, and only apartment numbers for ppo:
    // one claim, SR on apartment, in the same order here (0.740 vs 0.630) but p 0.092, and the
    // paragraph under the table says so.
    let text = std::fs::read_to_string(fixture().join("expected/fixture.md")).unwrap();
    let (apartment, hm3d) = text.split_once("## hm3d").unwrap();
    let claims = apartment
        .split("### The paper's claims on dense")
        .nth(1)
        .unwrap();
    assert!(
        claims.contains(
            "| hwm's SR above ppo_e2e's | 0.752 vs 0.631 | 0.740 vs 0.630 | 0.092 | same order, not significant |"
        ),
        "{claims}"
    );
    assert_eq!(claims.matches("| hwm's ").count(), 1, "{claims}");
    assert!(
        claims.contains(
            "In our world, of the paper's 1 claim here, none holds significantly. 1 keeps the \
             paper's order, not significantly."
        ),
        "{claims}"
    );
    assert!(!hm3d.contains("The paper's claims"), "{hm3d}");
}

#[test]
fn the_shipped_experiment_files_resolve_every_cell() {
    // Each method's config loads with every family's and seed's overrides and its agent builds,
    // as `experiment run` checks before training anything (method paths are relative to the
    // workspace, the tests' working directory).
    let dir = common::workspace().join("configs/experiments");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "yaml"))
        .collect();
    files.sort();
    assert!(files.len() >= 3, "{files:?}");
    for file in files {
        let spec = hwmrl::experiment::spec::load(&file)
            .unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let cells = hwmrl::experiment::cell::resolve(&spec)
            .unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let s = spec.spec();
        let expected = s.methods.len() * s.families.len() * s.seeds.len();
        assert_eq!(cells.len(), expected, "{}", file.display());
    }
}
