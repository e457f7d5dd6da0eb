//! Atomic output: write to a temporary file beside the target, then rename,
//! so a killed run never leaves a half-written file.

use crate::error::{Error, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Test-only fault injection: when the environment variable
/// `TRACTOR_SWEEP_FAULT` equals `point`, the process kills itself with
/// SIGKILL right there (no destructors, no cleanup: what a kill -9 or a power
/// cut leaves).
pub fn fault(point: &str) {
    if std::env::var("TRACTOR_SWEEP_FAULT").is_ok_and(|v| v == point) {
        eprintln!("TRACTOR_SWEEP_FAULT: killed at {point}");
        #[cfg(unix)]
        unsafe {
            libc::kill(libc::getpid(), libc::SIGKILL);
        }
        std::process::abort();
    }
}

/// Writes `path` atomically: `f` fills a buffered writer on `path.tmp`, which is
/// renamed over `path` only when `f` and the flush succeed.
pub fn write_atomic<F>(path: &Path, f: F) -> Result<()>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    if special_file(path)? {
        // a device or pipe (`--trace /dev/null`, `/dev/stdout`): renaming a
        // temporary over it would replace the device itself, so write through
        let mut w = std::fs::OpenOptions::new()
            .write(true)
            .open(path)
            .map_err(|e| Error::io(path, e))?;
        return f(&mut w)
            .and_then(|()| w.flush())
            .map_err(|e| Error::io(path, e));
    }
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
    }
    let tmp = tmp_path(path);
    let result = (|| {
        let file = std::fs::File::create(&tmp)?;
        let mut w = std::io::BufWriter::new(file);
        f(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        let name = path.file_name().unwrap_or_default().to_string_lossy();
        fault(&format!("write:{name}"));
        std::fs::rename(&tmp, path)?;
        fault(&format!("wrote:{name}"));
        Ok(())
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    Ok(())
}

/// Whether `path` is an existing file that is neither regular nor a folder
/// (a device, pipe or socket); a folder is refused.
fn special_file(path: &Path) -> Result<bool> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => Err(Error::io(
            path,
            std::io::Error::other("is a folder, not a file"),
        )),
        Ok(m) => Ok(!m.is_file()),
        Err(_) => Ok(false),
    }
}

/// Writes several files as one: every file goes to its `.tmp` first, and
/// only when all are written are they renamed into place; a failure on the
/// way removes the temporary files, so a refused or failed set leaves none
/// of its files behind.
pub fn write_set_atomic(files: &[(PathBuf, Vec<u8>)]) -> Result<()> {
    let mut written: Vec<PathBuf> = Vec::new();
    let cleanup = |tmps: &[PathBuf]| {
        for t in tmps {
            let _ = std::fs::remove_file(t);
        }
    };
    for (path, _) in files {
        if special_file(path)? {
            return Err(Error::io(
                path,
                std::io::Error::other("is a device or pipe, not a file a set can replace"),
            ));
        }
    }
    for (path, bytes) in files {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            if let Err(e) = std::fs::create_dir_all(dir) {
                cleanup(&written);
                return Err(Error::io(dir, e));
            }
        }
        let tmp = tmp_path(path);
        let r = (|| {
            let mut f = std::fs::File::create(&tmp)?;
            f.write_all(bytes)?;
            f.sync_all()
        })();
        written.push(tmp);
        if let Err(e) = r {
            cleanup(&written);
            return Err(Error::io(path, e));
        }
        let name = path.file_name().unwrap_or_default().to_string_lossy();
        fault(&format!("write:{name}"));
    }
    for (k, (path, _)) in files.iter().enumerate() {
        if let Err(e) = std::fs::rename(&written[k], path) {
            cleanup(&written[k..]);
            return Err(Error::io(path, e));
        }
    }
    Ok(())
}

/// This process's peak resident memory (Linux `VmHWM`), kB.
pub fn peak_rss_kb() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn tmp_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(format!(".{}.tmp", std::process::id()));
    path.with_file_name(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_write_leaves_no_file() {
        let dir = std::env::temp_dir().join(format!("ts-io-{}", std::process::id()));
        let p = dir.join("x.csv");
        let r = write_atomic(&p, |w| {
            w.write_all(b"half")?;
            Err(std::io::Error::other("killed"))
        });
        assert!(r.is_err());
        assert!(!p.exists());
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
        write_atomic(&p, |w| w.write_all(b"whole")).unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "whole");
        // a set with one file that cannot be written leaves none of them
        let q = dir.join("y.csv");
        let blocked = dir.join("sub");
        std::fs::write(&blocked, "a file where a folder should be").unwrap();
        let set = [
            (q.clone(), b"y".to_vec()),
            (blocked.join("z.csv"), b"z".to_vec()),
        ];
        assert!(write_set_atomic(&set).is_err());
        assert!(!q.exists());
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 2);
        write_set_atomic(&set[..1]).unwrap();
        assert_eq!(std::fs::read_to_string(&q).unwrap(), "y");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn a_pipe_or_device_is_written_through_not_replaced() {
        use std::os::unix::fs::FileTypeExt;
        let dir = std::env::temp_dir().join(format!("ts-io-fifo-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // a FIFO stands in for /dev/null: renaming a temporary over it would
        // replace it with a regular file (as root, /dev/null itself)
        let fifo = dir.join("pipe");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        // the reading end open first, non-blocking, so nothing can hang
        use std::io::Read;
        use std::os::unix::fs::OpenOptionsExt;
        let mut reader = std::fs::OpenOptions::new()
            .read(true)
            .custom_flags(libc::O_NONBLOCK)
            .open(&fifo)
            .unwrap();
        write_atomic(&fifo, |w| w.write_all(b"through")).unwrap();
        let mut got = String::new();
        reader.read_to_string(&mut got).unwrap();
        assert_eq!(got, "through");
        let meta = std::fs::symlink_metadata(&fifo).unwrap();
        assert!(meta.file_type().is_fifo(), "the pipe was replaced");
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            1,
            "no temporary left"
        );
        // a set refuses it, and a folder is refused as a target
        let set = [(fifo.clone(), b"x".to_vec())];
        assert!(write_set_atomic(&set).is_err());
        let e = write_atomic(&dir, |w| w.write_all(b"x")).unwrap_err();
        assert!(e.to_string().contains("is a folder"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
