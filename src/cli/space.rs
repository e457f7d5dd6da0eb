use clap::Args;

#[derive(Args)]
pub struct SpaceArgs {}

pub fn space(_a: SpaceArgs) -> anyhow::Result<()> {
    anyhow::bail!("not built yet")
}
