//! The Python package's native module: the library's `Study` behind four
//! functions. Tables come back as typed columns (raw little-endian buffers
//! and validity bitmaps) that `tractor_sweep/_arrow.py` wraps into a pyarrow
//! Table without copying or formatting; errors are `TractorSweepError` with
//! the library's message.

use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList, PyTuple};
use serde::de::{value::StrDeserializer, IntoDeserializer};
use serde::Deserialize;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use tractor_sweep::gpu::BackendChoice;
use tractor_sweep::maps::MachineType;
use tractor_sweep::params::TireModelKind;
use tractor_sweep::report::{self, trace, Cell, Table};
use tractor_sweep::space::{Candidate, Topology};
use tractor_sweep::study::{Progress, Study};
use tractor_sweep::sweep::run::Backend;
use tractor_sweep::sweep::Sources;

pyo3::create_exception!(
    _native,
    TractorSweepError,
    PyException,
    "An input or a run refused by tractor-sweep (the message names the file, field and value)."
);

fn fail(e: impl std::fmt::Display) -> PyErr {
    TractorSweepError::new_err(e.to_string())
}

/// A library error with its causes, as the command line prints it.
fn refused(e: tractor_sweep::Error) -> PyErr {
    let mut text = e.to_string();
    let mut cause = std::error::Error::source(&e);
    while let Some(c) = cause {
        text.push_str(&format!(": {c}"));
        cause = c.source();
    }
    fail(text)
}

/// A name from the config's vocabulary (`axle_individual`, `psm`, `lugre`, …),
/// refused with the accepted names.
fn named<'de, T: Deserialize<'de>>(field: &str, value: &'de str) -> PyResult<T> {
    let d: StrDeserializer<'de, serde::de::value::Error> = value.into_deserializer();
    T::deserialize(d).map_err(|e| fail(format!("{field}: value '{value}': {e}")))
}

/// The inputs a call names; the embedded defaults where it names none.
#[derive(FromPyObject, Default)]
#[pyo3(from_item_all)]
struct Inputs {
    config: Option<PathBuf>,
    cycles: Option<Vec<PathBuf>>,
    maps: Option<PathBuf>,
    dt_s: Option<f64>,
    tire_model: Option<String>,
    slip_control: Option<bool>,
}

impl Inputs {
    fn sources(&self) -> PyResult<Sources> {
        let tire_model = match &self.tire_model {
            Some(t) => Some(named::<TireModelKind>("tire_model", t)?),
            None => None,
        };
        Ok(Sources {
            config: self.config.clone(),
            cycles: self.cycles.clone().unwrap_or_default(),
            maps: self.maps.clone(),
            dt_s: self.dt_s,
            tire_model,
            slip_control: self.slip_control.unwrap_or(false),
            ..Sources::default()
        })
    }
    fn study(&self, py: Python<'_>) -> PyResult<Study> {
        let sources = self.sources()?;
        py.detach(|| Study::load(sources)).map_err(refused)
    }
}

/// The loaded inputs of a config (`tractor_sweep.Study`): loaded and checked
/// once, then swept, evaluated or simulated as often as asked.
#[pyclass(name = "Study", module = "tractor_sweep._native", frozen)]
struct PyStudy {
    study: Study,
    /// The backend each (choice, adapter) gave on its first `evaluate`, kept
    /// for the next batches (an optimiser's loop probes adapters once).
    backends: Mutex<Vec<(BackendKey, Arc<Backend>)>>,
}

type BackendKey = (BackendChoice, Option<String>);

impl PyStudy {
    fn backend_for(
        &self,
        choice: BackendChoice,
        adapter: Option<String>,
        candidates: &[Candidate],
        progress: &dyn Progress,
    ) -> tractor_sweep::Result<Arc<Backend>> {
        let mut kept = self.backends.lock().unwrap_or_else(|p| p.into_inner());
        let key = (choice, adapter);
        if let Some((_, b)) = kept.iter().find(|(k, _)| *k == key) {
            return Ok(b.clone());
        }
        let b = Arc::new(
            self.study
                .backend(choice, key.1.as_deref(), candidates, progress)?,
        );
        kept.push((key, b.clone()));
        Ok(b)
    }
}

#[pymethods]
impl PyStudy {
    #[new]
    fn new(py: Python<'_>, inputs: Inputs) -> PyResult<Self> {
        Ok(PyStudy {
            study: inputs.study(py)?,
            backends: Mutex::new(Vec::new()),
        })
    }
    /// The cycles' names, in the order of the per-cycle columns.
    fn cycles(&self) -> Vec<String> {
        self.study
            .prepared
            .cycles
            .iter()
            .map(|c| c.name.clone())
            .collect()
    }
    /// The number of candidates in the design space.
    fn size(&self) -> usize {
        self.study.inputs.candidates.len()
    }
}

fn backend(name: &str) -> PyResult<BackendChoice> {
    match name {
        "auto" => Ok(BackendChoice::Auto),
        "gpu" => Ok(BackendChoice::Gpu),
        "cpu" => Ok(BackendChoice::Cpu),
        _ => Err(fail(format!(
            "backend: value '{name}': must be 'auto', 'gpu' or 'cpu'"
        ))),
    }
}

/// Notes and lane counts of a run: notes to stderr, lanes as a bar on stderr
/// when asked (drawn at most every 1 %, from whichever thread advances).
struct Bar {
    show: bool,
    total: AtomicUsize,
    done: AtomicUsize,
    drawn: AtomicUsize,
}

impl Bar {
    fn new(show: bool) -> Self {
        Bar {
            show,
            total: AtomicUsize::new(0),
            done: AtomicUsize::new(0),
            drawn: AtomicUsize::new(0),
        }
    }
}

impl Progress for Bar {
    fn note(&self, line: &str) {
        if self.show {
            eprintln!("{line}");
        }
    }
    fn start(&self, lanes: usize, resumed: usize, _: f64) {
        self.total.store(lanes, Ordering::Relaxed);
        self.done.store(resumed, Ordering::Relaxed);
    }
    fn advance(&self, lanes: usize) {
        let done = self.done.fetch_add(lanes, Ordering::Relaxed) + lanes;
        let total = self.total.load(Ordering::Relaxed).max(1);
        // Every 1 % on a terminal (redrawn in place), every 10 % in a log.
        let tty = std::io::stderr().is_terminal();
        let step = if tty { 1 } else { 10 };
        let pct = (100 * done / total).min(100) / step * step;
        if self.show && self.drawn.fetch_max(pct + 1, Ordering::Relaxed) < pct + 1 {
            let (start, end) = if tty { ("\r", "") } else { ("", "\n") };
            eprint!("{start}{pct:3} % of {total} lanes{end}");
        }
    }
    fn finish(&self) {
        if self.show && self.drawn.load(Ordering::Relaxed) > 0 && std::io::stderr().is_terminal() {
            eprintln!();
        }
    }
}

/// One column as the Python side builds it: (name, kind, length, data,
/// validity bitmap or None). Kinds: "f64", "i64" (little-endian buffers),
/// "bool" (a bitmap), "str" (a list of str or None).
fn column<'py>(py: Python<'py>, name: &str, cells: &[&Cell]) -> PyResult<Bound<'py, PyTuple>> {
    let n = cells.len();
    let valid: Vec<bool> = cells.iter().map(|c| !matches!(c, Cell::Empty)).collect();
    let has = |f: fn(&Cell) -> bool| cells.iter().any(|c| f(c));
    let bitmap = |bits: &mut dyn Iterator<Item = bool>| {
        let mut b = vec![0u8; n.div_ceil(8)];
        for (i, x) in bits.enumerate() {
            b[i / 8] |= u8::from(x) << (i % 8);
        }
        b
    };
    let validity: Option<Vec<u8>> =
        (!valid.iter().all(|&v| v)).then(|| bitmap(&mut valid.iter().copied()));
    let validity = validity.map(|v| PyBytes::new(py, &v).into_any());
    let (kind, data): (&str, Bound<'py, PyAny>) = if has(|c| matches!(c, Cell::Text(_))) {
        let texts: Vec<Option<String>> = cells
            .iter()
            .map(|c| (!matches!(c, Cell::Empty)).then(|| c.to_csv()))
            .collect();
        ("str", PyList::new(py, texts)?.into_any())
    } else if has(|c| matches!(c, Cell::Float(_))) || !has(|c| !matches!(c, Cell::Empty)) {
        let mut bytes = Vec::with_capacity(8 * n);
        for c in cells {
            let x = if matches!(c, Cell::Empty) {
                0.0
            } else {
                c.number()
            };
            bytes.extend_from_slice(&x.to_le_bytes());
        }
        ("f64", PyBytes::new(py, &bytes).into_any())
    } else if has(|c| matches!(c, Cell::Int(_))) {
        let mut bytes = Vec::with_capacity(8 * n);
        for c in cells {
            let x = if let Cell::Int(x) = c { *x } else { 0 };
            bytes.extend_from_slice(&x.to_le_bytes());
        }
        ("i64", PyBytes::new(py, &bytes).into_any())
    } else {
        let bits = bitmap(&mut cells.iter().map(|c| matches!(c, Cell::Bool(true))));
        ("bool", PyBytes::new(py, &bits).into_any())
    };
    let validity = validity.unwrap_or_else(|| py.None().into_bound(py));
    PyTuple::new(
        py,
        [
            name.into_pyobject(py)?.into_any(),
            kind.into_pyobject(py)?.into_any(),
            n.into_pyobject(py)?.into_any(),
            data,
            validity,
        ],
    )
}

/// Columns from a header and rows of cells.
fn columns<'py>(
    py: Python<'py>,
    header: &[String],
    rows: &[Vec<Cell>],
) -> PyResult<Bound<'py, PyList>> {
    let out = PyList::empty(py);
    for (k, name) in header.iter().enumerate() {
        let cells: Vec<&Cell> = rows.iter().map(|r| &r[k]).collect();
        out.append(column(py, name, &cells)?)?;
    }
    Ok(out)
}

fn table_columns<'py>(py: Python<'py>, t: &Table) -> PyResult<Bound<'py, PyList>> {
    let rows: Vec<Vec<Cell>> = t.rows.iter().map(|r| t.cells(r)).collect();
    columns(py, &t.header(), &rows)
}

/// The design variables of a candidate, as sweep.csv names them: the
/// categorical ones, then `Candidate::design_variables`' in their order.
fn design_names() -> Vec<&'static str> {
    let mut v = vec!["topology", "machine_front", "machine_rear", "gears"];
    v.extend(Candidate::DESIGN_VARIABLE_NAMES);
    v
}

fn candidate_cells(c: &Candidate) -> Vec<Cell> {
    let v = c.design_variables();
    let mut cells = vec![
        Cell::Int(c.id as i64),
        Cell::Text(c.topology.to_string()),
        Cell::Text(c.machine_front.to_string()),
        Cell::Text(c.machine_rear.to_string()),
        Cell::Int(i64::from(c.gears)),
    ];
    cells.extend(v.iter().map(|&x| Cell::Float(x)));
    cells
}

/// The design space of the config: one row per candidate, its id and design
/// variables.
#[pyfunction]
#[pyo3(signature = (study))]
fn space<'py>(py: Python<'py>, study: &PyStudy) -> PyResult<Bound<'py, PyList>> {
    let study = &study.study;
    let mut header = vec!["candidate_id".to_string()];
    header.extend(design_names().iter().map(|s| s.to_string()));
    let rows: Vec<Vec<Cell>> = study
        .inputs
        .candidates
        .iter()
        .map(candidate_cells)
        .collect();
    columns(py, &header, &rows)
}

/// The whole sweep of the config, in memory: the rows sweep.csv would hold.
#[pyfunction]
#[pyo3(signature = (study, backend_name, adapter, progress))]
fn sweep<'py>(
    py: Python<'py>,
    study: &PyStudy,
    backend_name: &str,
    adapter: Option<String>,
    progress: bool,
) -> PyResult<Bound<'py, PyList>> {
    let choice = backend(backend_name)?;
    let study = &study.study;
    let bar = Bar::new(progress);
    let table =
        py.detach(|| {
            let mut s = tractor_sweep::study::RunSettings::in_memory(choice);
            s.adapter = adapter;
            study.plan(s, &bar)?.run(&bar)?.table.ok_or_else(|| {
                tractor_sweep::Error::run("sweep", "a run in memory builds its table")
            })
        });
    table_columns(py, &table.map_err(refused)?)
}

fn float(row: usize, d: &Bound<'_, PyDict>, key: &str, default: f64) -> PyResult<f64> {
    match d.get_item(key)? {
        Some(v) if !v.is_none() => v.extract::<f64>().map_err(|_| {
            fail(format!(
                "designs row {row}: {key}: value '{v}': must be a number"
            ))
        }),
        _ => Ok(default),
    }
}

fn text(row: usize, d: &Bound<'_, PyDict>, key: &str) -> PyResult<Option<String>> {
    match d.get_item(key)? {
        Some(v) if !v.is_none() => v.extract::<String>().map(Some).map_err(|_| {
            fail(format!(
                "designs row {row}: {key}: value '{v}': must be a name"
            ))
        }),
        _ => Ok(None),
    }
}

/// The columns of the study's result tables (and `design`): a row of a sweep
/// or an evaluation passes as a design, its results ignored.
fn result_columns(study: &Study) -> std::collections::BTreeSet<String> {
    let mut c: std::collections::BTreeSet<String> =
        report::header_for(&study.inputs.cycle_infos(), true, true)
            .into_iter()
            .collect();
    c.insert("design".into());
    c
}

/// A design from a dict of design variables (row `row` of the batch: its id);
/// other columns of a result table are ignored, any other key refused.
/// Missing powers are 0, a missing gear step 1, gears 1, the rear machine the
/// front's.
fn design(
    row: usize,
    d: &Bound<'_, PyDict>,
    results: &std::collections::BTreeSet<String>,
) -> PyResult<Candidate> {
    for k in d.keys() {
        let k: String = k.extract()?;
        if !design_names().contains(&k.as_str()) && !results.contains(&k) {
            return Err(fail(format!(
                "designs: column '{k}': not a design variable (they are {})",
                design_names().join(", ")
            )));
        }
    }
    let topology = text(row, d, "topology")?
        .ok_or_else(|| fail(format!("designs row {row}: topology: missing")))?;
    let front = text(row, d, "machine_front")?.unwrap_or_else(|| "psm".into());
    let rear = text(row, d, "machine_rear")?.unwrap_or_else(|| front.clone());
    let gears = float(row, d, "gears", 1.0)?;
    if !(gears.fract() == 0.0 && (0.0..=16.0).contains(&gears)) {
        return Err(fail(format!(
            "designs row {row}: gears: value '{gears}': must be a whole number of gears"
        )));
    }
    let f = |key: &str| float(row, d, key, 0.0);
    Ok(Candidate {
        id: row,
        topology: named::<Topology>("topology", &topology)?,
        machine_front: named::<MachineType>("machine_front", &front)?,
        machine_rear: named::<MachineType>("machine_rear", &rear)?,
        gears: gears as u32,
        power_front_kw: f("power_front_kw")?,
        power_rear_kw: f("power_rear_kw")?,
        power_central_kw: f("power_central_kw")?,
        power_wheel_kw: f("power_wheel_kw")?,
        gear_step: float(row, d, "gear_step", 1.0)?,
        power_engine_kw: f("power_engine_kw")?,
        power_generator_kw: f("power_generator_kw")?,
        battery_kwh: f("battery_kwh")?,
    })
}

/// A batch of designs (dicts of design variables) evaluated as lanes over
/// the config's cycles on the chosen backend: the rows sweep.csv would give
/// them, in the order given, with `design` (the row) first and
/// `candidate_id` the design-space id where the design is one (else None).
#[pyfunction]
#[pyo3(signature = (study, designs, backend_name, adapter, progress))]
fn evaluate<'py>(
    py: Python<'py>,
    study: &PyStudy,
    designs: Vec<Bound<'py, PyDict>>,
    backend_name: &str,
    adapter: Option<String>,
    progress: bool,
) -> PyResult<Bound<'py, PyList>> {
    let choice = backend(backend_name)?;
    let py_study = study;
    let study = &study.study;
    let results = result_columns(study);
    let cands = designs
        .iter()
        .enumerate()
        .map(|(i, d)| design(i, d, &results))
        .collect::<PyResult<Vec<_>>>()?;
    let bar = Bar::new(progress);
    let table = py
        .detach(|| {
            let backend = py_study.backend_for(choice, adapter, &cands, &bar)?;
            study.evaluate_table(&cands, &backend, &bar)
        })
        .map_err(refused)?;
    let mut header = vec!["design".to_string()];
    header.extend(table.header());
    let rows: Vec<Vec<Cell>> = table
        .rows
        .iter()
        .map(|r| {
            let mut cells = table.cells(r);
            let space_id = study
                .with_space_id(Candidate {
                    id: usize::MAX,
                    ..r.candidate
                })
                .id;
            cells[0] = if space_id == usize::MAX {
                Cell::Empty
            } else {
                Cell::Int(space_id as i64)
            };
            cells.insert(0, Cell::Int(r.candidate.id as i64));
            cells
        })
        .collect();
    columns(py, &header, &rows)
}

/// One design on one cycle on the CPU reference: its trace (a record every
/// `every_s`) and its lane figures as a dict.
#[pyfunction]
#[pyo3(signature = (study, design_vars, cycle, every_s))]
fn simulate<'py>(
    py: Python<'py>,
    study: &PyStudy,
    design_vars: Bound<'py, PyDict>,
    cycle: &str,
    every_s: f64,
) -> PyResult<(Bound<'py, PyList>, Bound<'py, PyDict>)> {
    let study = &study.study;
    let mut cand = design(0, &design_vars, &result_columns(study))?;
    cand.id = usize::MAX;
    let cand = study.with_space_id(cand);
    let yi = study.cycle_index("cycle", cycle).map_err(refused)?;
    let traced = py
        .detach(|| study.trace(&cand, yi, every_s))
        .map_err(refused)?;
    let cols = trace::columns(&traced.trace, traced.n_units);
    let header: Vec<String> = cols.iter().map(|c| c.name.clone()).collect();
    let rows: Vec<Vec<Cell>> = traced
        .trace
        .rows
        .iter()
        .map(|r| cols.iter().map(|c| c.cell(r)).collect())
        .collect();
    let figures = PyDict::new(py);
    let info = &study.inputs.cycle_infos()[yi];
    let hybrid = cand.topology.is_hybrid();
    let battery = study.inputs.config.sim.battery_kwh;
    let cells = report::cycle_cells(&traced.metrics, info, battery, hybrid);
    for (name, cell) in report::cycle_column_names(hybrid).iter().zip(&cells) {
        figures.set_item(name, cell_value(py, cell)?)?;
    }
    figures.set_item(
        "candidate_id",
        match traced.candidate.id {
            usize::MAX => py.None().into_bound(py),
            id => id.into_pyobject(py)?.into_any(),
        },
    )?;
    Ok((columns(py, &header, &rows)?, figures))
}

fn cell_value<'py>(py: Python<'py>, c: &Cell) -> PyResult<Bound<'py, PyAny>> {
    Ok(match c {
        Cell::Int(x) => x.into_pyobject(py)?.into_any(),
        Cell::Float(x) => x.into_pyobject(py)?.into_any(),
        Cell::Bool(x) => x.into_pyobject(py)?.to_owned().into_any(),
        Cell::Text(x) => x.into_pyobject(py)?.into_any(),
        Cell::Empty => py.None().into_bound(py),
    })
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // As the CLI does: Mesa's adapters complain on every probe without it.
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        std::env::set_var("XDG_RUNTIME_DIR", std::env::temp_dir());
    }
    m.add("TractorSweepError", m.py().get_type::<TractorSweepError>())?;
    m.add("VERSION", env!("CARGO_PKG_VERSION"))?;
    m.add("DESIGN_VARIABLES", design_names())?;
    m.add_class::<PyStudy>()?;
    m.add_function(wrap_pyfunction!(space, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    Ok(())
}
