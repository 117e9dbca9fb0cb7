//! Which code a result came from: the git commit the binary was built from and whether its
//! code or configs had uncommitted changes then (recorded by `build.rs`), so a cell whose method
//! changed after it ran can be found and rerun. A binary built outside git falls back to the
//! working directory's checkout.

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Commit {
    /// `git rev-parse HEAD`; `None` outside a git checkout (or without git).
    pub commit: Option<String>,
    /// Whether `git status --porcelain` listed anything (tracked changes or new files).
    pub dirty: Option<bool>,
}

/// The commit of the code this binary was built from, else of the working directory.
pub fn current() -> Commit {
    match option_env!("HWMRL_BUILD_COMMIT") {
        Some(commit) => Commit {
            commit: Some(commit.to_string()),
            dirty: option_env!("HWMRL_BUILD_DIRTY").map(|d| d == "true"),
        },
        None => checkout(),
    }
}

/// The commit of the working directory's checkout.
pub fn checkout() -> Commit {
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
