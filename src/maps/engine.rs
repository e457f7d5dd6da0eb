//! Diesel engine maps (issue 9, docs/model.md §9): brake efficiency η_d over (speed,
//! torque) and the full-load torque curve, in the file format of the electric
//! maps (maps/README.md "Engine map") with its own metadata, loader and checks,
//! and the physical model `maps generate` samples for the project's engine.
//!
//! Model (Willans line with Chen–Flynn friction), per cycle and displacement:
//!   p_me = e·p_mf − FMEP                      (Willans; Guzzella & Onder 2010, §2.3)
//!   FMEP = C + A·p_max + B·c_m + D·c_m²       (Chen & Flynn 1965, SAE 650733)
//!   p_max = p_max,0 + k_p·p_me                (peak cylinder pressure rising with load)
//!   p_me = 4π·T/V_d (four-stroke), c_m = 2·S·n/60
//!   η_d = p_me/p_mf = e·p_me/(p_me + FMEP)
//! Fuel: ṁ_f = P/(H_u·η_d), BSFC = 3.6e6/(H_u·η_d) g/kWh with H_u in J/g.
//!
//! Lookups use the bilinear formula of `grid.rs` (the same cell and weights).

use super::format::{parse_table, place_points, regular_axis, GRID_TOL};
use super::grid::{grid_cell, Grid, Lookup};
use crate::error::{utf8_text, Error, Result};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Highest brake efficiency a map may hold (a diesel's brake efficiency is
/// below 0.5; a larger value is a unit or column mistake).
pub const ETA_ENGINE_MAX: f64 = 0.5;

/// Descriptive data of an engine map (`<name>.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EngineMeta {
    /// e.g. "diesel_157kw".
    pub name: String,
    /// Always "engine".
    pub component: String,
    /// Rated (maximum) power of the map's reference engine.
    pub reference_power_kw: f64,
    /// Speed of rated power (the top of the operating range).
    pub rated_speed_rpm: f64,
    /// Lowest operating speed; the full-load curve below it is a placeholder.
    pub idle_speed_rpm: f64,
    /// Peak of the full-load curve.
    pub max_torque_nm: f64,
    /// Lower heating value of the fuel the efficiency refers to.
    pub fuel_lhv_mj_kg: f64,
    /// What generated it (model and parameter set, or "measured").
    pub generator: String,
}

/// A brake-efficiency map with its full-load curve on the grid's speed points.
#[derive(Debug, Clone, PartialEq)]
pub struct EngineMap {
    pub meta: EngineMeta,
    pub grid: Grid,
    /// η[i,j] = eta[j·n_speed + i].
    pub eta: Vec<f64>,
    /// T_max at each speed grid point.
    pub torque_max_nm: Vec<f64>,
}

impl EngineMap {
    #[inline]
    pub fn at(&self, i: usize, j: usize) -> f64 {
        self.eta[j * self.grid.n_speed + i]
    }

    /// Full-load torque, linear between grid speeds, clamped to the grid.
    #[inline]
    pub fn torque_max(&self, speed_rpm: f64) -> f64 {
        let (i, a) = grid_cell(speed_rpm, self.grid.speed_step_rpm, self.grid.n_speed);
        (1.0 - a) * self.torque_max_nm[i] + a * self.torque_max_nm[i + 1]
    }

    /// Full-load power T_max(n)·ω (W).
    pub fn power_max_w(&self, speed_rpm: f64) -> f64 {
        self.torque_max(speed_rpm) * speed_rpm * PI / 30.0
    }

    /// η_d(n, T) bilinear (grid.rs formula), T clamped to [0, T_max(n)]; `clamped` reports it.
    pub fn lookup(&self, speed_rpm: f64, torque_nm: f64) -> Lookup {
        let tmax = self.torque_max(speed_rpm);
        let clamped = torque_nm > tmax * (1.0 + 1e-9);
        let c = self.grid.cell(speed_rpm, torque_nm.clamp(0.0, tmax));
        let n = self.grid.n_speed;
        let k = c.j * n + c.i;
        let (e00, e10, e01, e11) = (
            self.eta[k],
            self.eta[k + 1],
            self.eta[k + n],
            self.eta[k + n + 1],
        );
        Lookup {
            eta: (1.0 - c.a) * (1.0 - c.b) * e00
                + c.a * (1.0 - c.b) * e10
                + (1.0 - c.a) * c.b * e01
                + c.a * c.b * e11,
            clamped,
        }
    }

    /// Highest efficiency at grid points with n ≥ idle, T > 0 inside the
    /// envelope: (η, speed rpm, torque N·m).
    pub fn peak(&self) -> (f64, f64, f64) {
        let g = &self.grid;
        let mut best = (0.0, 0.0, 0.0);
        for i in 0..g.n_speed {
            let n = g.speed_rpm(i);
            if n < self.meta.idle_speed_rpm - GRID_TOL * g.speed_step_rpm {
                continue;
            }
            for j in 1..g.n_torque {
                let t = g.torque_nm(j);
                if t <= self.torque_max_nm[i] + 1e-9 && self.at(i, j) > best.0 {
                    best = (self.at(i, j), n, t);
                }
            }
        }
        best
    }
}

/// Brake-specific fuel consumption of an efficiency: 3.6e6/(H_u·η) g/kWh (H_u in J/g).
pub fn bsfc_g_per_kwh(eta: f64, fuel_lhv_mj_kg: f64) -> f64 {
    3.6e6 / (fuel_lhv_mj_kg * 1e3 * eta)
}

// ---------- the physical model ----------

/// Parameters of the Willans/Chen–Flynn model and the full-load curve.
/// Sources and reasoning per value: maps/README.md "Engine map".
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DieselParams {
    pub rated_power_kw: f64,
    pub rated_speed_rpm: f64,
    pub max_torque_nm: f64,
    /// Low end of the full-torque plateau (the curve rises to it from idle).
    pub peak_torque_speed_rpm: f64,
    pub idle_speed_rpm: f64,
    /// T_max(idle)/T_max,peak.
    pub idle_torque_fraction: f64,
    /// Displacement V_d (m³) and stroke S (m), four-stroke.
    pub displacement_m3: f64,
    pub stroke_m: f64,
    /// Willans slope e (indicated fuel-conversion efficiency).
    pub willans_e: f64,
    /// Chen–Flynn C (bar), A (–), B (bar·s/m), D (bar·s²/m²).
    pub cf_c_bar: f64,
    pub cf_a: f64,
    pub cf_b_bar_s_m: f64,
    pub cf_d_bar_s2_m2: f64,
    /// p_max = p_max,0 + k_p·p_me (bar).
    pub p_max0_bar: f64,
    pub p_max_per_bmep: f64,
    pub fuel_lhv_mj_kg: f64,
}

impl Default for DieselParams {
    /// A 157 kW / 900 N·m / 2300 rpm tractor diesel (the hybrid paper's size).
    fn default() -> Self {
        Self {
            rated_power_kw: 157.0,
            rated_speed_rpm: 2300.0,
            max_torque_nm: 900.0,
            peak_torque_speed_rpm: 1400.0,
            idle_speed_rpm: 800.0,
            idle_torque_fraction: 0.7,
            displacement_m3: 6.8e-3,
            stroke_m: 0.127,
            willans_e: 0.46,
            cf_c_bar: 0.4,
            cf_a: 0.005,
            cf_b_bar_s_m: 0.09,
            cf_d_bar_s2_m2: 0.0009,
            p_max0_bar: 60.0,
            p_max_per_bmep: 7.0,
            fuel_lhv_mj_kg: 43.0,
        }
    }
}

impl DieselParams {
    /// Start of the constant-power branch: P_rated/T_max,peak (rpm).
    pub fn constant_power_speed_rpm(&self) -> f64 {
        self.rated_power_kw * 1e3 / self.max_torque_nm * 30.0 / PI
    }

    /// Full-load torque: below idle held at T(idle) (a placeholder: the engine
    /// does not run there); idle → peak-torque speed a parabola
    /// T = T_pk·(1 − (1 − f_idle)·((n_pk − n)/(n_pk − n_idle))²); a plateau at
    /// T_pk up to n_cp = P_rated/T_pk; constant power P_rated/ω up to rated speed.
    pub fn full_load_torque_nm(&self, speed_rpm: f64) -> f64 {
        let n = speed_rpm.max(self.idle_speed_rpm);
        let t_pk = self.max_torque_nm;
        if n <= self.peak_torque_speed_rpm {
            let x = (self.peak_torque_speed_rpm - n)
                / (self.peak_torque_speed_rpm - self.idle_speed_rpm);
            t_pk * (1.0 - (1.0 - self.idle_torque_fraction) * x * x)
        } else if n <= self.constant_power_speed_rpm() {
            t_pk
        } else {
            self.rated_power_kw * 1e3 / (n * PI / 30.0)
        }
    }

    /// Brake mean effective pressure of a torque: p_me = 4π·T/V_d (bar).
    pub fn bmep_bar(&self, torque_nm: f64) -> f64 {
        4.0 * PI * torque_nm / self.displacement_m3 * 1e-5
    }

    /// Mean piston speed c_m = 2·S·n/60 (m/s).
    pub fn mean_piston_speed_mps(&self, speed_rpm: f64) -> f64 {
        2.0 * self.stroke_m * speed_rpm / 60.0
    }

    /// FMEP = C + A·(p_max,0 + k_p·p_me) + B·c_m + D·c_m² (bar).
    pub fn fmep_bar(&self, speed_rpm: f64, bmep_bar: f64) -> f64 {
        let cm = self.mean_piston_speed_mps(speed_rpm);
        self.cf_c_bar
            + self.cf_a * (self.p_max0_bar + self.p_max_per_bmep * bmep_bar)
            + self.cf_b_bar_s_m * cm
            + self.cf_d_bar_s2_m2 * cm * cm
    }

    /// Brake efficiency η_d = e·p_me/(p_me + FMEP); 0 where no power is given
    /// (n = 0 or T ≤ 0).
    pub fn brake_efficiency(&self, speed_rpm: f64, torque_nm: f64) -> f64 {
        if speed_rpm <= 0.0 || torque_nm <= 0.0 {
            return 0.0;
        }
        let p = self.bmep_bar(torque_nm);
        self.willans_e * p / (p + self.fmep_bar(speed_rpm, p))
    }
}

/// Points per axis of the generated engine grid (100 steps).
pub const ENGINE_GRID_POINTS: usize = 101;
/// File stem of the project's engine map.
pub const ENGINE_MAP_NAME: &str = "diesel_157kw";

/// The project's engine map: the model sampled on 0..rated speed × 0..T_max
/// (101 × 101), the whole grid listed (the model extrapolated above the envelope).
pub fn diesel_map(p: &DieselParams, name: &str) -> EngineMap {
    let grid = Grid {
        speed_step_rpm: p.rated_speed_rpm / (ENGINE_GRID_POINTS - 1) as f64,
        torque_step_nm: p.max_torque_nm / (ENGINE_GRID_POINTS - 1) as f64,
        n_speed: ENGINE_GRID_POINTS,
        n_torque: ENGINE_GRID_POINTS,
    };
    let mut eta = vec![0.0; grid.n_speed * grid.n_torque];
    for j in 0..grid.n_torque {
        for i in 0..grid.n_speed {
            eta[j * grid.n_speed + i] = p.brake_efficiency(grid.speed_rpm(i), grid.torque_nm(j));
        }
    }
    EngineMap {
        meta: EngineMeta {
            name: name.into(),
            component: "engine".into(),
            reference_power_kw: p.rated_power_kw,
            rated_speed_rpm: p.rated_speed_rpm,
            idle_speed_rpm: p.idle_speed_rpm,
            max_torque_nm: p.max_torque_nm,
            fuel_lhv_mj_kg: p.fuel_lhv_mj_kg,
            generator: "tractor-sweep maps generate: Willans line with Chen-Flynn friction, \
                        6.8 L four-stroke diesel, maps/README.md"
                .into(),
        },
        grid,
        eta,
        torque_max_nm: (0..grid.n_speed)
            .map(|i| p.full_load_torque_nm(grid.speed_rpm(i)))
            .collect(),
    }
}

/// The project's engine map (157 kW / 900 N·m / 2300 rpm).
pub fn project_engine_map() -> EngineMap {
    diesel_map(&DieselParams::default(), ENGINE_MAP_NAME)
}

// ---------- files ----------

/// The three file texts, fixed precision: (csv, fullload, toml).
pub fn engine_map_texts(m: &EngineMap) -> (String, String, String) {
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
        "name = \"{}\"\ncomponent = \"{}\"\nreference_power_kw = {:.3}\nrated_speed_rpm = {:.3}\n\
         idle_speed_rpm = {:.3}\nmax_torque_nm = {:.4}\nfuel_lhv_mj_kg = {:.3}\ngenerator = \"{}\"\n",
        md.name,
        md.component,
        md.reference_power_kw,
        md.rated_speed_rpm,
        md.idle_speed_rpm,
        md.max_torque_nm,
        md.fuel_lhv_mj_kg,
        md.generator
    );
    (csv, fl, toml)
}

/// Writes `<dir>/<name>.csv`, `_fullload.csv` and `.toml`, each atomically.
pub fn write_engine_map(m: &EngineMap, dir: &Path) -> Result<()> {
    let (csv, fl, toml) = engine_map_texts(m);
    let base = dir.join(format!("{}.csv", m.meta.name));
    let (fl_path, toml_path) = super::format::companion_paths(&base);
    for (p, text) in [(&base, csv), (&fl_path, fl), (&toml_path, toml)] {
        crate::io::write_atomic(p, |w| w.write_all(text.as_bytes()))?;
    }
    Ok(())
}

fn read(path: &Path, csv: bool) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    utf8_text(path, bytes, csv)
}

/// Loads `<name>.csv` with `<name>_fullload.csv` and `<name>.toml` beside it.
pub fn load_engine_map(csv: &Path) -> Result<EngineMap> {
    let (fl, meta) = super::format::companion_paths(csv);
    load_engine_map_from_str(
        &read(csv, true)?,
        &read(&fl, true)?,
        &read(&meta, false)?,
        csv,
    )
}

/// The committed engine map's texts (csv, full-load csv, sidecar), compiled in.
pub const EMBEDDED_ENGINE: (&str, &str, &str) = (
    include_str!("../../maps/diesel_157kw.csv"),
    include_str!("../../maps/diesel_157kw_fullload.csv"),
    include_str!("../../maps/diesel_157kw.toml"),
);

/// The committed engine map, compiled in.
pub fn embedded_engine_map() -> Result<EngineMap> {
    let (csv, fl, meta) = EMBEDDED_ENGINE;
    load_engine_map_from_str(csv, fl, meta, &PathBuf::from("maps/diesel_157kw.csv"))
}

/// Parses an engine map from its three texts; `csv_path` names the files in
/// errors. Refuses what the electric loader refuses (grid, holes, NaN) and:
/// efficiency outside (0, 0.5] where power is given (n > 0, 0 < T ≤ T_max(n)),
/// outside [0, 0.5] elsewhere; a full-load torque that is not finite and > 0;
/// a full-load power T_max(n)·ω that falls with speed (then the speeds able to
/// give a power are not one interval and the operating-point search is ill-posed).
pub fn load_engine_map_from_str(
    csv: &str,
    fullload: &str,
    meta: &str,
    csv_path: &Path,
) -> Result<EngineMap> {
    let (fl_path, meta_path) = super::format::companion_paths(csv_path);
    let meta = parse_engine_meta(meta, &meta_path)?;
    let points = parse_table(csv, csv_path, &["speed_rpm", "torque_nm", "efficiency"])?;
    let (speed_step, n_speed) = regular_axis(&points, 0, "speed_rpm", csv_path)?;
    let (torque_step, n_torque) = regular_axis(&points, 1, "torque_nm", csv_path)?;
    let grid = Grid {
        speed_step_rpm: speed_step,
        torque_step_nm: torque_step,
        n_speed,
        n_torque,
    };
    let torque_max_nm = parse_engine_fullload(fullload, &fl_path, &grid)?;
    check_engine_meta(&meta, &grid, &meta_path)?;

    let cells = place_points(&points, &grid, csv_path)?;
    let bound = super::format::EtaBound {
        max: ETA_ENGINE_MAX,
        what: "brake efficiency",
    };
    let eta = super::format::fill_eta(&cells, &grid, &torque_max_nm, csv_path, &bound)?;
    Ok(EngineMap {
        meta,
        grid,
        eta,
        torque_max_nm,
    })
}

fn parse_engine_meta(text: &str, path: &Path) -> Result<EngineMeta> {
    super::format::parse_map_toml(text, path)
}

fn check_engine_meta(m: &EngineMeta, grid: &Grid, path: &Path) -> Result<()> {
    let bad = |field: &str, v: f64, why: &str| Err(Error::input(path, 0, field, v, why));
    if m.component != "engine" {
        return Err(Error::input(
            path,
            0,
            "component",
            &m.component,
            "must be engine",
        ));
    }
    if !(m.reference_power_kw.is_finite() && m.reference_power_kw > 0.0) {
        return bad("reference_power_kw", m.reference_power_kw, "must be > 0");
    }
    let n_top = grid.max_speed_rpm() * (1.0 + 1e-9);
    if !(m.rated_speed_rpm > 0.0 && m.rated_speed_rpm <= n_top) {
        return bad(
            "rated_speed_rpm",
            m.rated_speed_rpm,
            "must be in (0, grid max speed]",
        );
    }
    if !(m.idle_speed_rpm >= 0.0 && m.idle_speed_rpm < m.rated_speed_rpm) {
        return bad(
            "idle_speed_rpm",
            m.idle_speed_rpm,
            "must be in [0, rated_speed_rpm)",
        );
    }
    if !(m.max_torque_nm > 0.0 && m.max_torque_nm <= grid.max_torque_nm() * (1.0 + 1e-9)) {
        return bad(
            "max_torque_nm",
            m.max_torque_nm,
            "must be in (0, grid max torque]",
        );
    }
    if !(m.fuel_lhv_mj_kg > 0.0 && m.fuel_lhv_mj_kg <= 100.0) {
        return bad("fuel_lhv_mj_kg", m.fuel_lhv_mj_kg, "must be in (0, 100]");
    }
    Ok(())
}

fn parse_engine_fullload(text: &str, path: &Path, grid: &Grid) -> Result<Vec<f64>> {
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
    let mut out: Vec<f64> = Vec::with_capacity(rows.len());
    let mut prev_power = 0.0;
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
        if !(t > 0.0 && t <= grid.max_torque_nm() * (1.0 + 1e-9)) {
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
        let power = t * n;
        if power < prev_power * (1.0 - 1e-6) {
            return Err(Error::input(
                path,
                *row,
                "torque_max_nm",
                t,
                format!(
                    "full-load power T_max·ω must not fall with speed (here {:.1} kW, {:.1} kW at the previous speed)",
                    power * PI / 30.0 / 1e3,
                    prev_power * PI / 30.0 / 1e3
                ),
            ));
        }
        prev_power = prev_power.max(power);
        out.push(t);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) {
        assert!((a - b).abs() <= tol, "{a} vs {b} (tol {tol})");
    }

    #[test]
    fn full_load_curve_by_hand() {
        let p = DieselParams::default();
        // below idle: T(800) = 0.7·900 = 630
        close(p.full_load_torque_nm(0.0), 630.0, 1e-9);
        close(p.full_load_torque_nm(800.0), 630.0, 1e-9);
        // 1100 rpm: x = 300/600 = 0.5; 900·(1 − 0.3·0.25) = 832.5
        close(p.full_load_torque_nm(1100.0), 832.5, 1e-9);
        close(p.full_load_torque_nm(1500.0), 900.0, 1e-9);
        // n_cp = 157000/900·30/π = 1665.82 rpm
        close(p.constant_power_speed_rpm(), 1665.8217, 1e-4);
        // rated: 157000/(2300·π/30) = 157000/240.855 = 651.843 N·m
        close(p.full_load_torque_nm(2300.0), 651.8433, 1e-4);
    }

    #[test]
    fn brake_efficiency_at_the_peak_torque_point_by_hand() {
        let p = DieselParams::default();
        // 1400 rpm, 900 N·m: p_me = 4π·900/6.8e-3·1e-5 = 16.6320 bar;
        // c_m = 2·0.127·1400/60 = 5.92667 m/s;
        // FMEP = 0.4 + 0.005·(60 + 7·16.6320) + 0.09·5.92667 + 0.0009·35.1254
        //      = 0.4 + 0.882120 + 0.533400 + 0.031613 = 1.847133 bar;
        // η = 0.46·16.6320/(16.6320 + 1.847133) = 0.414020; BSFC = 3.6e6/(43e3·0.41402) = 202.22 g/kWh
        close(p.bmep_bar(900.0), 16.6320, 1e-4);
        close(p.fmep_bar(1400.0, p.bmep_bar(900.0)), 1.847133, 1e-5);
        let e = p.brake_efficiency(1400.0, 900.0);
        close(e, 0.414020, 1e-5);
        close(bsfc_g_per_kwh(e, 43.0), 202.22, 0.01);
        assert_eq!(p.brake_efficiency(0.0, 900.0), 0.0);
        assert_eq!(p.brake_efficiency(1400.0, 0.0), 0.0);
    }

    #[test]
    fn generated_map_round_trips_through_its_files() {
        let m = project_engine_map();
        let (csv, fl, toml) = engine_map_texts(&m);
        let back = load_engine_map_from_str(&csv, &fl, &toml, Path::new("x.csv")).unwrap();
        assert_eq!(back.grid, m.grid);
        for (a, b) in back.eta.iter().zip(&m.eta) {
            assert!((a - b).abs() <= 5e-7);
        }
    }

    #[test]
    fn lookup_between_grid_points_is_bilinear() {
        let m = project_engine_map();
        // grid: Δn = 23 rpm, ΔT = 9 N·m; (60.25·23 rpm, 50.5·9 N·m): a = 0.25, b = 0.5
        let want = 0.75 * 0.5 * m.at(60, 50)
            + 0.25 * 0.5 * m.at(61, 50)
            + 0.75 * 0.5 * m.at(60, 51)
            + 0.25 * 0.5 * m.at(61, 51);
        close(m.lookup(60.25 * 23.0, 50.5 * 9.0).eta, want, 1e-12);
        // above the envelope: clamped and reported
        let l = m.lookup(2300.0, 800.0);
        assert!(l.clamped);
        close(l.eta, m.lookup(2300.0, m.torque_max(2300.0)).eta, 1e-12);
    }
}
