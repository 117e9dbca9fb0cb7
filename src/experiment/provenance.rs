//! Which code a result came from: the git commit of the working directory and whether the
//! tree had uncommitted changes, so a cell whose method changed after it ran can be found and
//! rerun.

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Commit {
    /// `git rev-parse HEAD`; `None` outside a git checkout (or without git).
    pub commit: Option<String>,
    /// Whether `git status --porcelain` listed anything (tracked changes or new files).
    pub dirty: Option<bool>,
}

/// The commit of the working directory's checkout.
pub fn current() -> Commit {
    let commit = git(&["rev-parse", "HEAD"]).map(|s| s.trim().to_string());
    let dirty = commit
        .as_ref()
        .and_then(|_| git(&["status", "--porcelain", "--untracked-files=normal"]))
        .map(|s| !s.trim().is_empty());
    Commit { commit, dirty }
}

fn git(args: &[&str]) -> Option<String> {
    let out = std::process::Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).into_owned())
}
