use clap::Args;

#[derive(Args)]
pub struct SweepArgs {}
#[derive(Args)]
pub struct SimulateArgs {}
#[derive(Args)]
pub struct BenchArgs {}

pub fn sweep(_a: SweepArgs) -> anyhow::Result<()> {
    anyhow::bail!("not built yet")
}
pub fn simulate(_a: SimulateArgs) -> anyhow::Result<()> {
    anyhow::bail!("not built yet")
}
pub fn bench(_a: BenchArgs) -> anyhow::Result<()> {
    anyhow::bail!("not built yet")
}
