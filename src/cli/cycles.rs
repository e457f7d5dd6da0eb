use clap::Subcommand;

#[derive(Subcommand)]
pub enum CyclesCmd {
    /// Print statistics of cycle files (default: the reference cycles).
    Info { files: Vec<std::path::PathBuf> },
}

pub fn run(_cmd: CyclesCmd) -> anyhow::Result<()> {
    anyhow::bail!("cycles: not built yet")
}
