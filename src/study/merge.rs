//! `merge`: the shard folders of one sweep into the outputs a single run
//! writes. Everything is checked before anything is written: each shard's
//! manifest and lanes.csv (rows and SHA-256 as the shard recorded them, so a
//! truncated or edited file is refused), config.toml against the config hash,
//! that the manifests agree (program, config, space, cycles, maps, step,
//! backend kind), and that the shards cover every candidate exactly once.

use super::outputs::write_provenance;
use super::Progress;
use crate::config::Config;
use crate::error::{During, Error, Result};
use crate::lanes::LaneRow;
use crate::manifest::{Manifest, MergedShard, CONFIG_FILE_NAME};
use crate::outset::OutSet;
use crate::report::{CandidateResult, CycleInfo, Table};
use crate::shard::{ranges, Shard};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One shard's folder, read and checked against its manifest.
pub struct ShardDir {
    pub dir: PathBuf,
    pub manifest: Manifest,
    pub shard: Shard,
    pub rows: Vec<LaneRow>,
    config_text: String,
}

/// What a merge wrote.
pub struct Merged {
    pub table: Table,
    pub config: Config,
    /// Shards merged, candidates and cycles of the space.
    pub shards: usize,
    pub candidates: usize,
    pub cycles: usize,
}

/// A file of the shard folder, its bytes checked against the manifest's
/// size and SHA-256.
fn checked_file(dir: &Path, manifest: &Manifest, name: &str) -> Result<Vec<u8>> {
    let p = dir.join(name);
    let bytes = std::fs::read(&p).map_err(|e| Error::io(&p, e))?;
    let Some(want) = manifest.file(name) else {
        return Err(Error::output(dir, format!("the manifest lists no {name}")));
    };
    let sha = crate::hash::sha256_hex(&bytes);
    if sha != want.sha256 || bytes.len() as u64 != want.bytes {
        let lines = bytes.iter().filter(|&&b| b == b'\n').count();
        return Err(Error::output(
            &p,
            format!(
                "truncated or changed since the shard wrote it: {} bytes, {lines} lines, sha256 \
                 {}; the manifest says {} bytes, {} rows, sha256 {} — run that shard again",
                bytes.len(),
                crate::manifest::short(&sha),
                want.bytes,
                want.rows,
                crate::manifest::short(&want.sha256)
            ),
        ));
    }
    Ok(bytes)
}

/// Reads a shard folder: its manifest (of kind "shard"), lanes.csv and
/// config.toml, each as the manifest recorded it.
pub fn read_shard(dir: &Path) -> Result<ShardDir> {
    let manifest = Manifest::read(dir)?;
    let Some(info) = manifest.shard.clone().filter(|_| manifest.kind == "shard") else {
        return Err(Error::output(
            dir,
            format!(
                "not a shard folder (manifest kind '{}'); merge takes the folders written by \
                 `sweep --shard K/N`",
                manifest.kind
            ),
        ));
    };
    let shard = Shard::new(info.index, info.count)
        .map_err(|e| Error::output(dir, format!("manifest [shard]: {e}")))?;
    let lanes = checked_file(dir, &manifest, "lanes.csv")?;
    let config = checked_file(dir, &manifest, CONFIG_FILE_NAME)?;
    let config_text = String::from_utf8(config)
        .map_err(|_| Error::output(dir.join(CONFIG_FILE_NAME), "is not UTF-8"))?;
    if crate::hash::sha256_hex(config_text.as_bytes()) != manifest.inputs.config_sha256 {
        return Err(Error::output(
            dir,
            "config.toml does not match the manifest's config_sha256",
        ));
    }
    let p = dir.join("lanes.csv");
    let rows = crate::lanes::parse(&p, &String::from_utf8_lossy(&lanes))?;
    Ok(ShardDir {
        dir: dir.to_path_buf(),
        manifest,
        shard,
        rows,
        config_text,
    })
}

/// The manifests agree (program, inputs, run identity, shard count).
fn refuse_disagreement(shards: &[ShardDir]) -> Result<()> {
    let first = &shards[0];
    let mut disagree = Vec::new();
    for s in &shards[1..] {
        let pair = format!("{} vs {}", first.dir.display(), s.dir.display());
        for d in first.manifest.identity_differences(&s.manifest) {
            disagree.push(format!("{pair}: {d}"));
        }
        if s.shard.count != first.shard.count {
            disagree.push(format!(
                "{pair}: shard count {} vs {}",
                first.shard.count, s.shard.count
            ));
        }
    }
    if disagree.is_empty() {
        return Ok(());
    }
    Err(Error::Shards {
        reason: "the shards are not of one sweep".into(),
        problems: disagree,
    })
}

/// Every shard index once.
fn shard_problems(shards: &[ShardDir]) -> Vec<String> {
    let count = shards[0].shard.count;
    let mut by_index: BTreeMap<usize, Vec<String>> = BTreeMap::new();
    for s in shards {
        by_index
            .entry(s.shard.index)
            .or_default()
            .push(s.dir.display().to_string());
    }
    let mut problems = Vec::new();
    for (k, dirs) in &by_index {
        if dirs.len() > 1 {
            problems.push(format!(
                "shard {k}/{count} is given {} times: {}",
                dirs.len(),
                dirs.join(", ")
            ));
        }
    }
    let missing: Vec<String> = (1..=count)
        .filter(|k| !by_index.contains_key(k))
        .map(|k| format!("{k}/{count}"))
        .collect();
    if !missing.is_empty() {
        problems.push(format!("missing shards: {}", missing.join(", ")));
    }
    problems
}

/// Which shard holds each (candidate, cycle) lane, from the rows.
struct Coverage {
    seen: Vec<Vec<Option<usize>>>,
    /// Candidate ids given more than once, with the folders that hold them.
    dup: BTreeMap<usize, Vec<String>>,
    foreign: Vec<String>,
}

/// The cycle index of every row of every shard, refusing a cycle the
/// manifests do not name.
fn cycle_of_rows(shards: &[ShardDir], cycles: &[String]) -> Result<Vec<Vec<usize>>> {
    shards
        .iter()
        .map(|s| {
            s.rows
                .iter()
                .enumerate()
                .map(|(ri, r)| {
                    cycles.iter().position(|c| *c == r.cycle).ok_or_else(|| {
                        Error::input(
                            s.dir.join("lanes.csv"),
                            ri + 1,
                            "cycle",
                            &r.cycle,
                            format!("not among the manifest's cycles ({})", cycles.join(", ")),
                        )
                    })
                })
                .collect()
        })
        .collect()
}

fn coverage(shards: &[ShardDir], yis: &[Vec<usize>], n: usize, n_cycles: usize) -> Coverage {
    let mut c = Coverage {
        seen: vec![vec![None; n_cycles]; n],
        dup: BTreeMap::new(),
        foreign: Vec::new(),
    };
    for (si, s) in shards.iter().enumerate() {
        for (ri, (r, &yi)) in s.rows.iter().zip(&yis[si]).enumerate() {
            let id = r.candidate_id;
            if id >= n || !s.shard.contains(id) {
                c.foreign.push(format!(
                    "{}: row {}: candidate {id} is not in shard {}",
                    s.dir.join("lanes.csv").display(),
                    ri + 1,
                    s.shard
                ));
                continue;
            }
            let here = s.dir.display().to_string();
            match c.seen[id][yi] {
                Some(other) if other != si => {
                    let there = shards[other].dir.display().to_string();
                    c.dup.entry(id).or_default().extend([there, here]);
                }
                Some(_) => c.dup.entry(id).or_default().push(here),
                None => c.seen[id][yi] = Some(si),
            }
        }
    }
    c
}

/// Every candidate × cycle exactly once, in the shard it belongs to.
fn refuse_gaps(shards: &[ShardDir], yis: &[Vec<usize>], n: usize, n_cycles: usize) -> Result<()> {
    let mut problems = shard_problems(shards);
    let c = coverage(shards, yis, n, n_cycles);
    problems.extend(c.foreign.into_iter().take(5));
    if !c.dup.is_empty() {
        let ids: Vec<usize> = c.dup.keys().copied().collect();
        let mut where_: Vec<String> = c.dup.values().flatten().cloned().collect();
        where_.sort();
        where_.dedup();
        problems.push(format!(
            "candidates given more than once ({} ids): {} (in {})",
            ids.len(),
            ranges(&ids),
            where_.join(", ")
        ));
    }
    let missing: Vec<usize> = (0..n)
        .filter(|&i| c.seen[i].iter().any(|s| s.is_none()))
        .collect();
    if !missing.is_empty() {
        problems.push(format!(
            "candidates missing ({} of {n}): {}",
            missing.len(),
            ranges(&missing)
        ));
    }
    if problems.is_empty() {
        return Ok(());
    }
    Err(Error::Shards {
        reason: "the shards do not cover the design space exactly once".into(),
        problems,
    })
}

/// The table a single run builds, from the shards' rows and config.toml.
fn rebuild(shards: &[ShardDir], yis: &[Vec<usize>]) -> Result<(Table, Config)> {
    let first = &shards[0];
    let config = Config::from_toml_str(&first.config_text, "config.toml")?;
    config.validate()?;
    let n = first.manifest.inputs.candidates;
    let candidates = crate::space::enumerate_with(&config.space, &config.hybrid);
    if candidates.len() != n {
        return Err(Error::run(
            "merge",
            format!(
                "config.toml's design space has {} candidates, the manifests say {n}",
                candidates.len()
            ),
        ));
    }
    let cycles = &first.manifest.inputs.cycles;
    let mut metrics = vec![vec![None; cycles.len()]; n];
    for (s, yis) in shards.iter().zip(yis) {
        for (r, &yi) in s.rows.iter().zip(yis) {
            metrics[r.candidate_id][yi] = Some(r.metrics);
        }
    }
    let results: Vec<CandidateResult> = candidates
        .iter()
        .zip(metrics)
        .map(|(c, m)| CandidateResult {
            candidate: *c,
            speed_factor: 1.0,
            per_cycle: m.into_iter().map(|x| x.expect("covered")).collect(),
        })
        .collect();
    let infos: Vec<CycleInfo> = cycles
        .iter()
        .map(|c| CycleInfo {
            name: c.name.clone(),
            width_m: c.width_m,
            time_share: c.time_share,
        })
        .collect();
    let objectives = config.objectives.list();
    let table = crate::report::build_table_with(results, &infos, &config.sim, &objectives)?;
    Ok((table, config))
}

/// The merge's manifest: the first shard's inputs and run, this host and
/// start, and one entry per shard in index order.
fn merged_manifest(shards: &[ShardDir], started_utc: String) -> Manifest {
    let first = &shards[0];
    let mut sorted: Vec<&ShardDir> = shards.iter().collect();
    sorted.sort_by_key(|s| s.shard.index);
    let mut run = first.manifest.run.clone();
    run.host = crate::manifest::host_name();
    run.started_utc = started_utc;
    run.threads = rayon::current_num_threads();
    run.resumed_lanes = 0;
    let merged_shards = sorted
        .iter()
        .map(|s| MergedShard {
            index: s.shard.index,
            count: s.shard.count,
            dir: s.dir.display().to_string(),
            host: s.manifest.run.host.clone(),
            backend_description: s.manifest.run.backend_description.clone(),
            started_utc: s.manifest.run.started_utc.clone(),
            finished_utc: s.manifest.run.finished_utc.clone(),
            lanes_sha256: s
                .manifest
                .file("lanes.csv")
                .map(|f| f.sha256.clone())
                .unwrap_or_default(),
        })
        .collect();
    Manifest {
        kind: "merge".into(),
        program: crate::manifest::Program::current(),
        inputs: first.manifest.inputs.clone(),
        run,
        shard: None,
        merged_shards,
        files: Vec::new(),
    }
}

/// Merges the shard folders `dirs` into `out` (replaced as one set; a folder
/// of files without an output set of ours only with `force`). Nothing is
/// written unless every check passes.
pub fn merge(dirs: &[PathBuf], out: &Path, force: bool, progress: &dyn Progress) -> Result<Merged> {
    let started = crate::manifest::utc_now();
    let out_canon = out.canonicalize().ok();
    let mut shards = Vec::new();
    for d in dirs {
        if out_canon.is_some() && d.canonicalize().ok() == out_canon {
            return Err(Error::run(
                "--out",
                format!(
                    "{} is one of the shard folders; give a folder of its own",
                    out.display()
                ),
            ));
        }
        shards.push(read_shard(d)?);
    }
    if shards.is_empty() {
        return Err(Error::run("merge", "give at least one shard folder"));
    }
    refuse_disagreement(&shards)?;
    let inputs = &shards[0].manifest.inputs;
    let names: Vec<String> = inputs.cycles.iter().map(|c| c.name.clone()).collect();
    let yis = cycle_of_rows(&shards, &names)?;
    refuse_gaps(&shards, &yis, inputs.candidates, names.len())?;
    let (table, config) = rebuild(&shards, &yis)?;
    let n = inputs.candidates;
    let set = OutSet::open(out, 200_000 + n as u64 * 4000, force)
        .during(|| "checking the output folder".into())?;
    for note in &set.notices {
        progress.note(note);
    }
    let staging = set.staging()?;
    crate::report::write_outputs_with(&table, &staging, Some(&config.to_toml_string()))
        .during(|| format!("writing results to {}", out.display()))?;
    let manifest = merged_manifest(&shards, started);
    write_provenance(&staging, &config, manifest, &crate::report::RESULT_FILES)?;
    set.commit()
        .during(|| format!("switching the merged results into {}", out.display()))?;
    Ok(Merged {
        table,
        config,
        shards: shards.len(),
        candidates: n,
        cycles: names.len(),
    })
}
