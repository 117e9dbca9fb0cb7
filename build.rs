//! Records which code the binary was built from (`git rev-parse HEAD`, and whether the code or
//! configs differed from it), so an experiment cell names the commit that really ran even when
//! the checkout moved on after the build (`src/experiment/provenance.rs`).

use std::process::Command;

/// What "dirty" looks at: the code and the configs, not results or docs.
const CODE: &[&str] = &[
    "src",
    "agents",
    "envs",
    "configs",
    "Cargo.toml",
    "Cargo.lock",
    "build.rs",
];

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    for path in CODE {
        println!("cargo:rerun-if-changed={path}");
    }
    // A commit or checkout moves HEAD or the branch it names. (Not the index, which
    // `git status` may rewrite with nothing changed.)
    if let Some(dir) = git(&["rev-parse", "--absolute-git-dir"]) {
        println!("cargo:rerun-if-changed={dir}/HEAD");
    }
    // The branches: their loose refs (a directory, scanned by cargo) and packed-refs, if any;
    // only paths that exist, as cargo runs the script again on every build for a missing one.
    if let Some(common) = git(&["rev-parse", "--path-format=absolute", "--git-common-dir"]) {
        for path in [format!("{common}/refs"), format!("{common}/packed-refs")] {
            if std::path::Path::new(&path).exists() {
                println!("cargo:rerun-if-changed={path}");
            }
        }
    }
    let Some(commit) = git(&["rev-parse", "HEAD"]) else {
        return;
    };
    let mut status = vec!["status", "--porcelain", "--untracked-files=normal", "--"];
    status.extend(CODE);
    let dirty = git(&status).map(|s| !s.is_empty());
    println!("cargo:rustc-env=HWMRL_BUILD_COMMIT={commit}");
    if let Some(d) = dirty {
        println!("cargo:rustc-env=HWMRL_BUILD_DIRTY={d}");
    }
}
