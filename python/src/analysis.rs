//! The linear model and its margins, the phase-margin map, the calibration and the suite: the
//! CLI's `linearize`, `stability`, `calibrate` and `suite`, with the GIL released.

use crate::errors;
use crate::progress::Progress;
use crate::{json, PyScenario};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pneumatic_teleop::analysis::{self, calibrate as cal, Timing};
use pneumatic_teleop::report::suite::{run_suite, SuiteOptions};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// `"sampled"` or `"continuous"`.
fn timing(s: &str) -> PyResult<Timing> {
    match s {
        "sampled" => Ok(Timing::Sampled),
        "continuous" => Ok(Timing::Continuous),
        other => Err(errors::parameter(
            "timing",
            format!("`{other}`: expected \"sampled\" or \"continuous\""),
        )),
    }
}

/// A row-major matrix as a 2-D array (`cols` columns when it has no rows).
fn matrix<'py>(
    py: Python<'py>,
    m: &[Vec<f64>],
    cols: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = m.len();
    let c = m.first().map_or(cols, Vec::len);
    let flat: Vec<f64> = m.iter().flatten().copied().collect();
    PyArray1::from_vec(py, flat).reshape([n, c])
}

/// The linear model about the equilibrium (`analysis::export::linearization_with`, the code
/// of `linearize --json`). Returns a dict: `json` (the CLI's JSON text), `A`, `B`, `C`, `D`.
#[pyfunction]
#[pyo3(signature = (scenario, timing = "sampled", progress = None))]
pub fn linearize<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    timing: &str,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let t = self::timing(timing)?;
    let bar = Progress::new(progress);
    let sc = &scenario.inner;
    let lin = py
        .allow_threads(|| {
            analysis::export::linearization_with(sc, t, true, &mut |f, _| bar.report(f))
        })
        .map_err(|e| errors::analysis(&e))?;
    let d = PyDict::new(py);
    d.set_item("json", json(&lin)?)?;
    let (ns, ni) = (lin.states.len(), lin.inputs.len());
    d.set_item("A", matrix(py, &lin.a, ns)?)?;
    d.set_item("B", matrix(py, &lin.b, ni)?)?;
    d.set_item("C", matrix(py, &lin.c, ns)?)?;
    d.set_item("D", matrix(py, &lin.d, ni)?)?;
    Ok(d)
}

/// The phase-margin map over `kp` [V/Pa] × `ks` [N/m] (the code of `stability`). Returns a
/// dict of (len(kp), len(ks)) arrays `phase_margin_deg`, `gain_margin_db`, `crossover_hz`,
/// `closed_loop_stable`, and `operating_point` (K_p [V/Pa], K_s [N/m]) of the rig.
#[pyfunction]
#[pyo3(signature = (scenario, kp, ks, timing = "sampled", progress = None))]
pub fn stability_map<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    kp: Vec<f64>,
    ks: Vec<f64>,
    timing: &str,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    use pneumatic_teleop::pneumatics::controller::{MAX_KP, MAX_KS};
    let t = self::timing(timing)?;
    for (name, v, max) in [("kp", &kp, MAX_KP), ("ks", &ks, MAX_KS)] {
        if v.is_empty() || v.iter().any(|x| !(x.is_finite() && *x > 0.0 && *x <= max)) {
            return Err(errors::parameter(
                name,
                format!("every gain must be finite, > 0 and at most {max:e} (SI), and at least one given"),
            ));
        }
    }
    let bar = Progress::new(progress);
    let sc = &scenario.inner;
    let (map, op) = py
        .allow_threads(|| -> Result<_, analysis::AnalysisError> {
            let (sc, _band) = analysis::line_band::resolve(sc, t)?;
            let l = analysis::stiffness_loop(&sc)?;
            let ctrl = &l.plant.network.controllers()[l.controller];
            let op = (ctrl.kp, ctrl.ks);
            let map = analysis::map::phase_margin_map(&l, &kp, &ks, t, &|f| bar.report(f));
            Ok((map, op))
        })
        .map_err(|e| errors::analysis(&e))?;
    let (n, m) = (kp.len(), ks.len());
    let grid = |f: &dyn Fn(&analysis::map::MapPoint) -> f64| {
        let flat: Vec<f64> = map.iter().flatten().map(f).collect();
        PyArray1::from_vec(py, flat).reshape([n, m])
    };
    let d = PyDict::new(py);
    d.set_item("phase_margin_deg", grid(&|p| p.phase_margin_deg)?)?;
    d.set_item("gain_margin_db", grid(&|p| p.gain_margin_db)?)?;
    d.set_item("crossover_hz", grid(&|p| p.crossover_hz)?)?;
    let stable: Vec<bool> = map.iter().flatten().map(|p| p.closed_loop_stable).collect();
    d.set_item(
        "closed_loop_stable",
        PyArray1::from_vec(py, stable).reshape([n, m])?,
    )?;
    d.set_item("operating_point", op)?;
    Ok(d)
}

/// Least-squares fit of `fit` (dotted names; default: supply pressure and dead volume) to
/// `targets` (`METRIC=VALUE[@SIGMA]`; default: the paper's) (the code of `calibrate`). Returns
/// the report's JSON text (`calibrate --json`); `progress(step / MAX_ITERATIONS)` per step.
#[pyfunction]
#[pyo3(signature = (scenario, fit = None, targets = None, timing = "sampled", progress = None))]
pub fn calibrate(
    py: Python<'_>,
    scenario: &PyScenario,
    fit: Option<Vec<String>>,
    targets: Option<Vec<String>>,
    timing: &str,
    progress: Option<Py<PyAny>>,
) -> PyResult<String> {
    let t = self::timing(timing)?;
    let fit = fit.unwrap_or_else(|| cal::PAPER_FIT_PARAMS.map(String::from).to_vec());
    let targets: Vec<cal::Target> = match targets {
        None => cal::paper_targets(),
        Some(v) => v
            .iter()
            .map(|s| cal::Target::parse(s))
            .collect::<Result<_, _>>()
            .map_err(|e| errors::calibration(&e))?,
    };
    let bar = Progress::new(progress);
    let sc = &scenario.inner;
    let report = py
        .allow_threads(|| {
            cal::calibrate_with(sc, &fit, &targets, t, &mut |k, _| {
                bar.report(k as f64 / cal::MAX_ITERATIONS as f64)
            })
        })
        .map_err(|e| errors::calibration(&e))?;
    json(&report)
}

/// Every scenario of `dir` with the transparency report, written into `out` (the code of
/// `suite`); returns the report's JSON text. `progress(done / total)` per work item.
#[pyfunction]
#[pyo3(signature = (dir, out, traces = true, sweeps = true, progress = None))]
pub fn suite(
    py: Python<'_>,
    dir: PathBuf,
    out: PathBuf,
    traces: bool,
    sweeps: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<String> {
    let opts = SuiteOptions {
        dir,
        out,
        traces,
        sweeps,
        shard: None,
    };
    let bar = Progress::new(progress);
    let report = py
        .allow_threads(|| {
            run_suite(&opts, &|done, total, _| {
                bar.report(done as f64 / total.max(1) as f64)
            })
        })
        .map_err(|e| errors::report(&e))?;
    json(&report)
}

/// The design optimisation of the spec at `spec` (the code of `optimize SPEC --out DIR`):
/// NSGA-II on the linear model, the sensitivity study, the Rapier verification of the best
/// designs when `verify`, every output (pareto.csv, pareto.png, sensitivity.csv/png,
/// report.md) written into `out`. Returns the report's markdown text; `progress(fraction)` as
/// the search goes.
#[pyfunction]
#[pyo3(signature = (spec, out, verify = true, progress = None))]
pub fn optimize(
    py: Python<'_>,
    spec: PathBuf,
    out: PathBuf,
    verify: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<String> {
    use pneumatic_teleop::report::optimize::part::{assemble, provenance, run_shard};
    use pneumatic_teleop::report::optimize::write::write_outputs;
    use pneumatic_teleop::report::optimize::{OptimizeError, Spec};
    let bar = Progress::new(progress);
    let text = py
        .allow_threads(|| -> Result<String, OptimizeError> {
            let t0 = std::time::Instant::now();
            let s = Spec::from_file(&spec)?;
            let prov = provenance(&s, &spec)?;
            pneumatic_teleop::output::check_dir(&out)?;
            let part = run_shard(&s, 0, 1, prov, &|f| bar.report(f))?;
            let outcome = assemble(&s, &[part], verify)?;
            write_outputs(&s, &outcome, &out, t0.elapsed().as_secs_f64())
        })
        .map_err(|e| errors::optimize(&e))?;
    Ok(text)
}
