//! Efficiency maps on a regular (speed, torque) grid, the bilinear lookup that
//! CPU and GPU share, scaling to a rated power (docs/model.md §4).
//!
//! Index and weight formula (the WGSL twin `bilinear_lookup` does exactly this):
//!   u = clamp(n / Δn, 0, N_n − 1),  i = min(floor(u), N_n − 2),  a = u − i
//!   w = clamp(T / ΔT, 0, N_T − 1),  j = min(floor(w), N_T − 2),  b = w − j
//!   η = (1−a)(1−b)·η[i,j] + a(1−b)·η[i+1,j] + (1−a)b·η[i,j+1] + ab·η[i+1,j+1]
//! with η stored row-major by torque: η[i,j] = eta[j·N_n + i] (texture x = speed, y = torque).

use serde::{Deserialize, Serialize};

/// Electric machine technology of a motor (docs/model.md §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MachineType {
    Psm,
    Im,
}

impl MachineType {
    pub const ALL: [MachineType; 2] = [MachineType::Psm, MachineType::Im];
    pub fn as_str(self) -> &'static str {
        match self {
            MachineType::Psm => "psm",
            MachineType::Im => "im",
        }
    }
    pub fn index(self) -> usize {
        self as usize
    }
}

impl std::fmt::Display for MachineType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A regular grid starting at (0 rpm, 0 N·m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    pub speed_step_rpm: f64,
    pub torque_step_nm: f64,
    pub n_speed: usize,
    pub n_torque: usize,
}

impl Grid {
    pub fn speed_rpm(&self, i: usize) -> f64 {
        i as f64 * self.speed_step_rpm
    }
    pub fn torque_nm(&self, j: usize) -> f64 {
        j as f64 * self.torque_step_nm
    }
    pub fn max_speed_rpm(&self) -> f64 {
        self.speed_rpm(self.n_speed - 1)
    }
    pub fn max_torque_nm(&self) -> f64 {
        self.torque_nm(self.n_torque - 1)
    }
}

/// Continuous index clamped to the grid, its cell and the weight inside it.
#[inline]
pub fn grid_cell(x: f64, step: f64, n: usize) -> (usize, f64) {
    // max/min rather than clamp: no min ≤ max assertion in the hot loop; NaN → 0.
    let u = (x / step).max(0.0).min((n - 1) as f64);
    // u ∈ [0, n − 1] (NaN became 0 above), so truncation is floor and the
    // unchecked conversion is in range (no libm floor, no saturation checks).
    // SAFETY: u is finite and 0 ≤ u ≤ n − 1 < usize::MAX.
    let i = unsafe { u.to_int_unchecked::<usize>() }.min(n - 2);
    (i, u - i as f64)
}

/// Cell and weights of one lookup; shared by all maps on the same grid.
#[derive(Debug, Clone, Copy)]
pub struct Cell {
    pub i: usize,
    pub j: usize,
    pub a: f64,
    pub b: f64,
}

impl Grid {
    #[inline]
    pub fn cell(&self, speed_rpm: f64, torque_nm: f64) -> Cell {
        let (i, a) = grid_cell(speed_rpm, self.speed_step_rpm, self.n_speed);
        let (j, b) = grid_cell(torque_nm, self.torque_step_nm, self.n_torque);
        Cell { i, j, a, b }
    }
}

/// Descriptive data of a map (what made it, what it is rated for).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapMeta {
    /// e.g. "psm_motor", "im_inverter", "psm_gearbox_2".
    pub name: String,
    /// "motor", "inverter" or "gearbox".
    pub component: String,
    pub machine: MachineType,
    pub reference_power_kw: f64,
    pub base_speed_rpm: f64,
    pub max_speed_rpm: f64,
    pub max_torque_nm: f64,
    /// Gear count for gearbox maps, 0 otherwise.
    #[serde(default)]
    pub gears: u32,
    /// What generated it (model and parameter set, or "measured").
    pub generator: String,
}

/// One efficiency map with its full-load envelope on the grid's speed points.
#[derive(Debug, Clone, PartialEq)]
pub struct EffMap {
    pub meta: MapMeta,
    pub grid: Grid,
    /// η[i,j] = eta[j·n_speed + i].
    pub eta: Vec<f64>,
    /// T_max at each speed grid point.
    pub torque_max_nm: Vec<f64>,
}

/// Result of a lookup: the efficiency and whether the torque was clamped to the envelope.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lookup {
    pub eta: f64,
    pub clamped: bool,
}

impl EffMap {
    #[inline]
    pub fn at(&self, i: usize, j: usize) -> f64 {
        self.eta[j * self.grid.n_speed + i]
    }

    /// Bilinear interpolation in a precomputed cell.
    #[inline]
    pub fn bilinear(&self, c: Cell) -> f64 {
        let n = self.grid.n_speed;
        let k = c.j * n + c.i;
        let (r0, r1) = (&self.eta[k..k + 2], &self.eta[k + n..k + n + 2]);
        let (e00, e10, e01, e11) = (r0[0], r0[1], r1[0], r1[1]);
        (1.0 - c.a) * (1.0 - c.b) * e00
            + c.a * (1.0 - c.b) * e10
            + (1.0 - c.a) * c.b * e01
            + c.a * c.b * e11
    }

    /// Full-load torque at a speed, linear between grid speeds, clamped to [0, n_max].
    #[inline]
    pub fn torque_max(&self, speed_rpm: f64) -> f64 {
        let (i, a) = grid_cell(speed_rpm, self.grid.speed_step_rpm, self.grid.n_speed);
        (1.0 - a) * self.torque_max_nm[i] + a * self.torque_max_nm[i + 1]
    }

    /// η(n, |T|) with |T| clamped to the envelope; `clamped` reports it.
    pub fn lookup(&self, speed_rpm: f64, torque_nm: f64) -> Lookup {
        let tmax = self.torque_max(speed_rpm);
        let t = torque_nm.abs();
        let clamped = t > tmax;
        let c = self.grid.cell(speed_rpm.abs(), t.min(tmax));
        Lookup {
            eta: self.bilinear(c),
            clamped,
        }
    }

    /// The map scaled to a rated power: η_P(n, T) = η_ref(n, T/k), T_max,P = k·T_max,ref.
    pub fn scaled(&self, power_kw: f64) -> Scaled<'_> {
        Scaled {
            map: self,
            k: power_kw / self.meta.reference_power_kw,
        }
    }
}

/// A reference map seen at another rated power (docs/model.md §4, method paper Fig. 3).
#[derive(Debug, Clone, Copy)]
pub struct Scaled<'a> {
    pub map: &'a EffMap,
    pub k: f64,
}

impl Scaled<'_> {
    pub fn torque_max(&self, speed_rpm: f64) -> f64 {
        self.k * self.map.torque_max(speed_rpm)
    }
    pub fn lookup(&self, speed_rpm: f64, torque_nm: f64) -> Lookup {
        self.map.lookup(speed_rpm, torque_nm / self.k)
    }
}

#[cfg(test)]
pub(crate) fn test_map() -> EffMap {
    // 3 speeds × 3 torques, η = 0.5 + 0.001·n/100 + 0.01·T/10 at grid points.
    let grid = Grid {
        speed_step_rpm: 100.0,
        torque_step_nm: 10.0,
        n_speed: 3,
        n_torque: 3,
    };
    let mut eta = vec![0.0; 9];
    for j in 0..3 {
        for i in 0..3 {
            eta[j * 3 + i] = 0.5 + 0.001 * i as f64 + 0.01 * j as f64 + 0.1 * (i * j) as f64;
        }
    }
    EffMap {
        meta: MapMeta {
            name: "test".into(),
            component: "motor".into(),
            machine: MachineType::Psm,
            reference_power_kw: 10.0,
            base_speed_rpm: 100.0,
            max_speed_rpm: 200.0,
            max_torque_nm: 20.0,
            gears: 0,
            generator: "test".into(),
        },
        grid,
        eta,
        torque_max_nm: vec![20.0, 20.0, 10.0],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) {
        assert!((a - b).abs() < 1e-12, "{a} vs {b}");
    }

    #[test]
    fn lookup_at_grid_points_returns_the_stored_value() {
        let m = test_map();
        close(m.lookup(0.0, 0.0).eta, 0.5);
        close(m.lookup(100.0, 10.0).eta, 0.5 + 0.001 + 0.01 + 0.1);
        close(m.lookup(100.0, 20.0).eta, 0.5 + 0.001 + 0.02 + 0.2);
        close(m.lookup(200.0, 10.0).eta, 0.5 + 0.002 + 0.01 + 0.2);
    }

    #[test]
    fn lookup_between_grid_points_by_hand() {
        let m = test_map();
        // (50 rpm, 5 N·m): a = b = 0.5; corners 0.5, 0.501, 0.51, 0.611 → mean 0.5305.
        close(m.lookup(50.0, 5.0).eta, 0.5305);
        // (125, 12.5): i=1, a=0.25, j=1, b=0.25; corners 0.611, 0.712, 0.721, 0.922.
        let want = 0.75 * 0.75 * 0.611 + 0.25 * 0.75 * 0.712 + 0.75 * 0.25 * 0.721 + 0.0625 * 0.922;
        close(m.lookup(125.0, 12.5).eta, want);
    }

    #[test]
    fn out_of_envelope_torque_is_clamped_and_reported() {
        let m = test_map();
        // T_max(150) = 15; lookup at 30 N·m equals lookup at 15.
        let l = m.lookup(150.0, 30.0);
        assert!(l.clamped);
        close(l.eta, m.lookup(150.0, 15.0).eta);
        assert!(!m.lookup(150.0, 14.0).clamped);
        // generating torque uses |T|
        close(m.lookup(150.0, -12.0).eta, m.lookup(150.0, 12.0).eta);
    }

    #[test]
    fn scaling_stretches_the_torque_axis_only() {
        let m = test_map();
        let s = m.scaled(20.0); // k = 2
        close(s.k, 2.0);
        close(s.torque_max(50.0), 40.0);
        close(s.torque_max(150.0), 30.0);
        close(s.lookup(125.0, 25.0).eta, m.lookup(125.0, 12.5).eta);
    }
}
