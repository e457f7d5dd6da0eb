//! Records the git commit the binary is built from (for the provenance
//! manifest), or "unknown" outside a git checkout or without git. Set
//! TRACTOR_SWEEP_COMMIT to override (e.g. in a container build without .git).

use std::path::Path;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    if !out.status.success() {
        return None;
    }
    let s = String::from_utf8(out.stdout).ok()?.trim().to_string();
    (!s.is_empty()).then_some(s)
}

/// Cargo treats a watched path that does not exist as changed on every
/// build, so only existing paths are declared.
fn watch(path: &Path) {
    if path.exists() {
        println!("cargo:rerun-if-changed={}", path.display());
    }
}

fn main() {
    println!("cargo:rerun-if-env-changed=TRACTOR_SWEEP_COMMIT");
    let commit = std::env::var("TRACTOR_SWEEP_COMMIT")
        .ok()
        .filter(|s| !s.is_empty())
        .or_else(|| git(&["rev-parse", "HEAD"]))
        .unwrap_or_else(|| "unknown".into());
    // Rebuild when HEAD moves: HEAD itself (branch switch) and the branch
    // ref. A branch ref lives as a loose file or in packed-refs; the folder
    // that holds the loose file is watched, so a commit that writes it is
    // seen even when the ref was packed (cargo scans a folder's files).
    if let Some(dir) = git(&["rev-parse", "--absolute-git-dir"]) {
        watch(&Path::new(&dir).join("HEAD"));
    }
    if let (Some(common), Some(head_ref)) = (
        git(&["rev-parse", "--path-format=absolute", "--git-common-dir"]),
        git(&["symbolic-ref", "-q", "HEAD"]),
    ) {
        let common = Path::new(&common);
        if let Some(folder) = Path::new(&head_ref).parent() {
            watch(&common.join(folder));
        }
        watch(&common.join("packed-refs"));
    }
    println!("cargo:rustc-env=TRACTOR_SWEEP_COMMIT={commit}");
}
