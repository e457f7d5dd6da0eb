//! Thin CLI: parse flags, call the library, print errors with their cause chain.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod cli;

#[derive(Parser)]
#[command(
    name = "tractor-sweep",
    version,
    about = "Sweep electric tractor drivetrains over real-world load cycles"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Load cycles: inspect recordings, synthesize the reference operations,
    /// decode CAN logs.
    #[command(subcommand)]
    Cycles(cli::cycles::CyclesCmd),
    /// Efficiency maps: generate, inspect and validate, plot.
    #[command(subcommand)]
    Maps(cli::maps::MapsCmd),
    /// Print the design space: candidate counts per topology and gear count.
    Space(cli::space::SpaceArgs),
    /// Run every candidate over every cycle and write the result tables.
    Sweep(cli::sweep::SweepArgs),
    /// Combine the shard folders of one sweep (`sweep --shard K/N`) into the
    /// outputs a single run writes, after checking they agree and cover
    /// every candidate exactly once.
    Merge(cli::merge::MergeArgs),
    /// Simulate one candidate on one cycle and write its time series.
    Simulate(cli::simulate::SimulateArgs),
    /// Lane-steps per second of each backend on a fixed workload.
    Bench(cli::bench::BenchArgs),
    /// Run a sample of lanes on GPU and CPU and compare them.
    Check(cli::check::CheckArgs),
    /// The method paper's published figures against this model (docs/paper-comparison.md).
    Paper(cli::paper::PaperArgs),
    /// Measure time-step convergence on a sample of lanes (how the default dt is chosen).
    Converge(cli::converge::ConvergeArgs),
    /// Search the design space with the method paper's particle swarm, and
    /// with `--compare-seeds N` rank its results against the exhaustive sweep.
    Optimize(cli::optimize::OptimizeArgs),
    /// Run a published test as a scenario and compare with the paper (`scenario 4wid`).
    Scenario(cli::scenario::ScenarioArgs),
}

fn main() -> ExitCode {
    // Mesa's software adapters complain on every probe without a runtime dir.
    // Set before any thread exists.
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        std::env::set_var("XDG_RUNTIME_DIR", std::env::temp_dir());
    }
    let code = match run(Cli::parse()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    };
    // For the memory tests: this process's own peak (a child's rusage
    // includes the parent's memory before exec).
    if std::env::var_os("TRACTOR_SWEEP_PEAK_RSS").is_some() {
        if let Some(kb) = tractor_sweep::io::peak_rss_kb() {
            eprintln!("peak RSS: {kb} kB");
        }
    }
    code
}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Cycles(c) => cli::cycles::run(c)?,
        Command::Maps(c) => cli::maps::run(c)?,
        Command::Space(a) => cli::space::space(a)?,
        Command::Sweep(a) => cli::sweep::sweep(a)?,
        Command::Merge(a) => cli::merge::merge(a)?,
        Command::Simulate(a) => cli::simulate::simulate(a)?,
        Command::Bench(a) => cli::bench::bench(a)?,
        Command::Check(a) => return cli::check::check(a),
        Command::Converge(a) => cli::converge::converge(a)?,
        Command::Scenario(a) => cli::scenario::scenario(a)?,
        Command::Paper(a) => cli::paper::paper(a)?,
        Command::Optimize(a) => cli::optimize::optimize(a)?,
    }
    Ok(ExitCode::SUCCESS)
}
