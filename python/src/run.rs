//! Runs and stepping: `run` (the CLI's `run`, traces kept in memory) and `Simulation` (one
//! physics step at a time, rows collected in Rust).

use crate::errors;
use crate::progress::Progress;
use crate::{json, PyScenario};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pneumatic_teleop::scenario::{self, vector, Simulation, TraceRow, TRACE_COLUMNS};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Number of trace columns.
const NCOL: usize = TRACE_COLUMNS.len();

/// `rows` as an `(n, 19)` float64 array in [`TRACE_COLUMNS`] order.
fn trace_array<'py>(py: Python<'py>, rows: &[TraceRow]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = rows.iter().flat_map(TraceRow::values).collect();
    PyArray1::from_vec(py, flat).reshape([rows.len(), NCOL])
}

/// Flat `(n, 19)` row-major values as an array.
fn flat_array(py: Python<'_>, flat: Vec<f64>) -> PyResult<Bound<'_, PyArray2<f64>>> {
    let n = flat.len() / NCOL;
    PyArray1::from_vec(py, flat).reshape([n, NCOL])
}

/// Runs `scenario` to its duration (`scenario::run`, the code the CLI's `run` executes) with
/// the GIL released. Returns a dict: `summary` (JSON text of `summary.json`), `channels` (a
/// list, the scenario's channel first: `name`, `master_axis`, `slave_axis`, `trace` (n, 19),
/// `summary` JSON) and, for a multi-axis rig, `felt` and `contact` (n, 3) world force vectors
/// [N] and `e_vector` (n,) [-] per output row.
#[pyfunction]
#[pyo3(signature = (scenario, progress = None))]
pub fn run<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let sc = &scenario.inner;
    let bar = Progress::new(progress);
    let r = py
        .allow_threads(|| scenario::run(sc, |f| bar.report(f)))
        .map_err(|e| errors::scenario(&e))?;
    let out = PyDict::new(py);
    out.set_item("summary", json(&r.summary)?)?;
    let chans = r.channel_traces();
    let list = pyo3::types::PyList::empty(py);
    for (k, c) in chans.iter().enumerate() {
        let d = PyDict::new(py);
        d.set_item("name", c.name)?;
        d.set_item("master_axis", c.master_axis.to_vec())?;
        d.set_item("slave_axis", c.slave_axis.to_vec())?;
        d.set_item("trace", trace_array(py, c.rows)?)?;
        let summary = if k == 0 {
            &r.summary
        } else {
            &r.channels[k - 1].summary
        };
        d.set_item("summary", json(summary)?)?;
        list.append(d)?;
    }
    out.set_item("channels", list)?;
    if chans.len() > 1 {
        let n = chans[0].rows.len();
        let (mut felt, mut contact, mut e) = (Vec::with_capacity(3 * n), Vec::new(), Vec::new());
        for k in 0..n {
            let (f, c, ev) = vector::vectors_at(&chans, k);
            felt.extend(f);
            contact.extend(c);
            e.push(ev);
        }
        out.set_item("felt", PyArray1::from_vec(py, felt).reshape([n, 3])?)?;
        out.set_item("contact", PyArray1::from_vec(py, contact).reshape([n, 3])?)?;
        out.set_item("e_vector", PyArray1::from_vec(py, e))?;
    }
    Ok(out)
}

/// A running simulation (`scenario::Simulation`): every step's row of every channel collected
/// in Rust (with `collect`), read as arrays.
#[pyclass(name = "Simulation", module = "pneumatic_teleop._native")]
pub struct PySimulation {
    sim: Simulation,
    collect: bool,
    /// Per channel (the scenario's first), flat rows in [`TRACE_COLUMNS`] order.
    rows: Vec<Vec<f64>>,
    names: Vec<String>,
}

impl PySimulation {
    /// Appends the current rows of every channel (`main`: the scenario channel's).
    fn keep(&mut self, main: TraceRow) {
        if !self.collect {
            return;
        }
        self.rows[0].extend(main.values());
        let rows = &mut self.rows;
        self.sim.channel_rows(|k, r| rows[k + 1].extend(r.values()));
    }
}

#[pymethods]
impl PySimulation {
    /// Builds the scenario's world (the state at t = 0 is the first collected row).
    #[new]
    #[pyo3(signature = (scenario, collect = true))]
    fn new(py: Python<'_>, scenario: &PyScenario, collect: bool) -> PyResult<Self> {
        let sim = py
            .allow_threads(|| Simulation::new(&scenario.inner))
            .map_err(|e| errors::scenario(&e))?;
        let mut names = vec![sim.channel().name.clone()];
        names.extend(sim.other_channels());
        let mut s = Self {
            rows: vec![Vec::new(); names.len()],
            names,
            sim,
            collect,
        };
        let row = s.sim.row();
        s.keep(row);
        Ok(s)
    }

    /// Advances one physics step.
    fn step(&mut self) {
        let row = self.sim.step();
        self.keep(row);
    }

    /// Advances `n` physics steps with the GIL released.
    fn step_n(&mut self, py: Python<'_>, n: u64) {
        py.allow_threads(|| {
            for _ in 0..n {
                let row = self.sim.step();
                self.keep(row);
            }
        });
    }

    /// Simulated time [s].
    #[getter]
    fn time(&self) -> f64 {
        self.sim.time
    }

    /// Physics steps taken.
    #[getter]
    fn steps(&self) -> u64 {
        self.sim.steps
    }

    /// Channel names, the scenario's first.
    #[getter]
    fn channels(&self) -> Vec<String> {
        self.names.clone()
    }

    /// Total gas mass in the network [kg].
    fn gas_mass(&self) -> f64 {
        self.sim.gas_mass()
    }

    /// The scenario channel's current row as a dict (column -> value, SI).
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in TRACE_COLUMNS.iter().zip(self.sim.row().values()) {
            d.set_item(*k, v)?;
        }
        Ok(d)
    }

    /// The collected rows of channel `k` (0: the scenario's) as an (n, 19) array.
    #[pyo3(signature = (k = 0))]
    fn trace<'py>(&self, py: Python<'py>, k: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows = self.rows.get(k).ok_or_else(|| {
            errors::parameter(
                "channel",
                format!("no channel {k} (of {})", self.rows.len()),
            )
        })?;
        flat_array(py, rows.clone())
    }
}
