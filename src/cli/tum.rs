//! `tractor-sweep cycles from-tum`: list and import the public TUM
//! Agricultural Load Cycles (`tractor_sweep::cycle::tum`).

use super::cycles::{print_stats, GapArgs};
use anyhow::{bail, Context};
use std::path::PathBuf;
use tractor_sweep::cycle::recording::{load_from_str, samples_to_csv};
use tractor_sweep::cycle::tum::{self, Dataset, Entry, TumOptions};

#[derive(clap::Args)]
pub struct FromTumArgs {
    /// A tractor's zip from the dataset (`Fendt 314.zip`, read in place) or
    /// a folder unpacked from one.
    path: PathBuf,
    /// Print what is inside (tractor, work type, field, duration, distance,
    /// mean speed in work, implement and width) and write nothing.
    #[arg(long)]
    list: bool,
    /// With --list: every working stretch of each file (start, length, speed).
    #[arg(long)]
    passes: bool,
    /// Only this tractor (as the folder names it, e.g. "Fendt 314"; case and
    /// spaces ignored).
    #[arg(long)]
    tractor: Option<String>,
    /// Only these work types (the folder name, e.g. "Disc Harrow", or the
    /// operation it maps to, e.g. tillage); repeatable.
    #[arg(long = "work-type", value_name = "TYPE")]
    work_types: Vec<String>,
    /// Only these fields (Field_3 or 3); repeatable.
    #[arg(long = "field", value_name = "FIELD")]
    fields: Vec<String>,
    /// Output folder for the cycles.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Engine reference torque SPN 544 for the cycles, N·m: the dataset has
    /// none (the engine's maximum torque from its data sheet).
    #[arg(long, value_name = "NM", value_parser = super::flags::ref_torque_nm)]
    engine_ref_torque: Option<f64>,
    /// Nominal friction subtracted from the recorded (indicated) torque, % of
    /// the reference torque, for the net torque the cycle format holds; 0
    /// keeps the indicated torque (recorded so in the sidecar). Required.
    #[arg(long, value_name = "PCT", value_parser = super::flags::friction_pct)]
    friction_pct: Option<f64>,
    /// Start of a window in the file's Time_(s) (one file selected).
    #[arg(long, value_name = "S", value_parser = super::flags::seconds)]
    from: Option<f64>,
    /// End of the window in the file's Time_(s).
    #[arg(long, value_name = "S", value_parser = super::flags::seconds)]
    to: Option<f64>,
    /// One cycle per hitch-in-work pass.
    #[arg(long)]
    split_on_hitch: bool,
    #[command(flatten)]
    gap_args: GapArgs,
}

fn squash(s: &str) -> String {
    s.chars()
        .filter(|c| c.is_alphanumeric())
        .flat_map(char::to_lowercase)
        .collect()
}

/// The entries the selection flags pick (field files; full logs only listed).
fn selected<'a>(a: &FromTumArgs, ds: &'a Dataset) -> Vec<&'a Entry> {
    let field_ok = |f: &str| {
        a.fields.is_empty()
            || a.fields.iter().any(|want| {
                let w = squash(want);
                squash(f) == w || squash(f) == format!("field{w}")
            })
    };
    ds.entries
        .iter()
        .filter(|e| {
            a.tractor
                .as_ref()
                .is_none_or(|t| squash(&e.tractor) == squash(t))
        })
        .filter(|e| {
            let wt = e.work_type.as_deref().unwrap_or("");
            a.work_types.is_empty()
                || a.work_types
                    .iter()
                    .any(|w| squash(w) == squash(wt) || squash(w) == squash(&tum::operation_of(wt)))
        })
        .filter(|e| e.field.as_deref().is_some_and(field_ok) || (a.list && e.field.is_none()))
        .collect()
}

pub fn from_tum(a: FromTumArgs) -> anyhow::Result<()> {
    let ds = Dataset::open(&a.path)?;
    if ds.pickles > 0 {
        println!(
            "{}: {} .pkl files left alone (never unpickled: a pickle can run code)",
            a.path.display(),
            ds.pickles
        );
    }
    let picked = selected(&a, &ds);
    if picked.is_empty() {
        let all: Vec<&str> = ds.entries.iter().map(|e| e.name.as_str()).collect();
        bail!(
            "{}: no file matches --tractor/--work-type/--field; the dataset has: {}",
            a.path.display(),
            all.join(", ")
        );
    }
    if a.list {
        return list(&ds, &picked, a.passes);
    }
    import(&a, &ds, &picked)
}

fn list(ds: &Dataset, picked: &[&Entry], passes: bool) -> anyhow::Result<()> {
    println!(
        "{:<12} {:<18} {:<10} {:>9} {:>9} {:>6} {:>8} {:>6} {:>8} {:<14} implement",
        "tractor",
        "work_type",
        "field",
        "time_s",
        "dist_m",
        "km/h",
        "work_kmh",
        "width",
        "frozen_s",
        "operation"
    );
    for e in picked {
        let s = tum::survey(ds, e)?;
        let wt = e.work_type.as_deref().unwrap_or("(full log)");
        let work_kmh = if s.work_s > 0.0 {
            3.6 * s.work_m / s.work_s
        } else {
            0.0
        };
        let secs = s.last_s - s.first_s;
        let kmh = if secs > 0.0 {
            3.6 * s.distance_m / secs
        } else {
            0.0
        };
        println!(
            "{:<12} {:<18} {:<10} {:>9.1} {:>9.1} {:>6.2} {:>8.2} {:>6} {:>8.1} {:<14} {}",
            e.tractor,
            wt,
            e.field.as_deref().unwrap_or("-"),
            secs,
            s.distance_m,
            kmh,
            work_kmh,
            s.width_m.map_or("-".into(), |w| format!("{w:.1}")),
            s.frozen_rows as f64 * 0.1,
            tum::operation_of(wt),
            s.header.implement
        );
        if passes {
            for p in &s.passes {
                println!(
                    "    pass from {:>9.1} s: {:>7.1} s, {:>8.1} m, {:>6.2} km/h",
                    p.start_s,
                    p.duration_s,
                    p.distance_m,
                    p.mean_kmh()
                );
            }
        }
    }
    Ok(())
}

fn options(a: &FromTumArgs) -> anyhow::Result<TumOptions> {
    let Some(t) = a.engine_ref_torque else {
        bail!(
            "--engine-ref-torque NM is needed: the dataset has no engine reference torque \
             (SPN 544); give the engine's maximum torque from the tractor's data sheet"
        );
    };
    let Some(friction_pct) = a.friction_pct else {
        bail!(
            "--friction-pct PCT is needed: the dataset's ActualEngPercentTorque_(%) is the \
             indicated torque (SPN 513, the engine's friction in it) and it has no friction \
             signal (SPN 514), while the cycle format holds the net torque; give the engine's \
             nominal friction in % of the reference torque (README, \"The public \
             recordings\"), or 0 to keep the indicated torque"
        );
    };
    Ok(TumOptions {
        engine_ref_torque_nm: t,
        friction_pct,
        from_s: a.from,
        to_s: a.to,
        split_on_hitch: a.split_on_hitch,
        gaps: a.gap_args.rules(),
        limits: a.gap_args.limits()?,
    })
}

fn import(a: &FromTumArgs, ds: &Dataset, picked: &[&Entry]) -> anyhow::Result<()> {
    let Some(out) = &a.out else {
        bail!("--out DIR is needed to import (or --list to see what is inside)");
    };
    let o = options(a)?;
    if (a.from.is_some() || a.to.is_some()) && picked.len() > 1 {
        bail!("--from/--to cut one file: select one with --work-type and --field");
    }
    let mut files: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    let mut recordings = Vec::new();
    for e in picked {
        let stem = tractor_sweep::cycle::can::operation_key(&format!(
            "{}_{}_{}",
            e.tractor,
            e.work_type.as_deref().unwrap_or(""),
            e.field.as_deref().unwrap_or("")
        ));
        let imp = tum::import(ds, e, &stem, &o)
            .with_context(|| format!("importing {} (nothing written)", ds.display(e).display()))?;
        println!("{}:", ds.display(e).display());
        for g in &imp.gaps {
            println!("  gap: {}", g.describe());
        }
        for n in &imp.notes {
            println!("  note: {n}");
        }
        for c in &imp.cycles {
            let csv_path = out.join(format!("{}.csv", c.name));
            let csv = samples_to_csv(&c.samples);
            let toml = tum::sidecar(ds, e, &imp, c, &o);
            let rec = load_from_str(&csv_path.to_string_lossy(), &csv, &toml)
                .with_context(|| format!("checking {} (nothing written)", csv_path.display()))?;
            let last = c.samples[c.samples.len() - 1];
            println!(
                "  {} ({} samples, {:.1} s, {:.1} m, from {:.1} s of the file; operation {})",
                csv_path.display(),
                c.samples.len(),
                last.time_s,
                last.distance_m,
                c.start_s,
                rec.meta.operation
            );
            recordings.push(rec);
            files.push((csv_path.clone(), csv.into_bytes()));
            files.push((csv_path.with_extension("toml"), toml.into_bytes()));
        }
    }
    println!("\ncheck (as `cycles info`):");
    print_stats(&recordings)?;
    tractor_sweep::io::write_set_atomic(&files)?;
    println!("wrote {} files into {}", files.len(), out.display());
    Ok(())
}
