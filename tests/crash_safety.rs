//! Crash safety: a training process killed with SIGKILL at any moment (mid-checkpoint
//! included) leaves a loadable latest checkpoint, `train --resume` continues from it exactly,
//! and `metrics.jsonl` ends with one whole line per update. A damaged checkpoint, a run
//! directory that cannot be created and a full disk each fail with one error line naming the
//! file, and no panic.

mod common;

use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use hwmrl::checkpoint::{self, CheckpointError};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Updates of the run below.
const UPDATES: usize = 40;

/// A CartPole run of `UPDATES` short updates, each logged and checkpointed.
const CONFIG: &str = "seed: 5
env: {id: CartPole-v1, num_envs: 2, threads: 1}
agent: {name: mlp}
trainer: {total_steps: 1280, n_steps: 16, batch_size: 32, n_epochs: 1, checkpoint_every: 1, keep_checkpoints: 2}
logging: {progress: lines, log_every: 1}
";

fn hwmrl() -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_hwmrl"));
    cmd.stdout(Stdio::piped()).stderr(Stdio::piped());
    cmd
}

fn write_config(dir: &Path) -> PathBuf {
    let path = dir.join("exp.yaml");
    std::fs::write(&path, CONFIG).unwrap();
    path
}

/// `train` into `run`: a resume when it has a checkpoint, else a fresh start.
fn train(config: &Path, run: &Path) -> Command {
    let mut cmd = hwmrl();
    cmd.arg("train");
    if checkpoint::exists(run) {
        cmd.arg("--resume").arg(run);
    } else {
        cmd.arg("--config").arg(config).arg("--run-dir").arg(run);
    }
    cmd
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn succeed(cmd: &mut Command) -> Output {
    let out = cmd.output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    out
}

/// `train` for `updates` updates (a resume when `run` has a checkpoint).
fn short_run(config: &Path, run: &Path, updates: &str) {
    succeed(train(config, run).args(["--updates", updates]));
}

/// Wait for a child that was killed, or that finished first; `true` if it finished.
fn reap(child: Child) -> bool {
    let out = child.wait_with_output().unwrap();
    match (out.status.success(), out.status.signal()) {
        (true, _) => true,
        (false, Some(9)) => false,
        _ => panic!("training failed: {:?}\n{}", out.status, stderr(&out)),
    }
}

fn kill_after(mut child: Child, delay: Duration) -> bool {
    std::thread::sleep(delay);
    let _ = child.kill();
    reap(child)
}

/// An unfinished checkpoint: the temporary directory `checkpoint::save` renames into place.
fn checkpoint_being_written(run: &Path) -> bool {
    std::fs::read_dir(checkpoint::checkpoints_dir(run)).is_ok_and(|entries| {
        entries.flatten().any(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            name.starts_with(".update-") && name.ends_with(".tmp")
        })
    })
}

fn latest_name(run: &Path) -> Option<String> {
    std::fs::read_to_string(checkpoint::checkpoints_dir(run).join("latest")).ok()
}

/// Poll until `ready` or the child exits.
fn wait_for(child: &mut Child, ready: impl Fn() -> bool) {
    let deadline = Instant::now() + Duration::from_secs(60);
    while !ready() && child.try_wait().unwrap().is_none() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_micros(200));
    }
}

/// Kill while a checkpoint is being written. A leftover of an earlier kill may be there at the
/// start: start-up sweeps it, so one seen after the first save is this process's own.
fn kill_mid_checkpoint(mut child: Child, run: &Path) -> bool {
    let start = latest_name(run);
    wait_for(&mut child, || {
        latest_name(run) != start && !checkpoint_being_written(run)
    });
    wait_for(&mut child, || checkpoint_being_written(run));
    let _ = child.kill();
    reap(child)
}

/// The updates of the whole lines of `metrics.jsonl`; the last line may be torn by a kill.
fn logged_updates(run: &Path) -> Vec<usize> {
    let text = std::fs::read_to_string(run.join("metrics.jsonl")).unwrap_or_default();
    let whole = text.rsplit_once('\n').map_or("", |(whole, _torn)| whole);
    whole
        .lines()
        .map(|l| {
            let row: serde_json::Value =
                serde_json::from_str(l).unwrap_or_else(|e| panic!("torn line `{l}`: {e}"));
            row["update"].as_u64().unwrap() as usize
        })
        .collect()
}

/// `latest`'s checkpoint is complete: its three files load and it is the update it is named.
fn assert_complete(ckpt: &Path) -> usize {
    let state: serde_json::Value = checkpoint::load_state(ckpt).unwrap();
    let update = state["update"].as_u64().unwrap() as usize;
    assert!(ckpt.ends_with(format!("update-{update:06}")), "{ckpt:?}");
    burn::store::ModuleRecord::load(ckpt.join("model.bpk")).unwrap();
    burn::optim::OptimizerRecord::load(ckpt.join("optim.bpk")).unwrap();
    update
}

/// What a kill may leave: no checkpoint yet, or `latest` naming a complete one, and whole
/// lines for updates 1, 2, … reaching at least that checkpoint. Returns its update.
fn check_after_kill(run: &Path) -> usize {
    let update = match checkpoint::latest(run) {
        Ok(ckpt) => assert_complete(&ckpt),
        Err(CheckpointError::Missing(_)) => 0,
        Err(e) => panic!("after a kill: {e}"),
    };
    let logged = logged_updates(run);
    assert_eq!(logged, (1..=logged.len()).collect::<Vec<_>>());
    assert!(
        logged.len() >= update,
        "{} lines, checkpoint {update}",
        logged.len()
    );
    update
}

/// metrics.jsonl without the wall-clock scalars (`time/…`), every line whole.
fn metrics(run: &Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(run.join("metrics.jsonl")).unwrap();
    assert!(text.ends_with('\n'), "torn last line");
    text.lines()
        .map(|l| {
            let mut row: serde_json::Value = serde_json::from_str(l).unwrap();
            row.as_object_mut()
                .unwrap()
                .retain(|k, _| !k.starts_with("time/"));
            row
        })
        .collect()
}

/// A finished run: `UPDATES` lines, the same as a run never killed, and no leftovers.
fn assert_finished(run: &Path, reference: &[serde_json::Value]) {
    assert_eq!(logged_updates(run), (1..=UPDATES).collect::<Vec<_>>());
    assert_eq!(
        metrics(run),
        reference,
        "a resumed run differs from one never killed"
    );
    let latest = checkpoint::latest(run).unwrap();
    assert_eq!(assert_complete(&latest), UPDATES);
    assert_eq!(
        checkpoint_names(run),
        ["latest", "update-000039", "update-000040"]
    );
}

fn run_to_end(config: &Path, run: &Path) {
    let out = succeed(&mut train(config, run));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains(&format!("finished after {UPDATES} updates")),
        "{stdout}"
    );
}

/// A run under repeated kills; one that finishes is checked and a new one begun.
struct Crashes {
    tmp: tempfile::TempDir,
    config: PathBuf,
    reference: Vec<serde_json::Value>,
    /// How long the reference run took: kill delays scale with it, to land mid-run on any
    /// machine.
    full_run: Duration,
    run: PathBuf,
    runs: usize,
    update: usize,
}

impl Crashes {
    fn new() -> Self {
        let tmp = common::tempdir();
        let config = write_config(tmp.path());
        let reference = tmp.path().join("reference");
        let started = Instant::now();
        run_to_end(&config, &reference);
        Self {
            full_run: started.elapsed(),
            reference: metrics(&reference),
            run: tmp.path().join("run-0"),
            tmp,
            config,
            runs: 0,
            update: 0,
        }
    }

    /// Start `train`, `kill` it, check what it left; `true` if it left a checkpoint
    /// half-written.
    fn round(&mut self, kill: impl FnOnce(Child, &Path) -> bool) -> bool {
        let finished = kill(train(&self.config, &self.run).spawn().unwrap(), &self.run);
        let half_written = !finished && checkpoint_being_written(&self.run);
        let update = check_after_kill(&self.run);
        eprintln!(
            "{}: latest {update}, finished {finished}",
            self.run.display()
        );
        assert!(
            update >= self.update,
            "latest went back from {}",
            self.update
        );
        self.update = update;
        if finished {
            assert_finished(&self.run, &self.reference);
            self.runs += 1;
            self.run = self.tmp.path().join(format!("run-{}", self.runs));
            self.update = 0;
        }
        half_written
    }
}

#[test]
fn a_run_killed_at_random_moments_resumes_from_its_latest_checkpoint() {
    let rounds: usize = common::env_or("HWMRL_KILL_ROUNDS", 6);
    let mut rng = ChaCha8Rng::seed_from_u64(common::env_or("HWMRL_KILL_SEED", 7));
    let mut crashes = Crashes::new();
    let mut mid_checkpoint = 0;
    for round in 0..rounds {
        // Every third kill waits for a checkpoint write; the others land anywhere.
        if round % 3 == 2 {
            mid_checkpoint += usize::from(crashes.round(kill_mid_checkpoint));
        } else {
            let delay = crashes.full_run.mul_f64(rng.random_range(0.0..0.5));
            crashes.round(|child, _| kill_after(child, delay));
        }
    }
    // On a fast disk a save is short and the kill may come after it: try again.
    for _ in 0..20 {
        if rounds < 3 || mid_checkpoint > 0 {
            break;
        }
        mid_checkpoint += usize::from(crashes.round(kill_mid_checkpoint));
    }
    run_to_end(&crashes.config, &crashes.run);
    assert_finished(&crashes.run, &crashes.reference);
    eprintln!(
        "{rounds} kills, {} runs finished between them, {mid_checkpoint} mid-checkpoint",
        crashes.runs
    );
    assert!(
        rounds < 3 || mid_checkpoint > 0,
        "no kill landed mid-checkpoint"
    );
}

fn checkpoint_names(run: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(checkpoint::checkpoints_dir(run))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    names
}

#[test]
fn a_resume_tidies_what_a_killed_save_left() {
    let tmp = common::tempdir();
    let config = write_config(tmp.path());
    let run = tmp.path().join("run");
    short_run(&config, &run, "3");
    let dir = checkpoint::checkpoints_dir(&run);
    // Killed before pruning, mid-save, and after saving a checkpoint `latest` never named.
    copy_dir(&dir.join("update-000002"), &dir.join("update-000001"));
    copy_dir(&dir.join("update-000003"), &dir.join(".update-000004.tmp"));
    copy_dir(&dir.join("update-000003"), &dir.join("update-000009"));
    std::fs::write(run.join(".metrics.jsonl.tmp"), "{").unwrap();
    short_run(&config, &run, "0");
    assert_eq!(
        checkpoint_names(&run),
        ["latest", "update-000002", "update-000003"]
    );
    assert!(!run.join(".metrics.jsonl.tmp").exists());
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), target).unwrap();
        }
    }
}

/// One line on stderr that names `path`, exit code 1, no panic.
fn assert_one_error(out: &Output, path: &Path, what: &str) {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(1), "{what}: {err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{what}: one line: {err}");
    assert!(lines[0].starts_with("error: "), "{what}: {err}");
    assert!(
        lines[0].contains(&path.display().to_string()),
        "{what}: `{}` names {}",
        lines[0],
        path.display()
    );
}

struct Damage {
    what: &'static str,
    /// The damaged file, relative to the checkpoints directory.
    file: &'static str,
    /// `None` removes the file; `Some(f)` replaces it with `f` of its bytes.
    with: Option<fn(Vec<u8>) -> Vec<u8>>,
    /// `eval` reads it (it loads only `latest` and the model).
    eval_reads: bool,
}

const CKPT: &str = "update-000002";

const DAMAGES: &[Damage] = &[
    Damage {
        what: "model.bpk truncated",
        file: "update-000002/model.bpk",
        with: Some(|b| b[..b.len() / 2].to_vec()),
        eval_reads: true,
    },
    Damage {
        what: "model.bpk empty",
        file: "update-000002/model.bpk",
        with: Some(|_| Vec::new()),
        eval_reads: true,
    },
    Damage {
        what: "model.bpk missing",
        file: "update-000002/model.bpk",
        with: None,
        eval_reads: true,
    },
    Damage {
        what: "optim.bpk missing",
        file: "update-000002/optim.bpk",
        with: None,
        eval_reads: false,
    },
    Damage {
        what: "optim.bpk truncated",
        file: "update-000002/optim.bpk",
        with: Some(|b| b[..b.len() - 1].to_vec()),
        eval_reads: false,
    },
    Damage {
        what: "trainer.json garbage",
        file: "update-000002/trainer.json",
        with: Some(|b| b[..b.len() / 2].to_vec()),
        eval_reads: false,
    },
    Damage {
        what: "latest empty",
        file: "latest",
        with: Some(|_| Vec::new()),
        eval_reads: true,
    },
    Damage {
        what: "latest naming a missing directory",
        file: "latest",
        with: Some(|_| b"update-000009".to_vec()),
        eval_reads: true,
    },
    Damage {
        what: "latest naming a path outside",
        file: "latest",
        with: Some(|_| b"../../config.yaml".to_vec()),
        eval_reads: true,
    },
];

#[test]
fn a_damaged_checkpoint_fails_with_one_error_naming_the_file() {
    let tmp = common::tempdir();
    let config = write_config(tmp.path());
    let good = tmp.path().join("good");
    short_run(&config, &good, "2");
    assert!(checkpoint::latest(&good).unwrap().ends_with(CKPT));
    for (i, damage) in DAMAGES.iter().enumerate() {
        let run = tmp.path().join(format!("damaged-{i}"));
        copy_dir(&good, &run);
        let path = checkpoint::checkpoints_dir(&run).join(damage.file);
        match damage.with {
            Some(f) => std::fs::write(&path, f(std::fs::read(&path).unwrap())).unwrap(),
            None => std::fs::remove_file(&path).unwrap(),
        }
        let out = train(&config, &run).output().unwrap();
        assert_one_error(&out, &path, &format!("train --resume, {}", damage.what));
        let out = hwmrl()
            .args(["eval", "--episodes", "1", "--run-dir"])
            .arg(&run)
            .output()
            .unwrap();
        if damage.eval_reads {
            assert_one_error(&out, &path, &format!("eval, {}", damage.what));
        } else {
            assert!(
                out.status.success(),
                "eval, {}: {}",
                damage.what,
                stderr(&out)
            );
        }
    }
}

#[test]
fn a_run_directory_that_cannot_be_created_is_bad_input() {
    let tmp = common::tempdir();
    let config = write_config(tmp.path());
    // Tests run as root, whom permissions do not stop: a directory beneath a file does.
    let file = tmp.path().join("file");
    std::fs::write(&file, "").unwrap();
    let run = file.join("run");
    let out = train(&config, &run).output().unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains(&format!("--run-dir {}: cannot create", run.display())),
        "{err}"
    );
}

/// `train` with files limited to `blocks` of 512 bytes: writes beyond fail with EFBIG, as
/// writes to a full disk fail with ENOSPC (SIGXFSZ, which would kill it, is ignored).
fn with_file_limit(train: &Command, blocks: u32) -> Output {
    Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -f {blocks}; trap '' XFSZ; exec \"$0\" \"$@\""
        ))
        .arg(train.get_program())
        .args(train.get_args())
        .output()
        .unwrap()
}

#[test]
fn a_full_disk_fails_at_start_with_one_error() {
    let tmp = common::tempdir();
    let config = write_config(tmp.path());
    let fresh = tmp.path().join("fresh");
    let out = with_file_limit(&train(&config, &fresh), 0);
    assert_one_error(&out, &fresh.join("config.yaml"), "a fresh run");

    let run = tmp.path().join("run");
    short_run(&config, &run, "1");
    let metrics = std::fs::read(run.join("metrics.jsonl")).unwrap();
    let out = with_file_limit(&train(&config, &run), 0);
    assert_one_error(&out, &run, "a resume");
    assert!(
        stderr(&out).contains("does not take writes"),
        "{}",
        stderr(&out)
    );
    assert!(checkpoint::latest(&run).unwrap().ends_with("update-000001"));
    assert_eq!(std::fs::read(run.join("metrics.jsonl")).unwrap(), metrics);
}

#[test]
fn a_disk_filling_up_mid_run_fails_with_one_error_naming_the_file() {
    let tmp = common::tempdir();
    let config = write_config(tmp.path());
    let run = tmp.path().join("run");
    // 16 KiB: room for the config and the first log lines, not for the model (~40 KiB).
    let out = with_file_limit(&train(&config, &run), 32);
    let model = checkpoint::checkpoints_dir(&run).join(".update-000001.tmp/model.bpk");
    assert_one_error(&out, &model, "the first checkpoint");
    assert!(matches!(
        checkpoint::latest(&run),
        Err(CheckpointError::Missing(_))
    ));
    // Without checkpoints the log files reach the limit (tensorboard-rs's writer panicked).
    let logs = tmp.path().join("logs");
    let mut cmd = train(&config, &logs);
    cmd.args(["--set", "trainer.checkpoint_every=1000"]);
    assert_one_error(&with_file_limit(&cmd, 32), &logs, "the logs");
}
