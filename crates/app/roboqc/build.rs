//! Build script: puts the git commit the binary was built from into `roboqc --version`
//! (`roboqc 0.1.0 (commit 1a2b3c4d5e6f)`), so a bug report says exactly which code ran. Outside
//! a git checkout (a source tarball, `cargo install` from a registry) or without git, the
//! version is the crate's alone; `ROBOQC_GIT_COMMIT` sets the commit for builds that package
//! the source without its `.git`.

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let output = Command::new("git").args(args).output().ok()?;
    let text = String::from_utf8(output.stdout).ok()?;
    let text = text.trim();
    (output.status.success() && !text.is_empty()).then(|| text.to_owned())
}

fn main() {
    let version = std::env::var("CARGO_PKG_VERSION").unwrap_or_default();
    println!("cargo:rerun-if-env-changed=ROBOQC_GIT_COMMIT");
    let commit = std::env::var("ROBOQC_GIT_COMMIT")
        .ok()
        .filter(|c| !c.trim().is_empty())
        .or_else(|| git(&["rev-parse", "--short=12", "HEAD"]));
    // Rebuild when HEAD moves: HEAD itself (a checkout) and the branch it names (a commit).
    if let Some(head) = git(&["rev-parse", "--git-path", "HEAD"]) {
        println!("cargo:rerun-if-changed={head}");
    }
    if let Some(branch) = git(&["symbolic-ref", "-q", "HEAD"])
        && let Some(reference) = git(&["rev-parse", "--git-path", &branch])
    {
        println!("cargo:rerun-if-changed={reference}");
    }
    let long = match commit {
        Some(commit) => format!("{version} (commit {commit})"),
        None => version,
    };
    println!("cargo:rustc-env=ROBOQC_LONG_VERSION={long}");
}
