//! The map file format (maps/README.md): `<name>.csv` (speed_rpm, torque_nm,
//! efficiency on a regular grid from (0, 0)), `<name>_fullload.csv` (speed_rpm,
//! torque_max_nm on the same speed points) and `<name>.toml` (MapMeta).
//! The loader refuses what the simulation cannot use and names file, row,
//! column and value; the writer prints fixed precision so outputs are byte-stable.

use super::grid::{EffMap, Grid, MapMeta};
use crate::error::{utf8_text, Error, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Relative tolerance (of a grid step) for a value to sit on a grid point.
pub(crate) const GRID_TOL: f64 = 1e-3;
/// Most points on one axis (the committed maps have ≈ 100): bounds the grid
/// allocated before its points are checked.
pub const MAX_AXIS_POINTS: usize = 1000;

/// The full-load and metadata file names that go with a map's CSV.
pub fn companion_paths(csv: &Path) -> (PathBuf, PathBuf) {
    let stem = csv
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    (
        csv.with_file_name(format!("{stem}_fullload.csv")),
        csv.with_file_name(format!("{stem}.toml")),
    )
}

fn read(path: &Path, csv: bool) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    utf8_text(path, bytes, csv)
}

/// Loads `<name>.csv` with `<name>_fullload.csv` and `<name>.toml` beside it.
pub fn load_map(csv: &Path) -> Result<EffMap> {
    let (fl, meta) = companion_paths(csv);
    load_map_from_str(
        &read(csv, true)?,
        &read(&fl, true)?,
        &read(&meta, false)?,
        csv,
    )
}

/// As [`load_map_from_str`], from the files' bytes (which must be UTF-8).
pub fn load_map_from_bytes(
    csv: &[u8],
    fullload: &[u8],
    meta: &[u8],
    csv_path: &Path,
) -> Result<EffMap> {
    let (fl_path, meta_path) = companion_paths(csv_path);
    load_map_from_str(
        &utf8_text(csv_path, csv.to_vec(), true)?,
        &utf8_text(&fl_path, fullload.to_vec(), true)?,
        &utf8_text(&meta_path, meta.to_vec(), false)?,
        csv_path,
    )
}

/// Parses a map from its three texts; `csv_path` names the files in errors
/// (the full-load and metadata names are derived from it).
pub fn load_map_from_str(csv: &str, fullload: &str, meta: &str, csv_path: &Path) -> Result<EffMap> {
    let (fl_path, meta_path) = companion_paths(csv_path);
    let meta = parse_meta(meta, &meta_path)?;
    let points = parse_table(csv, csv_path, &["speed_rpm", "torque_nm", "efficiency"])?;
    let (speed_step, n_speed) = regular_axis(&points, 0, "speed_rpm", csv_path)?;
    let (torque_step, n_torque) = regular_axis(&points, 1, "torque_nm", csv_path)?;
    let grid = Grid {
        speed_step_rpm: speed_step,
        torque_step_nm: torque_step,
        n_speed,
        n_torque,
    };
    let torque_max_nm = parse_fullload(fullload, &fl_path, &grid)?;
    check_meta(&meta, &grid, &meta_path)?;

    let cells = place_points(&points, &grid, csv_path)?;
    let eta = fill_eta(&cells, &grid, &torque_max_nm, csv_path, &MACHINE_ETA)?;
    Ok(EffMap {
        meta,
        grid,
        eta,
        torque_max_nm,
    })
}

/// The points on the grid (efficiency and row, for messages); a point given
/// twice is refused.
pub(crate) fn place_points(
    points: &[(usize, Vec<f64>)],
    grid: &Grid,
    csv_path: &Path,
) -> Result<Vec<Option<(f64, usize)>>> {
    let (speed_step, torque_step) = (grid.speed_step_rpm, grid.torque_step_nm);
    let n_speed = grid.n_speed;
    let mut cells: Vec<Option<(f64, usize)>> = vec![None; n_speed * grid.n_torque];
    for (row, v) in points {
        let i = (v[0] / speed_step).round() as usize;
        let j = (v[1] / torque_step).round() as usize;
        let c = &mut cells[j * n_speed + i];
        if c.is_some() {
            return Err(Error::input(
                csv_path,
                *row,
                "speed_rpm,torque_nm",
                format!("{},{}", v[0], v[1]),
                "duplicate grid point",
            ));
        }
        *c = Some((v[2], *row));
    }
    Ok(cells)
}

/// The efficiency a map's grid may hold, and its name in messages.
pub(crate) struct EtaBound {
    pub max: f64,
    pub what: &'static str,
}

/// A machine map's efficiency: up to 1.
const MACHINE_ETA: EtaBound = EtaBound {
    max: 1.0,
    what: "efficiency",
};

/// The efficiency grid, column by column: each given value checked against
/// `bound`, a hole inside the envelope refused, the values above it filled in
/// (machine maps and the engine's brake efficiency alike).
pub(crate) fn fill_eta(
    cells: &[Option<(f64, usize)>],
    grid: &Grid,
    torque_max_nm: &[f64],
    csv_path: &Path,
    bound: &EtaBound,
) -> Result<Vec<f64>> {
    let max = bound.max;
    let (n_speed, n_torque, torque_step) = (grid.n_speed, grid.n_torque, grid.torque_step_nm);
    let mut eta = vec![0.0; n_speed * n_torque];
    for i in 0..n_speed {
        let tmax = torque_max_nm[i] + GRID_TOL * torque_step;
        let mut last_row = 0;
        for j in 0..n_torque {
            let n = grid.speed_rpm(i);
            let t = grid.torque_nm(j);
            let inside = t <= tmax;
            match cells[j * n_speed + i] {
                Some((e, row)) => {
                    let zero_power = i == 0 || j == 0;
                    let ok = if inside && !zero_power {
                        e > 0.0 && e <= max
                    } else {
                        (0.0..=max).contains(&e)
                    };
                    if !ok {
                        let open = if inside && !zero_power { "(" } else { "[" };
                        return Err(Error::input(
                            csv_path,
                            row,
                            "efficiency",
                            e,
                            format!(
                                "{} at ({n} rpm, {t} N·m) must be in {open}0, {max}]",
                                bound.what
                            ),
                        ));
                    }
                    eta[j * n_speed + i] = e;
                    last_row = row;
                }
                None if inside => {
                    return Err(Error::input(
                        csv_path,
                        last_row,
                        "torque_nm",
                        t,
                        format!(
                            "hole inside the envelope: grid point ({n} rpm, {t} N·m) is missing \
                             (after row {last_row}; T_max = {} N·m)",
                            torque_max_nm[i]
                        ),
                    ));
                }
                // Above the envelope and not given: the value at the envelope.
                None => eta[j * n_speed + i] = eta[(j - 1) * n_speed + i],
            }
        }
    }
    Ok(eta)
}

fn parse_meta(text: &str, path: &Path) -> Result<MapMeta> {
    parse_map_toml(text, path)
}

/// A map's TOML metadata (machine or engine); a parse error names the line,
/// the offending text and the parser's message.
pub(crate) fn parse_map_toml<T: serde::de::DeserializeOwned>(text: &str, path: &Path) -> Result<T> {
    toml::from_str::<T>(text).map_err(|e| {
        let t = crate::tomlerr::TomlError::new(text, &e);
        let snippet = e
            .span()
            .and_then(|s| text.get(s.start..s.end))
            .unwrap_or_default()
            .to_string();
        Error::input(path, t.line, "toml", snippet, t.message)
    })
}

fn check_meta(m: &MapMeta, grid: &Grid, path: &Path) -> Result<()> {
    let bad = |field: &str, v: f64, why: &str| Err(Error::input(path, 0, field, v, why));
    if !(m.reference_power_kw.is_finite() && m.reference_power_kw > 0.0) {
        return bad("reference_power_kw", m.reference_power_kw, "must be > 0");
    }
    let n_top = grid.max_speed_rpm() * (1.0 + 1e-9);
    if !(m.max_speed_rpm > 0.0 && m.max_speed_rpm <= n_top) {
        return bad(
            "max_speed_rpm",
            m.max_speed_rpm,
            "must be in (0, grid max speed]",
        );
    }
    if !(m.base_speed_rpm >= 0.0 && m.base_speed_rpm <= m.max_speed_rpm) {
        return bad(
            "base_speed_rpm",
            m.base_speed_rpm,
            "must be in [0, max_speed_rpm]",
        );
    }
    if !(m.max_torque_nm > 0.0 && m.max_torque_nm <= grid.max_torque_nm() * (1.0 + 1e-9)) {
        return bad(
            "max_torque_nm",
            m.max_torque_nm,
            "must be in (0, grid max torque]",
        );
    }
    if !matches!(m.component.as_str(), "motor" | "inverter" | "gearbox") {
        return Err(Error::input(
            path,
            0,
            "component",
            &m.component,
            "must be motor, inverter or gearbox",
        ));
    }
    Ok(())
}

/// Rows of a CSV with the named columns as numbers: (1-based row, values).
pub(crate) fn parse_table(
    text: &str,
    path: &Path,
    columns: &[&str],
) -> Result<Vec<(usize, Vec<f64>)>> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let headers = rdr
        .headers()
        .map_err(|e| Error::input(path, 0, "header", "", e.to_string()))?
        .clone();
    let header_line = headers.iter().collect::<Vec<_>>().join(",");
    let idx: Vec<usize> = columns
        .iter()
        .map(|c| {
            let mut at = headers
                .iter()
                .enumerate()
                .filter(|(_, h)| h == c)
                .map(|p| p.0);
            let first = at.next().ok_or_else(|| {
                Error::input(path, 0, *c, &header_line, format!("missing column '{c}'"))
            })?;
            match at.next() {
                Some(second) => Err(Error::input(
                    path,
                    0,
                    *c,
                    &header_line,
                    format!(
                        "column given twice (fields {} and {}): which one is meant?",
                        first + 1,
                        second + 1
                    ),
                )),
                None => Ok(first),
            }
        })
        .collect::<Result<_>>()?;
    let mut out = Vec::new();
    for (k, rec) in rdr.records().enumerate() {
        let row = k + 1;
        let rec = rec.map_err(|e| Error::input(path, row, "", "", e.to_string()))?;
        let mut v = Vec::with_capacity(columns.len());
        for (c, &ix) in columns.iter().zip(&idx) {
            let s = rec.get(ix).unwrap_or("");
            let x: f64 = s
                .parse()
                .map_err(|_| Error::input(path, row, *c, s, "not a number"))?;
            if !x.is_finite() {
                return Err(Error::input(path, row, *c, s, "not a finite number"));
            }
            v.push(x);
        }
        out.push((row, v));
    }
    if out.is_empty() {
        return Err(Error::input(path, 0, columns[0], "", "no data rows"));
    }
    Ok(out)
}

/// How well the axis values fit the regular grid {0, step, 2·step, …}: the
/// values off it, the grid points no value sits on, and the highest index.
struct Fit {
    off: Vec<f64>,
    missing: Option<u64>,
    n_missing: u64,
    top_index: u64,
}

impl Fit {
    /// Values to move or add to make the axis regular.
    fn errors(&self) -> u64 {
        self.off.len() as u64 + self.n_missing.saturating_sub(self.off.len() as u64)
    }
}

fn fit(distinct: &[f64], step: f64) -> Fit {
    let mut off = Vec::new();
    let mut on: Vec<u64> = Vec::new();
    for &x in distinct {
        let k = (x / step).round();
        if (x - k * step).abs() <= GRID_TOL * step && on.last() != Some(&(k as u64)) {
            on.push(k as u64);
        } else {
            off.push(x);
        }
    }
    let top_index = on.last().copied().unwrap_or(0);
    let n_missing = (top_index + 1).saturating_sub(on.len() as u64);
    let missing = (n_missing > 0).then(|| {
        (0..)
            .zip(&on)
            .find(|&(k, &i)| k != i)
            .map_or(top_index, |p| p.0)
    });
    Fit {
        off,
        missing,
        n_missing,
        top_index,
    }
}

/// Step and point count of a regular axis from 0. The step is the one that
/// needs the fewest values moved or added, so the message names the value
/// that is off the grid, not a correct one after it.
pub(crate) fn regular_axis(
    points: &[(usize, Vec<f64>)],
    col: usize,
    name: &str,
    path: &Path,
) -> Result<(f64, usize)> {
    let mut vals: Vec<f64> = points.iter().map(|(_, v)| v[col]).collect();
    vals.sort_by(f64::total_cmp);
    let top = *vals.last().unwrap();
    let first = vals[0];
    let eps = 1e-9 * top.abs().max(1.0);
    let find_row = |x: f64| {
        points
            .iter()
            .find(|(_, v)| v[col] == x)
            .map(|p| p.0)
            .unwrap_or(0)
    };
    if first.abs() > eps {
        return Err(Error::input(
            path,
            find_row(first),
            name,
            first,
            "the grid must start at 0",
        ));
    }
    let distinct = distinct_values(&vals, eps, name, path)?;
    let (step, best) = best_fit(&distinct, top);
    if let Some(&x) = best.off.first() {
        let nearest = (x / step).round() * step;
        return Err(Error::input(
            path,
            find_row(x),
            name,
            x,
            format!(
                "not on the regular grid (step {step}, starting at 0): nearest point {nearest}"
            ),
        ));
    }
    if let Some(k) = best.missing {
        let gap = k as f64 * step;
        let after = distinct.iter().copied().find(|&x| x > gap).unwrap_or(top);
        return Err(Error::input(
            path,
            find_row(after),
            name,
            after,
            format!("the regular grid (step {step}, starting at 0) has no point at {gap}: a whole line of the grid is missing before this value"),
        ));
    }
    Ok((top / best.top_index as f64, best.top_index as usize + 1))
}

/// The axis values without repeats (within `eps`), between 2 and
/// [`MAX_AXIS_POINTS`] of them.
fn distinct_values(vals: &[f64], eps: f64, name: &str, path: &Path) -> Result<Vec<f64>> {
    let top = *vals.last().unwrap();
    let mut distinct: Vec<f64> = Vec::new();
    for &x in vals {
        if distinct.last().is_none_or(|&l| x - l > eps) {
            distinct.push(x);
        }
    }
    if distinct.len() < 2 {
        return Err(Error::input(
            path,
            0,
            name,
            top,
            "the grid needs at least two points on this axis",
        ));
    }
    if distinct.len() > MAX_AXIS_POINTS {
        return Err(Error::input(
            path,
            0,
            name,
            distinct.len(),
            format!("more than {MAX_AXIS_POINTS} distinct values on this axis"),
        ));
    }
    Ok(distinct)
}

/// Of the steps between neighbours (and the mean step), the one that fits best.
fn best_fit(distinct: &[f64], top: f64) -> (f64, Fit) {
    let mut steps: Vec<f64> = distinct.windows(2).map(|w| w[1] - w[0]).collect();
    steps.push(top / (distinct.len() - 1) as f64);
    steps.sort_by(|a, b| b.total_cmp(a));
    steps.dedup_by(|a, b| (*a - *b).abs() <= GRID_TOL * *b);
    // Fewest errors, then fewest values off the grid (a missing line is likelier
    // than moved values); on a tie the larger step (the list is descending).
    let key = |f: &Fit| (f.errors(), f.off.len());
    steps
        .iter()
        .map(|&s| (s, fit(distinct, s)))
        .reduce(|a, b| if key(&b.1) < key(&a.1) { b } else { a })
        .unwrap()
}

fn parse_fullload(text: &str, path: &Path, grid: &Grid) -> Result<Vec<f64>> {
    let rows = parse_table(text, path, &["speed_rpm", "torque_max_nm"])?;
    if rows.len() != grid.n_speed {
        return Err(Error::input(
            path,
            rows.len(),
            "speed_rpm",
            rows.len(),
            format!(
                "full-load curve must list the map's {} speed points",
                grid.n_speed
            ),
        ));
    }
    let mut out = Vec::with_capacity(rows.len());
    for (i, (row, v)) in rows.iter().enumerate() {
        let n = grid.speed_rpm(i);
        if (v[0] - n).abs() > GRID_TOL * grid.speed_step_rpm {
            return Err(Error::input(
                path,
                *row,
                "speed_rpm",
                v[0],
                format!("expected the map's speed point {n} rpm (same speeds, ascending)"),
            ));
        }
        let t = v[1];
        let top = grid.max_torque_nm() * (1.0 + 1e-9);
        if !(t > 0.0 && t <= top) {
            return Err(Error::input(
                path,
                *row,
                "torque_max_nm",
                t,
                format!(
                    "must be in (0, {}] (the grid's torque range)",
                    grid.max_torque_nm()
                ),
            ));
        }
        if let Some(&prev) = out.last() {
            if t > prev * (1.0 + 1e-9) {
                return Err(Error::input(
                    path,
                    *row,
                    "torque_max_nm",
                    t,
                    format!("envelope must not rise with speed (previous {prev} N·m)"),
                ));
            }
        }
        out.push(t);
    }
    Ok(out)
}

/// The three file texts of a map, fixed precision: (csv, fullload, toml).
pub fn map_texts(m: &EffMap) -> (String, String, String) {
    let g = &m.grid;
    let mut csv = String::with_capacity(g.n_speed * g.n_torque * 28);
    csv.push_str("speed_rpm,torque_nm,efficiency\n");
    for i in 0..g.n_speed {
        for j in 0..g.n_torque {
            let _ = writeln!(
                csv,
                "{:.3},{:.4},{:.6}",
                g.speed_rpm(i),
                g.torque_nm(j),
                m.at(i, j)
            );
        }
    }
    let mut fl = String::from("speed_rpm,torque_max_nm\n");
    for i in 0..g.n_speed {
        let _ = writeln!(fl, "{:.3},{:.4}", g.speed_rpm(i), m.torque_max_nm[i]);
    }
    let md = &m.meta;
    let toml = format!(
        "name = \"{}\"\ncomponent = \"{}\"\nmachine = \"{}\"\nreference_power_kw = {:.3}\n\
         base_speed_rpm = {:.3}\nmax_speed_rpm = {:.3}\nmax_torque_nm = {:.4}\ngears = {}\n\
         generator = \"{}\"\n",
        md.name,
        md.component,
        md.machine,
        md.reference_power_kw,
        md.base_speed_rpm,
        md.max_speed_rpm,
        md.max_torque_nm,
        md.gears,
        md.generator
    );
    (csv, fl, toml)
}

/// Writes `<dir>/<name>.csv`, `_fullload.csv` and `.toml`, each atomically.
pub fn write_map(m: &EffMap, dir: &Path) -> Result<()> {
    let (csv, fl, toml) = map_texts(m);
    let base = dir.join(format!("{}.csv", m.meta.name));
    let (fl_path, toml_path) = companion_paths(&base);
    for (p, text) in [(&base, csv), (&fl_path, fl), (&toml_path, toml)] {
        crate::io::write_atomic(p, |w| w.write_all(text.as_bytes()))?;
    }
    Ok(())
}
