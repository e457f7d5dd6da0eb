//! Atomic output: write to a temporary file beside the target, then rename,
//! so a killed run never leaves a half-written file.

use crate::error::{Error, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes `path` atomically: `f` fills a buffered writer on `path.tmp`, which is
/// renamed over `path` only when `f` and the flush succeed.
pub fn write_atomic<F>(path: &Path, f: F) -> Result<()>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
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
        crate::outset::fault(&format!("write:{name}"));
        std::fs::rename(&tmp, path)?;
        crate::outset::fault(&format!("wrote:{name}"));
        Ok(())
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    Ok(())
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
        crate::outset::fault(&format!("write:{name}"));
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
}
