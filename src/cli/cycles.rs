//! `tractor-sweep cycles info|synth|from-can`: inspect recordings (with the
//! same plausibility checks a run applies), reproduce the synthesized
//! reference cycles, decode CAN logs into cycles.

use anyhow::{bail, Context};
use clap::{Subcommand, ValueEnum};
use std::io::Write;
use std::path::{Path, PathBuf};
use tractor_sweep::cycle::can::j1939::Column;
use tractor_sweep::cycle::can::{self, encode, ImportOptions, TorqueMode};
use tractor_sweep::cycle::gaps::{GapMode, GapRules};
use tractor_sweep::cycle::preprocess::PreprocessParams;
use tractor_sweep::cycle::recording::{load_from_str, samples_to_csv, sidecar_path};
use tractor_sweep::cycle::reference::reference_recordings;
use tractor_sweep::cycle::stats::{cycle_stats, mix_stats, CycleStats};
use tractor_sweep::cycle::synth::{recording_files, synthesize, Operation, REFERENCE_SEED};
use tractor_sweep::cycle::{load, validate_time_shares, Recording};
use tractor_sweep::params::{SimParams, Tractor};

#[derive(Subcommand)]
pub enum CyclesCmd {
    /// Print statistics of cycle files (default: the embedded reference cycles).
    Info {
        /// Cycle CSV files, each with its `<stem>.toml` sidecar beside it, or
        /// folders of them.
        files: Vec<PathBuf>,
    },
    /// Write the five synthesized reference cycles (CSV + TOML sidecar each).
    Synth {
        /// Output folder.
        #[arg(long, default_value = "cycles")]
        out: PathBuf,
        /// Seed of the synthesizer; the committed files use the default.
        #[arg(long, default_value_t = REFERENCE_SEED)]
        seed: u64,
    },
    /// Decode CAN logs (candump -l or Vector ASC, J1939) into cycles: CSV and
    /// a sidecar template each, then check them as `cycles info` does.
    FromCan(FromCanArgs),
    /// List or import the public TUM Agricultural Load Cycles (Götz et al.,
    /// Data in Brief 60 (2025) 111494; doi 10.5281/zenodo.14619787; CC BY 4.0).
    FromTum(super::tum::FromTumArgs),
    /// Encode a 10 Hz cycle CSV as a synthetic J1939 CAN log (how
    /// cycles/examples/ was made).
    #[command(hide = true)]
    ToCan {
        csv: PathBuf,
        #[arg(long)]
        out: PathBuf,
        #[arg(long, value_enum, default_value_t = LogKind::Candump)]
        format: LogKind,
        /// Only the first S seconds of the cycle.
        #[arg(long, value_name = "S", value_parser = super::flags::seconds)]
        seconds: Option<f64>,
        /// The cycle back and forth for H hours (a long synthetic log).
        #[arg(long, value_name = "H", value_parser = super::flags::hours)]
        hours: Option<f64>,
        /// No EEC3: SPN 513 carries the net torque (the older example log's form).
        #[arg(long)]
        no_friction: bool,
    },
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TorqueArg {
    Net,
    Indicated,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum GapsArg {
    Split,
    Bridge,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LogKind {
    Candump,
    Asc,
}

/// The gap rules and limits, shared by `from-can` and `from-tum`.
#[derive(clap::Args)]
pub struct GapArgs {
    /// A gap longer than --max-bridge: split = end the cycle and start the
    /// next after it (NAME_01, NAME_02, …); bridge = refuse the recording.
    #[arg(long, value_enum, default_value_t = GapsArg::Split)]
    gaps: GapsArg,
    /// Gaps up to S seconds are bridged: the missing values interpolated.
    #[arg(long, value_name = "S", default_value_t = 2.0, value_parser = super::flags::bridge_s)]
    max_bridge: f64,
    /// Relax a plausibility limit for the check and in the sidecar's
    /// [limits]: KEY=VALUE, e.g. step_speed_kmh_max=200 (repeatable).
    #[arg(long = "limit", value_name = "KEY=VALUE")]
    limits: Vec<String>,
}

impl GapArgs {
    pub fn rules(&self) -> GapRules {
        GapRules {
            mode: match self.gaps {
                GapsArg::Split => GapMode::Split,
                GapsArg::Bridge => GapMode::Bridge,
            },
            max_bridge_s: self.max_bridge,
        }
    }

    pub fn limits(&self) -> anyhow::Result<std::collections::BTreeMap<String, f64>> {
        limit_flags(&self.limits)
    }
}

#[derive(clap::Args)]
pub struct FromCanArgs {
    /// CAN logs; each is one recording and gives its own cycle(s).
    #[arg(required = true)]
    logs: Vec<PathBuf>,
    /// Output folder for `<stem>.csv` and `<stem>.toml`.
    #[arg(long)]
    out: PathBuf,
    /// Decode signals by this DBC instead of the standard J1939 definitions
    /// (columns it does not name keep the standard ones).
    #[arg(long, value_name = "FILE")]
    dbc: Option<PathBuf>,
    /// With --dbc: COLUMN=SIGNAL or COLUMN=MESSAGE.SIGNAL, e.g.
    /// rear_draft_kn=RHS.Draft (repeatable).
    #[arg(long = "signal", value_name = "COLUMN=SIGNAL")]
    signals: Vec<String>,
    /// Start of the window, seconds since the log's first frame.
    #[arg(long, value_name = "S", value_parser = super::flags::seconds)]
    from: Option<f64>,
    /// End of the window, seconds since the log's first frame.
    #[arg(long, value_name = "S", value_parser = super::flags::seconds)]
    to: Option<f64>,
    /// One cycle per hitch-in-work pass, each with the headland after it.
    #[arg(long)]
    split_on_hitch: bool,
    /// Output stem (default: the log's file name without extensions);
    /// numbered `NAME_1`, `NAME_2`, … for several logs.
    #[arg(long)]
    name: Option<String>,
    /// Take PGN from this source address, not the one with the most valid
    /// values: PGN=SA, SA decimal or 0x-hex, e.g. 61444=0x00 (repeatable).
    #[arg(long = "source-address", value_name = "PGN=SA")]
    source_addresses: Vec<String>,
    /// Only frames on this channel: a candump interface (can0) or an ASC
    /// channel number (1).
    #[arg(long, value_name = "NAME")]
    channel: Option<String>,
    /// engine_torque_pct: net = SPN 513 − SPN 514 (brake torque, the cycle
    /// format's; needs EEC3), indicated = SPN 513 as sent (the friction included).
    #[arg(long, value_enum, default_value_t = TorqueArg::Net)]
    engine_torque: TorqueArg,
    /// A held value older than S seconds is missing (default: five message
    /// periods of each signal, at least 0.5 s).
    #[arg(long, value_name = "S", value_parser = super::flags::stale_s)]
    stale: Option<f64>,
    #[command(flatten)]
    gap_args: GapArgs,
    /// Skip and count malformed log lines instead of refusing the log.
    #[arg(long)]
    lenient: bool,
}

pub fn run(cmd: CyclesCmd) -> anyhow::Result<()> {
    match cmd {
        CyclesCmd::Info { files } => info(&files),
        CyclesCmd::Synth { out, seed } => synth(&out, seed),
        CyclesCmd::FromCan(args) => from_can(args),
        CyclesCmd::FromTum(args) => super::tum::from_tum(args),
        CyclesCmd::ToCan {
            csv,
            out,
            format,
            seconds,
            hours,
            no_friction,
        } => to_can(&csv, &out, format, (seconds, hours), no_friction),
    }
}

fn info(files: &[PathBuf]) -> anyhow::Result<()> {
    let recordings: Vec<Recording> = if files.is_empty() {
        reference_recordings().context("embedded reference cycles")?
    } else {
        super::settings::cycle_files(files)
            .iter()
            .map(|f| load(f).with_context(|| format!("reading cycle {}", f.display())))
            .collect::<anyhow::Result<_>>()?
    };
    print_stats(&recordings)
}

/// The `cycles info` table of `recordings` and their mix.
pub fn print_stats(recordings: &[Recording]) -> anyhow::Result<()> {
    let (tractor, sim, pp) = (
        Tractor::default(),
        SimParams::default(),
        PreprocessParams::default(),
    );
    let stats: Vec<CycleStats> = recordings
        .iter()
        .map(|r| cycle_stats(r, &tractor, &sim, &pp))
        .collect::<Result<_, _>>()?;
    validate_time_shares(
        recordings
            .iter()
            .map(|r| (r.meta.operation.as_str(), r.meta.time_share)),
    )?;
    let mut out = std::io::stdout().lock();
    write_stats_table(&mut out, &stats)?;
    write_mix(&mut out, &stats, recordings)
}

/// One row per cycle.
fn write_stats_table(out: &mut impl Write, stats: &[CycleStats]) -> anyhow::Result<()> {
    writeln!(
        out,
        "{:<12} {:>9} {:>9} {:>7} {:>7} {:>10} {:>9} {:>8} {:>8} {:>8} {:>9} {:>7} {:>7} {:>6}",
        "cycle",
        "time_s",
        "dist_m",
        "km/h",
        "work_%",
        "draft_kn",
        "max_kn",
        "pto_kwh",
        "pto_kw",
        "eng_kw",
        "alt_rng_m",
        "width_m",
        "ci_kpa",
        "share"
    )?;
    for c in stats {
        let mark = if c.draft_in_work { ' ' } else { '*' };
        writeln!(
            out,
            "{:<12} {:>9.1} {:>9.1} {:>7.2} {:>7.1} {:>9.2}{mark} {:>9.2} {:>8.3} {:>8.2} {:>8.1} {:>9.2} {:>7} {:>7.0} {:>6.3}",
            c.operation,
            c.duration_s,
            c.distance_m,
            c.mean_speed_kmh,
            100.0 * c.in_work_share,
            c.draft_mean_kn,
            c.draft_max_kn,
            c.pto_energy_kwh,
            c.pto_in_work_kw,
            c.engine_mean_kw,
            c.altitude_max_m - c.altitude_min_m,
            c.width_m.map_or("-".to_string(), |w| format!("{w:.1}")),
            c.cone_index_kpa,
            c.time_share,
        )?;
    }
    Ok(())
}

/// The time-share-weighted mix, and any relaxed limits.
fn write_mix(
    out: &mut impl Write,
    stats: &[CycleStats],
    recordings: &[Recording],
) -> anyhow::Result<()> {
    let mix = mix_stats(stats);
    writeln!(
        out,
        "\ndraft and pto_kw are in-work means; * = no in-work time, whole-cycle mean (trailer draft)"
    )?;
    writeln!(
        out,
        "reference mix (weighted by time share, shares sum to {:.3}): mean speed {:.2} km/h, \
         in work {:.1} %, engine {:.1} kW, PTO {:.2} kW",
        mix.share_sum,
        mix.mean_speed_kmh,
        100.0 * mix.in_work_share,
        mix.engine_mean_kw,
        mix.pto_mean_kw
    )?;
    for c in stats {
        writeln!(
            out,
            "  {:<12} share {:>5.1} %",
            c.operation,
            100.0 * c.time_share / mix.share_sum
        )?;
    }
    for r in recordings {
        let relaxed = r.relaxed_limits();
        if !relaxed.is_empty() {
            writeln!(
                out,
                "{}: limits relaxed in the sidecar: {}",
                r.meta.operation,
                relaxed.join("; ")
            )?;
        }
    }
    Ok(())
}

fn synth(out: &std::path::Path, seed: u64) -> anyhow::Result<()> {
    for op in Operation::ALL {
        let s = synthesize(op, seed);
        let (csv, toml) = recording_files(&s.recording);
        for (ext, text) in [("csv", &csv), ("toml", &toml)] {
            let path = out.join(format!("{}.{ext}", op.key()));
            tractor_sweep::io::write_atomic(&path, |w| w.write_all(text.as_bytes()))?;
            println!("wrote {}", path.display());
        }
    }
    Ok(())
}

/// `--source-address PGN=SA` flags.
fn source_addresses(flags: &[String]) -> anyhow::Result<Vec<(u32, u8)>> {
    let mut source_addresses: Vec<(u32, u8)> = Vec::new();
    for s in flags {
        let parse = |t: &str| match t.strip_prefix("0x").or_else(|| t.strip_prefix("0X")) {
            Some(h) => u32::from_str_radix(h, 16).ok(),
            None => t.parse().ok(),
        };
        let (pgn, sa) = s
            .split_once('=')
            .and_then(|(p, a)| Some((parse(p.trim())?, parse(a.trim())?)))
            .with_context(|| format!("--source-address '{s}': expected PGN=SA, e.g. 61444=0x00"))?;
        if pgn > 0x3_FFFF || sa > 0xFD {
            bail!("--source-address '{s}': PGN must be < 262144 and SA <= 0xFD");
        }
        if source_addresses.iter().any(|(p, _)| *p == pgn) {
            bail!("--source-address: PGN {pgn} given twice");
        }
        source_addresses.push((pgn, sa as u8));
    }
    Ok(source_addresses)
}

/// `--limit KEY=VALUE` flags (checked against the limits table by the import).
fn limit_flags(flags: &[String]) -> anyhow::Result<std::collections::BTreeMap<String, f64>> {
    let mut limits = std::collections::BTreeMap::new();
    for s in flags {
        let (k, v) = s
            .split_once('=')
            .and_then(|(k, v)| Some((k.trim(), v.trim().parse::<f64>().ok()?)))
            .with_context(|| {
                format!("--limit '{s}': expected KEY=VALUE, e.g. step_speed_kmh_max=200")
            })?;
        limits.insert(k.to_string(), v);
    }
    Ok(limits)
}

/// Raw flags → import options, refusing what cannot be right.
fn import_options(a: &FromCanArgs) -> anyhow::Result<ImportOptions> {
    if let Some(from) = a.from {
        if !(from.is_finite() && from >= 0.0) {
            bail!("--from {from}: must be a time >= 0 s since the log's first frame");
        }
    }
    if let Some(to) = a.to {
        if !(to.is_finite() && to > a.from.unwrap_or(0.0)) {
            bail!("--to {to}: must be a time after --from");
        }
    }
    if let Some(name) = &a.name {
        if name.is_empty() || name.contains(['/', '\\']) || name.starts_with('.') {
            bail!("--name '{name}': must be a plain file stem");
        }
    }
    let source_addresses = source_addresses(&a.source_addresses)?;
    let mut overrides = Vec::new();
    for s in &a.signals {
        let (col, name) = s
            .split_once('=')
            .with_context(|| format!("--signal '{s}': expected COLUMN=SIGNAL"))?;
        let column = Column::from_name(col.trim()).with_context(|| {
            let names: Vec<&str> = Column::ALL.iter().map(|c| c.name()).collect();
            format!(
                "--signal '{s}': no column '{col}'; columns: {}",
                names.join(", ")
            )
        })?;
        overrides.push((column, name.trim().to_string()));
    }
    let dbc = match &a.dbc {
        Some(path) => {
            let bytes =
                std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
            let map = can::dbc::load(path, &String::from_utf8_lossy(&bytes), &overrides)?;
            println!(
                "{}: {} columns from the DBC:",
                path.display(),
                map.signals.len()
            );
            for s in map.signals.values() {
                let assumed = if s.unit_assumed {
                    " (no unit in the DBC: taken as the column's)"
                } else {
                    ""
                };
                println!("  {:<20} {}{assumed}", s.column.name(), s.describe());
            }
            for n in &map.notes {
                println!("  note: {n}");
            }
            Some(map)
        }
        None if !overrides.is_empty() => bail!("--signal needs --dbc"),
        None => None,
    };
    let limits = a.gap_args.limits()?;
    Ok(ImportOptions {
        from_s: a.from,
        to_s: a.to,
        split_on_hitch: a.split_on_hitch,
        lenient: a.lenient,
        source_addresses,
        channel: a.channel.clone(),
        dbc,
        engine_torque: match a.engine_torque {
            TorqueArg::Net => TorqueMode::Net,
            TorqueArg::Indicated => TorqueMode::Indicated,
        },
        stale_s: a.stale,
        gaps: a.gap_args.rules(),
        limits,
    })
}

/// "field_12.candump.log" → "field_12".
fn log_stem(path: &Path) -> String {
    let name = path.file_name().unwrap_or_default().to_string_lossy();
    name.split('.').next().unwrap_or("").to_string()
}

fn from_can(a: FromCanArgs) -> anyhow::Result<()> {
    let opts = import_options(&a)?;
    let stems: Vec<String> = a
        .logs
        .iter()
        .enumerate()
        .map(|(i, log)| match (&a.name, a.logs.len()) {
            (Some(n), 1) => n.clone(),
            (Some(n), _) => format!("{n}_{}", i + 1),
            (None, _) => log_stem(log),
        })
        .collect();
    for (i, s) in stems.iter().enumerate() {
        if s.is_empty() {
            bail!(
                "{}: no file stem to name the cycle; give --name",
                a.logs[i].display()
            );
        }
        if stems[..i].contains(s) {
            bail!("two logs would both write {s}.csv: give --name");
        }
    }
    // Everything is decoded and checked before anything is written.
    let mut files: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    let mut recordings = Vec::new();
    for (log, stem) in a.logs.iter().zip(&stems) {
        let imp = can::import_file(log, stem, &opts)
            .with_context(|| format!("decoding {} (nothing written)", log.display()))?;
        print!("{}", imp.report);
        let log_name = log.file_name().unwrap_or_default().to_string_lossy();
        for c in &imp.cycles {
            let csv_path = a.out.join(format!("{}.csv", c.name));
            let csv = samples_to_csv(&c.samples);
            let toml_path = sidecar_path(&csv_path);
            let record = can::import_record(&imp.report, c, &opts, &log_name);
            let (toml, kept) = sidecar_text(&toml_path, &c.name, &log_name, &opts.limits, &record)?;
            let rec = load_from_str(&csv_path.to_string_lossy(), &csv, &toml)
                .with_context(|| format!("checking {} (nothing written)", csv_path.display()))?;
            let last = c.samples[c.samples.len() - 1];
            println!(
                "{} ({} samples, {:.1} s, {:.1} m, from {:.1} s of the log); {}",
                csv_path.display(),
                c.samples.len(),
                last.time_s,
                last.distance_m,
                c.start_s,
                if kept {
                    format!("{} kept, its [import] table updated", toml_path.display())
                } else {
                    format!(
                        "{} (template: set the fields marked SET)",
                        toml_path.display()
                    )
                }
            );
            recordings.push(rec);
            files.push((csv_path, csv.into_bytes()));
            files.push((toml_path, toml.into_bytes()));
        }
    }
    println!("\ncheck (as `cycles info`):");
    print_stats(&recordings)?;
    tractor_sweep::io::write_set_atomic(&files)?;
    println!("wrote {} files into {}", files.len(), a.out.display());
    Ok(())
}

/// The sidecar to write: the existing one with its `[import]` table
/// replaced (true), or a new template with `--limit`'s `[limits]`.
fn sidecar_text(
    path: &Path,
    stem: &str,
    log_name: &str,
    limits: &std::collections::BTreeMap<String, f64>,
    record: &str,
) -> anyhow::Result<(String, bool)> {
    if path.exists() {
        let old =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        return Ok((can::set_import_table(&old, record), true));
    }
    let mut t = can::sidecar_template(stem, log_name);
    if !limits.is_empty() {
        t.push_str("\n[limits]  # from --limit\n");
        for (k, v) in limits {
            t.push_str(&format!("{k} = {v:?}\n"));
        }
    }
    t.push('\n');
    t.push_str(record);
    Ok((t, false))
}

fn to_can(
    csv: &Path,
    out: &Path,
    kind: LogKind,
    (seconds, hours): (Option<f64>, Option<f64>),
    no_friction: bool,
) -> anyhow::Result<()> {
    let rec = load(csv).with_context(|| format!("reading cycle {}", csv.display()))?;
    let t0 = rec.samples[0].time_s;
    let mut samples: Vec<_> = rec
        .samples
        .iter()
        .filter(|s| seconds.is_none_or(|m| s.time_s - t0 <= m + 1e-9))
        .copied()
        .collect();
    if let Some(h) = hours {
        samples = encode::repeat(&samples, h);
    }
    let o = encode::EncodeOptions {
        friction: (!no_friction).then_some(encode::EXAMPLE_FRICTION),
        ..Default::default()
    };
    if let Some((k, column, v)) = encode::misfit(&samples, o.friction) {
        bail!(
            "{}: row {}: {} = {v} does not fit its J1939 field",
            csv.display(),
            k + 1,
            column.name()
        );
    }
    let frames = encode::encode(&samples, &o);
    let text = match kind {
        LogKind::Candump => encode::to_candump(&frames, "can0"),
        LogKind::Asc => encode::to_asc(&frames, false),
    };
    tractor_sweep::io::write_atomic(out, |w| w.write_all(text.as_bytes()))?;
    println!("wrote {} ({} frames)", out.display(), frames.len());
    Ok(())
}
