//! `pneumatic_teleop._native`: the PyO3 extension under the Python package `pneumatic_teleop`
//! (issue 29). Every computation is the Rust crate's: this module converts arguments, releases
//! the GIL around long work and turns results into numpy arrays and JSON text (which the
//! package's Python layer, `python/pneumatic_teleop/`, parses: the same serialisation as the
//! CLI's `--json` outputs and `summary.json`, so equal values are equal bits). SI units
//! throughout, pressures absolute.

mod analysis;
mod errors;
mod progress;
mod run;

use pneumatic_teleop::pneumatics::params::Source;
use pneumatic_teleop::rig::urdf::{load_rig_file, load_rig_str};
use pneumatic_teleop::scenario::{Scenario, TRACE_COLUMNS};
use pyo3::prelude::*;
use std::path::PathBuf;

/// A loaded and checked scenario: configuration, rig, resolved parameters (`Scenario`).
#[pyclass(name = "Scenario", module = "pneumatic_teleop._native")]
#[derive(Clone)]
pub struct PyScenario {
    pub(crate) inner: Scenario,
}

#[pymethods]
impl PyScenario {
    /// Loads a scenario file (TOML); a `.urdf` file is wrapped in the CLI's minimal scenario.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        py.allow_threads(|| Scenario::from_rig_or_scenario_file(&path))
            .map(|inner| Self { inner })
            .map_err(|e| errors::scenario(&e))
    }

    /// Parses scenario text; `file` labels errors, `base` resolves a relative rig path.
    #[staticmethod]
    #[pyo3(signature = (text, file = "<string>", base = "."))]
    fn from_str(py: Python<'_>, text: &str, file: &str, base: &str) -> PyResult<Self> {
        py.allow_threads(|| Scenario::from_str(text, file, std::path::Path::new(base)))
            .map(|inner| Self { inner })
            .map_err(|e| errors::scenario(&e))
    }

    /// The embedded default scenario (5 m rig, slave against a wall).
    #[staticmethod]
    fn default_wall() -> PyResult<Self> {
        Scenario::default_wall()
            .map(|inner| Self { inner })
            .map_err(|e| errors::scenario(&e))
    }

    /// The file label used in errors and reports.
    #[getter]
    fn file(&self) -> String {
        self.inner.file.clone()
    }

    /// Physics step [s].
    #[getter]
    fn physics_step(&self) -> f64 {
        self.inner.config.physics_step
    }

    /// Scheduled duration [s].
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.config.duration
    }

    /// Channel names of the rig, in rig order.
    #[getter]
    fn channels(&self) -> Vec<String> {
        self.inner
            .rig
            .channels
            .iter()
            .map(|c| c.name.clone())
            .collect()
    }

    /// An independent copy.
    fn copy(&self) -> Self {
        self.clone()
    }

    /// Sets every parameter matching the dotted `name` (`*` = one segment) to `value` (SI);
    /// returns how many were set. Nothing matched: `ParameterError`; a bound or consistency
    /// rule broken: `ScenarioCircuitError` (the scenario is left as it was).
    fn set_parameter(&mut self, name: &str, value: f64) -> PyResult<usize> {
        let mut next = self.inner.clone();
        let hits = next.set_parameter(name, value, Source::Scenario("python".into()));
        if hits == 0 {
            return Err(errors::parameter(
                name,
                "matches no model parameter (see Scenario.params())".into(),
            ));
        }
        next.check_parameters().map_err(|e| errors::scenario(&e))?;
        self.inner = next;
        Ok(hits)
    }

    /// Every resolved parameter as JSON (`pneumatic-teleop params --json`).
    fn params_json(&self) -> PyResult<String> {
        json(&self.inner.param_rows())
    }
}

/// A rig description loaded and checked (`RigDescription`).
#[pyclass(name = "Rig", module = "pneumatic_teleop._native")]
pub struct PyRig {
    inner: pneumatic_teleop::rig::RigDescription,
    path: Option<PathBuf>,
}

#[pymethods]
impl PyRig {
    /// Loads a rig file (URDF with `<pneumatic_circuit>`).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let inner = py
            .allow_threads(|| load_rig_file(&path))
            .map_err(|e| errors::rig(&e))?;
        Ok(Self {
            inner,
            path: Some(path),
        })
    }

    /// Parses rig text; `file` labels errors.
    #[staticmethod]
    #[pyo3(signature = (text, file = "<string>"))]
    fn from_str(py: Python<'_>, text: &str, file: &str) -> PyResult<Self> {
        let inner = py
            .allow_threads(|| load_rig_str(text, file))
            .map_err(|e| errors::rig(&e))?;
        Ok(Self { inner, path: None })
    }

    /// The file path or label.
    #[getter]
    fn file(&self) -> String {
        self.inner.file.clone()
    }

    /// The URDF robot name.
    #[getter]
    fn robot_name(&self) -> String {
        self.inner.robot_name.clone()
    }

    /// Channel names, in rig order.
    #[getter]
    fn channels(&self) -> Vec<String> {
        self.inner.channels.iter().map(|c| c.name.clone()).collect()
    }

    /// Joint names, in file order.
    #[getter]
    fn joints(&self) -> Vec<String> {
        self.inner.joints.iter().map(|j| j.name.clone()).collect()
    }

    /// The rig in the CLI's minimal scenario (hand-held master holding still, free slave, 1 s):
    /// what `params`, `linearize`, `stability` and `calibrate` analyse for a rig file. Only for
    /// a rig loaded from a file (the scenario names it by path).
    fn scenario(&self, py: Python<'_>) -> PyResult<PyScenario> {
        let path = self.path.as_deref().ok_or_else(|| {
            errors::parameter(
                "rig",
                "a rig parsed from text has no path: write it to a file, or load a scenario \
                 text that names it"
                    .into(),
            )
        })?;
        py.allow_threads(|| Scenario::from_rig_file(path))
            .map(|inner| PyScenario { inner })
            .map_err(|e| errors::scenario(&e))
    }
}

/// JSON text of `v` (serde_json, as the CLI writes it).
pub(crate) fn json<T: serde::Serialize>(v: &T) -> PyResult<String> {
    serde_json::to_string(v).map_err(|e| errors::parameter("json", e.to_string()))
}

/// The native module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add_class::<PyScenario>()?;
    m.add_class::<PyRig>()?;
    m.add_class::<run::PySimulation>()?;
    m.add("TRACE_COLUMNS", TRACE_COLUMNS.to_vec())?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::linearize, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::stability_map, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::suite, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::optimize, m)?)?;
    Ok(())
}
