//! Outputs replaced as one set. A sweep's files (sweep.csv, pareto.csv,
//! best.csv, pareto.svg, README.md, manifest.toml, config.toml, or a shard's
//! lanes.csv) are written into a staging folder `.NAME.new` beside the target
//! `NAME`, which is then switched in with one `renameat2(RENAME_EXCHANGE)`
//! (Linux; ext4, xfs, btrfs, tmpfs support it): after any kill the target
//! holds the old set or the new set, never a mix. Where the exchange is not
//! supported (NFS, other systems) the switch is two renames, target →
//! `.NAME.old`, staging → target; a kill between them leaves the target
//! missing and the old set in `.NAME.old`, which the next run into the same
//! folder restores before anything else.
//!
//! Beside the target also lives the lock `.NAME.lock` (pid, host, start
//! time): a second sweep into the same folder refuses while the holder runs;
//! a lock whose process is gone (same host) is taken over. Inside the target,
//! `.tractor-sweep/checkpoint/` holds a running sweep's finished chunks for
//! `--resume`; it is not part of the set and goes when the new set comes.
//! Files in the target that are not sweep outputs are carried into the new
//! set unchanged; a sub-folder that is not ours is refused up front, and so is
//! a folder of files without an output set of ours (its manifest) unless
//! `--force`.

use crate::error::{Error, Result};
use std::ffi::OsString;
use std::path::{Path, PathBuf};

/// The names a sweep, shard or merge writes besides the result files
/// (`report::RESULT_FILES`); anything else in the target is the user's and
/// is carried over.
const OTHER_OUTPUT_NAMES: [&str; 3] = [
    "lanes.csv",
    crate::manifest::FILE_NAME,
    crate::manifest::CONFIG_FILE_NAME,
];

/// Every name an output set may hold.
pub fn output_names() -> impl Iterator<Item = &'static str> {
    crate::report::RESULT_FILES
        .into_iter()
        .chain(OTHER_OUTPUT_NAMES)
}
/// The work folder inside the target (checkpoint).
pub const WORK_DIR: &str = ".tractor-sweep";

/// An output folder held for writing: locked, recovered from earlier
/// interrupted runs, checked usable.
pub struct OutSet {
    target: PathBuf,
    parent: PathBuf,
    name: OsString,
    lock: PathBuf,
    /// What was done on opening (stale files removed, a set restored).
    pub notices: Vec<String>,
}

impl OutSet {
    /// Checks the target (a folder or creatable, not a symbolic link, not the
    /// working directory or above it, no foreign sub-folders), takes the lock,
    /// recovers from an interrupted switch, removes stale staging and
    /// temporary files, and checks that the file system has room for about
    /// `estimate_bytes` twice over (the new set beside the old). A folder
    /// holding files but no output set of this program (its manifest) is
    /// refused unless `force`: its README.md or config.toml would be replaced.
    pub fn open(target: &Path, estimate_bytes: u64, force: bool) -> Result<OutSet> {
        let (name, parent) = name_and_parent(target)?;
        check_target(target)?;
        let lock = sibling(&parent, &name, "lock");
        take_lock(&lock, target)?;
        let mut set = OutSet {
            target: target.to_path_buf(),
            parent,
            name,
            lock,
            notices: Vec::new(),
        };
        set.recover()?;
        set.check_contents(force)?;
        check_room(&set.parent, &set.target, estimate_bytes)?;
        Ok(set)
    }

    /// An existing target holds no foreign folders (nor, unless `force`,
    /// foreign files) and is writable.
    fn check_contents(&self, force: bool) -> Result<()> {
        if self.target.is_dir() {
            let foreign = foreign_dirs(&self.target)?;
            if !foreign.is_empty() {
                return Err(Error::output(
                    &self.target,
                    format!(
                        "holds folders that are not sweep outputs ({}); the output folder is \
                         replaced as a whole: give a new or empty folder",
                        foreign.join(", ")
                    ),
                ));
            }
        }
        if self.target.is_dir() && !force {
            refuse_foreign_files(&self.target)?;
        }
        // The lock proved the parent writable; probe the folder itself
        // (nothing is created in it until the run writes its checkpoint).
        if self.target.is_dir() {
            let probe = self
                .target
                .join(format!(".probe.{}.tmp", std::process::id()));
            std::fs::write(&probe, b"probe")
                .and_then(|_| std::fs::remove_file(&probe))
                .map_err(|e| Error::output(&self.target, format!("is not writable: {e}")))?;
        }
        Ok(())
    }

    pub fn target(&self) -> &Path {
        &self.target
    }

    pub fn work_dir(&self) -> PathBuf {
        self.target.join(WORK_DIR)
    }

    pub fn checkpoint_dir(&self) -> PathBuf {
        self.work_dir().join("checkpoint")
    }

    fn staging_path(&self) -> PathBuf {
        sibling(&self.parent, &self.name, "new")
    }

    fn old_path(&self) -> PathBuf {
        sibling(&self.parent, &self.name, "old")
    }

    /// A fresh, empty staging folder to write the new set into.
    pub fn staging(&self) -> Result<PathBuf> {
        let s = self.staging_path();
        remove_dir(&s)?;
        std::fs::create_dir(&s).map_err(|e| Error::io(&s, e))?;
        Ok(s)
    }

    /// Switches the staged set in: carries the user's files over, syncs,
    /// exchanges staging and target (or renames twice where the exchange is
    /// not supported), removes the old set and releases the lock.
    pub fn commit(self) -> Result<()> {
        let staging = self.staging_path();
        let old = self.old_path();
        if self.target.is_dir() {
            for entry in read_dir(&self.target)? {
                let name = entry.file_name();
                let keep = !is_ours(&name) && !is_tmp(&name);
                let from = entry.path();
                if keep && from.is_file() {
                    let to = staging.join(&name);
                    std::fs::hard_link(&from, &to)
                        .or_else(|_| std::fs::copy(&from, &to).map(|_| ()))
                        .map_err(|e| Error::io(&to, e))?;
                }
            }
        }
        sync_dir(&staging);
        crate::io::fault("switch:before");
        if !self.target.exists() {
            std::fs::rename(&staging, &self.target).map_err(|e| Error::io(&self.target, e))?;
        } else if exchange(&staging, &self.target).is_ok() {
            crate::io::fault("switch:exchanged");
            // `staging` now holds the old set.
            remove_dir(&staging)?;
        } else {
            std::fs::rename(&self.target, &old).map_err(|e| Error::io(&old, e))?;
            crate::io::fault("switch:old-moved");
            std::fs::rename(&staging, &self.target).map_err(|e| Error::io(&self.target, e))?;
            crate::io::fault("switch:renamed");
            remove_dir(&old)?;
        }
        sync_dir(&self.parent);
        Ok(())
    }

    /// Undoes what an interrupted run left: a switch cut between its two
    /// renames (target missing, `.NAME.old` present: the old set comes back),
    /// an old set not yet removed, a staging folder, temporary files.
    fn recover(&mut self) -> Result<()> {
        let old = self.old_path();
        if old.is_dir() {
            if self.target.exists() {
                remove_dir(&old)?;
                self.notices.push(format!(
                    "removed {}, the previous results left by an interrupted switch",
                    old.display()
                ));
            } else {
                std::fs::rename(&old, &self.target).map_err(|e| Error::io(&self.target, e))?;
                self.notices.push(format!(
                    "restored the previous results into {} from {} (a switch was interrupted)",
                    self.target.display(),
                    old.display()
                ));
            }
        }
        let staging = self.staging_path();
        if staging.exists() {
            remove_dir(&staging)?;
            self.notices.push(format!(
                "removed {}, the unfinished staging folder of an interrupted run",
                staging.display()
            ));
        }
        let mut removed = 0;
        for dir in [self.target.clone(), self.checkpoint_dir()] {
            if !dir.is_dir() {
                continue;
            }
            for entry in read_dir(&dir)? {
                if is_tmp(&entry.file_name()) && entry.path().is_file() {
                    std::fs::remove_file(entry.path()).map_err(|e| Error::io(entry.path(), e))?;
                    removed += 1;
                }
            }
        }
        if removed > 0 {
            self.notices.push(format!(
                "removed {removed} temporary file(s) left by an interrupted run in {}",
                self.target.display()
            ));
        }
        Ok(())
    }
}

impl Drop for OutSet {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.lock);
    }
}

/// The target's name and the folder holding it (created if missing).
fn name_and_parent(target: &Path) -> Result<(OsString, PathBuf)> {
    let name = target
        .file_name()
        .filter(|n| *n != "." && *n != "..")
        .ok_or_else(|| {
            Error::output(
                target,
                "give the output folder by name (e.g. out or ../runs/a): the folder is \
                 replaced as a whole, so '.', '..' and '/' cannot be used",
            )
        })?
        .to_os_string();
    let parent = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent).map_err(|e| {
        Error::output(
            &parent,
            format!("cannot create the folder holding --out: {e}"),
        )
    })?;
    Ok((name, parent))
}

/// An existing target is a folder, not a link, and not the working directory
/// or above it.
fn check_target(target: &Path) -> Result<()> {
    if let Ok(meta) = std::fs::symlink_metadata(target) {
        if meta.file_type().is_symlink() {
            return Err(Error::output(
                target,
                "is a symbolic link; give the folder it points to (the folder is replaced \
                 by a rename, which would replace the link)",
            ));
        }
        if !meta.is_dir() {
            return Err(Error::output(target, "exists and is not a folder"));
        }
        if let (Ok(t), Ok(cwd)) = (
            target.canonicalize(),
            std::env::current_dir().and_then(|c| c.canonicalize()),
        ) {
            if cwd.starts_with(&t) {
                return Err(Error::output(
                    target,
                    "is the working directory or above it; the output folder is replaced as \
                     a whole, give a folder of its own",
                ));
            }
        }
    }
    Ok(())
}

fn sibling(parent: &Path, name: &OsString, what: &str) -> PathBuf {
    let mut n = OsString::from(".");
    n.push(name);
    n.push(format!(".{what}"));
    parent.join(n)
}

fn is_ours(name: &std::ffi::OsStr) -> bool {
    name == WORK_DIR || output_names().any(|n| name == n)
}

fn is_tmp(name: &std::ffi::OsStr) -> bool {
    name.to_string_lossy().ends_with(".tmp")
}

fn read_dir(dir: &Path) -> Result<Vec<std::fs::DirEntry>> {
    std::fs::read_dir(dir)
        .and_then(|rd| rd.collect::<std::io::Result<Vec<_>>>())
        .map_err(|e| Error::io(dir, e))
}

fn foreign_dirs(dir: &Path) -> Result<Vec<String>> {
    let mut out = Vec::new();
    for e in read_dir(dir)? {
        if e.path().is_dir() && !is_ours(&e.file_name()) {
            out.push(e.file_name().to_string_lossy().into_owned());
        }
    }
    out.sort();
    Ok(out)
}

/// Whether `dir` holds an output set of this program: a manifest.toml whose
/// `[program] name` is ours (read loosely, so an older version's counts).
pub fn holds_output_set(dir: &Path) -> bool {
    std::fs::read_to_string(dir.join(crate::manifest::FILE_NAME))
        .ok()
        .and_then(|t| t.parse::<toml::Table>().ok())
        .and_then(|t| {
            t.get("program")?
                .get("name")?
                .as_str()
                .map(|n| n == "tractor-sweep")
        })
        .unwrap_or(false)
}

/// Refuses a folder with files of its own and no output set of this program
/// (the switch would replace its README.md, config.toml, sweep.csv); the
/// work folder and temporary files of an interrupted run do not count.
fn refuse_foreign_files(dir: &Path) -> Result<()> {
    if holds_output_set(dir) {
        return Ok(());
    }
    let mut names: Vec<String> = read_dir(dir)?
        .iter()
        .map(|e| e.file_name())
        .filter(|n| n != WORK_DIR && !is_tmp(n))
        .map(|n| n.to_string_lossy().into_owned())
        .collect();
    if names.is_empty() {
        return Ok(());
    }
    names.sort();
    let replaced: Vec<&str> = output_names()
        .filter(|n| names.iter().any(|m| m == n))
        .collect();
    let shown = names.len().min(5);
    Err(Error::output(
        dir,
        format!(
            "holds files ({}{}) but no output set of tractor-sweep (no manifest.toml of this \
             program); the run would replace {}: give a new or empty folder, or --force to \
             write into it (files that are not sweep outputs are kept)",
            names[..shown].join(", "),
            if names.len() > shown { ", …" } else { "" },
            if replaced.is_empty() {
                "nothing but would write its outputs among them".to_string()
            } else {
                replaced.join(", ")
            }
        ),
    ))
}

fn remove_dir(p: &Path) -> Result<()> {
    match std::fs::remove_dir_all(p) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(Error::io(p, e)),
        _ => Ok(()),
    }
}

fn sync_dir(p: &Path) {
    if let Ok(f) = std::fs::File::open(p) {
        let _ = f.sync_all();
    }
}

/// Swaps two paths atomically (Linux renameat2 RENAME_EXCHANGE).
/// `TRACTOR_SWEEP_NO_EXCHANGE=1` (tests) takes the two-rename path.
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    if std::env::var_os("TRACTOR_SWEEP_NO_EXCHANGE").is_some() {
        return Err(std::io::Error::other("exchange disabled"));
    }
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::ffi::OsStrExt;
        let ca = std::ffi::CString::new(a.as_os_str().as_bytes())?;
        let cb = std::ffi::CString::new(b.as_os_str().as_bytes())?;
        let r = unsafe {
            libc::renameat2(
                libc::AT_FDCWD,
                ca.as_ptr(),
                libc::AT_FDCWD,
                cb.as_ptr(),
                libc::RENAME_EXCHANGE,
            )
        };
        if r == 0 {
            Ok(())
        } else {
            Err(std::io::Error::last_os_error())
        }
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = (a, b);
        Err(std::io::Error::other("no atomic exchange on this system"))
    }
}

/// Room on the file system of `parent` for about `estimate_bytes` twice over
/// (the new set beside the old).
fn check_room(parent: &Path, target: &Path, estimate_bytes: u64) -> Result<()> {
    let Some(free) = free_bytes(parent) else {
        return Ok(());
    };
    let need = estimate_bytes.saturating_mul(2);
    if free < need {
        return Err(Error::output(
            target,
            format!(
                "about {:.1} MB are needed (the new results beside the old, estimated), \
                 {:.1} MB are free on its file system",
                need as f64 / 1e6,
                free as f64 / 1e6
            ),
        ));
    }
    Ok(())
}

/// Bytes free to an unprivileged user on the file system of `p`
/// (`TRACTOR_SWEEP_FREE_BYTES` stands in for the file system in tests).
fn free_bytes(p: &Path) -> Option<u64> {
    if let Some(v) = std::env::var("TRACTOR_SWEEP_FREE_BYTES")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        return Some(v);
    }
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt;
        let c = std::ffi::CString::new(p.as_os_str().as_bytes()).ok()?;
        let mut s: libc::statvfs = unsafe { std::mem::zeroed() };
        if unsafe { libc::statvfs(c.as_ptr(), &mut s) } != 0 {
            return None;
        }
        Some((s.f_bavail as u64).saturating_mul(s.f_frsize as u64))
    }
    #[cfg(not(unix))]
    {
        let _ = p;
        None
    }
}

fn pid_alive(pid: i32) -> bool {
    #[cfg(unix)]
    {
        if pid <= 0 {
            return false;
        }
        let r = unsafe { libc::kill(pid, 0) };
        r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        true
    }
}

/// Creates the lock file exclusively; a lock of a process that is gone (on
/// this host) is taken over, a live one refused with its holder.
fn take_lock(lock: &Path, target: &Path) -> Result<()> {
    use std::io::Write;
    let host = crate::manifest::host_name();
    for _ in 0..2 {
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(lock)
        {
            Ok(mut f) => {
                let text = format!(
                    "pid = {}\nhost = \"{}\"\nstarted_utc = \"{}\"\n",
                    std::process::id(),
                    host,
                    crate::manifest::utc_now()
                );
                f.write_all(text.as_bytes())
                    .and_then(|_| f.sync_all())
                    .map_err(|e| Error::io(lock, e))?;
                return Ok(());
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                let text = std::fs::read_to_string(lock).unwrap_or_default();
                let field = |k: &str| {
                    text.lines()
                        .find_map(|l| l.strip_prefix(k))
                        .and_then(|r| r.trim_start().strip_prefix('='))
                        .map(|v| v.trim().trim_matches('"').to_string())
                };
                let pid: Option<i32> = field("pid").and_then(|p| p.parse().ok());
                let their_host = field("host").unwrap_or_default();
                let since = field("started_utc").unwrap_or_default();
                let stale = pid.is_some_and(|p| !pid_alive(p)) && their_host == host;
                if stale {
                    let _ = std::fs::remove_file(lock);
                    continue;
                }
                return Err(Error::output(
                    target,
                    format!(
                        "another tractor-sweep is writing this folder (pid {} on host {}, since \
                         {}; lock {}); wait for it to finish, or if no such run is alive remove \
                         the lock file",
                        pid.map(|p| p.to_string()).unwrap_or("?".into()),
                        if their_host.is_empty() {
                            "?"
                        } else {
                            &their_host
                        },
                        if since.is_empty() { "?" } else { &since },
                        lock.display()
                    ),
                ));
            }
            Err(e) => {
                return Err(Error::output(
                    target,
                    format!(
                        "cannot create the lock {} (is the folder holding --out writable?): {e}",
                        lock.display()
                    ),
                ))
            }
        }
    }
    Err(Error::output(target, "could not take the lock"))
}
