//! What `from-can` prints about a log, and what it writes into the sidecar:
//! the template for a new one and the `[import]` table (how the cycle was
//! made), which replaces the table of an existing sidecar.

use super::{operation_key, Cycle, ImportOptions, Report, Role, TorqueMode};
use crate::cycle::gaps::GapAction;
use std::fmt::{self, Write as _};

/// A TOML string literal.
pub fn toml_str(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// A TOML array of strings, one per line.
pub fn toml_list(items: &[String]) -> String {
    if items.is_empty() {
        return "[]".into();
    }
    let lines: Vec<String> = items
        .iter()
        .map(|s| format!("  {},", toml_str(s)))
        .collect();
    format!("[\n{}\n]", lines.join("\n"))
}

/// The sidecar `<stem>.toml` written beside a decoded cycle: valid as it
/// stands (so the cycle can be checked and run), with every value the log
/// cannot tell marked for the user.
pub fn sidecar_template(stem: &str, log_name: &str) -> String {
    let op = operation_key(stem);
    format!(
        "# Sidecar template written by `tractor-sweep cycles from-can`: the log cannot tell\n\
         # these values. Set the ones marked SET before a sweep (cycles/README.md, \"The sidecar\").\n\
         operation = \"{op}\"  # SET: operation key (lower-case letters, digits, '_'), e.g. \"tillage\"\n\
         description = \"decoded from {log}\"  # free text\n\
         # width_m = 3.0  # SET: implement working width, m (omit for transport)\n\
         cone_index_kpa = 1000.0  # SET: soil cone index CI, kPa (placeholder)\n\
         time_share = 1.0  # SET: share of this operation's time in the mix, 0..1\n\
         # trailer_mass_kg = 10600.0  # SET for transport: towed trailer mass, kg (replaces the draft)\n\
         source = \"CAN log {log}\"  # SET: where the recording comes from (tractor, field, date)\n",
        log = log_name.replace(['"', '\\'], "_"),
    )
}

/// `text` with its `[import]` table (up to the next table header) replaced
/// by `table`, or `table` appended; everything else kept as it was.
pub fn set_import_table(text: &str, table: &str) -> String {
    let mut out = String::new();
    let mut skipping = false;
    for line in text.lines() {
        let t = line.trim_start();
        if t.starts_with('[') {
            skipping = t.starts_with("[import]");
        }
        if !skipping {
            out.push_str(line);
            out.push('\n');
        }
    }
    while out.ends_with("\n\n") {
        out.pop();
    }
    if !out.is_empty() {
        out.push('\n');
    }
    out.push_str(table);
    out
}

/// The `[import]` table of one cycle: the log, its window, the torque, the
/// senders, the gap rules and what they did. Informational: nothing reads it.
pub fn import_record(report: &Report, cycle: &Cycle, opts: &ImportOptions, log: &str) -> String {
    let torque = match opts.engine_torque {
        TorqueMode::Net => "net: SPN 513 − SPN 514 (EEC1 − EEC3), the brake torque",
        TorqueMode::Indicated => {
            "indicated: SPN 513 as sent (--engine-torque indicated), the engine's friction \
             included: engine power too high by it"
        }
    };
    let senders: Vec<String> = report
        .signals
        .iter()
        .filter(|r| r.role != Role::Unused)
        .map(|r| {
            let from = r.sender.clone().unwrap_or_else(|| "none".into());
            format!("{}: {} from {from}", r.column.name(), r.source)
        })
        .collect();
    let stale = match opts.stale_s {
        Some(s) => format!("{s} s (--stale)"),
        None => format!(
            "five message periods of each signal, at least {} s",
            super::STALE_MIN_S
        ),
    };
    let bridged: Vec<String> = cycle.bridged.iter().map(|g| g.describe()).collect();
    let cut: Vec<String> = report
        .gaps
        .iter()
        .filter(|g| g.action != GapAction::Bridged)
        .map(|g| g.describe())
        .collect();
    let mut s = String::from(
        "[import]  # how this cycle was made (written by the importer; nothing reads it)\n",
    );
    let _ = writeln!(s, "tool = {}", toml_str("tractor-sweep cycles from-can"));
    let _ = writeln!(s, "log = {}", toml_str(log));
    let _ = writeln!(
        s,
        "log_window_s = [{:.1}, {:.1}]  # seconds since the log's first frame",
        cycle.start_s, cycle.end_s
    );
    let _ = writeln!(s, "engine_torque = {}", toml_str(torque));
    let _ = writeln!(s, "senders = {}", toml_list(&senders));
    let _ = writeln!(s, "stale = {}", toml_str(&stale));
    let _ = writeln!(s, "gaps = {}", toml_str(opts.gaps.mode.name()));
    let _ = writeln!(s, "max_bridge_s = {:?}", opts.gaps.max_bridge_s);
    let _ = writeln!(s, "bridged = {}", toml_list(&bridged));
    let _ = writeln!(s, "cut_in_log = {}", toml_list(&cut));
    s
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.fmt_log(f)?;
        self.fmt_signals(f)?;
        self.fmt_clock(f)
    }
}

impl Report {
    fn fmt_log(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = &self.log_stats;
        writeln!(
            f,
            "{}: {} (times {}), {} lines, {} frames over {:.1} s",
            self.log.display(),
            self.format.name(),
            s.time_form,
            s.lines,
            s.frames,
            self.span_s
        )?;
        if s.malformed > 0 {
            let shown: Vec<String> = s
                .malformed_lines
                .iter()
                .take(10)
                .map(|l| l.to_string())
                .collect();
            let more = if s.malformed > 10 { ", …" } else { "" };
            writeln!(
                f,
                "  --lenient: {} malformed lines skipped (lines {}{more})",
                s.malformed,
                shown.join(", ")
            )?;
        }
        if s.out_of_order > 0 {
            writeln!(
                f,
                "  {} frames out of time order sorted into place (largest step back {:.3} s)",
                s.out_of_order,
                s.max_backward_us as f64 * 1e-6
            )?;
        }
        if s.channels.len() > 1 {
            writeln!(
                f,
                "  channels: {}; {} frames on other channels than --channel left out",
                s.channels.join(", "),
                self.other_channel_frames
            )?;
        }
        writeln!(
            f,
            "  transport protocol: {} messages reassembled, {} incomplete",
            self.tp.complete, self.tp.incomplete
        )
    }

    fn fmt_signals(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "  {:<20} {:<40} {:>9} {:>7} {:>7} {:>6} {:>6} {:>9} {:>7}",
            "column",
            "source",
            "sender",
            "frames",
            "rate_Hz",
            "n/a_%",
            "err_%",
            "max_gap_s",
            "stale_s"
        )?;
        for r in self.signals.iter().filter(|r| r.role != Role::Unused) {
            writeln!(
                f,
                "  {:<20} {:<40} {:>9} {:>7} {:>7.1} {:>6.1} {:>6.1} {:>9.2} {:>7}",
                r.column.name(),
                r.source,
                r.sender.as_deref().unwrap_or("-"),
                r.frames,
                r.rate_hz,
                100.0 * r.not_available_share(),
                100.0 * r.error_share(),
                r.max_gap_s,
                r.stale_s.map_or("-".into(), |s| format!("{s:.2}"))
            )?;
            if r.short > 0 {
                writeln!(f, "    {} messages too short for the field", r.short)?;
            }
            if !r.other_sources.is_empty() {
                let list: Vec<String> = r
                    .other_sources
                    .iter()
                    .map(|o| format!("{} ({} messages, {} valid)", o.name, o.frames, o.valid))
                    .collect();
                writeln!(
                    f,
                    "    PGN {} also from {} (not used)",
                    r.pgn,
                    list.join(", ")
                )?;
            }
        }
        Ok(())
    }

    fn fmt_clock(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = &self.log_stats;
        let shown: Vec<String> = self
            .ignored_pgns
            .iter()
            .take(8)
            .map(|(p, n)| format!("{p} ({n})"))
            .collect();
        let more = self.ignored_pgns.len().saturating_sub(8);
        writeln!(
            f,
            "  ignored: PGNs {}{}; 11-bit {}, remote {}, error {}, CAN FD {}, TxRq {}, other events {}",
            if shown.is_empty() { "none".into() } else { shown.join(", ") },
            if more > 0 { format!(" and {more} more") } else { String::new() },
            s.standard_frames,
            s.remote_frames,
            s.error_frames,
            s.fd_frames,
            s.tx_requests,
            s.other_events
        )?;
        writeln!(
            f,
            "  10 Hz clock from {:.3} s to {:.3} s since the first frame; engine torque {}",
            self.start_s,
            self.end_s,
            match self.engine_torque {
                TorqueMode::Net => "net (SPN 513 − SPN 514)",
                TorqueMode::Indicated => "indicated (SPN 513 as sent, --engine-torque indicated)",
            }
        )?;
        for g in &self.gaps {
            writeln!(f, "  gap: {}", g.describe())?;
        }
        if self.torque_below_range + self.torque_above_range > 0 {
            writeln!(
                f,
                "  engine_torque_pct: {} samples below 0 % and {} above the limit clamped",
                self.torque_below_range, self.torque_above_range
            )?;
        }
        if self.distance_wraps + self.distance_resets > 0 {
            writeln!(
                f,
                "  distance counter: {} wraps, {} resets",
                self.distance_wraps, self.distance_resets
            )?;
        }
        for n in &self.notes {
            writeln!(f, "  note: {n}")?;
        }
        Ok(())
    }
}
