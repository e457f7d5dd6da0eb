use clap::Args;

#[derive(Args)]
pub struct CheckArgs {}

pub fn check(_a: CheckArgs) -> anyhow::Result<std::process::ExitCode> {
    anyhow::bail!("not built yet")
}
