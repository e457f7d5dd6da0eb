//! Cycle synthesizer: raw 10 Hz recordings that stand in for the method
//! paper's recordings (docs/model.md §5, both tables), since published as the
//! TUM Agricultural Load Cycles (`cycle::tum`).
//!
//! A field operation is a row of passes (implement in work) joined by
//! headland turns (lifted, ≈ 5 km/h); the first turn has a stop, the cycle
//! starts at rest in work and ends at rest, lifted for the final stop. Transport is a
//! road climbing at 1.55 % (grades up to 1.75 %) with a 10.6 t trailer. The
//! seed drill's power harrow digs in at the start of the first pass with an
//! 80 kW PTO peak. The draft in work fluctuates along the distance as a seeded
//! Gaussian process ([`DraftVariation`]: soil heterogeneity and soil failure at
//! the tools), so the feasibility rule sees realistic draft peaks. The kinematics come from a smooth speed follower
//! (critically damped, 50 Hz internal step) with a power cap: where 103 kW
//! would not hold the speed (peaks of draft, uphill, accelerating the trailer)
//! the tractor slows down. The engine signals are physically consistent with
//! the loads: the slip is the one the tire model (§6) needs for the traction,
//! P_trac = F_gross·v_wheel and P_eng = (P_trac/η_T + P_pto/η_pto)/(1 − 0.137),
//! so that preprocessing inverts them. The in-work speed (the cruise speed
//! for transport), the load scales and the stop's length are solved for so
//! that distance, mean speed, in-work share and in-work loads match the tables.
//! All randomness is a seeded splitmix64; numbers are written with fixed
//! precision, so one seed always gives the same bytes.

use super::preprocess::{
    axle_tire_states, gross_traction_n, rolling_resistance_n, trailer_draft_n, PreprocessParams,
};
use super::recording::{load_from_str, meta_to_toml, samples_to_csv, CycleMeta, Recording, Sample};
use crate::model::tire::{traction_amplitude, wheel_speed_for_slip};
use crate::model::vehicle::{drag_force, slope_force};
use crate::params::{SimParams, SoilCoefficients, Tractor};
use crate::rng::SplitMix64;
use std::f64::consts::PI;

/// Seed of the committed reference cycles in `cycles/`.
pub const REFERENCE_SEED: u64 = 2025;
/// Rated power of the recorded diesel tractor; no synthesized engine signal exceeds it.
pub const ENGINE_RATED_W: f64 = 104e3;
/// The synthesized driver keeps the engine at or below this (1 kW below the
/// rating: the written engine signals are rounded).
const ENGINE_CAP_W: f64 = 103e3;
/// Engine reference torque written to the recordings (SPN 544).
pub const ENGINE_REF_TORQUE_NM: f64 = 600.0;
/// Headland-turn speed.
pub const TURN_SPEED_KMH: f64 = 5.0;

const DT: f64 = 0.02;
/// Longest run of a plan, s: far beyond any reference cycle (232 s).
const RUN_LIMIT_S: f64 = 3600.0;
const SUBSTEPS: usize = 5; // 10 Hz samples
const RAMP_SPEED_M: f64 = 8.0;
const RAMP_DRAFT_IN_M: f64 = 1.5;
const RAMP_DRAFT_OUT_M: f64 = 1.0;
const RAMP_PTO_M: f64 = 0.5;

/// Draft variation of the field operations (docs/model.md §5 has the sources):
/// disc harrow, seed drill combination, and the light draft of a spreader or
/// mower (skids and wheels).
pub const TILLAGE_DRAFT: DraftVariation = DraftVariation {
    cv: 0.20,
    correlation_m: 15.0,
};
pub const DRILL_DRAFT: DraftVariation = DraftVariation {
    cv: 0.12,
    correlation_m: 15.0,
};
pub const LIGHT_DRAFT: DraftVariation = DraftVariation {
    cv: 0.10,
    correlation_m: 15.0,
};

/// The five reference operations, in the reference order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Operation {
    Tillage,
    Fertilizing,
    SeedDrill,
    Mowing,
    Transport,
}

impl Operation {
    pub const ALL: [Operation; 5] = [
        Operation::Tillage,
        Operation::Fertilizing,
        Operation::SeedDrill,
        Operation::Mowing,
        Operation::Transport,
    ];

    /// Operation key (file stem, column names).
    pub fn key(self) -> &'static str {
        self.spec().key
    }

    pub fn from_key(key: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|o| o.key() == key)
    }

    /// Targets of docs/model.md §5 (Table 1) and the loads calibrated to the method
    /// paper's per-operation results for its design (issue 13; the values and
    /// what they were before are in cycles/README.md, "Calibration";
    /// `cargo run --release --example calibrate` solves them).
    pub fn spec(self) -> OpSpec {
        match self {
            Operation::Tillage => TILLAGE,
            Operation::Fertilizing => FERTILIZING,
            Operation::SeedDrill => SEED_DRILL,
            Operation::Mowing => MOWING,
            Operation::Transport => TRANSPORT,
        }
    }
}

const fn field(
    passes: usize,
    turn_m: f64,
    in_work_share: f64,
    draft_kn: f64,
    draft_var: DraftVariation,
    pto: Option<(f64, f64)>,
    pto_peak: Option<PtoPeak>,
) -> OpKind {
    OpKind::Field(FieldSpec {
        passes,
        turn_m,
        in_work_share,
        draft_kn,
        draft_var,
        pto,
        pto_peak,
    })
}

const TILLAGE: OpSpec = OpSpec {
    key: "tillage",
    description: "tillage with a disc harrow",
    distance_m: 638.0,
    mean_speed_kmh: 9.9,
    width_m: Some(3.0),
    cone_index_kpa: 900.0,
    time_share: 0.45,
    kind: field(3, 10.0, 0.90, 19.43, TILLAGE_DRAFT, None, None),
};

const FERTILIZING: OpSpec = OpSpec {
    key: "fertilizing",
    description: "fertilizing with a mounted spreader",
    distance_m: 319.0,
    mean_speed_kmh: 9.5,
    width_m: Some(15.0),
    cone_index_kpa: 700.0,
    time_share: 0.12,
    kind: field(2, 8.0, 0.90, 0.3, LIGHT_DRAFT, Some((2.5, 540.0)), None),
};

const SEED_DRILL: OpSpec = OpSpec {
    key: "seed_drill",
    description: "seed drill combination (power harrow and drill)",
    distance_m: 97.0,
    mean_speed_kmh: 6.8,
    width_m: Some(3.0),
    cone_index_kpa: 450.0,
    time_share: 0.10,
    kind: field(
        2,
        10.0,
        0.70,
        13.20,
        DRILL_DRAFT,
        Some((24.63, 1000.0)),
        Some(PtoPeak {
            peak_kw: 80.0,
            start_m: 0.5,
            length_m: 2.0,
        }),
    ),
};

const MOWING: OpSpec = OpSpec {
    key: "mowing",
    description: "mowing with front and rear mowers",
    distance_m: 272.0,
    mean_speed_kmh: 10.1,
    width_m: Some(8.3),
    cone_index_kpa: 1200.0,
    time_share: 0.15,
    kind: field(
        3,
        12.0,
        0.75,
        1.23,
        LIGHT_DRAFT,
        Some((15.51, 1000.0)),
        None,
    ),
};

const TRANSPORT: OpSpec = OpSpec {
    key: "transport",
    description: "transport with a 10.6 t trailer on a hilly farm road",
    distance_m: 711.0,
    mean_speed_kmh: 28.7,
    width_m: None,
    cone_index_kpa: 1800.0,
    time_share: 0.18,
    kind: OpKind::Road {
        trailer_mass_kg: 10_600.0,
        stop_s: 2.0,
        mean_grade: 0.0155,
        hill_grades: (0.0015, 0.0005),
    },
};

/// Targets of one reference operation.
#[derive(Debug, Clone, PartialEq)]
pub struct OpSpec {
    pub key: &'static str,
    pub description: &'static str,
    pub distance_m: f64,
    pub mean_speed_kmh: f64,
    pub width_m: Option<f64>,
    pub cone_index_kpa: f64,
    pub time_share: f64,
    pub kind: OpKind,
}

impl OpSpec {
    pub fn duration_s(&self) -> f64 {
        self.distance_m / (self.mean_speed_kmh / 3.6)
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum OpKind {
    Field(FieldSpec),
    /// Transport: trailer, and the stop before moving off (its length is solved).
    Road {
        trailer_mass_kg: f64,
        stop_s: f64,
        /// Mean grade of the road (net climb over the distance), tan θ.
        mean_grade: f64,
        /// Peak grades of the two hills on top of the mean.
        hill_grades: (f64, f64),
    },
}

/// A field operation: passes, turns and in-work loads.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldSpec {
    pub passes: usize,
    pub turn_m: f64,
    pub in_work_share: f64,
    /// Mean draft in work and its fluctuation along the distance.
    pub draft_kn: f64,
    pub draft_var: DraftVariation,
    /// Mean PTO power in work (kW, the peak below included) at a PTO speed (rpm).
    pub pto: Option<(f64, f64)>,
    /// A PTO power peak in the first pass (the implement digging in as the
    /// tractor moves off); it sets the PTO drive's size (docs/model.md §3).
    pub pto_peak: Option<PtoPeak>,
}

/// Draft fluctuation in work: a stationary Gaussian process over distance,
/// exponentially correlated (Ornstein–Uhlenbeck): the soil's heterogeneity
/// along a pass (docs/model.md §5 gives the sources, and why no part shorter
/// than a metre: a 10 Hz recording does not carry it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DraftVariation {
    /// Coefficient of variation of the draft (before the floor at
    /// [`DRAFT_FACTOR_MIN`], 4 σ below the mean for tillage).
    pub cv: f64,
    /// Correlation length, m.
    pub correlation_m: f64,
}

/// Grid of a draft path; far below the correlation length.
const DRAFT_FIELD_DX_M: f64 = 0.05;
/// Smallest draft factor: a Gaussian path can dip below zero, a draft cannot.
pub const DRAFT_FACTOR_MIN: f64 = 0.2;

/// One seeded sample path of a [`DraftVariation`]: the draft factor
/// (mean ≈ 1) on a fine distance grid, interpolated linearly.
struct DraftField {
    values: Vec<f64>,
}

impl DraftField {
    fn new(rng: &mut SplitMix64, length_m: f64, var: &DraftVariation) -> Self {
        let n = (length_m / DRAFT_FIELD_DX_M).ceil() as usize + 2;
        // exact discretisation of an Ornstein–Uhlenbeck path of unit variance
        let a = (-DRAFT_FIELD_DX_M / var.correlation_m).exp();
        let b = (1.0 - a * a).sqrt();
        let mut z = rng.normal();
        let mut values = Vec::with_capacity(n);
        for _ in 0..n {
            values.push((1.0 + var.cv * z).max(DRAFT_FACTOR_MIN));
            z = a * z + b * rng.normal();
        }
        Self { values }
    }

    fn at(&self, x: f64) -> f64 {
        let u = (x / DRAFT_FIELD_DX_M).max(0.0);
        let i = (u as usize).min(self.values.len() - 2);
        let f = (u - i as f64).min(1.0);
        self.values[i] + f * (self.values[i + 1] - self.values[i])
    }
}

/// A sin²-shaped PTO power peak over distance, at the start of the first pass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PtoPeak {
    /// Peak PTO power, kW.
    pub peak_kw: f64,
    /// Where it starts, from the start of the first pass, m.
    pub start_m: f64,
    /// Its length, m.
    pub length_m: f64,
}

impl PtoPeak {
    /// PTO power of the peak at distance x from the start of the first pass, W.
    pub fn power_w(&self, x: f64) -> f64 {
        let u = (x - self.start_m) / self.length_m;
        if (0.0..=1.0).contains(&u) {
            self.peak_kw * 1e3 * (PI * u).sin().powi(2)
        } else {
            0.0
        }
    }
}

/// A synthesized recording and the loads it was made from, sample by sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Synthesized {
    pub recording: Recording,
    /// Draft behind the tractor (implement, or trailer for transport), N.
    pub truth_draft_n: Vec<f64>,
    pub truth_pto_power_w: Vec<f64>,
}

/// The CSV and sidecar text of a recording (byte-stable).
pub fn recording_files(rec: &Recording) -> (String, String) {
    (samples_to_csv(&rec.samples), meta_to_toml(&rec.meta))
}

/// Sum of sines over distance, normalised to [−1, 1].
struct Wiggle {
    parts: Vec<(f64, f64, f64)>, // (amplitude, wavenumber, phase)
}

impl Wiggle {
    fn new(rng: &mut SplitMix64, wavelengths_m: &[f64]) -> Self {
        let mut parts: Vec<(f64, f64, f64)> = wavelengths_m
            .iter()
            .map(|&l| {
                let amp = rng.range(0.5, 1.0);
                let lambda = l * rng.range(0.8, 1.25);
                (amp, 2.0 * PI / lambda, rng.range(0.0, 2.0 * PI))
            })
            .collect();
        let sum: f64 = parts.iter().map(|p| p.0).sum();
        parts.iter_mut().for_each(|p| p.0 /= sum);
        Self { parts }
    }
    fn at(&self, x: f64) -> f64 {
        self.parts
            .iter()
            .map(|&(a, k, p)| a * (k * x + p).sin())
            .sum()
    }
}

/// Altitude as a sum of sinusoids with given peak grades: h(x) and θ(x).
struct Terrain {
    base_m: f64,
    /// Constant grade under the sinusoids (net climb), tan θ.
    mean_grade: f64,
    parts: Vec<(f64, f64, f64)>, // (grade amplitude, wavenumber, phase)
}

impl Terrain {
    fn altitude(&self, x: f64) -> f64 {
        self.base_m
            + self.mean_grade * x
            + self
                .parts
                .iter()
                .map(|&(g, k, p)| g / k * (k * x + p).sin())
                .sum::<f64>()
    }
    fn slope_rad(&self, x: f64) -> f64 {
        (self.mean_grade
            + self
                .parts
                .iter()
                .map(|&(g, k, p)| g * (k * x + p).cos())
                .sum::<f64>())
        .atan()
    }
}

/// The recorded tractor: solves the slip for the traction and gives the engine power.
struct Rig {
    tractor: Tractor,
    soil: SoilCoefficients,
    ci_kpa: f64,
    v_min: f64,
    trailer_kg: Option<f64>,
    pp: PreprocessParams,
}

#[derive(Debug, Clone, Copy)]
struct Load {
    v_wheel: f64,
    /// Implement or trailer draft.
    draft_n: f64,
    engine_w: f64,
}

impl Rig {
    fn load(&self, v: f64, a: f64, slope: f64, implement_n: f64, pto_w: f64) -> Load {
        let t = &self.tractor;
        let draft = implement_n
            + self
                .trailer_kg
                .map_or(0.0, |m| trailer_draft_n(m, self.pp.trailer_c_rr, slope, a));
        let pto_engine = pto_w / self.pp.eta_pto_f314;
        let standing = v == 0.0 && a == 0.0;
        let (v_wheel, p_trac) = if standing {
            (0.0, 0.0)
        } else {
            let air = drag_force(t, v);
            let states = axle_tire_states(t, &self.soil, self.ci_kpa, slope, draft, air, a);
            let f_req = draft + slope_force(t, slope) + air + t.mass_kg * a;
            let s = solve_slip(&states, f_req, &self.soil);
            let v_wheel = wheel_speed_for_slip(s, v, self.v_min);
            (v_wheel, gross_traction_n(&states, s, &self.soil) * v_wheel)
        };
        let engine_w =
            (p_trac.max(0.0) / self.pp.eta_t_f314 + pto_engine) / (1.0 - self.pp.aux_share);
        Load {
            v_wheel,
            draft_n: draft,
            engine_w,
        }
    }

    /// Largest acceleration ≤ `a_hi` that keeps the engine at the cap.
    fn accel_cap(&self, v: f64, slope: f64, implement_n: f64, pto_w: f64, a_hi: f64) -> f64 {
        let g = |a: f64| self.load(v, a, slope, implement_n, pto_w).engine_w - ENGINE_CAP_W;
        let (mut lo, mut hi) = (-3.0, a_hi);
        let (mut g_lo, mut g_hi) = (g(lo), g(hi));
        if g_lo >= 0.0 {
            return lo;
        }
        // Illinois regula falsi: the power is nearly linear in a.
        let mut side = 0;
        for _ in 0..60 {
            let a = (lo * g_hi - hi * g_lo) / (g_hi - g_lo);
            let ga = g(a);
            if ga.abs() < 1.0 || hi - lo < 1e-9 {
                return if ga <= 0.0 { a } else { lo };
            }
            if ga > 0.0 {
                hi = a;
                g_hi = ga;
                if side == 1 {
                    g_lo *= 0.5;
                }
                side = 1;
            } else {
                lo = a;
                g_lo = ga;
                if side == -1 {
                    g_hi *= 0.5;
                }
                side = -1;
            }
        }
        lo
    }
}

/// Slip at which Σ 2·F_w·(GT(s) − ρ(s)) = F_req, both axles at the same slip;
/// safeguarded Newton on [−0.5, 0.5], where the net traction rises with s.
fn solve_slip(states: &[(f64, f64); 2], f_req: f64, c: &SoilCoefficients) -> f64 {
    let f = |s: f64| gross_traction_n(states, s, c) - rolling_resistance_n(states, s, c) - f_req;
    let df = |s: f64| -> f64 {
        states
            .iter()
            .map(|&(fw, bn)| {
                2.0 * fw
                    * (traction_amplitude(bn, c) * c.gt_c * (-c.gt_c * s.abs()).exp()
                        - c.rr_b * s.signum() / bn.sqrt())
            })
            .sum()
    };
    let (mut lo, mut hi) = (-0.5, 0.5);
    if f(hi) <= 0.0 {
        return hi;
    }
    if f(lo) >= 0.0 {
        return lo;
    }
    let mut s = 0.0;
    for _ in 0..100 {
        let fs = f(s);
        if fs.abs() < 1e-7 {
            break;
        }
        if fs > 0.0 {
            hi = s;
        } else {
            lo = s;
        }
        let next = s - fs / df(s);
        s = if next > lo && next < hi {
            next
        } else {
            0.5 * (lo + hi)
        };
        if hi - lo < 1e-14 {
            break;
        }
    }
    s
}

/// Where the route is at distance x.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Leg {
    /// In work: pass start and end.
    Pass {
        start: f64,
        end: f64,
    },
    Turn,
    Road,
}

/// Everything one run of the kinematics needs.
struct Plan {
    rig: Rig,
    terrain: Terrain,
    legs: Vec<(f64, f64, Leg)>,
    /// Stop positions with their dwell (s); the last one is the end of the cycle.
    stops: Vec<(f64, f64)>,
    dwell_at_start_s: f64,
    v_low: f64,
    v_high: f64,
    follow_omega: f64,
    brake_decel: f64,
    draft_field: Option<DraftField>,
    pto_wiggle: Option<Wiggle>,
    draft_scale_n: f64,
    pto_scale_w: f64,
    pto_rpm: f64,
    /// PTO peak in the first pass (absolute, not scaled).
    pto_peak: Option<PtoPeak>,
    /// Engine speed while the PTO runs: PTO speed × this.
    pto_engine_ratio: f64,
}

/// One 10 Hz sample of the run, before it is written.
struct RawSample {
    t: f64,
    x: f64,
    v: f64,
    a: f64,
    in_work: bool,
}

struct Run {
    samples: Vec<RawSample>,
    in_work_s: f64,
    /// Time-weighted in-work means of the draft and PTO shapes (scale 1),
    /// and of the PTO peak (W).
    draft_shape_mean: f64,
    pto_shape_mean: f64,
    pto_peak_mean_w: f64,
    duration_s: f64,
}

/// The follower's state within [`Plan::run`].
struct Motion {
    t: f64,
    x: f64,
    v: f64,
    a: f64,
    step: usize,
    next_stop: usize,
    dwell_until: f64,
    /// Braking: start time, start speed, duration of the cosine profile.
    braking: Option<(f64, f64, f64)>,
}

/// Time in work and the time integrals of the draft and PTO shapes and the PTO peak.
#[derive(Default)]
struct WorkSums {
    in_work_s: f64,
    d_sum: f64,
    p_sum: f64,
    peak_sum: f64,
}

fn ramp(u: f64) -> f64 {
    u.clamp(0.0, 1.0)
}

impl Plan {
    fn leg(&self, x: f64) -> Leg {
        self.legs
            .iter()
            .find(|l| x < l.1)
            .map_or(self.legs.last().unwrap().2, |l| l.2)
    }

    fn v_des(&self, x: f64) -> f64 {
        match self.leg(x) {
            Leg::Pass { start, end } => {
                let r = ramp(((x - start).min(end - x)) / RAMP_SPEED_M);
                self.v_low + (self.v_high - self.v_low) * r
            }
            Leg::Turn => self.v_low,
            Leg::Road => self.v_high,
        }
    }

    /// Draft and PTO shapes (scale 1) and the PTO speed at x.
    fn work(&self, x: f64) -> (f64, f64, f64) {
        let Leg::Pass { start, end } = self.leg(x) else {
            return (0.0, 0.0, 0.0);
        };
        let d = self.draft_field.as_ref().map_or(0.0, |w| {
            ramp((x - start) / RAMP_DRAFT_IN_M).min(ramp((end - x) / RAMP_DRAFT_OUT_M)) * w.at(x)
        });
        let (p, n) = self.pto_wiggle.as_ref().map_or((0.0, 0.0), |w| {
            let r = ramp((x - start).min(end - x) / RAMP_PTO_M);
            (r * (1.0 + 0.05 * w.at(x)), r * self.pto_rpm)
        });
        (d, p, n)
    }

    /// PTO peak power at x (W): only in the first pass, where the PTO turns.
    fn pto_peak_w(&self, x: f64) -> f64 {
        match (self.pto_peak, self.legs.first()) {
            (Some(pk), Some(&(start, _, Leg::Pass { .. }))) => pk.power_w(x - start),
            _ => 0.0,
        }
    }

    fn loads_at(&self, x: f64) -> (f64, f64, f64, f64) {
        let (d, p, n) = self.work(x);
        let peak = if n > 0.0 { self.pto_peak_w(x) } else { 0.0 };
        (
            self.terrain.slope_rad(x),
            d * self.draft_scale_n,
            (p * self.pto_scale_w).max(peak),
            n,
        )
    }

    fn run(&self) -> Run {
        let mut samples = Vec::new();
        let mut m = Motion {
            t: 0.0,
            x: 0.0,
            v: 0.0,
            a: 0.0,
            step: 0,
            next_stop: 0,
            dwell_until: self.dwell_at_start_s,
            braking: None,
        };
        let mut sums = WorkSums::default();
        loop {
            // the implement is lifted for the final stop
            let final_stop = m.braking.is_some() && m.next_stop + 1 == self.stops.len();
            let in_work = matches!(self.leg(m.x), Leg::Pass { .. }) && !final_stop;
            if m.step.is_multiple_of(SUBSTEPS) {
                samples.push(RawSample {
                    t: m.t,
                    x: m.x,
                    v: m.v,
                    a: m.a,
                    in_work,
                });
            }
            // a plan the tractor cannot drive (stuck on a climb) ends here
            if m.next_stop == self.stops.len() || m.t > RUN_LIMIT_S {
                break;
            }
            if in_work {
                self.add_work(m.x, &mut sums);
            }
            let (v_new, a_new) = self.next_speed(&mut m);
            m.x += 0.5 * (m.v + v_new) * DT;
            m.v = v_new;
            m.a = a_new;
            m.step += 1;
            m.t = m.step as f64 * DT;
        }
        // end on a sample boundary, standing
        while !m.step.is_multiple_of(SUBSTEPS) {
            m.step += 1;
        }
        let t_end = m.step as f64 * DT;
        if samples.last().is_some_and(|s| s.t < t_end) {
            samples.push(RawSample {
                t: t_end,
                x: m.x,
                v: 0.0,
                a: 0.0,
                in_work: false,
            });
        }
        let WorkSums {
            in_work_s,
            d_sum,
            p_sum,
            peak_sum,
        } = sums;
        Run {
            samples,
            in_work_s,
            draft_shape_mean: d_sum / in_work_s.max(DT),
            pto_shape_mean: p_sum / in_work_s.max(DT),
            pto_peak_mean_w: peak_sum / in_work_s.max(DT),
            duration_s: t_end,
        }
    }

    /// One in-work step at x into the time-weighted sums.
    fn add_work(&self, x: f64, sums: &mut WorkSums) {
        let (d, p, n) = self.work(x);
        sums.in_work_s += DT;
        sums.d_sum += d * DT;
        // the scaled shape fills in where the peak is below it
        let peak = if n > 0.0 { self.pto_peak_w(x) } else { 0.0 };
        if peak > p * self.pto_scale_w {
            sums.peak_sum += peak * DT;
        } else {
            sums.p_sum += p * DT;
        }
    }

    /// Speed and acceleration at the end of the step: dwelling, braking for
    /// the next stop, or following the desired speed under the power cap.
    fn next_speed(&self, m: &mut Motion) -> (f64, f64) {
        let (t, x, v) = (m.t, m.x, m.v);
        if t < m.dwell_until {
            (0.0, 0.0)
        } else if let Some((t0, v0, tb)) = m.braking {
            let u = (t + DT - t0) / tb;
            if u >= 1.0 {
                m.braking = None;
                m.dwell_until = t + DT + self.stops[m.next_stop].1;
                m.next_stop += 1;
                (0.0, 0.0)
            } else {
                (
                    0.5 * v0 * (1.0 + (PI * u).cos()),
                    -0.5 * v0 * PI / tb * (PI * u).sin(),
                )
            }
        } else if x + PI * v * v / (4.0 * self.brake_decel) >= self.stops[m.next_stop].0 {
            // cosine stop: v(τ) = v0·(1 + cos πτ/T)/2 covers v0·T/2 with peak decel a_b
            let tb = (PI * v / (2.0 * self.brake_decel)).max(DT);
            m.braking = Some((t, v, tb));
            let u = DT / tb;
            (
                0.5 * v * (1.0 + (PI * u).cos()),
                -0.5 * v * PI / tb * (PI * u).sin(),
            )
        } else {
            self.follow(x, v, m.a)
        }
    }

    /// The critically damped follower, its acceleration capped so that the
    /// engine stays at or below [`ENGINE_CAP_W`].
    fn follow(&self, x: f64, v: f64, a: f64) -> (f64, f64) {
        let w = self.follow_omega;
        let a_f = a + DT * (w * w * (self.v_des(x) - v) - 2.0 * w * a);
        // the cap holds where the sample is written: at the step's end
        // (speed and loads there; at low speed and on the PTO peak the
        // power changes much within a step)
        let mut a_new = a_f;
        for _ in 0..4 {
            let v_end = (v + 0.5 * (a + a_new) * DT).max(0.0);
            let (slope, draft, pto, _) = self.loads_at(x + 0.5 * (v + v_end) * DT);
            if self.rig.load(v_end, a_new, slope, draft, pto).engine_w <= ENGINE_CAP_W {
                break;
            }
            a_new = self.rig.accel_cap(v_end, slope, draft, pto, a_new);
        }
        ((v + 0.5 * (a + a_new) * DT).max(0.0), a_new)
    }

    fn engine_speed_rpm(&self, v: f64, in_work: bool, engine_w: f64) -> f64 {
        let base = if self.rig.trailer_kg.is_some() {
            1300.0 + 600.0 * (v / 10.0).min(1.0)
        } else if in_work && self.pto_rpm > 0.0 {
            // hand throttle at the PTO's rated speed
            self.pto_engine_ratio * self.pto_rpm
        } else if in_work {
            1950.0
        } else {
            850.0 + 1050.0 * (v / (TURN_SPEED_KMH / 3.6)).min(1.0)
        };
        // governor droop, and never above 90 % of the reference torque
        let droop = 80.0 * engine_w / ENGINE_RATED_W;
        let floor = 60.0 * engine_w / (2.0 * PI * 0.9 * ENGINE_REF_TORQUE_NM);
        (base - droop).max(floor).clamp(800.0, 2200.0)
    }

    /// Writes the run as a recording (through the CSV text, so the recording
    /// holds exactly the written numbers) with its truth.
    fn finish(&self, run: &Run, meta: CycleMeta) -> Synthesized {
        let mut rows = Vec::with_capacity(run.samples.len());
        let mut truth_draft = Vec::with_capacity(run.samples.len());
        let mut truth_pto = Vec::with_capacity(run.samples.len());
        for s in &run.samples {
            let (slope, draft, pto_w, pto_rpm) = self.loads_at(s.x);
            let (draft, pto_w, pto_rpm) = if s.in_work {
                (draft, pto_w, pto_rpm)
            } else {
                (0.0, 0.0, 0.0)
            };
            let load = self.rig.load(s.v, s.a, slope, draft, pto_w);
            let n_eng =
                (self.engine_speed_rpm(s.v, s.in_work, load.engine_w) * 10.0).round() / 10.0;
            let pct = 100.0 * load.engine_w * 60.0 / (2.0 * PI * n_eng * ENGINE_REF_TORQUE_NM);
            rows.push(Sample {
                time_s: s.t,
                engine_speed_rpm: n_eng,
                engine_ref_torque_nm: ENGINE_REF_TORQUE_NM,
                engine_torque_pct: pct,
                ground_speed_kmh: s.v * 3.6,
                wheel_speed_kmh: load.v_wheel * 3.6,
                distance_m: s.x,
                // the hitch sensor does not see a trailer on the drawbar
                rear_draft_kn: if self.rig.trailer_kg.is_some() {
                    0.0
                } else {
                    draft / 1e3
                },
                pto_speed_rpm: pto_rpm,
                hitch_in_work: s.in_work,
                altitude_m: self.terrain.altitude(s.x),
            });
            truth_draft.push(load.draft_n);
            truth_pto.push(pto_w);
        }
        let name = format!("{}.csv", meta.operation);
        let csv = samples_to_csv(&rows);
        let toml = meta_to_toml(&meta);
        let recording = load_from_str(&name, &csv, &toml)
            .unwrap_or_else(|e| panic!("synthesized {name} does not read back: {e}"));
        Synthesized {
            recording,
            truth_draft_n: truth_draft,
            truth_pto_power_w: truth_pto,
        }
    }
}

/// Secant iteration on a scalar with a positive, monotone response.
fn solve_speed(mut f: impl FnMut(f64) -> f64, v0: f64) -> f64 {
    let (mut x0, mut f0) = (v0, f(v0));
    let mut x1 = v0 * 1.05;
    let mut f1 = f(x1);
    for _ in 0..20 {
        if f1.abs() < 0.02 || (f1 - f0).abs() < 1e-12 {
            break;
        }
        let x2 = (x1 - f1 * (x1 - x0) / (f1 - f0)).clamp(0.5 * x1, 2.0 * x1);
        x0 = x1;
        f0 = f1;
        x1 = x2;
        f1 = f(x1);
    }
    x1
}

/// A raw 10 Hz recording of a reference operation (see the module docs).
pub fn synthesize(op: Operation, seed: u64) -> Synthesized {
    synthesize_spec(op, &op.spec(), seed)
}

/// A raw 10 Hz recording of `op` made to another spec (the calibration varies
/// the loads); the seed stream is the operation's, as in [`synthesize`].
pub fn synthesize_spec(op: Operation, spec: &OpSpec, seed: u64) -> Synthesized {
    let mut rng = SplitMix64::new(seed ^ (0xA076_1D64_78BD_642F_u64.wrapping_mul(op as u64 + 1)));
    let source = format!(
        "synthesized by `tractor-sweep cycles synth --seed {seed}`: a calibrated stand-in for \
         the method paper's recordings (docs/model.md section 5), not a measurement; the \
         recordings are public as the TUM Agricultural Load Cycles (Götz, Kusuma, Dörfler, \
         Lienkamp, Data in Brief 60 (2025) 111494; doi 10.5281/zenodo.14619787; CC BY 4.0), \
         which `tractor-sweep cycles from-tum` imports"
    );
    let meta = |trailer| CycleMeta {
        operation: spec.key.to_string(),
        description: spec.description.to_string(),
        width_m: spec.width_m,
        cone_index_kpa: spec.cone_index_kpa,
        time_share: spec.time_share,
        trailer_mass_kg: trailer,
        source: source.clone(),
        limits: Default::default(),
        import: None,
    };
    match &spec.kind {
        OpKind::Field(f) => {
            let plan = field_plan(spec, f, &mut rng);
            plan.finish(&plan.run(), meta(None))
        }
        OpKind::Road {
            trailer_mass_kg, ..
        } => {
            let plan = road_plan(spec, &mut rng);
            plan.finish(&plan.run(), meta(Some(*trailer_mass_kg)))
        }
    }
}

/// The recorded tractor on a cycle's soil.
fn rig(spec: &OpSpec, trailer_kg: Option<f64>) -> Rig {
    let sim = SimParams::default();
    Rig {
        tractor: Tractor::default(),
        soil: sim.soil,
        ci_kpa: spec.cone_index_kpa,
        v_min: sim.v_min_mps,
        trailer_kg,
        pp: PreprocessParams::default(),
    }
}

/// Passes and turns of a field operation, from the start.
fn field_legs(spec: &OpSpec, f: &FieldSpec) -> (Vec<(f64, f64, Leg)>, f64) {
    let turns = f.passes - 1;
    let pass_m = (spec.distance_m - turns as f64 * f.turn_m) / f.passes as f64;
    let mut legs = Vec::new();
    let mut x = 0.0;
    for i in 0..f.passes {
        let pass = Leg::Pass {
            start: x,
            end: x + pass_m,
        };
        legs.push((x, x + pass_m, pass));
        x += pass_m;
        if i < turns {
            legs.push((x, x + f.turn_m, Leg::Turn));
            x += f.turn_m;
        }
    }
    (legs, pass_m)
}

/// A field operation's plan with its in-work speed, load scales and stop solved.
fn field_plan(spec: &OpSpec, f: &FieldSpec, rng: &mut SplitMix64) -> Plan {
    let duration = spec.duration_s();
    let terrain = Terrain {
        base_m: rng.range(280.0, 340.0),
        mean_grade: 0.0,
        parts: vec![
            (
                0.008,
                2.0 * PI / rng.range(80.0, 140.0),
                rng.range(0.0, 2.0 * PI),
            ),
            (
                0.003,
                2.0 * PI / rng.range(30.0, 50.0),
                rng.range(0.0, 2.0 * PI),
            ),
        ],
    };
    let draft_field = Some(DraftField::new(rng, spec.distance_m, &f.draft_var));
    let pto_wiggle = f.pto.map(|_| Wiggle::new(rng, &[4.0, 9.0, 17.0]));
    let (legs, pass_m) = field_legs(spec, f);
    let first_turn_mid = pass_m + 0.5 * f.turn_m;
    let (pto_w, pto_rpm) = f.pto.map_or((0.0, 0.0), |(kw, rpm)| (kw * 1e3, rpm));
    let mut plan = Plan {
        rig: rig(spec, None),
        terrain,
        legs,
        stops: vec![(first_turn_mid, 0.0), (spec.distance_m, 0.0)],
        dwell_at_start_s: 0.0,
        v_low: TURN_SPEED_KMH / 3.6,
        v_high: 0.0,
        follow_omega: 1.5,
        brake_decel: 1.2,
        draft_field,
        pto_wiggle,
        draft_scale_n: f.draft_kn * 1e3,
        pto_scale_w: pto_w,
        pto_rpm,
        pto_peak: f.pto_peak,
        pto_engine_ratio: if pto_rpm < 800.0 { 3.5 } else { 1.95 },
    };
    let in_work_target = f.in_work_share * duration;
    let in_work_m = f.passes as f64 * pass_m;
    let v_work = solve_speed(
        |v| {
            plan.v_high = v;
            let r = plan.run();
            // keep the in-work means at the table's values
            plan.draft_scale_n = f.draft_kn * 1e3 / r.draft_shape_mean;
            if f.pto.is_some() {
                plan.pto_scale_w = (pto_w - r.pto_peak_mean_w) / r.pto_shape_mean;
            }
            r.in_work_s - in_work_target
        },
        in_work_m / in_work_target,
    );
    plan.v_high = v_work;
    let dwell = duration - plan.run().duration_s;
    assert!(
        dwell >= 0.0,
        "{}: the plan is too slow for {} km/h",
        spec.key,
        spec.mean_speed_kmh
    );
    plan.stops[0].1 = dwell;
    plan
}

/// The transport's plan with its cruise speed and the stop before moving off solved.
fn road_plan(spec: &OpSpec, rng: &mut SplitMix64) -> Plan {
    let OpKind::Road {
        trailer_mass_kg,
        stop_s,
        mean_grade,
        hill_grades,
    } = &spec.kind
    else {
        unreachable!("road_plan of a field operation")
    };
    // grade ≤ mean + hills: hills at 200 m and 600 m, a dip at 400 m
    let k1 = 2.0 * PI / 400.0;
    let terrain = Terrain {
        base_m: rng.range(280.0, 340.0),
        mean_grade: *mean_grade,
        parts: vec![
            (hill_grades.0, k1, -k1 * 100.0),
            (
                hill_grades.1,
                2.0 * PI / rng.range(120.0, 180.0),
                rng.range(0.0, 2.0 * PI),
            ),
        ],
    };
    let mut plan = Plan {
        rig: rig(spec, Some(*trailer_mass_kg)),
        terrain,
        legs: vec![(0.0, spec.distance_m, Leg::Road)],
        stops: vec![(spec.distance_m, 0.0)],
        dwell_at_start_s: 0.0,
        v_low: 0.0,
        v_high: 0.0,
        follow_omega: 0.4,
        brake_decel: 1.5,
        draft_field: None,
        pto_wiggle: None,
        draft_scale_n: 0.0,
        pto_scale_w: 0.0,
        pto_rpm: 0.0,
        pto_peak: None,
        pto_engine_ratio: 1.0,
    };
    let duration = spec.duration_s();
    let moving_target = duration - stop_s;
    let v_cruise = solve_speed(
        |v| {
            plan.v_high = v;
            plan.run().duration_s - moving_target
        },
        spec.distance_m / moving_target,
    );
    plan.v_high = v_cruise;
    plan.dwell_at_start_s = duration - plan.run().duration_s;
    assert!(plan.dwell_at_start_s >= 0.0, "transport plan too slow");
    plan
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_reference_values() {
        // first outputs of splitmix64 seeded with 0 (Vigna's reference implementation)
        let mut r = SplitMix64::new(0);
        assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn draft_field_has_the_variation_and_correlation_of_its_spec() {
        let var = TILLAGE_DRAFT;
        let mut rng = SplitMix64::new(5);
        let length = 30_000.0;
        let f = DraftField::new(&mut rng, length, &var);
        let dx = 0.5;
        let v: Vec<f64> = (0..(length / dx) as usize)
            .map(|i| f.at(i as f64 * dx))
            .collect();
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let var_s = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        // 2000 correlation lengths of 15 m: the sample moments within a few per cent
        assert!((mean - 1.0).abs() < 0.02, "{mean}");
        assert!(
            (var_s.sqrt() / var.cv - 1.0).abs() < 0.06,
            "{}",
            var_s.sqrt()
        );
        // exponential correlation: e⁻¹ at one correlation length, e⁻² at two
        for k in [1.0, 2.0] {
            let lag = (k * var.correlation_m / dx) as usize;
            let acf = (0..v.len() - lag)
                .map(|i| (v[i] - mean) * (v[i + lag] - mean))
                .sum::<f64>()
                / ((v.len() - lag) as f64 * var_s);
            assert!((acf - (-k).exp()).abs() < 0.06, "lag {k}: acf {acf}");
        }
        assert!(v.iter().all(|&x| x >= DRAFT_FACTOR_MIN));
    }

    #[test]
    fn slip_solve_balances_the_forces() {
        let t = Tractor::default();
        let c = SoilCoefficients::MODEL;
        let st = axle_tire_states(&t, &c, 900.0, 0.0, 17e3, 0.0, 0.0);
        let s = solve_slip(&st, 17e3, &c);
        let net = gross_traction_n(&st, s, &c) - rolling_resistance_n(&st, s, &c);
        assert!((net - 17e3).abs() < 1e-3, "{net}");
        assert!(s > 0.0 && s < 0.2, "{s}");
        // a braking force needs negative slip
        let s = solve_slip(&st, -5e3, &c);
        assert!(s < 0.0);
    }

    #[test]
    fn terrain_slope_is_the_altitude_derivative() {
        let tr = Terrain {
            base_m: 300.0,
            mean_grade: 0.0,
            parts: vec![
                (0.015, 2.0 * PI / 400.0, 0.3),
                (0.005, 2.0 * PI / 150.0, 1.0),
            ],
        };
        for x in [0.0, 50.0, 123.0, 400.0] {
            let num = (tr.altitude(x + 1e-3) - tr.altitude(x - 1e-3)) / 2e-3;
            assert!((tr.slope_rad(x).tan() - num).abs() < 1e-8);
            assert!(tr.slope_rad(x).tan().abs() <= 0.02 + 1e-12);
        }
    }
}
