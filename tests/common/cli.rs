//! Running the built binary on a tiny design space, and reading output
//! folders back as sets of files (for the shard, resume, output-set and
//! provenance tests).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub const BIN: &str = env!("CARGO_BIN_EXE_tractor-sweep");

/// 12 central-motor candidates (1 machine type, 1 and 2 gears, 3 powers,
/// gear steps 1, 2, 3) at the coarsest time step: a sweep takes seconds.
pub const TINY_TOML: &str = r#"
[sim]
dt_s = 0.1

[space]
topologies = ["central_motor"]
machine_types = ["psm"]
gears = [1, 2]
central_kw = { min_kw = 70.0, max_kw = 220.0, step_kw = 75.0 }
gear_step = { min = 1.0, max = 3.0, step = 1.0 }
"#;

/// A fresh scratch folder under the target dir (removed first).
pub fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes the tiny config (with `extra` appended) into `dir`.
pub fn tiny_config(dir: &Path, extra: &str) -> PathBuf {
    let p = dir.join("tiny.toml");
    std::fs::write(&p, format!("{TINY_TOML}{extra}")).unwrap();
    p
}

pub fn cmd(args: &[&str]) -> Command {
    let mut c = Command::new(BIN);
    c.args(args)
        .env_remove("TRACTOR_SWEEP_FAULT")
        .env_remove("TRACTOR_SWEEP_NO_EXCHANGE")
        .env_remove("TRACTOR_SWEEP_FREE_BYTES")
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX")
        .env_remove("AWS_BATCH_JOB_ARRAY_INDEX");
    c
}

pub fn run(args: &[&str]) -> Output {
    cmd(args).output().expect("the binary runs")
}

/// Runs and asserts success, printing stderr otherwise.
pub fn ok(args: &[&str]) -> Output {
    let o = run(args);
    assert!(
        o.status.success(),
        "{args:?} failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// Runs and asserts failure; returns stderr.
pub fn fails(args: &[&str]) -> String {
    let o = run(args);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!o.status.success(), "{args:?} should have failed:\n{err}");
    err
}

/// The plain files of a folder (not hidden ones), name → bytes.
pub fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut m = BTreeMap::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let e = e.unwrap();
        let name = e.file_name().to_string_lossy().into_owned();
        if e.path().is_file() && !name.starts_with('.') {
            m.insert(name, std::fs::read(e.path()).unwrap());
        }
    }
    m
}

/// The result files a single run and a merge write identically (the
/// manifest differs in times, kind and shards).
pub const RESULT_FILES: [&str; 8] = {
    let r = tractor_sweep::report::RESULT_FILES;
    [r[0], r[1], r[2], r[3], r[4], r[5], r[6], "config.toml"]
};

pub fn results(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut f = files(dir);
    f.retain(|k, _| RESULT_FILES.contains(&k.as_str()));
    f
}

/// Every entry of a folder, hidden ones included (leftover checks).
pub fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}
