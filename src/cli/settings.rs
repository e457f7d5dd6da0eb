//! Flags into settings, once: the input flags every subcommand shares
//! ([`InputArgs`] → `sweep::Sources`, which also carries the overrides of
//! the config's `[gpu]`), and a sweep's flags into the library's
//! `study::RunSettings` (shard, output folder, resume). The library checks
//! the settings; the few rules that are about the command line itself
//! (`{k}`/`{n}` in `--out`, the thread pool) are here.

use super::sweep::SweepArgs;
use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use std::path::{Path, PathBuf};
use tractor_sweep::params::TireModelKind;
use tractor_sweep::shard::Shard;
use tractor_sweep::study::{OutputSettings, RunSettings};
use tractor_sweep::sweep::{Inputs, Sources};

/// Where the inputs come from (embedded defaults when absent).
#[derive(Args, Clone, Default)]
pub struct InputArgs {
    /// TOML config (tractor, sim, space, preprocess); default: the embedded one.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Cycle CSV files (each with its .toml sidecar), or folders of them
    /// (every .csv inside); default: the five reference operations.
    #[arg(long, num_args = 1..)]
    pub cycles: Vec<PathBuf>,
    /// Folder of efficiency maps; default: the embedded maps.
    #[arg(long)]
    pub maps: Option<PathBuf>,
    /// Time step in s, overriding the config's `sim.dt_s` (0.001 is the method
    /// paper's step; the default was chosen by `converge`).
    #[arg(long, value_parser = super::flags::dt_s)]
    pub dt: Option<f64>,
    /// Tire model on every cycle, overriding `[sim.tire]` (its per-cycle entries too).
    #[arg(long, value_enum)]
    pub tire_model: Option<TireModelArg>,
    /// Slip-target traction control on (`[sim.slip_control]`, off by default).
    #[arg(long)]
    pub slip_control: bool,
}

/// `--cycles`: a folder stands for the .csv files in it, in name order (a
/// folder that cannot be read, or has none, is kept for the loader to refuse).
pub fn cycle_files(given: &[PathBuf]) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for p in given {
        let mut inside: Vec<PathBuf> = match std::fs::read_dir(p) {
            Ok(dir) => dir
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.extension().is_some_and(|x| x == "csv"))
                .collect(),
            Err(_) => Vec::new(),
        };
        inside.sort();
        if inside.is_empty() {
            out.push(p.clone());
        } else {
            out.extend(inside);
        }
    }
    out
}

/// `[sim.tire] model` on the command line, named as in the config.
#[derive(Clone, Copy, ValueEnum)]
#[value(rename_all = "snake_case")]
pub enum TireModelArg {
    Brixius,
    MagicFormula,
    Lugre,
}

impl InputArgs {
    pub fn sources(&self) -> Sources {
        Sources {
            config: self.config.clone(),
            cycles: cycle_files(&self.cycles),
            maps: self.maps.clone(),
            dt_s: self.dt,
            tire_model: self.tire_model.map(|t| match t {
                TireModelArg::Brixius => TireModelKind::Brixius,
                TireModelArg::MagicFormula => TireModelKind::MagicFormula,
                TireModelArg::Lugre => TireModelKind::Lugre,
            }),
            slip_control: self.slip_control,
            ..Sources::default()
        }
    }
    pub fn load(&self) -> Result<Inputs> {
        Ok(Inputs::load(&self.sources())?)
    }
}

/// The shard the flags ask for (the whole space without shard flags).
fn resolve_shard(a: &SweepArgs) -> Result<Option<Shard>> {
    if let Some(s) = &a.shard {
        return Ok(Some(Shard::parse(s)?));
    }
    if a.shard_from_env {
        let (shard, from) = Shard::from_env(&|k| std::env::var(k).ok(), a.shard_count)?;
        eprintln!("{from}");
        return Ok(Some(shard));
    }
    Ok(None)
}

/// `--out` with `{k}` and `{n}` replaced by the shard's index and count, so
/// one command line serves every task of a scheduler array.
fn shard_out(out: &Path, shard: Option<Shard>) -> Result<PathBuf> {
    let text = out.to_string_lossy();
    if !text.contains("{k}") && !text.contains("{n}") {
        return Ok(out.to_path_buf());
    }
    let Some(s) = shard else {
        bail!(
            "--out: value '{text}': {{k}} and {{n}} stand for the shard index and count; \
             give --shard or --shard-from-env"
        );
    };
    if out.to_str().is_none() {
        // the lossy text would name another folder than the one given
        bail!("--out: value '{text}': a name that is not UTF-8 cannot hold {{k}} and {{n}}");
    }
    Ok(PathBuf::from(
        text.replace("{k}", &s.index.to_string())
            .replace("{n}", &s.count.to_string()),
    ))
}

/// A sweep's flags as the library's settings.
pub fn sweep(a: &SweepArgs) -> Result<RunSettings> {
    let shard = resolve_shard(a)?;
    Ok(RunSettings {
        backend: a.backend,
        adapter: a.adapter.clone(),
        shard,
        chunk_candidates: a.checkpoint_every,
        allow_large: a.allow_large,
        out: Some(OutputSettings {
            dir: shard_out(&a.out, shard)?,
            resume: a.resume,
            force: a.force,
        }),
    })
}

pub fn set_threads(threads: Option<usize>) -> Result<()> {
    if let Some(n) = threads {
        if n == 0 {
            bail!("--threads: value '0': must be at least 1");
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("setting the thread count")?;
    }
    Ok(())
}
