//! Checkpoints of a running sweep, for `sweep --resume`: the candidates are
//! run in chunks, and each finished chunk's lanes are written atomically to
//! `chunk-NNNNNN.csv` (the `lanes` format) under the output folder's
//! `.tractor-sweep/checkpoint/`, beside `identity.toml` (program version and
//! commit, the inputs' hashes, backend, shard and chunk size). A resume reads
//! the chunks whose identity matches, runs the rest, and ends with the same
//! outputs as an uninterrupted run because each lane's result does not depend
//! on what else ran (bit-identical on the CPU). An identity that differs is
//! refused with the differences. Each chunk ends with a hash over the
//! identity and its rows: a chunk edited, cut short or copied from another
//! run does not verify and is run again, with a notice.

use crate::error::{Error, Result};
use crate::lanes::LaneRow;
use crate::manifest::{inputs_differences, InputsId};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub const IDENTITY_FILE: &str = "identity.toml";

/// What a checkpoint's chunks depend on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckpointId {
    pub version: String,
    pub commit: String,
    /// "cpu" or "gpu on <adapter name>".
    pub backend: String,
    /// "K/N" (1-based), "1/1" for a whole run.
    pub shard: String,
    pub chunk_candidates: usize,
    pub inputs: InputsId,
}

impl CheckpointId {
    /// One line per difference from `other` (the run asking to resume).
    pub fn differences(&self, other: &CheckpointId, with_backend: bool) -> Vec<String> {
        let mut d = Vec::new();
        let mut cmp = |what: &str, a: &str, b: &str| {
            if a != b {
                d.push(format!("{what}: checkpoint {a}, this run {b}"));
            }
        };
        cmp("program version", &self.version, &other.version);
        cmp("commit", &self.commit, &other.commit);
        cmp("shard", &self.shard, &other.shard);
        cmp(
            "candidates per chunk (--checkpoint-every)",
            &self.chunk_candidates.to_string(),
            &other.chunk_candidates.to_string(),
        );
        if with_backend {
            cmp("backend", &self.backend, &other.backend);
        }
        d.extend(
            inputs_differences(&self.inputs, &other.inputs)
                .into_iter()
                .map(|l| format!("{l} (checkpoint vs this run)")),
        );
        d
    }
}

/// Finished chunks by index.
pub type Chunks = BTreeMap<usize, Vec<LaneRow>>;

pub struct Checkpoint {
    dir: PathBuf,
}

impl Checkpoint {
    pub fn at(dir: &Path) -> Checkpoint {
        Checkpoint {
            dir: dir.to_path_buf(),
        }
    }

    /// The folder holding the identity and the chunks.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The identity of the checkpoint there, if any.
    pub fn identity(&self) -> Result<Option<CheckpointId>> {
        let p = self.dir.join(IDENTITY_FILE);
        let text = match std::fs::read_to_string(&p) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(Error::io(&p, e)),
        };
        toml::from_str(&text).map(Some).map_err(|e| {
            Error::output(
                &p,
                format!(
                    "not a checkpoint of this program version ({}); run without --resume to \
                     start over",
                    e.message().trim()
                ),
            )
        })
    }

    /// Chunk files present (index → path).
    pub fn chunk_files(&self) -> Result<BTreeMap<usize, PathBuf>> {
        let mut out = BTreeMap::new();
        let rd = match std::fs::read_dir(&self.dir) {
            Ok(rd) => rd,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(out),
            Err(e) => return Err(Error::io(&self.dir, e)),
        };
        for e in rd {
            let e = e.map_err(|e| Error::io(&self.dir, e))?;
            let name = e.file_name().to_string_lossy().into_owned();
            if let Some(k) = name
                .strip_prefix("chunk-")
                .and_then(|r| r.strip_suffix(".csv"))
                .and_then(|k| k.parse::<usize>().ok())
            {
                out.insert(k, e.path());
            }
        }
        Ok(out)
    }

    /// Starts afresh: removes earlier chunks, writes the identity.
    pub fn start(&self, id: &CheckpointId) -> Result<()> {
        std::fs::create_dir_all(&self.dir).map_err(|e| Error::io(&self.dir, e))?;
        for p in self.chunk_files()?.values() {
            std::fs::remove_file(p).map_err(|e| Error::io(p, e))?;
        }
        let text = toml::to_string(id).expect("identity serializes");
        crate::io::write_atomic(&self.dir.join(IDENTITY_FILE), |w| {
            w.write_all(text.as_bytes())
        })
    }

    /// The chunks written by the run `key` identifies ([`chunk_key`]) and
    /// holding exactly `expect(k)` (candidate id, cycle) keys, and a notice
    /// for each other chunk file: changed, damaged, from another run or of
    /// other candidates, it is run again, never used.
    pub fn load_chunks(
        &self,
        expect: &dyn Fn(usize) -> Option<Vec<(usize, String)>>,
        key: &str,
    ) -> Result<(Chunks, Vec<String>)> {
        let mut out = BTreeMap::new();
        let mut notices = Vec::new();
        for (k, p) in self.chunk_files()? {
            let name = p.file_name().unwrap_or_default().to_string_lossy();
            match read_chunk(&p, key, expect(k)) {
                Ok(rows) => {
                    out.insert(k, rows);
                }
                Err(why) => notices.push(format!(
                    "--resume: {}: {why}; its candidates are run again",
                    self.dir.join(&*name).display()
                )),
            }
        }
        Ok((out, notices))
    }

    /// Writes chunk `k` with its hash line (see [`chunk_key`]).
    pub fn write_chunk(&self, k: usize, rows: &[LaneRow], key: &str) -> Result<()> {
        let text = crate::lanes::to_csv(rows);
        let trailer = format!("{HASH_LINE}{}\n", chunk_hash(key, &text));
        crate::io::write_atomic(&self.dir.join(format!("chunk-{k:06}.csv")), |w| {
            w.write_all(text.as_bytes())?;
            w.write_all(trailer.as_bytes())
        })
    }
}

/// The last line of a chunk file: SHA-256 over the run's key and the rows.
const HASH_LINE: &str = "# sha256 ";

/// What a chunk's hash binds it to: SHA-256 of the checkpoint's identity as
/// identity.toml holds it, so a chunk of another run (another config, tire
/// model, map, program) does not verify in this one.
pub fn chunk_key(id: &CheckpointId) -> String {
    crate::hash::sha256_hex(toml::to_string(id).expect("identity serializes").as_bytes())
}

fn chunk_hash(key: &str, rows_text: &str) -> String {
    let mut h = crate::hash::Sha256::new();
    h.update(key.as_bytes());
    h.update(rows_text.as_bytes());
    h.hex()
}

/// A chunk's rows, if its hash verifies and it holds the `expect`ed keys.
fn read_chunk(
    p: &Path,
    key: &str,
    expect: Option<Vec<(usize, String)>>,
) -> std::result::Result<Vec<LaneRow>, String> {
    let keys = expect.ok_or("not a chunk of this run's candidates")?;
    let text = std::fs::read_to_string(p).map_err(|e| format!("unreadable ({e})"))?;
    let body = text.strip_suffix('\n').unwrap_or(&text);
    let (rows_text, hash) = match body.rsplit_once('\n') {
        Some((rows, last)) => (format!("{rows}\n"), last.strip_prefix(HASH_LINE)),
        None => (String::new(), None),
    };
    let hash = hash.ok_or("no hash line (cut short, or not written by this program)")?;
    if hash != chunk_hash(key, &rows_text) {
        return Err(
            "its hash does not verify: changed or damaged since it was written, or copied \
             from another run"
                .into(),
        );
    }
    let rows = crate::lanes::parse(p, &rows_text).map_err(|e| e.to_string())?;
    let got: Vec<(usize, String)> = rows
        .iter()
        .map(|r| (r.candidate_id, r.cycle.clone()))
        .collect();
    if got != keys {
        return Err("it holds other lanes than its candidates".into());
    }
    Ok(rows)
}
