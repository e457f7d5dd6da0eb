//! `paper`: the method paper's published figures against this model
//! (`tractor_sweep::paper`), printed and optionally written to a file.

use super::settings::{set_threads, InputArgs};
use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct PaperArgs {
    #[command(flatten)]
    pub inputs: InputArgs,
    /// Also write the table here (the committed copy is docs/paper-comparison.md).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

pub fn paper(a: PaperArgs) -> Result<()> {
    set_threads(a.threads)?;
    let inputs = a.inputs.load()?;
    let md = tractor_sweep::paper::compare(&inputs).to_markdown();
    print!("{md}");
    if let Some(p) = &a.out {
        tractor_sweep::io::write_atomic(p, |w| w.write_all(md.as_bytes()))
            .with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}
