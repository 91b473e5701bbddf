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
use crate::output::{self, Batch};
use crate::pneumatics::params::Source;
use crate::scenario::config::{Drive, Obstacle, Profile};
use crate::scenario::provenance::Provenance;
use crate::scenario::{self, Scenario, Summary, TraceRow};
use crate::transparency::impedance::{predicted_zt, ImpedanceEstimate};
use crate::transparency::steady::{felt_stiffness, series, tracking_error, TrackingError};
use crate::transparency::zwidth::{
    max_stable_ks, rendered_range, stable_stiffness_ranges, Environment, StiffnessRanges,
};
use crate::transparency::PassivityObserver;
use rayon::prelude::*;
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
    /// Run only this shard's share and write it as `out/shard-K-of-N.toml` (for a scheduler's
    /// array job); [`merge_suite`] assembles the shards' report. `None`: the whole suite.
    pub shard: Option<Shard>,
}

/// Shard `index` of `count` (`--shard K/N`, `K` in `0..N`): work item `i` (the `i`-th scenario
/// file in name order, then the felt-stiffness sweep, then the Z-width analysis) belongs to the
/// shard with `i mod N = K`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    /// This shard, `0..count`.
    pub index: usize,
    /// Number of shards, ≥ 1.
    pub count: usize,
}

impl Shard {
    /// Parses `K/N` with `0 ≤ K < N` (a Slurm array's `$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT`,
    /// a Kubernetes indexed Job's `$JOB_COMPLETION_INDEX/N`).
    pub fn parse(text: &str) -> Result<Self, String> {
        let bad = || format!("`{text}` is not a shard K/N with 0 ≤ K < N");
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        let (index, count) = (
            k.trim().parse::<usize>().map_err(|_| bad())?,
            n.trim().parse::<usize>().map_err(|_| bad())?,
        );
        if count == 0 || index >= count {
            return Err(bad());
        }
        if count > super::shard::MAX_SHARDS {
            return Err(format!(
                "`{text}`: {count} shards is more than the {} accepted",
                super::shard::MAX_SHARDS
            ));
        }
        Ok(Self { index, count })
    }
    /// Whether work item `i` is this shard's.
    pub fn takes(&self, i: usize) -> bool {
        i % self.count == self.index
    }
    fn file_name(&self) -> String {
        format!("shard-{}-of-{}.toml", self.index, self.count)
    }
}

/// What one shard of a suite computed, written as `shard-K-of-N.toml` (TOML keeps NaN and ±∞,
/// which the report holds, and prints every float so that it reads back to the same bits).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct SuitePart {
    /// The shard.
    pub shard: Shard,
    /// What the shard's job read and was asked (`merge` refuses parts that differ).
    pub provenance: crate::scenario::provenance::Provenance,
    /// File stems of the whole suite, in order (the work items' meaning).
    pub files: Vec<String>,
    /// Whether the suite includes the sweeps (work items `files.len()` and `files.len() + 1`).
    pub sweeps: bool,
    /// This shard's scenarios with their work-item index.
    pub scenarios: Vec<IndexedResult>,
    /// The felt-stiffness sweep, if this shard ran it.
    pub felt: Option<Vec<FeltPoint>>,
    /// The Z-width rows and the rendered band, if this shard ran them.
    pub zwidth: Option<ZWidthPart>,
}

/// The Z-width work item's results: the rows and the rendered band (as in [`SuiteReport`]).
pub type ZWidthPart = (Vec<ZWidthRow>, Vec<(f64, f64, f64)>);

/// A scenario result with its work-item index.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct IndexedResult {
    /// Work-item index (position in the suite's file order).
    pub index: usize,
    /// The result.
    pub result: ScenarioResult,
}

/// One scenario's result.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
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
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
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
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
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
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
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

/// Everything a suite (or its shard) runs, loaded and checked before anything is run or written.
struct Inputs<'a> {
    /// This shard's scenarios: work-item index, file, scenario.
    mine: Vec<(usize, &'a PathBuf, Scenario)>,
    /// The felt-stiffness sweep's base (`soft_plate_5m.toml`), if this shard runs it.
    plate: Option<Scenario>,
    /// The Z-width's base (`wall_5m.toml`), if this shard runs it.
    wall: Option<Scenario>,
}

/// Loads every input of the suite's share given by `takes` (file stems checked as safe names:
/// they become folder and figure names).
fn load_inputs<'a>(
    opts: &SuiteOptions,
    files: &'a [PathBuf],
    takes: &dyn Fn(usize) -> bool,
) -> Result<Inputs<'a>, SuiteError> {
    for p in files {
        output::check_name(&stem(p))
            .map_err(|m| ReportError::input(p.display().to_string(), format!("file name: {m}")))?;
    }
    let n_files = files.len();
    let mine = files
        .iter()
        .enumerate()
        .filter(|(i, _)| takes(*i))
        .map(|(i, p)| Ok((i, p, Scenario::from_file(p)?)))
        .collect::<Result<_, SuiteError>>()?;
    let plate_file = opts.dir.join("soft_plate_5m.toml");
    let plate = (opts.sweeps && takes(n_files) && plate_file.exists())
        .then(|| Scenario::from_file(&plate_file))
        .transpose()?;
    let wall = (opts.sweeps && takes(n_files + 1))
        .then(|| Scenario::from_file(&opts.dir.join("wall_5m.toml")))
        .transpose()?;
    Ok(Inputs { mine, plate, wall })
}

/// Runs the suite; `progress(done, total, name)` after each scenario and sweep.
pub fn run_suite(
    opts: &SuiteOptions,
    progress: &(dyn Fn(usize, usize, &str) + Sync),
) -> Result<SuiteReport, SuiteError> {
    let files = scenario_files(&opts.dir)?;
    // Names that would make two outputs one path, before anything is created.
    check_output_paths(&files)?;
    // A shard's provenance is taken before any work, and its count checked against the work.
    let provenance = match opts.shard {
        Some(s) => {
            let units = files.len() + if opts.sweeps { 2 } else { 0 };
            super::shard::check_count(s.count, units, "work items (scenario files and sweeps)")
                .map_err(|m| ReportError::input(opts.dir.display().to_string(), m))?;
            Some(suite_provenance(&files, opts.sweeps)?)
        }
        None => None,
    };
    // The output folder before any work (after the shard count: a refused count writes
    // nothing, not even the folder).
    output::check_dir(&opts.out)?;
    let n_files = files.len();
    let takes = |i: usize| opts.shard.is_none_or(|s| s.takes(i));
    let Inputs { mine, plate, wall } = load_inputs(opts, &files, &takes)?;
    // Created only by the batch's commit (`run_one` stages into `out`).
    let fig_dir = opts.out.join("figures");
    let total = (0..n_files + if opts.sweeps { 2 } else { 0 })
        .filter(|&i| takes(i))
        .count();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let tick = |what: &str| {
        let n = done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
        progress(n, total, what);
    };
    let (scenarios, batches): (Vec<ScenarioResult>, Vec<Batch>) = mine
        .par_iter()
        .map(|(_, p, sc)| {
            // Its errors name the file they concern (scenario, figure or folder).
            let mut batch = Batch::new();
            let r = run_one(p, sc, opts, &fig_dir, &mut batch);
            tick(&stem(p));
            r.map(|r| (r, batch))
        })
        .collect::<Result<Vec<_>, _>>()?
        .into_iter()
        .unzip();
    let mut batch = Batch::new();
    for b in batches {
        batch.extend(b);
    }
    let (mut felt, mut zwidth, mut rendered) = (Vec::new(), Vec::new(), Vec::new());
    if opts.sweeps && takes(n_files) {
        if let Some(base) = &plate {
            felt = felt_stiffness_sweep(base, &[200.0, 500.0, 1000.0, 2000.0, 5000.0, 2e4])?;
        }
        tick("felt-stiffness sweep");
    }
    if let Some(wall) = &wall {
        zwidth = zwidth_rows(wall, &[5.0, 10.0, 15.0])?;
        let l = stiffness_loop(wall)?;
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
    if let Some(shard) = opts.shard {
        let part = SuitePart {
            shard,
            provenance: provenance.unwrap_or_else(|| Provenance::new("")),
            files: files.iter().map(|p| stem(p)).collect(),
            sweeps: opts.sweeps,
            scenarios: mine
                .iter()
                .zip(&scenarios)
                .map(|((index, _, _), r)| IndexedResult {
                    index: *index,
                    result: r.clone(),
                })
                .collect(),
            felt: (opts.sweeps && shard.takes(n_files)).then(|| felt.clone()),
            zwidth: (opts.sweeps && shard.takes(n_files + 1))
                .then(|| (zwidth.clone(), rendered.clone())),
        };
        let path = opts.out.join(shard.file_name());
        let text = super::shard::part_text(&part)
            .map_err(|e| ReportError::input(path.display().to_string(), e))?;
        batch.write_bytes(&path, text)?;
        batch.commit()?;
        return Ok(SuiteReport {
            scenarios,
            felt,
            zwidth,
            rendered,
        });
    }
    let report = SuiteReport {
        scenarios,
        felt,
        zwidth,
        rendered,
    };
    write_report(&report, &opts.out, batch)?;
    Ok(report)
}

/// The provenance of a suite's shard: every scenario file (by file name) with its rig and meshes,
/// and whether the sweeps run.
fn suite_provenance(files: &[PathBuf], sweeps: bool) -> Result<Provenance, SuiteError> {
    let mut p = Provenance::new(format!("command=suite sweeps={sweeps}"));
    for f in files {
        let sc = Scenario::from_file(f)?;
        let name = f
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        p.add_scenario(&name, f, &sc)?;
    }
    Ok(p)
}

/// Writes the figures, `summary.json` and `suite.md` of `report` into `out`, then commits
/// `batch` (the files staged before) with them.
fn write_report(report: &SuiteReport, out: &Path, mut batch: Batch) -> Result<(), SuiteError> {
    let fig_dir = out.join("figures");
    output::create_dir(&fig_dir)?;
    write_figures(report, &fig_dir)?;
    batch.write_bytes(
        &out.join("summary.json"),
        serde_json::to_string_pretty(report)?,
    )?;
    batch.write_bytes(&out.join("suite.md"), markdown(report))?;
    batch.commit()?;
    Ok(())
}

/// Assembles the shards' parts in `out` (`shard-K-of-N.toml`, written by [`run_suite`] with
/// [`SuiteOptions::shard`]) into the suite's report, and writes it as an unsharded run does:
/// the same `summary.json`, `suite.md` and figures, bit for bit except the timing fields
/// (`wall_time_s`, `real_time_factor`), which measure each run's machine. Every shard `0..N`
/// must be there exactly once, all from the same suite.
pub fn merge_suite(out: &Path) -> Result<SuiteReport, SuiteError> {
    let report = assemble_suite(out)?;
    write_suite(&report, out)?;
    Ok(report)
}

/// Writes the figures, `summary.json` and `suite.md` of an assembled `report` into `out`, as
/// [`merge_suite`] does.
pub fn write_suite(report: &SuiteReport, out: &Path) -> Result<(), SuiteError> {
    write_report(report, out, Batch::new())
}

/// The report [`merge_suite`] writes, assembled and checked from the parts in `out`, nothing
/// written (for a merge that checks every kind of part before writing any).
pub fn assemble_suite(out: &Path) -> Result<SuiteReport, SuiteError> {
    let bad = |m: String| ReportError::input(out.display().to_string(), m);
    // Each part's fields, then the parts as one job, every shard once (report::shard).
    let parts: Vec<SuitePart> = super::shard::read_parts(out)?;
    let first = parts[0].clone();
    let mut slots: Vec<Option<ScenarioResult>> = vec![None; first.files.len()];
    let (mut felt, mut zwidth, mut rendered) = (Vec::new(), Vec::new(), Vec::new());
    for p in parts {
        for r in p.scenarios {
            if let Some(slot) = slots.get_mut(r.index) {
                *slot = Some(r.result);
            }
        }
        if let Some(f) = p.felt {
            felt = f;
        }
        if let Some((z, r)) = p.zwidth {
            (zwidth, rendered) = (z, r);
        }
    }
    let scenarios = slots
        .into_iter()
        .enumerate()
        .map(|(i, s)| s.ok_or_else(|| bad(format!("no shard holds scenario {}", first.files[i]))))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(SuiteReport {
        scenarios,
        felt,
        zwidth,
        rendered,
    })
}
