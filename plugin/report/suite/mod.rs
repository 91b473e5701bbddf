//! The contact-scenario suite: every scenario of a folder run headlessly with the transparency
//! metrics, the felt-stiffness sweep, the Z-width analysis and the transmitted impedance, and a
//! markdown report with PNG figures.
//!
//! Per scenario (in parallel, one rayon task each): the trace, [`crate::scenario::Summary`], the
//! steady force ratio, tracking error (mean absolute, RMS, at rest), the passivity observers on
//! the master port and the two-port ([`crate::transparency::passivity`]), and one figure with
//! positions, felt vs contact force and pressures. A scenario whose operator drives a
//! [`Profile::Multisine`] against a spring plate also gets `Z_t/Z_e` measured over the last whole
//! base periods of the run and the linear prediction ([`crate::transparency::impedance`]).
//!
//! Sweeps: the felt stiffness against a spring plate over a range of `K_e`, controller on and
//! off, against `K_t·K_e/(K_t + K_e)`; the Z-width (largest stable `K_s` per environment for
//! the 5, 10 and 15 m lines, the stable `K_e` ranges at the paper's gains and at 2.5 × `K_s`,
//! and the band of impedances rendered).
//!
//! Layer: report (uses scenario, transparency and analysis).

use super::{bode_plot, line_plot, panels, LinePlot, ReportError, Series};
use crate::analysis::loops::{held_stiffness, Timing};
use crate::analysis::lti::log_grid;
use crate::analysis::plant::Load;
use crate::analysis::stiffness_loop;
use crate::pneumatics::params::Source;
use crate::scenario::config::{Drive, Obstacle, Profile};
use crate::scenario::{self, Scenario, Summary, TraceRow};
use crate::transparency::impedance::{predicted_zt, ImpedanceEstimate};
use crate::transparency::steady::{felt_stiffness, series, tracking_error, TrackingError};
use crate::transparency::zwidth::{
    max_stable_ks, rendered_range, stable_stiffness_ranges, Environment, StiffnessRanges,
};
use crate::transparency::PassivityObserver;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

mod scenarios;
use scenarios::*;
mod analyses;
pub use analyses::*;
mod markdown;
pub use markdown::*;

/// Errors of the suite (boxed: scenario, analysis, plot and I/O errors, each naming its file).
pub type SuiteError = super::ReportError;

/// What to run and where to write.
#[derive(Clone, Debug)]
pub struct SuiteOptions {
    /// Folder of scenario TOML files (all `*.toml`, sorted by name).
    pub dir: PathBuf,
    /// Output folder: `suite.md`, `summary.json`, `figures/`, and per scenario `NAME/`.
    pub out: PathBuf,
    /// Write each scenario's `trace.csv` and `summary.json` into `out/NAME/`.
    pub traces: bool,
    /// Run the felt-stiffness sweep and the Z-width analysis.
    pub sweeps: bool,
}

/// One scenario's result.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ScenarioResult {
    /// File stem.
    pub name: String,
    /// The scenario's description.
    pub description: String,
    /// Run metrics.
    pub summary: Summary,
    /// Steady `f_hand/f_contact` [-] over the last 10 % (null without contact).
    pub steady_ratio: Option<f64>,
    /// Tracking error over the run (at rest: both pistons slower than 1 mm/s).
    pub tracking: TrackingError,
    /// Passivity observer on the master port.
    pub master_port: PassivityObserver,
    /// Passivity observer on the two-port (operator in, environment out).
    pub two_port: PassivityObserver,
    /// Figure file, relative to the report.
    pub figure: String,
    /// Measured `Z_t/Z_e` (multisine scenarios against a spring plate).
    pub impedance: Option<ImpedanceEstimate>,
    /// Linear prediction of `Z_t` at the measured lines [N·s/m] (real, imaginary).
    pub impedance_predicted: Vec<(f64, f64)>,
}

/// One point of the felt-stiffness sweep.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct FeltPoint {
    /// Environment stiffness `K_e` [N/m].
    pub k_env_n_per_m: f64,
    /// Controller on (`K_t = K_s`) or off (gas spring).
    pub controller: bool,
    /// Felt stiffness `ΔF_hand/Δx_m` from the simulation [N/m].
    pub felt_n_per_m: f64,
    /// `K_t·K_e/(K_t + K_e)` [N/m].
    pub series_n_per_m: f64,
}

/// The Z-width of one line length.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ZWidthRow {
    /// Line length \[m\].
    pub line_length_m: f64,
    /// `(K_e [N/m], largest stable K_s [N/m])`; `K_e = ∞` is the rigid wall, 0 the free slave.
    pub max_ks: Vec<(f64, f64)>,
    /// Stable `K_e` ranges at the paper's gains.
    pub ranges_paper_gains: StiffnessRanges,
    /// Stable `K_e` ranges at 2.5 × the paper's `K_s`.
    pub ranges_high_gain: StiffnessRanges,
}

/// The suite's results.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SuiteReport {
    /// Per scenario, in file-name order.
    pub scenarios: Vec<ScenarioResult>,
    /// Felt-stiffness sweep (empty without sweeps).
    pub felt: Vec<FeltPoint>,
    /// Z-width per line length (empty without sweeps).
    pub zwidth: Vec<ZWidthRow>,
    /// Rendered impedance band at the paper's gains, 5 m: `(f \[Hz\], |Z_t| free, |Z_t| rigid)`
    /// [N·s/m].
    pub rendered: Vec<(f64, f64, f64)>,
}

/// The scenario files of `dir`, sorted.
pub fn scenario_files(dir: &Path) -> Result<Vec<PathBuf>, SuiteError> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(ReportError::at(dir))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    if v.is_empty() {
        return Err(ReportError::input(
            dir.display().to_string(),
            "no *.toml scenarios",
        ));
    }
    Ok(v)
}

/// Runs the suite; `progress(done, total, name)` after each scenario and sweep.
pub fn run_suite(
    opts: &SuiteOptions,
    progress: &(dyn Fn(usize, usize, &str) + Sync),
) -> Result<SuiteReport, SuiteError> {
    let files = scenario_files(&opts.dir)?;
    let fig_dir = opts.out.join("figures");
    std::fs::create_dir_all(&fig_dir).map_err(ReportError::at(&fig_dir))?;
    let total = files.len() + if opts.sweeps { 2 } else { 0 };
    let done = std::sync::atomic::AtomicUsize::new(0);
    let tick = |what: &str| {
        let n = done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
        progress(n, total, what);
    };
    let scenarios: Vec<ScenarioResult> = files
        .par_iter()
        .map(|p| {
            // Its errors name the file they concern (scenario, figure or folder).
            let r = run_one(p, opts, &fig_dir);
            tick(&stem(p));
            r
        })
        .collect::<Result<_, _>>()?;
    let (mut felt, mut zwidth, mut rendered) = (Vec::new(), Vec::new(), Vec::new());
    if opts.sweeps {
        let plate_file = opts.dir.join("soft_plate_5m.toml");
        if plate_file.exists() {
            let base = Scenario::from_file(&plate_file)?;
            felt = felt_stiffness_sweep(&base, &[200.0, 500.0, 1000.0, 2000.0, 5000.0, 2e4])?;
        }
        tick("felt-stiffness sweep");
        let wall = Scenario::from_file(&opts.dir.join("wall_5m.toml"))?;
        zwidth = zwidth_rows(&wall, &[5.0, 10.0, 15.0])?;
        let l = stiffness_loop(&wall)?;
        let c = &wall.circuit.controllers[l.controller];
        rendered = rendered_range(
            &l,
            c.kp.value,
            c.ks.value,
            Timing::Sampled,
            &log_grid(0.05, 50.0, 20),
        );
        tick("Z-width");
    }
    let report = SuiteReport {
        scenarios,
        felt,
        zwidth,
        rendered,
    };
    write_figures(&report, &fig_dir)?;
    std::fs::write(
        opts.out.join("summary.json"),
        serde_json::to_string_pretty(&report)?,
    )?;
    std::fs::write(opts.out.join("suite.md"), markdown(&report))?;
    Ok(report)
}
