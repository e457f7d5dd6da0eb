//! `merge`: the shard folders of one sweep into the outputs a single run
//! writes. Everything is checked before anything is written: each shard's
//! manifest and lanes.csv (rows and SHA-256 as the shard recorded them, so a
//! truncated or edited file is refused), config.toml against the config hash,
//! that the manifests agree (program, config, space, cycles, maps, step,
//! backend kind), and that the shards cover every candidate exactly once.

use anyhow::{bail, Context, Result};
use clap::Args;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tractor_sweep::config::Config;
use tractor_sweep::lanes::LaneRow;
use tractor_sweep::manifest::{Manifest, MergedShard, CONFIG_FILE_NAME};
use tractor_sweep::outset::OutSet;
use tractor_sweep::report::{CandidateResult, CycleInfo};
use tractor_sweep::shard::{ranges, Shard};

#[derive(Args)]
pub struct MergeArgs {
    /// Shard folders written by `sweep --shard K/N` (any order).
    #[arg(required = true, num_args = 1..)]
    pub shards: Vec<PathBuf>,
    /// Output folder for the merged results (replaced as one set).
    #[arg(long)]
    pub out: PathBuf,
    /// Write into an `--out` folder that holds files but no earlier output
    /// set of this program (its README.md, config.toml, … are replaced).
    #[arg(long)]
    pub force: bool,
}

struct ShardDir {
    dir: PathBuf,
    manifest: Manifest,
    shard: Shard,
    rows: Vec<LaneRow>,
    config_text: String,
}

fn read_shard(dir: &Path) -> Result<ShardDir> {
    let manifest = Manifest::read(dir)?;
    let Some(info) = manifest.shard.clone().filter(|_| manifest.kind == "shard") else {
        bail!(
            "{}: not a shard folder (manifest kind '{}'); merge takes the folders written by \
             `sweep --shard K/N`",
            dir.display(),
            manifest.kind
        );
    };
    let shard = Shard::new(info.index, info.count)
        .with_context(|| format!("{}: manifest [shard]", dir.display()))?;
    let check = |name: &str| -> Result<Vec<u8>> {
        let p = dir.join(name);
        let bytes = std::fs::read(&p).with_context(|| format!("reading {}", p.display()))?;
        let Some(want) = manifest.file(name) else {
            bail!("{}: the manifest lists no {name}", dir.display());
        };
        let sha = tractor_sweep::hash::sha256_hex(&bytes);
        if sha != want.sha256 || bytes.len() as u64 != want.bytes {
            let lines = bytes.iter().filter(|&&b| b == b'\n').count();
            bail!(
                "{}: truncated or changed since the shard wrote it: {} bytes, {} lines, sha256 {}; \
                 the manifest says {} bytes, {} rows, sha256 {} — run that shard again",
                p.display(),
                bytes.len(),
                lines,
                tractor_sweep::manifest::short(&sha),
                want.bytes,
                want.rows,
                tractor_sweep::manifest::short(&want.sha256)
            );
        }
        Ok(bytes)
    };
    let lanes = check("lanes.csv")?;
    let config = check(CONFIG_FILE_NAME)?;
    let config_text = String::from_utf8(config).context("config.toml is not UTF-8")?;
    if tractor_sweep::hash::sha256_hex(config_text.as_bytes()) != manifest.inputs.config_sha256 {
        bail!(
            "{}: config.toml does not match the manifest's config_sha256",
            dir.display()
        );
    }
    let p = dir.join("lanes.csv");
    let rows = tractor_sweep::lanes::parse(&p, &String::from_utf8_lossy(&lanes))?;
    Ok(ShardDir {
        dir: dir.to_path_buf(),
        manifest,
        shard,
        rows,
        config_text,
    })
}

pub fn merge(a: MergeArgs) -> Result<()> {
    let started = tractor_sweep::manifest::utc_now();
    let out_canon = a.out.canonicalize().ok();
    let mut shards = Vec::new();
    for d in &a.shards {
        if out_canon.is_some() && d.canonicalize().ok() == out_canon {
            bail!(
                "--out {} is one of the shard folders; give a folder of its own",
                a.out.display()
            );
        }
        shards.push(read_shard(d)?);
    }
    // The manifests agree.
    let first = &shards[0];
    let mut disagree = Vec::new();
    for s in &shards[1..] {
        for d in first.manifest.identity_differences(&s.manifest) {
            disagree.push(format!(
                "{} vs {}: {d}",
                first.dir.display(),
                s.dir.display()
            ));
        }
        if s.shard.count != first.shard.count {
            disagree.push(format!(
                "{} vs {}: shard count {} vs {}",
                first.dir.display(),
                s.dir.display(),
                first.shard.count,
                s.shard.count
            ));
        }
    }
    if !disagree.is_empty() {
        bail!(
            "the shards are not of one sweep; nothing was written:\n  {}",
            disagree.join("\n  ")
        );
    }
    // Coverage: every shard once, every candidate × cycle exactly once.
    let count = first.shard.count;
    let mut by_index: BTreeMap<usize, Vec<String>> = BTreeMap::new();
    for s in &shards {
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
    let missing_shards: Vec<String> = (1..=count)
        .filter(|k| !by_index.contains_key(k))
        .map(|k| format!("{k}/{count}"))
        .collect();
    if !missing_shards.is_empty() {
        problems.push(format!("missing shards: {}", missing_shards.join(", ")));
    }
    let n = first.manifest.inputs.candidates;
    let cycle_names: Vec<String> = first
        .manifest
        .inputs
        .cycles
        .iter()
        .map(|c| c.name.clone())
        .collect();
    let mut seen: Vec<Vec<Option<usize>>> = vec![vec![None; cycle_names.len()]; n];
    let mut dup: BTreeMap<usize, Vec<String>> = BTreeMap::new();
    let mut foreign = Vec::new();
    for (si, s) in shards.iter().enumerate() {
        for (ri, r) in s.rows.iter().enumerate() {
            let Some(yi) = cycle_names.iter().position(|c| *c == r.cycle) else {
                bail!(
                    "{}: row {}: cycle '{}' is not among the manifest's cycles ({})",
                    s.dir.join("lanes.csv").display(),
                    ri + 1,
                    r.cycle,
                    cycle_names.join(", ")
                );
            };
            if r.candidate_id >= n || !s.shard.contains(r.candidate_id) {
                foreign.push(format!(
                    "{}: row {}: candidate {} is not in shard {}",
                    s.dir.join("lanes.csv").display(),
                    ri + 1,
                    r.candidate_id,
                    s.shard
                ));
                continue;
            }
            match seen[r.candidate_id][yi] {
                Some(other) if other != si => {
                    dup.entry(r.candidate_id)
                        .or_default()
                        .push(shards[other].dir.display().to_string());
                    dup.entry(r.candidate_id)
                        .or_default()
                        .push(s.dir.display().to_string());
                }
                Some(_) => {
                    dup.entry(r.candidate_id)
                        .or_default()
                        .push(s.dir.display().to_string());
                }
                None => seen[r.candidate_id][yi] = Some(si),
            }
        }
    }
    problems.extend(foreign.into_iter().take(5));
    if !dup.is_empty() {
        let ids: Vec<usize> = dup.keys().copied().collect();
        let mut where_: Vec<String> = dup.values().flatten().cloned().collect();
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
        .filter(|&i| seen[i].iter().any(|s| s.is_none()))
        .collect();
    if !missing.is_empty() {
        problems.push(format!(
            "candidates missing ({} of {n}): {}",
            missing.len(),
            ranges(&missing)
        ));
    }
    if !problems.is_empty() {
        bail!(
            "the shards do not cover the design space exactly once; nothing was written:\n  {}",
            problems.join("\n  ")
        );
    }

    // Rebuild what a single run builds.
    let config = Config::from_toml_str(&first.config_text, "config.toml")?;
    config.validate()?;
    let candidates = tractor_sweep::space::enumerate_with(&config.space, &config.hybrid);
    if candidates.len() != n {
        bail!(
            "config.toml's design space has {} candidates, the manifests say {n}",
            candidates.len()
        );
    }
    let mut metrics: Vec<Vec<Option<tractor_sweep::model::metrics::LaneMetrics>>> =
        vec![vec![None; cycle_names.len()]; n];
    for s in &shards {
        for r in &s.rows {
            let yi = cycle_names
                .iter()
                .position(|c| *c == r.cycle)
                .expect("checked");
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
    let cycles: Vec<CycleInfo> = first
        .manifest
        .inputs
        .cycles
        .iter()
        .map(|c| CycleInfo {
            name: c.name.clone(),
            width_m: c.width_m,
            time_share: c.time_share,
        })
        .collect();
    let table = tractor_sweep::report::build_table_with(
        results,
        &cycles,
        &config.sim,
        &config.objectives.list(),
    )?;

    let set = OutSet::open(&a.out, 200_000 + n as u64 * 4000, a.force)
        .context("checking the output folder")?;
    for note in &set.notices {
        eprintln!("{note}");
    }
    let staging = set.staging()?;
    tractor_sweep::report::write_outputs_with(&table, &staging, Some(&config.to_toml_string()))
        .with_context(|| format!("writing results to {}", a.out.display()))?;
    let mut sorted: Vec<&ShardDir> = shards.iter().collect();
    sorted.sort_by_key(|s| s.shard.index);
    let mut run = first.manifest.run.clone();
    run.host = tractor_sweep::manifest::host_name();
    run.started_utc = started;
    run.threads = rayon::current_num_threads();
    run.resumed_lanes = 0;
    let manifest = Manifest {
        kind: "merge".into(),
        program: tractor_sweep::manifest::Program::current(),
        inputs: first.manifest.inputs.clone(),
        run,
        shard: None,
        merged_shards: sorted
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
            .collect(),
        files: Vec::new(),
    };
    super::sweep::write_provenance(
        &staging,
        &config,
        manifest,
        &[
            "sweep.csv",
            "pareto.csv",
            "best.csv",
            "pareto.svg",
            "efficiency.svg",
            "report.html",
            "README.md",
        ],
    )?;
    set.commit()
        .with_context(|| format!("switching the merged results into {}", a.out.display()))?;
    println!(
        "{}",
        tractor_sweep::report::summary(&table, config.sim.battery_kwh)
    );
    if let Some(l) = tractor_sweep::report::near_threshold_line(&table, config.sim.dt_s) {
        println!("{l}");
    }
    println!(
        "merged {count} shards ({n} candidates × {} cycles); wrote {}/sweep.csv, pareto.csv, \
         best.csv, pareto.svg, README.md, manifest.toml, config.toml",
        cycle_names.len(),
        a.out.display()
    );
    Ok(())
}
