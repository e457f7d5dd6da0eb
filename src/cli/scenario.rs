//! `tractor-sweep scenario 4wid`: the 4WID paper's constant-draft test on its
//! design, with and without slip control, beside the paper's tractive
//! efficiencies (src/scenario.rs).

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use std::path::PathBuf;
use tractor_sweep::maps::Library;
use tractor_sweep::scenario;

#[derive(Clone, Copy, ValueEnum)]
pub enum ScenarioName {
    /// The 4WID paper's test (Baek et al.): soft/hard soil × low/high load × 7/5 km/h.
    #[value(name = "4wid")]
    FourWid,
    /// The hybrid paper's four designs over a stand-in for DLG PowerMix Z2P ploughing.
    Hybrid,
}

#[derive(Args)]
pub struct ScenarioArgs {
    pub name: ScenarioName,
    /// Write the scenario's cycle files (CSV + sidecar) to DIR instead of running
    /// (the committed ones in cycles/4wid/ are made this way).
    #[arg(long, value_name = "DIR")]
    pub write_cycles: Option<PathBuf>,
    /// Also write the table to FILE (Markdown).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

pub fn scenario(a: ScenarioArgs) -> Result<()> {
    if let ScenarioName::Hybrid = a.name {
        return hybrid(a);
    }
    let cfg = scenario::config()?;
    let lib = Library::embedded()?;
    if let Some(dir) = a.write_cycles {
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        for (name, csv, toml) in scenario::cycle_files(&cfg, &lib)? {
            tractor_sweep::io::write_atomic(&dir.join(format!("{name}.csv")), |w| {
                w.write_all(csv.as_bytes())
            })?;
            tractor_sweep::io::write_atomic(&dir.join(format!("{name}.toml")), |w| {
                w.write_all(toml.as_bytes())
            })?;
        }
        eprintln!(
            "wrote {} cycles to {}",
            scenario::cases().len(),
            dir.display()
        );
        return Ok(());
    }
    eprintln!(
        "4WID paper's design (4 × 25 kW induction motors) over {} constant-draft runs of {} m",
        scenario::cases().len(),
        scenario::RUN_M
    );
    let results = scenario::run(&cfg, &lib)?;
    let table = format!(
        "{}\n{}",
        scenario::table(&results),
        scenario::motion_resistance_notes(&results, &cfg)
    );
    println!("{table}");
    if let Some(p) = a.out {
        tractor_sweep::io::write_atomic(&p, |w| w.write_all(table.as_bytes()))?;
    }
    Ok(())
}

/// `scenario hybrid`: the four hybrid designs beside the paper's Table 2.
fn hybrid(a: ScenarioArgs) -> Result<()> {
    use tractor_sweep::hybrid_scenario as hs;
    let cfg = hs::config()?;
    let lib = Library::embedded()?;
    if let Some(dir) = a.write_cycles {
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let (csv, toml) = hs::cycle_files(&cfg)?;
        for (ext, text) in [("csv", csv), ("toml", toml)] {
            tractor_sweep::io::write_atomic(&dir.join(format!("{}.{ext}", hs::CYCLE_NAME)), |w| {
                w.write_all(text.as_bytes())
            })?;
        }
        eprintln!("wrote {} to {}", hs::CYCLE_NAME, dir.display());
        return Ok(());
    }
    eprintln!(
        "hybrid paper's designs (engine {} kW, generator {} kW, motor {} kW, battery {} kWh) over the Z2P stand-in ({} s, {} laps)",
        cfg.hybrid.engine.power_kw,
        cfg.hybrid.generator.power_kw,
        cfg.hybrid.motor_kw,
        cfg.hybrid.battery.pack_energy_kwh,
        hs::DURATION_S,
        hs::LAPS
    );
    let results = hs::run(&cfg, &lib)?;
    let table = format!(
        "{}\n\n{}",
        hs::motor_rating(&cfg, &lib),
        hs::table(&results)
    );
    println!("{table}");
    if let Some(p) = a.out {
        tractor_sweep::io::write_atomic(&p, |w| w.write_all(table.as_bytes()))?;
    }
    Ok(())
}
