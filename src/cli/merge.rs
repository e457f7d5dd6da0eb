//! `merge`: the shard folders of one sweep into the outputs a single run
//! writes (the checks and the writing are `study::merge`).

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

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

pub fn merge(a: MergeArgs) -> Result<()> {
    let progress = super::progress::Bar::default();
    let m = tractor_sweep::study::merge::merge(&a.shards, &a.out, a.force, &progress)?;
    let sim = &m.config.sim;
    println!(
        "{}",
        tractor_sweep::report::summary(&m.table, sim.battery_kwh)
    );
    if let Some(l) = tractor_sweep::report::near_threshold_line(&m.table, sim.dt_s) {
        println!("{l}");
    }
    println!(
        "merged {} shards ({} candidates × {} cycles); wrote {}/sweep.csv, pareto.csv, \
         best.csv, pareto.svg, README.md, manifest.toml, config.toml",
        m.shards,
        m.candidates,
        m.cycles,
        a.out.display()
    );
    Ok(())
}
