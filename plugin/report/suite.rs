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

fn stem(p: &Path) -> String {
    p.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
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

fn time_figure(path: &Path, name: &str, rows: &[TraceRow]) -> Result<(), SuiteError> {
    let every = (rows.len() / 2000).max(1);
    let pick = |f: &dyn Fn(&TraceRow) -> f64| -> Vec<(f64, f64)> {
        rows.iter().step_by(every).map(|r| (r.t_s, f(r))).collect()
    };
    let pos = LinePlot {
        title: format!("{name}: positions (cylinder coordinate)"),
        x_label: "t [s]".into(),
        y_label: "x [mm]".into(),
        series: vec![
            Series::dashed("hand x_h", pick(&|r| r.x_hand_m * 1e3)),
            Series::new("master x_m", pick(&|r| r.x_master_m * 1e3)),
            Series::new("slave x_s", pick(&|r| r.x_slave_m * 1e3)),
        ],
        log_x: false,
        log_y: false,
    };
    let forces = LinePlot {
        title: "felt force vs contact force".into(),
        x_label: "t [s]".into(),
        y_label: "force [N]".into(),
        series: vec![
            Series::new("felt f_hand", pick(&|r| r.f_hand_n)),
            Series::dashed("contact f_contact", pick(&|r| r.f_contact_n)),
        ],
        log_x: false,
        log_y: false,
    };
    let pressures = LinePlot {
        title: "chamber pressures (absolute)".into(),
        x_label: "t [s]".into(),
        y_label: "P [bar]".into(),
        series: vec![
            Series::new("master 1", pick(&|r| r.p_m1_pa * 1e-5)),
            Series::new("master 2", pick(&|r| r.p_m2_pa * 1e-5)),
            Series::dashed("slave 1", pick(&|r| r.p_s1_pa * 1e-5)),
            Series::dashed("slave 2", pick(&|r| r.p_s2_pa * 1e-5)),
        ],
        log_x: false,
        log_y: false,
    };
    panels(path, &[pos, forces, pressures], (1000, 1050))?;
    Ok(())
}

/// The multisine window: the last whole base periods after the fade-in plus one second.
fn multisine_window(sc: &Scenario) -> Option<(Vec<f64>, f64, f64)> {
    let Profile::Multisine {
        components,
        start,
        fade,
        ..
    } = &sc.config.operator.profile
    else {
        return None;
    };
    let f0 = components
        .iter()
        .map(|c| c[0])
        .fold(f64::INFINITY, f64::min);
    let t_end = sc.config.duration;
    let settled = start + fade + 1.0;
    let n = ((t_end - settled) * f0).floor();
    if n < 1.0 {
        return None;
    }
    let freqs = components.iter().map(|c| c[0]).collect();
    Some((freqs, t_end - n / f0, t_end))
}

fn plate(sc: &Scenario) -> Option<Environment> {
    sc.config.slave.obstacles.iter().find_map(|o| match o {
        Obstacle::SpringPlate {
            stiffness,
            damping,
            mass,
            ..
        } => Some(Environment {
            stiffness: *stiffness,
            damping: *damping,
            mass: mass.unwrap_or(0.1),
        }),
        _ => None,
    })
}

fn run_one(path: &Path, opts: &SuiteOptions, fig_dir: &Path) -> Result<ScenarioResult, SuiteError> {
    let sc = Scenario::from_file(path)?;
    let name = stem(path);
    let r = scenario::run(&sc, |_| {})?;
    let dt = sc.config.physics_step * (r.summary.steps as f64 / (r.trace.len() - 1) as f64);
    if opts.traces {
        let d = opts.out.join(&name);
        std::fs::create_dir_all(&d).map_err(ReportError::at(&d))?;
        let f = std::fs::File::create(d.join("trace.csv"))?;
        scenario::trace::write_csv(std::io::BufWriter::new(f), &r.trace)?;
        std::fs::write(
            d.join("summary.json"),
            serde_json::to_string_pretty(&r.summary)?,
        )?;
    }
    let figure = format!("{name}.png");
    time_figure(&fig_dir.join(&figure), &name, &r.trace)?;
    let (mut impedance, mut impedance_predicted) = (None, Vec::new());
    if let (Some((freqs, t0, t1)), Some(env), Some(c)) = (
        multisine_window(&sc),
        plate(&sc),
        sc.circuit.controllers.first(),
    ) {
        impedance = ImpedanceEstimate::from_trace(&r.trace, t0, t1, &freqs);
        let l = stiffness_loop(&sc)?;
        let kp = if c.enabled { c.kp.value } else { 0.0 };
        impedance_predicted = predicted_zt(&l, &env, kp, c.ks.value, Timing::Sampled, &freqs)
            .iter()
            .map(|z| (z.re, z.im))
            .collect();
    }
    Ok(ScenarioResult {
        description: sc.config.description.clone().unwrap_or_default(),
        steady_ratio: r
            .summary
            .transparency_error
            .map(|_| r.summary.steady.f_hand_n / r.summary.steady.f_contact_n),
        tracking: tracking_error(&r.trace, 0.0, f64::INFINITY, 1e-3),
        master_port: PassivityObserver::master_port(&r.trace, dt),
        two_port: PassivityObserver::two_port(&r.trace, dt),
        summary: r.summary,
        figure,
        impedance,
        impedance_predicted,
        name,
    })
}

/// Felt stiffness against a spring plate of each stiffness in `k_env` [N/m], controller on and
/// off, from `base` (a rod-force scenario against one spring plate with two force holds; the
/// steady windows are the last 0.5 s of each hold of its table profile).
pub fn felt_stiffness_sweep(base: &Scenario, k_env: &[f64]) -> Result<Vec<FeltPoint>, SuiteError> {
    let Profile::Table { points } = &base.config.operator.profile else {
        return Err(ReportError::input(
            &base.file,
            "the sweep needs a table force profile",
        ));
    };
    if base.config.operator.drive != Drive::RodForce {
        return Err(ReportError::input(
            &base.file,
            "the sweep needs drive = \"rod_force\"",
        ));
    }
    // Holds: consecutive table points with equal values; windows end at the hold's end.
    let holds: Vec<(f64, f64)> = points
        .windows(2)
        .filter(|w| w[0][1] == w[1][1] && w[1][1] != 0.0)
        .map(|w| (w[1][0] - 0.5, w[1][0]))
        .collect();
    if holds.len() < 2 {
        return Err(ReportError::input(
            &base.file,
            "the sweep needs two force holds",
        ));
    }
    let (a, b) = (holds[0], holds[holds.len() - 1]);
    let cases: Vec<(f64, bool)> = k_env
        .iter()
        .flat_map(|&k| [(k, true), (k, false)])
        .collect();
    cases
        .par_iter()
        .map(|&(k, on)| {
            let mut sc = base.clone();
            for o in &mut sc.config.slave.obstacles {
                if let Obstacle::SpringPlate { stiffness, .. } = o {
                    *stiffness = k;
                }
            }
            let ci = 0;
            let ctrl = sc
                .circuit
                .controllers
                .get_mut(ci)
                .ok_or_else(|| ReportError::input(&base.file, "no controller"))?;
            ctrl.enabled = on;
            let (kp, ks) = (ctrl.kp.value, ctrl.ks.value);
            let r = scenario::run(&sc, |_| {})?;
            let l = stiffness_loop(&sc)?;
            let kt = held_stiffness(&l, if on { kp } else { 0.0 }, ks);
            Ok(FeltPoint {
                k_env_n_per_m: k,
                controller: on,
                felt_n_per_m: felt_stiffness(&r.trace, a, b),
                series_n_per_m: series(kt, k),
            })
        })
        .collect()
}

/// The Z-width of `base` (hand holding the master) with its lines set to each of `lengths` \[m\].
pub fn zwidth_rows(base: &Scenario, lengths: &[f64]) -> Result<Vec<ZWidthRow>, SuiteError> {
    let mut k_grid: Vec<f64> = log_grid(10.0, 1e6, 6);
    k_grid.insert(0, 0.0);
    k_grid.push(f64::INFINITY);
    lengths
        .par_iter()
        .map(|&len| {
            let mut sc = base.clone();
            sc.set_parameter(
                "line.*.length",
                len,
                Source::Derived("suite: Z-width sweep"),
            );
            sc.check_parameters()?;
            let l = stiffness_loop(&sc)?;
            let c = &sc.circuit.controllers[l.controller];
            let hand = Load::Spring {
                stiffness: sc.hand.stiffness.value,
                damping: sc.hand.damping.value,
            };
            let max_ks = k_grid
                .iter()
                .map(|&k| {
                    let env = if k == 0.0 {
                        Environment::FREE
                    } else {
                        Environment::spring(k)
                    };
                    (
                        k,
                        max_stable_ks(&l, hand, &env, c.kp.value, Timing::Sampled, 1e5),
                    )
                })
                .collect();
            let finite: Vec<f64> = log_grid(10.0, 1e7, 10);
            Ok(ZWidthRow {
                line_length_m: len,
                max_ks,
                ranges_paper_gains: stable_stiffness_ranges(
                    &l,
                    hand,
                    c.kp.value,
                    c.ks.value,
                    Timing::Sampled,
                    &finite,
                    0.0,
                    0.0,
                ),
                ranges_high_gain: stable_stiffness_ranges(
                    &l,
                    hand,
                    c.kp.value,
                    2.5 * c.ks.value,
                    Timing::Sampled,
                    &finite,
                    0.0,
                    0.0,
                ),
            })
        })
        .collect()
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

fn write_figures(r: &SuiteReport, dir: &Path) -> Result<(), SuiteError> {
    for s in &r.scenarios {
        let (Some(est), false) = (&s.impedance, s.impedance_predicted.is_empty()) else {
            continue;
        };
        let meas_mag: Vec<(f64, f64)> =
            est.points.iter().map(|p| (p.freq_hz, p.ratio_db)).collect();
        let meas_ph: Vec<(f64, f64)> = est
            .points
            .iter()
            .map(|p| (p.freq_hz, p.ratio_phase_deg))
            .collect();
        let pred: Vec<(f64, f64, f64)> = est
            .points
            .iter()
            .zip(&s.impedance_predicted)
            .map(|(p, z)| {
                let q = nalgebra::Complex::new(z.0, z.1) / p.ze();
                (p.freq_hz, 20.0 * q.norm().log10(), q.arg().to_degrees())
            })
            .collect();
        bode_plot(
            &dir.join(format!("{}_zt_over_ze.png", s.name)),
            &format!("{}: transmitted impedance Z_t/Z_e", s.name),
            "|Z_t/Z_e| [dB]",
            vec![
                (
                    "measured (multisine, Rapier)".into(),
                    meas_mag,
                    meas_ph,
                    false,
                ),
                (
                    "linear model".into(),
                    pred.iter().map(|p| (p.0, p.1)).collect(),
                    pred.iter().map(|p| (p.0, p.2)).collect(),
                    true,
                ),
            ],
            (1000, 800),
        )?;
    }
    if !r.felt.is_empty() {
        let pick = |on: bool, f: &dyn Fn(&FeltPoint) -> f64| -> Vec<(f64, f64)> {
            r.felt
                .iter()
                .filter(|p| p.controller == on)
                .map(|p| (p.k_env_n_per_m * 1e-3, f(p) * 1e-3))
                .collect()
        };
        line_plot(
            &dir.join("felt_stiffness.png"),
            &LinePlot {
                title: "felt stiffness against a spring plate".into(),
                x_label: "environment stiffness K_e [N/mm]".into(),
                y_label: "felt stiffness [N/mm]".into(),
                series: vec![
                    Series::new("controller on, simulated", pick(true, &|p| p.felt_n_per_m)),
                    Series::dashed(
                        "controller on, K_s·K_e/(K_s+K_e)",
                        pick(true, &|p| p.series_n_per_m),
                    ),
                    Series::new("passive, simulated", pick(false, &|p| p.felt_n_per_m)),
                    Series::dashed(
                        "passive, K_gas·K_e/(K_gas+K_e)",
                        pick(false, &|p| p.series_n_per_m),
                    ),
                ],
                log_x: true,
                log_y: true,
            },
            (1000, 600),
        )?;
    }
    if !r.zwidth.is_empty() {
        let series = r
            .zwidth
            .iter()
            .map(|z| {
                Series::new(
                    format!("{} m lines", z.line_length_m),
                    z.max_ks
                        .iter()
                        .filter(|(k, _)| *k > 0.0 && k.is_finite())
                        .map(|(k, ks)| (k * 1e-3, ks * 1e-3))
                        .collect(),
                )
            })
            .collect();
        line_plot(
            &dir.join("zwidth_max_ks.png"),
            &LinePlot {
                title: "largest stable K_s against an environment spring (K_p = 2.9 V/bar)".into(),
                x_label: "environment stiffness K_e [N/mm]".into(),
                y_label: "largest stable K_s [N/mm]".into(),
                series,
                log_x: true,
                log_y: false,
            },
            (1000, 600),
        )?;
    }
    if !r.rendered.is_empty() {
        line_plot(
            &dir.join("zwidth_rendered_band.png"),
            &LinePlot {
                title: "impedance rendered at the master, 5 m, paper gains".into(),
                x_label: "frequency [Hz]".into(),
                y_label: "|Z_t| [N·s/m]".into(),
                series: vec![
                    Series::new(
                        "slave held (upper edge)",
                        r.rendered.iter().map(|p| (p.0, p.2)).collect(),
                    ),
                    Series::new(
                        "slave free (lower edge)",
                        r.rendered.iter().map(|p| (p.0, p.1)).collect(),
                    ),
                ],
                log_x: true,
                log_y: true,
            },
            (1000, 600),
        )?;
    }
    Ok(())
}

fn fmt_k(k: f64) -> String {
    if k.is_infinite() {
        "rigid".into()
    } else if k == 0.0 {
        "free".into()
    } else {
        format!("{:.3}", k * 1e-3)
    }
}

fn ranges_text(r: &StiffnessRanges) -> String {
    let mut s: Vec<String> = r
        .stable
        .iter()
        .map(|(a, b)| format!("{}–{} N/mm", fmt_k(*a), fmt_k(*b)))
        .collect();
    if s.is_empty() {
        s.push("none of 0.01–10⁴ N/mm".into());
    }
    format!(
        "{}; free slave {}, rigid wall {}",
        s.join(", "),
        if r.free { "stable" } else { "unstable" },
        if r.rigid { "stable" } else { "unstable" }
    )
}

/// The report as markdown (figures under `figures/`).
pub fn markdown(r: &SuiteReport) -> String {
    let mut m = String::new();
    let _ = writeln!(m, "# Contact-scenario suite\n");
    let _ = writeln!(
        m,
        "Generated by `pneumatic-teleop suite`. Every scenario of the folder, run headlessly on \
         the Rapier rig; SI units, pressures absolute, forces positive along +x. *Felt* is the \
         hand's force on the master rod, *contact* the end effector's force on the environment. \
         Steady values are means over the last 10 % of each run; tracking error is \
         `x_m − x_s` (at rest: both pistons slower than 1 mm/s); *E_min* is the lowest energy \
         the operator has put into the master port (passivity observer, ≥ 0 for a passive port \
         started at rest).\n"
    );
    let _ = writeln!(
        m,
        "| scenario | bounded | felt [N] | contact [N] | felt/contact | mean abs / RMS / at rest error [mm] | E_min [J] | real-time factor |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|---|");
    for s in &r.scenarios {
        let t = &s.tracking;
        let _ = writeln!(
            m,
            "| `{}` | {} | {:.4} | {:.4} | {} | {:.3} / {:.3} / {} | {:.2e} | {:.1} |",
            s.name,
            if s.summary.bounded { "yes" } else { "**no**" },
            s.summary.steady.f_hand_n,
            s.summary.steady.f_contact_n,
            s.steady_ratio
                .map_or("—".to_string(), |x| format!("{x:.5}")),
            t.mean_abs_m * 1e3,
            t.rms_m * 1e3,
            if t.at_rest_mean_abs_m.is_finite() {
                format!("{:.3}", t.at_rest_mean_abs_m * 1e3)
            } else {
                "—".into()
            },
            s.master_port.min_energy_j,
            s.summary.real_time_factor
        );
    }
    let _ = writeln!(m);
    for s in &r.scenarios {
        let _ = writeln!(m, "## `{}`\n\n{}\n", s.name, s.description);
        let _ = writeln!(
            m,
            "Peak contact {:.3} N, first contact at {}, operator energy {:.4} J (min {:.2e} J), two-port energy {:.4} J (min {:.2e} J), pressures {:.3}–{:.3} bar.\n",
            s.summary.peak_contact_n,
            s.summary
                .first_contact_s
                .map_or("—".to_string(), |t| format!("{t:.3} s")),
            s.master_port.energy_j,
            s.master_port.min_energy_j,
            s.two_port.energy_j,
            s.two_port.min_energy_j,
            s.summary.min_pressure_pa * 1e-5,
            s.summary.max_pressure_pa * 1e-5
        );
        if s.master_port.min_energy_j < -1e-3 * s.master_port.throughput_j {
            let _ = writeln!(
                m,
                "The master port returned more energy than it received (E_min < 0): the port \
                 is active here, or energy was stored in the gas by the controller before it \
                 was switched off and is returned to the hand (a passive port only guarantees \
                 E ≥ −E_stored).\n"
            );
        }
        let _ = writeln!(m, "![{}](figures/{})\n", s.name, s.figure);
        if let Some(est) = &s.impedance {
            let _ = writeln!(
                m,
                "Transmitted impedance over [{:.1}, {:.1}) s (Lawrence 1993), measured against the linear model:\n",
                est.t0_s, est.t1_s
            );
            let _ = writeln!(
                m,
                "| f [Hz] | \\|Z_t\\| measured [N·s/m] | \\|Z_t\\| linear | \\|Z_e\\| measured | \\|Z_t/Z_e\\| [dB] | phase [deg] |"
            );
            let _ = writeln!(m, "|---|---|---|---|---|---|");
            for (p, z) in est.points.iter().zip(&s.impedance_predicted) {
                let _ = writeln!(
                    m,
                    "| {} | {:.3} | {:.3} | {:.3} | {:.2} | {:.1} |",
                    p.freq_hz,
                    p.zt().norm(),
                    nalgebra::Complex::new(z.0, z.1).norm(),
                    p.ze().norm(),
                    p.ratio_db,
                    p.ratio_phase_deg
                );
            }
            let _ = writeln!(m, "\n![Z_t/Z_e](figures/{}_zt_over_ze.png)\n", s.name);
        }
    }
    if !r.felt.is_empty() {
        let _ = writeln!(m, "## Felt stiffness against environment stiffness\n");
        let _ = writeln!(
            m,
            "Spring plate, force holds on the master rod; felt = ΔF_hand/Δx_m between the holds. \
             Expected: transmission and environment in series, `K_t·K_e/(K_t + K_e)`, with \
             `K_t = K_s` (controller) or the trapped-gas spring (passive), both from the linear \
             model.\n"
        );
        let _ = writeln!(
            m,
            "| K_e [N/mm] | controller | felt [N/mm] | series [N/mm] | error |"
        );
        let _ = writeln!(m, "|---|---|---|---|---|");
        for p in &r.felt {
            let _ = writeln!(
                m,
                "| {:.1} | {} | {:.4} | {:.4} | {:+.2} % |",
                p.k_env_n_per_m * 1e-3,
                if p.controller { "on" } else { "off" },
                p.felt_n_per_m * 1e-3,
                p.series_n_per_m * 1e-3,
                100.0 * (p.felt_n_per_m / p.series_n_per_m - 1.0)
            );
        }
        let _ = writeln!(m, "\n![felt stiffness](figures/felt_stiffness.png)\n");
    }
    if !r.zwidth.is_empty() {
        let _ = writeln!(m, "## Z-width\n");
        let _ = writeln!(
            m,
            "Linear model, sampled controller, hand holding the master (k_h, B_h), slave against \
             an environment spring; the largest `K_s` below which every gain is stable (Colgate \
             & Brown 1994), at K_p = 2.9 V/bar.\n"
        );
        // The table shows the free slave, whole decades of K_e and the rigid wall; the figure
        // shows the whole grid.
        let shown =
            |k: f64| !k.is_finite() || k == 0.0 || (k.log10() - k.log10().round()).abs() < 1e-9;
        let mut head = "| line |".to_string();
        let mut rule = "|---|".to_string();
        for (k, _) in r.zwidth[0].max_ks.iter().filter(|(k, _)| shown(*k)) {
            let _ = write!(head, " K_e {} |", fmt_k(*k));
            rule.push_str("---|");
        }
        let _ = writeln!(m, "{head}\n{rule}");
        for z in &r.zwidth {
            let mut row = format!("| {} m |", z.line_length_m);
            for (_, ks) in z.max_ks.iter().filter(|(k, _)| shown(*k)) {
                let _ = write!(row, " {:.3} |", ks * 1e-3);
            }
            let _ = writeln!(m, "{row}");
        }
        let _ = writeln!(
            m,
            "\n(largest stable K_s in N/mm; K_e in N/mm.) Against stiff environments (K_e above \
             about 7 N/mm, the wall included) longer lines lower the stable gain, as the paper \
             expects; against soft ones and in free motion they raise it, because the longer \
             line damps the slave's gas-spring mode.\n"
        );
        for z in &r.zwidth {
            let _ = writeln!(
                m,
                "- {} m: stable environments at the paper's gains: {}; at 2.5 × K_s: {}.",
                z.line_length_m,
                ranges_text(&z.ranges_paper_gains),
                ranges_text(&z.ranges_high_gain)
            );
        }
        let _ = writeln!(
            m,
            "\n![Z-width](figures/zwidth_max_ks.png)\n\n![rendered band](figures/zwidth_rendered_band.png)\n"
        );
    }
    m
}
