//! Efficiency maps (docs/model.md §4): format, loader, generators, validation, plots.

pub mod engine;
pub mod format;
pub mod generate;
pub mod grid;
pub mod loss;
pub mod plot;
pub mod validate;

pub use engine::{EngineMap, EngineMeta};
pub use format::{load_map, load_map_from_str, map_texts, write_map};
pub use grid::{EffMap, Grid, Lookup, MachineType, MapMeta, Scaled};

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// The maps of one machine type, all on one grid so a lookup computes its cell once:
/// motor, inverter, and the gearbox with one and with two gears (over motor-side speed and torque).
#[derive(Debug, Clone, PartialEq)]
pub struct MachineMaps {
    pub motor: EffMap,
    pub inverter: EffMap,
    /// Index 0: single-speed gearbox, 1: two-speed gearbox.
    pub gearbox: [EffMap; 2],
    /// The four maps' values interleaved per grid point, [motor, inverter,
    /// gearbox 1, gearbox 2] (one cell, one cache line, as in the GPU's texture).
    pub interleaved: Vec<[f64; 4]>,
}

/// All maps the simulation uses, one set per machine type.
#[derive(Debug, Clone, PartialEq)]
pub struct Library {
    pub psm: MachineMaps,
    pub im: MachineMaps,
    /// The diesel's brake-efficiency map (the hybrid topologies).
    pub engine: engine::EngineMap,
}

impl Library {
    pub fn machine(&self, t: MachineType) -> &MachineMaps {
        match t {
            MachineType::Psm => &self.psm,
            MachineType::Im => &self.im,
        }
    }
}

/// File stems of a machine type's maps in `MachineMaps` order.
pub fn map_names(t: MachineType) -> [String; 4] {
    [
        format!("{t}_motor"),
        format!("{t}_inverter"),
        format!("{t}_gearbox_1"),
        format!("{t}_gearbox_2"),
    ]
}

/// Map `m` (from `p`) is the `component` (with `gears`) of a `t` machine.
fn check_role(t: MachineType, m: &EffMap, p: &Path, component: &str, gears: u32) -> Result<()> {
    let (_, toml) = format::companion_paths(p);
    if m.meta.machine != t {
        return Err(Error::input(
            toml,
            0,
            "machine",
            m.meta.machine,
            format!("expected {t}"),
        ));
    }
    if m.meta.component != component {
        return Err(Error::input(
            toml,
            0,
            "component",
            &m.meta.component,
            format!("expected {component}"),
        ));
    }
    if component == "gearbox" && m.meta.gears != gears {
        return Err(Error::input(
            toml,
            0,
            "gears",
            m.meta.gears,
            format!("expected {gears}"),
        ));
    }
    Ok(())
}

/// Map `m` (from `p`) has the grid, reference power and envelope of `first`.
fn check_same_set(m: &EffMap, p: &Path, first: &EffMap, first_path: &Path) -> Result<()> {
    let (_, toml) = format::companion_paths(p);
    let (a, b) = (&m.grid, &first.grid);
    let same = |x: f64, y: f64| (x - y).abs() <= 1e-9 * x.abs().max(y.abs());
    let against = format!(
        "differs from {} (the maps of one machine share one grid)",
        first_path.display()
    );
    if a.n_speed != b.n_speed || !same(a.speed_step_rpm, b.speed_step_rpm) {
        return Err(Error::input(
            p,
            0,
            "speed_rpm",
            format!("{} points, step {}", a.n_speed, a.speed_step_rpm),
            format!(
                "speed grid {against}: {} points, step {}",
                b.n_speed, b.speed_step_rpm
            ),
        ));
    }
    if a.n_torque != b.n_torque || !same(a.torque_step_nm, b.torque_step_nm) {
        return Err(Error::input(
            p,
            0,
            "torque_nm",
            format!("{} points, step {}", a.n_torque, a.torque_step_nm),
            format!(
                "torque grid {against}: {} points, step {}",
                b.n_torque, b.torque_step_nm
            ),
        ));
    }
    if !same(m.meta.reference_power_kw, first.meta.reference_power_kw) {
        return Err(Error::input(
            toml,
            0,
            "reference_power_kw",
            m.meta.reference_power_kw,
            format!(
                "reference power {against}: {}",
                first.meta.reference_power_kw
            ),
        ));
    }
    let (fl, _) = format::companion_paths(p);
    for (i, (x, y)) in m.torque_max_nm.iter().zip(&first.torque_max_nm).enumerate() {
        if (x - y).abs() > 1e-6 * y.abs().max(1.0) {
            return Err(Error::input(
                fl,
                i + 1,
                "torque_max_nm",
                x,
                format!("envelope {against}: {y}"),
            ));
        }
    }
    Ok(())
}

impl MachineMaps {
    /// Checks the four maps form one machine set: the right machine, component and
    /// gear count each, one grid, one reference power and one envelope.
    /// `paths` name the four CSV files in errors.
    pub fn new(t: MachineType, maps: [EffMap; 4], paths: [PathBuf; 4]) -> Result<MachineMaps> {
        let roles = [
            ("motor", 0),
            ("inverter", 0),
            ("gearbox", 1),
            ("gearbox", 2),
        ];
        let first = &maps[0];
        for ((m, p), (component, gears)) in maps.iter().zip(&paths).zip(roles) {
            check_role(t, m, p, component, gears)?;
            check_same_set(m, p, first, &paths[0])?;
        }
        let [motor, inverter, g1, g2] = maps;
        Ok(MachineMaps::from_parts(motor, inverter, [g1, g2]))
    }

    /// A machine set from maps already known to share one grid.
    pub fn from_parts(motor: EffMap, inverter: EffMap, gearbox: [EffMap; 2]) -> MachineMaps {
        let interleaved = (0..motor.eta.len())
            .map(|k| {
                [
                    motor.eta[k],
                    inverter.eta[k],
                    gearbox[0].eta[k],
                    gearbox[1].eta[k],
                ]
            })
            .collect();
        MachineMaps {
            motor,
            inverter,
            gearbox,
            interleaved,
        }
    }

    /// All four maps bilinearly interpolated in one cell (each channel exactly as
    /// [`EffMap::bilinear`]): [motor, inverter, gearbox 1, gearbox 2].
    #[inline]
    pub fn bilinear4(&self, c: grid::Cell) -> [f64; 4] {
        let n = self.motor.grid.n_speed;
        let k = c.j * n + c.i;
        let (r0, r1) = (
            &self.interleaved[k..k + 2],
            &self.interleaved[k + n..k + n + 2],
        );
        let w00 = (1.0 - c.a) * (1.0 - c.b);
        let w10 = c.a * (1.0 - c.b);
        let w01 = (1.0 - c.a) * c.b;
        let w11 = c.a * c.b;
        let (e00, e10, e01, e11) = (&r0[0], &r0[1], &r1[0], &r1[1]);
        let at = |q: usize| w00 * e00[q] + w10 * e10[q] + w01 * e01[q] + w11 * e11[q];
        [at(0), at(1), at(2), at(3)]
    }

    pub fn iter(&self) -> impl Iterator<Item = &EffMap> {
        [
            &self.motor,
            &self.inverter,
            &self.gearbox[0],
            &self.gearbox[1],
        ]
        .into_iter()
    }
}

macro_rules! embedded_map {
    ($name:literal) => {
        (
            $name,
            include_str!(concat!("../../maps/", $name, ".csv")),
            include_str!(concat!("../../maps/", $name, "_fullload.csv")),
            include_str!(concat!("../../maps/", $name, ".toml")),
        )
    };
}

/// The committed maps, compiled in: (stem, csv, fullload, toml).
const EMBEDDED: [(&str, &str, &str, &str); 8] = [
    embedded_map!("psm_motor"),
    embedded_map!("psm_inverter"),
    embedded_map!("psm_gearbox_1"),
    embedded_map!("psm_gearbox_2"),
    embedded_map!("im_motor"),
    embedded_map!("im_inverter"),
    embedded_map!("im_gearbox_1"),
    embedded_map!("im_gearbox_2"),
];

/// The committed texts of map `stem` (csv, full-load csv, sidecar toml), as
/// compiled in; None for an unknown stem.
pub fn embedded_sources(stem: &str) -> Option<(&'static str, &'static str, &'static str)> {
    EMBEDDED
        .iter()
        .find(|e| e.0 == stem)
        .map(|e| (e.1, e.2, e.3))
}

/// The engine map a `--maps` folder supplies (`diesel_157kw.csv`), or None:
/// then the built-in one runs, and the manifest and the summary say so.
pub fn engine_map_file(dir: &Path) -> Option<PathBuf> {
    let p = dir.join(format!("{}.csv", engine::ENGINE_MAP_NAME));
    p.exists().then_some(p)
}

impl Library {
    /// Loads the eight maps `<psm|im>_<motor|inverter|gearbox_1|gearbox_2>.csv` from `dir`.
    /// The engine map is `diesel_157kw.csv` of `dir` where it has one, else the embedded one.
    pub fn load_dir(dir: &Path) -> Result<Library> {
        let mut lib = Self::build(|stem| {
            let p = dir.join(format!("{stem}.csv"));
            Ok((format::load_map(&p)?, p))
        })?;
        if let Some(engine) = engine_map_file(dir) {
            lib.engine = engine::load_engine_map(&engine)?;
        }
        Ok(lib)
    }

    /// The maps committed in maps/, compiled into the binary.
    pub fn embedded() -> Result<Library> {
        Self::build(|stem| {
            let (_, csv, fl, toml) = EMBEDDED
                .iter()
                .find(|e| e.0 == stem)
                .expect("every map name is embedded");
            let p = PathBuf::from(format!("maps/{stem}.csv"));
            Ok((format::load_map_from_str(csv, fl, toml, &p)?, p))
        })
    }

    fn build(mut load: impl FnMut(&str) -> Result<(EffMap, PathBuf)>) -> Result<Library> {
        let mut machine = |t: MachineType| -> Result<MachineMaps> {
            let [a, b, c, d] = map_names(t).map(|s| load(&s));
            let (a, b, c, d) = (a?, b?, c?, d?);
            MachineMaps::new(t, [a.0, b.0, c.0, d.0], [a.1, b.1, c.1, d.1])
        };
        Ok(Library {
            psm: machine(MachineType::Psm)?,
            im: machine(MachineType::Im)?,
            engine: engine::embedded_engine_map()?,
        })
    }

    pub fn iter(&self) -> impl Iterator<Item = &EffMap> {
        self.psm.iter().chain(self.im.iter())
    }

    /// A map by file stem, e.g. "psm_gearbox_2".
    pub fn get(&self, name: &str) -> Option<&EffMap> {
        self.iter().find(|m| m.meta.name == name)
    }
}
