//! Provenance: the `manifest.toml` every sweep, shard and merge writes beside
//! its results. It says which program (version, commit), which inputs (hash
//! of the effective configuration after defaults, of the design space, of
//! each cycle and map file, the time step), which backend and adapter, how
//! many threads, when and with which command line, which shard and
//! candidates, and the row count and SHA-256 of every file written. The
//! `[inputs]` table with the program version and the backend kind is the
//! identity that shards, merge and resume compare.

use crate::error::{Error, Result};
use crate::hash::{sha256_hex, Sha256};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

pub const FILE_NAME: &str = "manifest.toml";
/// The effective configuration (after defaults and `--dt`), as hashed.
pub const CONFIG_FILE_NAME: &str = "config.toml";

/// The commit the binary was built from (build.rs), or "unknown".
pub const COMMIT: &str = env!("TRACTOR_SWEEP_COMMIT");
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// "sweep", "shard" or "merge".
    pub kind: String,
    pub program: Program,
    pub inputs: InputsId,
    pub run: RunInfo,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<ShardInfo>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub merged_shards: Vec<MergedShard>,
    #[serde(default)]
    pub files: Vec<FileInfo>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Program {
    pub name: String,
    pub version: String,
    pub commit: String,
    pub command_line: Vec<String>,
}

impl Program {
    pub fn current() -> Self {
        Self {
            name: "tractor-sweep".into(),
            version: VERSION.into(),
            commit: COMMIT.into(),
            // args_os: `std::env::args` panics on an argument that is not UTF-8
            command_line: std::env::args_os()
                .map(|a| a.to_string_lossy().into_owned())
                .collect(),
        }
    }
}

/// What the results depend on; equal for every shard of one sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputsId {
    /// SHA-256 of `config.toml` in this folder: the effective configuration.
    pub config_sha256: String,
    /// SHA-256 of the `[space]` section as TOML.
    pub space_sha256: String,
    pub dt_s: f64,
    /// Candidates of the whole design space (not only this shard's).
    pub candidates: usize,
    pub cycles: Vec<CycleId>,
    /// SHA-256 of each map file (csv, full-load csv, sidecar), the engine
    /// map's included.
    pub maps: BTreeMap<String, String>,
    /// Where the engine map came from: the `--maps` folder's file, or the
    /// built-in one (also when a `--maps` folder has none).
    pub engine_map: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CycleId {
    pub name: String,
    pub time_share: f64,
    /// Implement width, m; absent where the operation works no area.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub width_m: Option<f64>,
    /// SHA-256 of the cycle CSV and of its sidecar, as `sha256sum` prints.
    pub csv_sha256: String,
    pub sidecar_sha256: String,
    /// SHA-256 of the preprocessed demand the lanes ran on.
    pub demand_sha256: String,
    /// Where it came from: a path, or "embedded reference".
    pub source: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunInfo {
    /// "cpu" or "gpu".
    pub backend: String,
    pub backend_description: String,
    #[serde(default)]
    pub adapter: String,
    #[serde(default)]
    pub driver: String,
    pub threads: usize,
    pub host: String,
    pub started_utc: String,
    pub finished_utc: String,
    /// Lanes taken from a checkpoint of an interrupted run (0: none).
    #[serde(default)]
    pub resumed_lanes: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShardInfo {
    /// 1-based.
    pub index: usize,
    pub count: usize,
    pub assignment: String,
    pub candidates: usize,
    pub candidate_ids: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MergedShard {
    pub index: usize,
    pub count: usize,
    pub dir: String,
    pub host: String,
    pub backend_description: String,
    pub started_utc: String,
    pub finished_utc: String,
    pub lanes_sha256: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileInfo {
    pub name: String,
    /// Data rows (lines after the header) of a CSV; lines of other files.
    pub rows: usize,
    pub bytes: u64,
    pub sha256: String,
}

impl FileInfo {
    /// Streamed through a small buffer: one pass hashes and counts lines,
    /// without holding a large CSV in memory.
    pub fn of(dir: &Path, name: &str) -> Result<FileInfo> {
        use std::io::Read as _;
        let p = dir.join(name);
        let mut file = std::fs::File::open(&p).map_err(|e| Error::io(&p, e))?;
        let mut buf = vec![0u8; 1 << 18];
        let (mut hash, mut bytes, mut lines) = (Sha256::new(), 0u64, 0usize);
        loop {
            let n = match file.read(&mut buf) {
                Ok(0) => break,
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(Error::io(&p, e)),
            };
            hash.update(&buf[..n]);
            lines += memchr::memchr_iter(b'\n', &buf[..n]).count();
            bytes += n as u64;
        }
        Ok(FileInfo {
            name: name.into(),
            rows: if name.ends_with(".csv") {
                lines.saturating_sub(1)
            } else {
                lines
            },
            bytes,
            sha256: hash.hex(),
        })
    }
}

impl Manifest {
    pub fn to_toml(&self) -> String {
        format!(
            "# Provenance of this folder, written by tractor-sweep (see its README, \"Provenance\").\n\
             # Hashes are SHA-256 as sha256sum prints them; config.toml is the effective config.\n{}",
            toml::to_string(self).expect("manifest serializes")
        )
    }

    pub fn read(dir: &Path) -> Result<Manifest> {
        let p = dir.join(FILE_NAME);
        let text = std::fs::read_to_string(&p).map_err(|e| Error::io(&p, e))?;
        toml::from_str(&text).map_err(|e| {
            let t = crate::tomlerr::TomlError::new(&text, &e);
            Error::input(
                &p,
                t.line,
                t.path,
                t.text,
                format!("not a manifest of this program version: {}", t.message),
            )
        })
    }

    pub fn file(&self, name: &str) -> Option<&FileInfo> {
        self.files.iter().find(|f| f.name == name)
    }

    /// How the identity of `other` (program, inputs, backend kind) differs
    /// from this one: one line per difference, empty when they agree.
    pub fn identity_differences(&self, other: &Manifest) -> Vec<String> {
        let mut d = Vec::new();
        let mut cmp = |what: &str, a: String, b: String| {
            if a != b {
                d.push(format!("{what}: {a} vs {b}"));
            }
        };
        cmp(
            "program version",
            self.program.version.clone(),
            other.program.version.clone(),
        );
        cmp(
            "commit",
            self.program.commit.clone(),
            other.program.commit.clone(),
        );
        d.extend(inputs_differences(&self.inputs, &other.inputs));
        let mut cmp = |what: &str, a: String, b: String| {
            if a != b {
                d.push(format!("{what}: {a} vs {b}"));
            }
        };
        cmp(
            "backend",
            self.run.backend.clone(),
            other.run.backend.clone(),
        );
        d
    }
}

/// How two inputs' identities differ: one line per difference.
pub fn inputs_differences(a: &InputsId, b: &InputsId) -> Vec<String> {
    let mut d = Vec::new();
    let mut cmp = |what: &str, a: String, b: String| {
        if a != b {
            d.push(format!("{what}: {a} vs {b}"));
        }
    };
    cmp(
        "config_sha256",
        a.config_sha256.clone(),
        b.config_sha256.clone(),
    );
    cmp(
        "space_sha256",
        a.space_sha256.clone(),
        b.space_sha256.clone(),
    );
    cmp("dt_s", a.dt_s.to_string(), b.dt_s.to_string());
    cmp(
        "design-space candidates",
        a.candidates.to_string(),
        b.candidates.to_string(),
    );
    let names = |c: &[CycleId]| c.iter().map(|c| c.name.clone()).collect::<Vec<_>>();
    cmp(
        "cycles",
        names(&a.cycles).join(","),
        names(&b.cycles).join(","),
    );
    for (x, y) in a.cycles.iter().zip(&b.cycles) {
        let strip = |c: &CycleId| CycleId {
            source: String::new(),
            ..c.clone()
        };
        if strip(x) != strip(y) {
            cmp(
                &format!("cycle {} (csv, sidecar, demand sha256)", x.name),
                format!(
                    "{}/{}/{}",
                    short(&x.csv_sha256),
                    short(&x.sidecar_sha256),
                    short(&x.demand_sha256)
                ),
                format!(
                    "{}/{}/{}",
                    short(&y.csv_sha256),
                    short(&y.sidecar_sha256),
                    short(&y.demand_sha256)
                ),
            );
        }
    }
    let hash =
        |m: &BTreeMap<String, String>, k: &str| m.get(k).map_or("missing".into(), |s| short(s));
    let names: std::collections::BTreeSet<&String> = a.maps.keys().chain(b.maps.keys()).collect();
    for k in names {
        cmp(&format!("map {k}"), hash(&a.maps, k), hash(&b.maps, k));
    }
    d
}

/// The first 12 hex digits, for messages.
pub fn short(h: &str) -> String {
    h.chars().take(12).collect()
}

/// SHA-256 of every map file a run reads, by file name, and where the
/// engine map came from.
pub fn maps_id(dir: Option<&Path>) -> Result<(BTreeMap<String, String>, String)> {
    let read = |p: &Path| std::fs::read(p).map_err(|e| Error::io(p, e));
    let mut maps = BTreeMap::new();
    for t in [crate::maps::MachineType::Psm, crate::maps::MachineType::Im] {
        for stem in crate::maps::map_names(t) {
            let (a, b, c) =
                crate::maps::embedded_sources(&stem).expect("every map name is embedded");
            for (f, embedded) in [
                (format!("{stem}.csv"), a),
                (format!("{stem}_fullload.csv"), b),
                (format!("{stem}.toml"), c),
            ] {
                let bytes = match dir {
                    Some(d) => read(&d.join(&f))?,
                    None => embedded.as_bytes().to_vec(),
                };
                maps.insert(f, sha256_hex(&bytes));
            }
        }
    }
    let name = crate::maps::engine::ENGINE_MAP_NAME;
    let file = dir.and_then(crate::maps::engine_map_file);
    let (csv, fl, meta) = crate::maps::engine::EMBEDDED_ENGINE;
    let texts: [Vec<u8>; 3] = match &file {
        Some(p) => {
            let (fl, meta) = crate::maps::format::companion_paths(p);
            [read(p)?, read(&fl)?, read(&meta)?]
        }
        None => [csv.into(), fl.into(), meta.into()],
    };
    for (suffix, bytes) in [".csv", "_fullload.csv", ".toml"].iter().zip(texts) {
        maps.insert(format!("{name}{suffix}"), sha256_hex(&bytes));
    }
    let source = match (&file, dir) {
        (Some(p), _) => p.display().to_string(),
        (None, Some(d)) => format!(
            "built-in maps/{name} (the --maps folder {} has no {name}.csv)",
            d.display()
        ),
        (None, None) => format!("built-in maps/{name}"),
    };
    Ok((maps, source))
}

/// SHA-256 over a demand's name and every number of it (f64 bits, little endian).
pub fn demand_sha256(d: &crate::cycle::Demand) -> String {
    let mut h = Sha256::new();
    let mut f = |x: f64| h.update(&x.to_bits().to_le_bytes());
    f(d.width_m.unwrap_or(f64::NAN));
    f(d.cone_index_kpa);
    f(d.time_share);
    f(d.recorded_duration_s);
    f(d.dx_m);
    f(d.towed_mass_kg);
    for v in [
        &d.v_target_mps,
        &d.draft_n,
        &d.slope_rad,
        &d.pto_torque_nm,
        &d.pto_speed_rpm,
    ] {
        f(v.len() as f64);
        v.iter().for_each(|&x| f(x));
    }
    h.update(d.name.as_bytes());
    let work: Vec<u8> = d.in_work.iter().map(|&b| b as u8).collect();
    h.update(&work);
    h.hex()
}

/// This machine's host name ("" when unknown).
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| std::env::var("HOSTNAME").unwrap_or_default())
}

/// Now, as "2026-12-17T06:30:00Z".
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    utc_text(secs)
}

/// Seconds since 1970 as an RFC 3339 UTC time (Howard Hinnant's civil_from_days).
pub fn utc_text(secs: i64) -> String {
    let days = secs.div_euclid(86_400);
    let rem = secs.rem_euclid(86_400);
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = if m <= 2 { y + 1 } else { y };
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_text_known_dates() {
        assert_eq!(utc_text(0), "1970-01-01T00:00:00Z");
        assert_eq!(utc_text(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(utc_text(1_700_000_000), "2023-11-14T22:13:20Z");
    }
}
