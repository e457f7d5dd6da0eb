//! The public TUM Agricultural Load Cycles (Götz, Kusuma, Dörfler,
//! Lienkamp, *Agricultural load cycles*, Data in Brief 60 (2025) 111494;
//! Zenodo, doi 10.5281/zenodo.14619787; CC BY 4.0) as cycles
//! (`tractor-sweep cycles from-tum`): one zip per tractor (`Fendt 314.zip`,
//! read in place) or its unpacked folder, holding a full log
//! `Fendt 314/Fendt 314.csv` and per-field files
//! `Fendt 314/<WorkType>/Field_N.csv`; `.pkl` files are never unpickled (a
//! pickle can run code). Each selected field file gives a cycle by the gap
//! rules of [`crate::cycle::gaps`], the same as `from-can`'s.

pub mod rows;

use self::rows::{read_rows, Col, Header, Row, Status};
use super::can::{toml_list, toml_str};
use super::gaps::GapAction;
use super::gaps::{cut_cycles, field_bit, Assembler, Cycle, Gap, GapRules, Missing, ALL_MISSING};
use super::limits::Limits;
use super::recording::Sample;
use super::synth::{OpKind, Operation};
use crate::error::{Error, Result};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The dataset, as the sidecars cite it.
pub const CITATION: &str = "TUM Agricultural Load Cycles: Götz, Kusuma, Dörfler, Lienkamp, \
     Agricultural load cycles, Data in Brief 60 (2025) 111494; Zenodo, doi 10.5281/zenodo.14619787; \
     licence CC BY 4.0";
pub const DOI: &str = "10.5281/zenodo.14619787";
pub const LICENCE: &str = "CC BY 4.0";

/// One CSV file in the dataset.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// Its path inside the zip or the folder.
    pub name: String,
    pub tractor: String,
    /// None for the tractor's full log.
    pub work_type: Option<String>,
    pub field: Option<String>,
}

/// Where the files are: a zip (read in place) or a folder.
#[derive(Debug, Clone)]
pub struct Dataset {
    pub path: PathBuf,
    zip: bool,
    pub entries: Vec<Entry>,
    /// `.pkl` files seen and left alone.
    pub pickles: usize,
}

fn classify(name: &str) -> Option<Entry> {
    let parts: Vec<&str> = name.split('/').filter(|p| !p.is_empty()).collect();
    let file = parts.last()?;
    let stem = file
        .strip_suffix(".csv")
        .or_else(|| file.strip_suffix(".CSV"))?;
    let n = parts.len();
    let entry = |tractor: &str, wt: Option<&str>, field: Option<&str>| Entry {
        name: name.to_string(),
        tractor: tractor.to_string(),
        work_type: wt.map(str::to_string),
        field: field.map(str::to_string),
    };
    if n >= 3 && stem.to_ascii_lowercase().starts_with("field") {
        return Some(entry(parts[n - 3], Some(parts[n - 2]), Some(stem)));
    }
    let tractor = if n >= 2 { parts[n - 2] } else { stem };
    Some(entry(tractor, None, None))
}

impl Dataset {
    /// Lists a zip or a folder.
    pub fn open(path: &Path) -> Result<Dataset> {
        let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
        let names: Vec<String> = if meta.is_dir() {
            let mut v = Vec::new();
            walk(path, path, &mut v)?;
            v
        } else {
            let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
            let z = zip::ZipArchive::new(f).map_err(|e| {
                Error::input(
                    path,
                    0,
                    "zip",
                    "",
                    format!("not a zip the reader opens: {e}"),
                )
            })?;
            z.file_names().map(str::to_string).collect()
        };
        let pickles = names.iter().filter(|n| n.ends_with(".pkl")).count();
        let mut entries: Vec<Entry> = names.iter().filter_map(|n| classify(n)).collect();
        entries.sort_by_key(|e| natural(&e.name));
        if entries.is_empty() {
            return Err(Error::input(
                path,
                0,
                "file",
                "",
                "no .csv file inside: expected `<Tractor>/<WorkType>/Field_N.csv` (the TUM \
                 dataset's zips, or a folder unpacked from one)",
            ));
        }
        Ok(Dataset {
            path: path.to_path_buf(),
            zip: !meta.is_dir(),
            entries,
            pickles,
        })
    }

    /// The name of an entry in messages: `archive.zip:inner/path.csv`.
    pub fn display(&self, e: &Entry) -> PathBuf {
        if self.zip {
            PathBuf::from(format!("{}:{}", self.path.display(), e.name))
        } else {
            self.path.join(&e.name)
        }
    }

    /// Streams the rows of `e` (see [`rows::read_rows`]).
    pub fn rows(&self, e: &Entry, f: impl FnMut(Row, bool) -> Result<()>) -> Result<Header> {
        let shown = self.display(e);
        if !self.zip {
            let file = std::fs::File::open(&shown).map_err(|x| Error::io(&shown, x))?;
            return read_rows(&shown, file, f);
        }
        let file = std::fs::File::open(&self.path).map_err(|x| Error::io(&self.path, x))?;
        let mut z = zip::ZipArchive::new(file)
            .map_err(|x| Error::input(&self.path, 0, "zip", "", x.to_string()))?;
        let inner = z
            .by_name(&e.name)
            .map_err(|x| Error::input(&shown, 0, "zip", "", x.to_string()))?;
        read_rows(&shown, inner, f)
    }
}

fn walk(root: &Path, dir: &Path, out: &mut Vec<String>) -> Result<()> {
    for e in std::fs::read_dir(dir).map_err(|x| Error::io(dir, x))? {
        let p = e.map_err(|x| Error::io(dir, x))?.path();
        if p.is_dir() {
            walk(root, &p, out)?;
        } else if let Ok(rel) = p.strip_prefix(root) {
            out.push(rel.to_string_lossy().replace('\\', "/"));
        }
    }
    Ok(())
}

/// "Field_10" after "Field_9".
fn natural(s: &str) -> Vec<(String, u64)> {
    let mut out = Vec::new();
    let mut text = String::new();
    let mut num = String::new();
    for c in s.chars() {
        if c.is_ascii_digit() {
            num.push(c);
        } else {
            if !num.is_empty() || !text.is_empty() {
                out.push((std::mem::take(&mut text), num.parse().unwrap_or(0)));
                num.clear();
            }
            text.push(c);
        }
    }
    out.push((text, num.parse().unwrap_or(0)));
    out
}

/// Which speed is the ground speed (the slip's reference).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GroundSpeed {
    /// `SpeedOverGround_(m/s)`, GNSS.
    Gnss,
    /// `GroundBasedMachineSpeed_(m/s)` (radar or the tractor's estimate).
    GroundBased,
    /// Neither has a value: the wheel speed, so no slip.
    Wheel,
}

impl GroundSpeed {
    pub fn describe(self) -> &'static str {
        match self {
            GroundSpeed::Gnss => "SpeedOverGround_(m/s) (GNSS)",
            GroundSpeed::GroundBased => "GroundBasedMachineSpeed_(m/s) (no GNSS speed in the file)",
            GroundSpeed::Wheel => {
                "the wheel speed: no GNSS or ground-based speed in the file, so no slip"
            }
        }
    }
    fn col(self) -> Col {
        match self {
            GroundSpeed::Gnss => Col::Gnss,
            GroundSpeed::GroundBased => Col::GroundBased,
            GroundSpeed::Wheel => Col::WheelMs,
        }
    }
}

/// A stretch with `Status_[-]` = working.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pass {
    pub start_s: f64,
    pub duration_s: f64,
    pub distance_m: f64,
}

impl Pass {
    pub fn mean_kmh(&self) -> f64 {
        if self.duration_s > 0.0 {
            3.6 * self.distance_m / self.duration_s
        } else {
            0.0
        }
    }
}

/// One file, read once: what `--list` prints and the import needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Survey {
    pub header: Header,
    pub rows: usize,
    pub first_s: f64,
    pub last_s: f64,
    pub ground: GroundSpeed,
    /// Integrated ground speed, m.
    pub distance_m: f64,
    pub work_s: f64,
    pub work_m: f64,
    pub width_m: Option<f64>,
    pub sentinels: usize,
    /// Rows in logger freezes.
    pub frozen_rows: usize,
    /// Mean |draft| while working, kN (None: no draft column or no work).
    pub work_draft_kn: Option<f64>,
    pub passes: Vec<Pass>,
}

/// Speeds of a row, m/s, by source (for the distance before the choice).
fn speeds(r: &Row) -> [Option<f64>; 3] {
    let wheel = r
        .get(Col::WheelMs)
        .or(r.get(Col::WheelKmh).map(|v| v / 3.6));
    [r.get(Col::Gnss), r.get(Col::GroundBased), wheel]
}

/// The speeds integrated by source (GNSS, ground-based, wheel), while working
/// and per working stretch.
#[derive(Default)]
struct Distances {
    valid: [usize; 3],
    all: [f64; 3],
    work: [f64; 3],
    work_s: f64,
    passes: Vec<(f64, f64, [f64; 3])>,
}

impl Distances {
    /// From row `p` to row `r`.
    fn step(&mut self, p: &Row, r: &Row, working: bool) {
        let dt = (r.time_s - p.time_s).clamp(0.0, 1.0);
        let (pv, v) = (speeds(p), speeds(r));
        if working {
            self.work_s += dt;
            match self.passes.last_mut() {
                Some(ps) if p.status == Status::Working => ps.1 = r.time_s,
                _ => self.passes.push((p.time_s, r.time_s, [0.0; 3])),
            }
        }
        for k in 0..3 {
            if let (Some(a), Some(b)) = (pv[k], v[k]) {
                let step = 0.5 * (a + b) * dt;
                self.all[k] += step;
                if working {
                    self.work[k] += step;
                    if let Some(ps) = self.passes.last_mut() {
                        ps.2[k] += step;
                    }
                }
            }
        }
    }
}

/// Reads `e` once for its listing.
pub fn survey(ds: &Dataset, e: &Entry) -> Result<Survey> {
    let mut d = Distances::default();
    let (mut n, mut first, mut last) = (0usize, f64::NAN, f64::NAN);
    let (mut sentinels, mut frozen_rows) = (0usize, 0usize);
    let (mut draft_sum, mut draft_n, mut width) = (0.0, 0usize, None);
    let mut prev: Option<Row> = None;
    let header = ds.rows(e, |r, frozen| {
        n += 1;
        sentinels += r.sentinels as usize;
        frozen_rows += usize::from(frozen);
        if first.is_nan() {
            first = r.time_s;
        }
        last = r.time_s;
        width = width.or(r.get(Col::Width));
        let working = r.status == Status::Working && !frozen;
        if let Some(x) = r.get(Col::Draft).filter(|_| working) {
            draft_sum += x.abs() / 1000.0;
            draft_n += 1;
        }
        if let Some(p) = prev.as_ref().filter(|_| !frozen) {
            d.step(p, &r, working);
        }
        for (k, v) in speeds(&r).iter().enumerate() {
            d.valid[k] += usize::from(v.is_some());
        }
        prev = Some(r);
        Ok(())
    })?;
    let ground = match d.valid {
        [g, _, _] if g > 0 => GroundSpeed::Gnss,
        [_, b, _] if b > 0 => GroundSpeed::GroundBased,
        _ => GroundSpeed::Wheel,
    };
    let k = ground as usize;
    Ok(Survey {
        header,
        rows: n,
        first_s: first,
        last_s: last,
        ground,
        distance_m: d.all[k],
        work_s: d.work_s,
        work_m: d.work[k],
        width_m: width,
        sentinels,
        frozen_rows,
        work_draft_kn: (draft_n > 0).then(|| draft_sum / draft_n as f64),
        passes: d
            .passes
            .into_iter()
            .map(|(a, b, m)| Pass {
                start_s: a,
                duration_s: b - a,
                distance_m: m[k],
            })
            .collect(),
    })
}

/// What `from-tum` does besides the gap rules.
#[derive(Debug, Clone, Default)]
pub struct TumOptions {
    /// SPN 544 for the cycle, N·m (the dataset has none).
    pub engine_ref_torque_nm: f64,
    /// Nominal friction subtracted from the recorded (indicated) torque, %.
    pub friction_pct: f64,
    /// A window in the file's `Time_(s)`.
    pub from_s: Option<f64>,
    pub to_s: Option<f64>,
    pub split_on_hitch: bool,
    pub gaps: GapRules,
    pub limits: BTreeMap<String, f64>,
}

/// The operation key of a work type: the method paper's five by name
/// (disc harrow → tillage, …), any other as its own key.
pub fn operation_of(work_type: &str) -> String {
    let w = work_type.to_ascii_lowercase();
    let paper = [
        ("disc", "tillage"),
        ("fertili", "fertilizing"),
        ("mow", "mowing"),
        ("seed", "seed_drill"),
        ("sow", "seed_drill"),
        ("transport", "transport"),
    ];
    match paper.iter().find(|(k, _)| w.contains(k)) {
        Some((_, op)) => op.to_string(),
        None => super::can::operation_key(work_type),
    }
}

/// The reference operation of that key, for its cone index, share, trailer.
pub fn reference_operation(key: &str) -> Option<Operation> {
    Operation::ALL.into_iter().find(|o| o.key() == key)
}

/// One imported file.
#[derive(Debug, Clone, PartialEq)]
pub struct TumImport {
    pub cycles: Vec<Cycle>,
    pub gaps: Vec<Gap>,
    pub notes: Vec<String>,
    pub survey: Survey,
}

/// Rows → 10 Hz samples → cycles.
pub fn import(ds: &Dataset, e: &Entry, name: &str, o: &TumOptions) -> Result<TumImport> {
    let shown = ds.display(e);
    let limits = Limits::with_overrides(&o.limits)
        .map_err(|(key, reason)| Error::input(&shown, 0, "--limit", &key, reason))?;
    let survey = survey(ds, e)?;
    let mut c = Clock::new(&survey, o, &limits);
    ds.rows(e, |r, frozen| c.push(&shown, &r, frozen))?;
    let (pieces, gaps) = c.gaps.finish();
    let mut notes = notes_of(&survey, o);
    let cycles = cut_cycles(&shown, name, pieces, o.split_on_hitch, &limits, &mut notes)?;
    Ok(TumImport {
        cycles,
        gaps,
        notes,
        survey,
    })
}

fn notes_of(s: &Survey, o: &TumOptions) -> Vec<String> {
    let mut notes = vec![format!("ground speed: {}", s.ground.describe())];
    if let Some(d) = s.work_draft_kn.filter(|d| *d < 1.0) {
        notes.push(format!(
            "RearDraft_(N) reads {d:.2} kN on average while working: the lower-link sensing sees \
             three-point-mounted implements only, so this implement is towed (or a trailer): \
             the cycle's draft is ≈ 0 (for transport the sidecar's trailer_mass_kg gives it)"
        ));
    }
    if o.friction_pct == 0.0 {
        notes.push(
            "engine torque: ActualEngPercentTorque_(%) as recorded (indicated: the dataset has \
             no friction signal); --friction-pct subtracts a nominal friction"
                .into(),
        );
    }
    if s.sentinels > 0 {
        notes.push(format!(
            "{} values above their J1939 range (not available) are missing",
            s.sentinels
        ));
    }
    notes
}

/// The rows on the 10 Hz clock.
struct Clock<'a> {
    o: &'a TumOptions,
    ground: GroundSpeed,
    has: Vec<Col>,
    torque_max: f64,
    tick0: i64,
    prev_tick: Option<i64>,
    /// Tick, ground speed m/s and distance of the last row with a ground speed.
    last: Option<(i64, f64, f64)>,
    gaps: Assembler,
}

impl<'a> Clock<'a> {
    fn new(s: &Survey, o: &'a TumOptions, limits: &Limits) -> Clock<'a> {
        let origin = o.from_s.unwrap_or(s.first_s).max(s.first_s);
        let tick0 = (origin / 0.1).round() as i64;
        Clock {
            o,
            ground: s.ground,
            has: s.header.has.clone(),
            torque_max: limits.get(super::limits::Lim::TorquePctMax),
            tick0,
            prev_tick: None,
            last: None,
            gaps: Assembler::new(o.gaps, tick0 as f64 * 0.1),
        }
    }

    fn push(&mut self, shown: &Path, r: &Row, frozen: bool) -> Result<()> {
        if self.o.from_s.is_some_and(|f| r.time_s < f - 1e-9)
            || self.o.to_s.is_some_and(|t| r.time_s > t + 1e-9)
        {
            return Ok(());
        }
        let tick = (r.time_s / 0.1).round() as i64 - self.tick0;
        if self.prev_tick.is_some_and(|p| tick <= p) {
            return Err(Error::input(
                shown,
                r.line,
                "Time_(s)",
                r.time_s,
                "time does not advance by 0.1 s from the row before (the dataset is at 10 Hz)",
            ));
        }
        self.prev_tick = Some(tick);
        if frozen {
            self.gaps.gap(tick, 1, None, || {
                format!(
                    "logger frozen from line {}: every value and the position unchanged for \
                     60 s or more while Status_[-] claims activity",
                    r.line
                )
            });
            return Ok(());
        }
        let (s, missing, why) = self.sample(r, tick);
        if missing == 0 {
            let rules = self.o.gaps;
            self.gaps
                .row(tick, s)
                .map_err(|e| Error::input(shown, r.line, "Time_(s)", r.time_s, e.reason(&rules)))?;
        } else {
            self.gaps.gap(tick, 1, Some((s, missing)), || why);
        }
        Ok(())
    }

    /// A column's value; a column the file has but this row lacks is missing.
    fn value(&self, r: &Row, c: Col, lacks: &mut Vec<&'static str>) -> Option<f64> {
        let v = r.get(c);
        if v.is_none() && self.has.contains(&c) {
            lacks.push(rows::COLS[c as usize].1);
        }
        v
    }

    /// The sample of a row, the mask of what it lacks and why.
    fn sample(&mut self, r: &Row, tick: i64) -> (Sample, Missing, String) {
        let mut lacks = Vec::new();
        let mut missing: Missing = 0;
        let mut need = |v: Option<f64>, field: &str| {
            missing |= if v.is_none() { field_bit(field) } else { 0 };
            v.unwrap_or(0.0)
        };
        let wheel_v = match r.get(Col::WheelMs) {
            Some(v) => Some(v),
            None => r.get(Col::WheelKmh).map(|v| v / 3.6),
        };
        let ground_v = match self.ground {
            GroundSpeed::Wheel => wheel_v,
            gs => self.value(r, gs.col(), &mut lacks),
        };
        let n = need(self.value(r, Col::EngSpeed, &mut lacks), "engine_speed_rpm");
        let t = need(self.value(r, Col::Torque, &mut lacks), "engine_torque_pct");
        let w = need(wheel_v, "wheel_speed_kmh");
        let g = need(ground_v, "ground_speed_kmh");
        let draft = need(
            self.value(r, Col::Draft, &mut lacks)
                .or(self.absent(Col::Draft)),
            "rear_draft_kn",
        );
        let pto = need(
            self.value(r, Col::Pto, &mut lacks)
                .or(self.absent(Col::Pto)),
            "pto_speed_rpm",
        );
        let alt = need(
            self.value(r, Col::Alt, &mut lacks)
                .or(self.absent(Col::Alt)),
            "altitude_m",
        );
        let hitch = match self.value(r, Col::Hitch, &mut lacks) {
            Some(h) => h == 1.0,
            None if self.has.contains(&Col::Hitch) => {
                missing |= field_bit("hitch_in_work");
                false
            }
            None => r.status == Status::Working,
        };
        if wheel_v.is_none() {
            lacks.push("WheelBasedMachineSpeed_(m/s)");
        }
        let dist = match (self.last, ground_v) {
            (Some((pt, pv, pd)), Some(v)) => pd + 0.5 * (pv + v) * (tick - pt) as f64 * 0.1,
            (Some((_, _, pd)), None) => pd,
            (None, _) => 0.0,
        };
        match ground_v {
            Some(v) => self.last = Some((tick, v, dist)),
            None => missing |= field_bit("distance_m"),
        }
        let s = Sample {
            time_s: 0.0,
            engine_speed_rpm: n,
            engine_ref_torque_nm: self.o.engine_ref_torque_nm,
            engine_torque_pct: (t - self.o.friction_pct).clamp(0.0, self.torque_max),
            ground_speed_kmh: 3.6 * g,
            wheel_speed_kmh: 3.6 * w,
            distance_m: dist,
            rear_draft_kn: draft / 1000.0,
            pto_speed_rpm: pto,
            hitch_in_work: hitch,
            altitude_m: alt,
        };
        let why = format!("not available or empty: {}", lacks.join(", "));
        (s, missing & ALL_MISSING, why)
    }

    /// The value of a column the file does not have: none (0).
    fn absent(&self, c: Col) -> Option<f64> {
        (!self.has.contains(&c)).then_some(0.0)
    }
}

/// The sidecar of an imported cycle: every value the dataset gives, the
/// method paper's for its five operations where it gives none (marked SET
/// for the others), the citation, and the `[import]` table.
pub fn sidecar(ds: &Dataset, e: &Entry, imp: &TumImport, c: &Cycle, o: &TumOptions) -> String {
    let wt = e.work_type.clone().unwrap_or_else(|| "full log".into());
    let op = operation_of(&wt);
    let reference = reference_operation(&op).map(|r| r.spec());
    let h = &imp.survey.header;
    let mut t = String::from(
        "# Written by `tractor-sweep cycles from-tum` from the public TUM Agricultural Load Cycles.\n",
    );
    let field = e.field.clone().unwrap_or_default();
    let what = format!(
        "{} {wt} {field}: {} ({})",
        e.tractor, h.implement, h.work_type
    );
    t += &format!("operation = {}\n", toml_str(&op));
    t += &format!("description = {}\n", toml_str(&what));
    let transport = matches!(
        reference.as_ref().map(|r| &r.kind),
        Some(OpKind::Road { .. })
    );
    match imp.survey.width_m.filter(|w| *w > 0.0 && !transport) {
        Some(w) => t += &format!("width_m = {w:?}  # Implement_Width_(m)\n"),
        None if !transport => {
            t += "# width_m = 3.0  # SET: the file gives no Implement_Width_(m)\n"
        }
        None => {}
    }
    let set = "  # SET: not in the dataset; the method paper's value for this operation";
    let placeholder = "  # SET: not in the dataset (placeholder)";
    let (ci, share, note) = match &reference {
        Some(r) => (r.cone_index_kpa, r.time_share, set),
        None => (1000.0, 1.0, placeholder),
    };
    t += &format!("cone_index_kpa = {ci:?}{note}\n");
    t += &format!("time_share = {share:?}{note}\n");
    if let Some(OpKind::Road {
        trailer_mass_kg, ..
    }) = reference.as_ref().map(|r| &r.kind)
    {
        t += &format!(
            "trailer_mass_kg = {trailer_mass_kg:?}{set} (a towed trailer reads ≈ 0 draft)\n"
        );
    }
    t += &format!(
        "source = {}\n",
        toml_str(&format!("{CITATION}; file {}", e.name))
    );
    t += &limits_table(&o.limits);
    t += &import_table(ds, e, imp, c, o);
    t
}

fn limits_table(limits: &BTreeMap<String, f64>) -> String {
    if limits.is_empty() {
        return String::new();
    }
    let mut t = String::from("\n[limits]  # from --limit\n");
    for (k, v) in limits {
        t += &format!("{k} = {v:?}\n");
    }
    t
}

fn import_table(ds: &Dataset, e: &Entry, imp: &TumImport, c: &Cycle, o: &TumOptions) -> String {
    let torque = if o.friction_pct == 0.0 {
        "indicated: ActualEngPercentTorque_(%) as recorded (the dataset has no friction \
         signal; engine power includes the engine's friction)"
            .to_string()
    } else {
        format!(
            "net: ActualEngPercentTorque_(%) − {} % nominal friction (--friction-pct)",
            o.friction_pct
        )
    };
    let bridged: Vec<String> = c.bridged.iter().map(Gap::describe).collect();
    let cut: Vec<String> = imp
        .gaps
        .iter()
        .filter(|g| g.action != GapAction::Bridged)
        .map(Gap::describe)
        .collect();
    let mut t = String::from("\n[import]  # how this cycle was made (nothing reads it)\n");
    t += &format!("tool = {}\n", toml_str("tractor-sweep cycles from-tum"));
    t += &format!("dataset = {}\n", toml_str(CITATION));
    t += &format!("doi = {}\nlicence = {}\n", toml_str(DOI), toml_str(LICENCE));
    t += &format!("archive = {}\n", toml_str(&ds.path.display().to_string()));
    t += &format!("file = {}\n", toml_str(&e.name));
    t += &format!(
        "file_window_s = [{:.1}, {:.1}]  # Time_(s) of the file\n",
        c.start_s, c.end_s
    );
    t += &format!(
        "engine_ref_torque_nm = {:?}  # --engine-ref-torque: the dataset has no SPN 544\n",
        o.engine_ref_torque_nm
    );
    t += &format!("engine_torque = {}\n", toml_str(&torque));
    t += &format!(
        "ground_speed = {}\n",
        toml_str(imp.survey.ground.describe())
    );
    t += &format!(
        "gaps = {}\nmax_bridge_s = {:?}\n",
        toml_str(o.gaps.mode.name()),
        o.gaps.max_bridge_s
    );
    t += &format!(
        "bridged = {}\ncut_in_file = {}\n",
        toml_list(&bridged),
        toml_list(&cut)
    );
    t += &format!("notes = {}\n", toml_list(&imp.notes));
    t
}
