use clap::Subcommand;

#[derive(Subcommand)]
pub enum MapsCmd {
    /// Print each map's figures and its validation against the published maps.
    Info,
}

pub fn run(_cmd: MapsCmd) -> anyhow::Result<()> {
    anyhow::bail!("maps: not built yet")
}
