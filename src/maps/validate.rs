//! Map figures and the comparison of a generated motor map with a published one.
//! The published maps' figures are committed in `maps/reference/` (a sampled
//! subgrid of each map and its full-load curve, with their source and licence
//! in its README) and compiled in; `maps info --reference DIR` reads the same
//! files from a folder instead, e.g. the full published grids. The reference
//! lists in-envelope points of its own grid; our map, scaled to the
//! reference's maximum torque, is evaluated there with the simulation's lookup.

use super::grid::{EffMap, MachineType};
use crate::error::{Error, Result};
use std::path::Path;

/// Published map each machine type is validated against.
pub fn reference_name(t: MachineType) -> &'static str {
    match t {
        MachineType::Psm => "PSM_M300_n16000_0.3",
        MachineType::Im => "ASM_M300_n12000_0.3",
    }
}

/// The committed reference figures of each published map: (efficiency CSV,
/// full-load CSV), in `maps/reference/`.
fn embedded_texts(t: MachineType) -> (&'static str, &'static str) {
    macro_rules! files {
        ($name:literal) => {
            (
                include_str!(concat!("../../maps/reference/", $name, "_efficiency.csv")),
                include_str!(concat!("../../maps/reference/", $name, "_fullload.csv")),
            )
        };
    }
    match t {
        MachineType::Psm => files!("PSM_M300_n16000_0.3"),
        MachineType::Im => files!("ASM_M300_n12000_0.3"),
    }
}

/// Highest efficiency at grid points inside the envelope above 1 % of max speed
/// and above zero torque: (η, speed rpm, torque N·m).
pub fn peak(m: &EffMap) -> (f64, f64, f64) {
    let g = &m.grid;
    let mut best = (0.0, 0.0, 0.0);
    for i in 0..g.n_speed {
        let n = g.speed_rpm(i);
        if n < 0.01 * g.max_speed_rpm() {
            continue;
        }
        for j in 1..g.n_torque {
            let t = g.torque_nm(j);
            if t <= m.torque_max_nm[i] + 1e-9 && m.at(i, j) > best.0 {
                best = (m.at(i, j), n, t);
            }
        }
    }
    best
}

/// A published map: its in-envelope points and full-load torque maximum.
#[derive(Debug, Clone)]
pub struct Reference {
    pub name: String,
    /// (speed rpm, torque N·m, η)
    pub points: Vec<(f64, f64, f64)>,
    pub max_speed_rpm: f64,
    pub max_torque_nm: f64,
}

/// The columns `cols` of CSV `text` as numbers; `path` names it in errors.
fn read_columns(text: &str, path: &Path, cols: &[&str]) -> Result<Vec<Vec<f64>>> {
    let mut rdr = csv::Reader::from_reader(text.as_bytes());
    let h = rdr
        .headers()
        .map_err(|e| Error::input(path, 0, "header", "", e.to_string()))?
        .clone();
    let idx: Vec<usize> = cols
        .iter()
        .map(|c| {
            h.iter()
                .position(|x| x == *c)
                .ok_or_else(|| Error::input(path, 0, *c, "", "missing column"))
        })
        .collect::<Result<_>>()?;
    let mut out = Vec::new();
    for (k, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(|e| Error::input(path, k + 1, "", "", e.to_string()))?;
        let mut v = Vec::new();
        for (c, &i) in cols.iter().zip(&idx) {
            let s = rec.get(i).unwrap_or("");
            v.push(
                s.parse::<f64>()
                    .map_err(|_| Error::input(path, k + 1, *c, s, "not a number"))?,
            );
        }
        out.push(v);
    }
    Ok(out)
}

impl Reference {
    /// `<name>_efficiency.csv` and `<name>_fullload.csv` from `dir`.
    pub fn load(dir: &Path, name: &str) -> Result<Reference> {
        let read = |suffix: &str| {
            let p = dir.join(format!("{name}_{suffix}.csv"));
            std::fs::read_to_string(&p)
                .map(|t| (t, p.clone()))
                .map_err(|e| Error::io(&p, e))
        };
        let (eff, eff_path) = read("efficiency")?;
        let (fl, fl_path) = read("fullload")?;
        Self::parse(name, (&eff, &eff_path), (&fl, &fl_path))
    }

    /// The committed figures of `t`'s published map (`maps/reference/`).
    pub fn embedded(t: MachineType) -> Result<Reference> {
        let name = reference_name(t);
        let (eff, fl) = embedded_texts(t);
        let at = |suffix: &str| Path::new("maps/reference").join(format!("{name}_{suffix}.csv"));
        Self::parse(name, (eff, &at("efficiency")), (fl, &at("fullload")))
    }

    /// A reference from its two CSV texts, each with the path errors name.
    fn parse(name: &str, eff: (&str, &Path), fullload: (&str, &Path)) -> Result<Reference> {
        let pts = read_columns(eff.0, eff.1, &["speed_rpm", "torque_nm", "efficiency"])?;
        let fl = read_columns(fullload.0, fullload.1, &["speed_rpm", "torque_max_nm"])?;
        let points: Vec<_> = pts.iter().map(|v| (v[0], v[1], v[2])).collect();
        Ok(Reference {
            name: name.into(),
            max_speed_rpm: points.iter().map(|p| p.0).fold(0.0, f64::max),
            max_torque_nm: fl.iter().map(|v| v[1]).fold(0.0, f64::max),
            points,
        })
    }

    /// Peak over points above 1 % of max speed (rows below carry placeholders).
    pub fn peak(&self) -> (f64, f64, f64) {
        self.points
            .iter()
            .filter(|p| p.0 >= 0.01 * self.max_speed_rpm)
            .fold(
                (0.0, 0.0, 0.0),
                |b, p| if p.2 > b.0 { (p.2, p.0, p.1) } else { b },
            )
    }
}

/// How a motor map compares with a published one.
#[derive(Debug, Clone, PartialEq)]
pub struct Validation {
    pub reference: String,
    /// Torque scale applied to our map: T_max,ref / T_max,ours.
    pub k: f64,
    pub peak_ref: (f64, f64, f64),
    pub peak_ours: (f64, f64, f64),
    /// Mean |η_ours − η_ref| over the common envelope (fraction, not points).
    pub mean_abs_diff: f64,
    pub max_abs_diff: f64,
    pub n_common: usize,
    /// Points within 1 point of each map's own peak, and their intersection over union.
    pub n_near_ref: usize,
    pub n_near_ours: usize,
    pub iou: f64,
}

/// Compares `m` with `r` on the reference's own grid points above 5 % of max speed
/// and max torque that lie inside both envelopes.
pub fn validate(m: &EffMap, r: &Reference) -> Validation {
    let k = r.max_torque_nm / m.meta.max_torque_nm;
    let s = m.scaled(m.meta.reference_power_kw * k);
    let peak_ref = r.peak();
    let peak_ours = peak(m);
    let mut sum = 0.0;
    let mut max = 0.0f64;
    let (mut n, mut a, mut b, mut both) = (0usize, 0usize, 0usize, 0usize);
    for &(sp, tq, e_ref) in &r.points {
        if sp < 0.05 * r.max_speed_rpm || tq < 0.05 * r.max_torque_nm {
            continue;
        }
        if sp > m.grid.max_speed_rpm() || tq > s.torque_max(sp) * (1.0 + 1e-9) {
            continue;
        }
        let e = s.lookup(sp, tq).eta;
        let d = (e - e_ref).abs();
        sum += d;
        max = max.max(d);
        n += 1;
        let in_ref = e_ref >= peak_ref.0 - 0.01;
        let in_ours = e >= peak_ours.0 - 0.01;
        a += in_ref as usize;
        b += in_ours as usize;
        both += (in_ref && in_ours) as usize;
    }
    let union = a + b - both;
    Validation {
        reference: r.name.clone(),
        k,
        peak_ref,
        peak_ours,
        mean_abs_diff: if n > 0 { sum / n as f64 } else { f64::NAN },
        max_abs_diff: max,
        n_common: n,
        n_near_ref: a,
        n_near_ours: b,
        iou: if union > 0 {
            both as f64 / union as f64
        } else {
            0.0
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::maps::grid::test_map;

    #[test]
    fn a_map_against_its_own_points_agrees_and_one_shifted_by_a_point_differs_by_it() {
        let m = test_map();
        // reference = the map's own grid points inside its envelope, max torque 20 = ours (k = 1)
        let mut points = Vec::new();
        for i in 0..3 {
            for j in 0..3 {
                if m.grid.torque_nm(j) <= m.torque_max_nm[i] {
                    points.push((m.grid.speed_rpm(i), m.grid.torque_nm(j), m.at(i, j)));
                }
            }
        }
        let r = Reference {
            name: "self".into(),
            points: points.clone(),
            max_speed_rpm: 200.0,
            max_torque_nm: 20.0,
        };
        let v = validate(&m, &r);
        assert_eq!(v.k, 1.0);
        // common: speeds ≥ 10 rpm and torques ≥ 1 N·m: (100,10), (100,20), (200,10) → 3
        assert_eq!(v.n_common, 3);
        assert!(v.mean_abs_diff < 1e-12);
        assert_eq!(v.iou, 1.0);
        // peak over n ≥ 2 rpm, T > 0 inside the envelope: η(100, 20) = 0.5 + 0.001 + 0.02 + 0.2 = 0.721
        assert!((v.peak_ours.0 - 0.721).abs() < 1e-12);
        let shifted = Reference {
            points: points.iter().map(|p| (p.0, p.1, p.2 - 0.01)).collect(),
            ..r
        };
        let v = validate(&m, &shifted);
        assert!((v.mean_abs_diff - 0.01).abs() < 1e-12);
    }
}
