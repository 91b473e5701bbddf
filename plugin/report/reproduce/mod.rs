//! `pneumatic-teleop reproduce`: every claim of the paper (docs/model.md's table) recomputed with this
//! project's model, next to the paper's value, with how it was computed and why they differ;
//! writes `reproduction.md` and its PNG figures.
//!
//! Layering: above [`crate::analysis`] and [`crate::scenario`] (it runs both); the figures go
//! through the plotting functions of [`super`].
//!
//! Everything is computed, nothing is copied from earlier runs: the linear figures from
//! [`crate::analysis`], the simulated ones from headless Rapier runs of scenarios built here on
//! the embedded 5 m rig (10 m and 15 m by overriding `line.*.length`).

use super::{bode_plot, line_plot, panels, LinePlot, Series};
use crate::analysis::loops::{held_stiffness, tracking_bandwidth};
use crate::analysis::lti::log_grid;
use crate::analysis::map::{
    linspace, map_contours, phase_margin_map, MAP_HALVINGS, MAP_LEVELS_DEG,
};
use crate::analysis::{self, Timing};
use crate::scenario::{self, Scenario};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

mod experiment;
mod markdown;
pub use experiment::*;
pub use markdown::*;

/// Any error of the reproduction (scenario, analysis, plotting, I/O), as text naming its cause.
pub type ReproError = super::ReportError;

/// A parameter set: dotted parameter names → SI values (empty: the documented `fpmc2013` set).
pub type ParamSet = BTreeMap<String, f64>;

/// Builds a scenario on the embedded 5 m rig with `body` (TOML after the top-level keys) and
/// the parameter set (plus `extra` parameters).
fn scenario(
    label: &str,
    top: &str,
    body: &str,
    params: &ParamSet,
    extra: &[(&str, f64)],
) -> Result<Scenario, ReproError> {
    let mut p = params.clone();
    for (k, v) in extra {
        p.insert(k.to_string(), *v);
    }
    let mut table = String::from("[parameters]\n");
    for (k, v) in &p {
        let _ = writeln!(table, "{k:?} = {v:e}");
    }
    let text = format!("rig = \"builtin:teleop_5m\"\n{top}\n{table}\n{body}\n");
    Ok(Scenario::from_str(&text, label, Path::new("."))?)
}

/// The figures of one parameter set.
#[derive(Clone, Debug, Default)]
pub struct Reproduction {
    /// Name of the set.
    pub name: String,
    /// The parameter overrides (empty: documented set).
    pub params: ParamSet,
    /// Passive (open-loop) held stiffness, linear [N/m].
    pub passive_linear: f64,
    /// Passive held stiffness from the 10 N ramp in Rapier [N/m].
    pub passive_sim: f64,
    /// Closed-loop held stiffness, linear [N/m].
    pub closed_linear: f64,
    /// Closed-loop held stiffness from the 10 N ramp in Rapier [N/m].
    pub closed_sim: f64,
    /// Phase margin at the paper's gains, sampled \[deg\].
    pub pm_sampled: f64,
    /// Phase margin at the paper's gains, continuous \[deg\].
    pub pm_continuous: f64,
    /// Gain margin, sampled \[dB\].
    pub gm_sampled: f64,
    /// Crossover, sampled \[Hz\].
    pub fc_sampled: f64,
    /// Phase crossover (the slave resonance), sampled \[Hz\].
    pub f180_sampled: f64,
    /// Relative spread `(max − min)/mean` of `K_p·K_s` along the 60°, 70°, 80° lines.
    pub product_spread: Vec<(f64, f64, usize)>,
    /// Tracking, 25 mm at 0.4 Hz, K_s = 2.4 N/mm: mean |e| \[m\].
    pub tracking_mean_abs: f64,
    /// Same, RMS \[m\].
    pub tracking_rms: f64,
    /// Same at K_s = 1.2 N/mm (Fig. 9): mean |e| \[m\].
    pub tracking_mean_abs_ks12: f64,
    /// Error at rest after a 12.5 mm move \[m\].
    pub error_at_rest: f64,
    /// Line-length study rows.
    pub lines: Vec<LineRow>,
}

/// One row of the line-length study.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LineRow {
    /// Line length \[m\].
    pub length: f64,
    /// Passive held stiffness [N/m].
    pub passive: f64,
    /// Phase margin, sampled \[deg\].
    pub pm: f64,
    /// Gain margin, sampled \[dB\].
    pub gm: f64,
    /// Crossover \[Hz\].
    pub fc: f64,
    /// Tracking bandwidth \[Hz\].
    pub bandwidth: f64,
    /// Simulated tracking mean |e| (25 mm, 0.4 Hz) \[m\].
    pub tracking: f64,
    /// Closed loop stable at the paper's gains.
    pub stable: bool,
}

const TRACKING: &str = "[operator]\ndrive = \"hand_position\"\n\
    profile = { kind = \"sine\", amplitude = 0.0125, frequency = 0.4 }\n[slave]\nmode = \"free\"\n";
const HELD: &str = "[operator]\ndrive = \"rod_force\"\n\
    profile = { kind = \"ramp\", from = 0.0, to = 10.0, start = 0.2, duration = 2.0 }\n\
    [slave]\nmode = \"held\"\n";

/// Computes every figure for one parameter set; writes its plots into `fig_dir` with file names
/// prefixed by `prefix`.
pub fn compute(
    name: &str,
    params: &ParamSet,
    fig_dir: &Path,
    prefix: &str,
    progress: &mut dyn FnMut(&str),
) -> Result<Reproduction, ReproError> {
    let mut r = Reproduction {
        name: name.to_string(),
        params: params.clone(),
        ..Default::default()
    };
    crate::output::create_dir(fig_dir)?;
    let out = Out {
        name,
        params,
        fig_dir,
        prefix,
    };
    progress("linear model");
    let l = linear_margins_and_bode(&mut r, &out)?;
    progress("phase-margin map");
    phase_margin_map_and_product(&mut r, &out, &l)?;
    progress("held slave, 10 N ramp (Fig. 11)");
    held_slave(&mut r, &out)?;
    progress("tracking 25 mm at 0.4 Hz (Fig. 9/10)");
    tracking_and_rest(&mut r, &out)?;
    for len in [5.0, 10.0, 15.0] {
        progress(&format!("line length {len} m"));
        line_length_row(&mut r, &out, len)?;
    }
    Ok(r)
}

/// Where one parameter set's figures go, and its name and parameters.
struct Out<'a> {
    name: &'a str,
    params: &'a ParamSet,
    fig_dir: &'a Path,
    prefix: &'a str,
}

/// Linear stiffnesses and margins (sampled and continuous) and the loop-gain Bode figure.
fn linear_margins_and_bode(
    r: &mut Reproduction,
    out: &Out,
) -> Result<analysis::StiffnessLoop, ReproError> {
    let Out {
        name,
        params,
        fig_dir,
        prefix,
    } = *out;
    let base = scenario(
        "reproduce",
        "duration = 1.0",
        "[operator]\ndrive = \"hand_position\"\nprofile = { kind = \"hold\" }\n",
        params,
        &[],
    )?;
    let l = analysis::stiffness_loop(&base)?;
    let c = l.plant.network.controllers()[l.controller].clone();
    r.passive_linear = held_stiffness(&l, 0.0, c.ks);
    r.closed_linear = held_stiffness(&l, c.kp, c.ks);
    let gs = l.default_grid(Timing::Sampled);
    let gc = l.default_grid(Timing::Continuous);
    let s = l.analyse(c.kp, c.ks, Timing::Sampled, &gs);
    let cc = l.analyse(c.kp, c.ks, Timing::Continuous, &gc);
    r.pm_sampled = s.margins.phase_margin_deg;
    r.pm_continuous = cc.margins.phase_margin_deg;
    r.gm_sampled = s.margins.gain_margin_db;
    r.fc_sampled = s.margins.crossover_hz;
    r.f180_sampled = s.margins.phase_crossover_hz;
    // Bode of L.
    let freqs = log_grid(0.01, 0.999 * 0.5 / l.period, 80);
    let bode = |t: Timing| {
        let b = l.loop_gain_lti(c.kp, c.ks, t).bode(&freqs, 0, 0);
        let mag: Vec<(f64, f64)> = b.iter().map(|p| (p.freq_hz, p.mag_db)).collect();
        let pha: Vec<(f64, f64)> = b.iter().map(|p| (p.freq_hz, p.phase_deg)).collect();
        (mag, pha)
    };
    let (ms, ps) = bode(Timing::Sampled);
    let (mc, pc) = bode(Timing::Continuous);
    bode_plot(
        &fig_dir.join(format!("{prefix}bode_loop_gain.png")),
        &format!(
            "Loop gain L = -(K_s/A_p)·H at K_p = {:.1} V/bar, K_s = {:.1} N/mm ({name})",
            c.kp * 1e5,
            c.ks * 1e-3
        ),
        "|L| [dB]",
        vec![
            ("sampled 1 kHz (ZOH)".into(), ms, ps, false),
            ("continuous".into(), mc, pc, true),
        ],
        (1000, 800),
    )?;
    Ok(l)
}

/// Fig. 7: the phase-margin map over (K_p, K_s), and the spread of K_p·K_s along its 60°,
/// 70° and 80° iso-lines (the paper's product claim).
fn phase_margin_map_and_product(
    r: &mut Reproduction,
    out: &Out,
    l: &analysis::StiffnessLoop,
) -> Result<(), ReproError> {
    let Out {
        name,
        fig_dir,
        prefix,
        ..
    } = *out;
    let c = l.plant.network.controllers()[l.controller].clone();
    let kps: Vec<f64> = linspace(0.5, 6.0, 45).iter().map(|v| v * 1e-5).collect();
    let kss: Vec<f64> = linspace(0.2, 6.0, 45).iter().map(|v| v * 1e3).collect();
    let map = phase_margin_map(l, &kps, &kss, Timing::Sampled, &|_| {});
    let contours = map_contours(
        l,
        &map,
        Timing::Sampled,
        &MAP_LEVELS_DEG,
        MAP_HALVINGS,
        &|_| {},
    )?;
    super::map_figure::plot_map(
        &fig_dir.join(format!("{prefix}fig7_phase_margin_map.png")),
        &map,
        &contours,
        (c.kp, c.ks),
        name,
        Timing::Sampled,
    )?;
    let xs: Vec<f64> = kps.iter().map(|v| v * 1e5).collect();
    let ys: Vec<f64> = kss.iter().map(|v| v * 1e-3).collect();
    let z = crate::analysis::map::stable_margin_grid(&map);
    for level in [60.0, 70.0, 80.0] {
        let segs = super::iso_segments(&xs, &ys, &z, level);
        let prods: Vec<f64> = segs
            .iter()
            .flat_map(|(a, b)| [a.0 * a.1, b.0 * b.1])
            .collect();
        if prods.is_empty() {
            r.product_spread.push((level, f64::NAN, 0));
            continue;
        }
        let mean = prods.iter().sum::<f64>() / prods.len() as f64;
        let (lo, hi) = prods
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        r.product_spread
            .push((level, (hi - lo) / mean, prods.len()));
    }
    Ok(())
}

/// Fig. 11: held slave under a 10 N ramp, closed loop and passive, against the linear lines.
fn held_slave(r: &mut Reproduction, out: &Out) -> Result<(), ReproError> {
    let Out {
        name,
        params,
        fig_dir,
        prefix,
    } = *out;
    let held = scenario("held", "duration = 4.0", HELD, params, &[])?;
    let hr = scenario::run(&held, |_| {})?;
    let passive_sc = scenario(
        "held-passive",
        "duration = 4.0",
        &format!("[controller]\nenabled = false\n{HELD}"),
        params,
        &[],
    )?;
    let hp = scenario::run(&passive_sc, |_| {})?;
    r.closed_sim = hr.summary.steady_stiffness_n_per_m.unwrap_or(f64::NAN);
    r.passive_sim = hp.summary.steady_stiffness_n_per_m.unwrap_or(f64::NAN);
    let fd = |t: &[scenario::TraceRow]| -> Vec<(f64, f64)> {
        let (xm0, xs0) = (t[0].x_master_m, t[0].x_slave_m);
        t.iter()
            .step_by(5)
            .map(|row| {
                (
                    ((row.x_master_m - xm0) - (row.x_slave_m - xs0)) * 1e3,
                    row.f_hand_n,
                )
            })
            .collect()
    };
    let line = |k: f64, xmax_mm: f64| vec![(0.0, 0.0), (xmax_mm, k * xmax_mm * 1e-3)];
    let xmax = 10.0 / r.passive_linear.max(1.0) * 1e3;
    line_plot(
        &fig_dir.join(format!("{prefix}fig11_held_force.png")),
        &LinePlot {
            title: format!("Slave held, 10 N ramp on the master ({name})"),
            x_label: "x_m - x_s [mm]".into(),
            y_label: "force on the master [N]".into(),
            series: vec![
                Series::new("simulated, controller on", fd(&hr.trace)),
                Series::new("simulated, passive (controller off)", fd(&hp.trace)),
                Series::dashed(
                    format!("linear K_s = {:.2} N/mm", r.closed_linear * 1e-3),
                    line(r.closed_linear, 10.0 / r.closed_linear * 1e3),
                ),
                Series::dashed(
                    format!("linear passive {:.3} N/mm", r.passive_linear * 1e-3),
                    line(r.passive_linear, xmax),
                ),
            ],
            log_x: false,
            log_y: false,
        },
        (1000, 650),
    )?;
    Ok(())
}

/// Fig. 9/10: tracking of a 25 mm hand motion at 0.4 Hz (K_s = 2.4 and 1.2 N/mm), and the
/// error at rest after a move.
fn tracking_and_rest(r: &mut Reproduction, out: &Out) -> Result<(), ReproError> {
    let Out {
        name,
        params,
        fig_dir,
        prefix,
    } = *out;
    let tr = scenario::run(
        &scenario("tracking", "duration = 10.0", TRACKING, params, &[])?,
        |_| {},
    )?;
    r.tracking_mean_abs = tr.summary.tracking_error_mean_abs_m;
    r.tracking_rms = tr.summary.tracking_error_rms_m;
    let tr12 = scenario::run(
        &scenario(
            "tracking-ks1.2",
            "duration = 10.0",
            &format!("[controller]\nks_n_per_m = 1200.0\n{TRACKING}"),
            params,
            &[],
        )?,
        |_| {},
    )?;
    r.tracking_mean_abs_ks12 = tr12.summary.tracking_error_mean_abs_m;
    let pos = |t: &[scenario::TraceRow], f: fn(&scenario::TraceRow) -> f64| -> Vec<(f64, f64)> {
        t.iter()
            .step_by(10)
            .map(|row| (row.t_s, f(row) * 1e3))
            .collect()
    };
    panels(
        &fig_dir.join(format!("{prefix}fig9_10_tracking.png")),
        &[
            LinePlot {
                title: format!("Free slave, 25 mm hand motion at 0.4 Hz, K_s = 1.2 N/mm ({name})"),
                x_label: "t [s]".into(),
                y_label: "position [mm]".into(),
                series: vec![
                    Series::dashed("hand x_h", pos(&tr12.trace, |r| r.x_hand_m)),
                    Series::new("master x_m", pos(&tr12.trace, |r| r.x_master_m)),
                    Series::new("slave x_s", pos(&tr12.trace, |r| r.x_slave_m)),
                ],
                log_x: false,
                log_y: false,
            },
            LinePlot {
                title: "Tracking error x_m - x_s".into(),
                x_label: "t [s]".into(),
                y_label: "error [mm]".into(),
                series: vec![
                    Series::new(
                        "K_s = 1.2 N/mm",
                        pos(&tr12.trace, |r| r.x_master_m - r.x_slave_m),
                    ),
                    Series::new(
                        "K_s = 2.4 N/mm",
                        pos(&tr.trace, |r| r.x_master_m - r.x_slave_m),
                    ),
                ],
                log_x: false,
                log_y: false,
            },
        ],
        (1000, 800),
    )?;
    // At rest after a move: a 12.5 mm hand ramp over 1 s, then hold.
    let rest = scenario::run(
        &scenario(
            "rest",
            "duration = 4.0",
            "[operator]\ndrive = \"hand_position\"\n\
             profile = { kind = \"ramp\", to = 0.15, start = 0.2, duration = 1.0 }\n\
             [slave]\nmode = \"free\"\n",
            params,
            &[],
        )?,
        |_| {},
    )?;
    r.error_at_rest = rest.summary.steady.error_m;
    Ok(())
}

/// One row of the line-length table: passive stiffness, margins, bandwidth and simulated
/// tracking with every line `len` \[m\] long.
fn line_length_row(r: &mut Reproduction, out: &Out, len: f64) -> Result<(), ReproError> {
    let params = out.params;
    let ex = [("line.*.length", len)];
    let sc = scenario(
        "lines",
        "duration = 1.0",
        "[operator]\ndrive = \"hand_position\"\nprofile = { kind = \"hold\" }\n",
        params,
        &ex,
    )?;
    let ll = analysis::stiffness_loop(&sc)?;
    let cl = ll.plant.network.controllers()[ll.controller].clone();
    let a = ll.analyse(
        cl.kp,
        cl.ks,
        Timing::Sampled,
        &ll.default_grid(Timing::Sampled),
    );
    let bw = tracking_bandwidth(&ll, cl.kp, cl.ks, Timing::Continuous);
    let trl = scenario::run(
        &scenario("lines-tracking", "duration = 10.0", TRACKING, params, &ex)?,
        |_| {},
    )?;
    let tracking = if trl.summary.bounded {
        trl.summary.tracking_error_mean_abs_m
    } else {
        f64::NAN
    };
    r.lines.push(LineRow {
        length: len,
        passive: held_stiffness(&ll, 0.0, cl.ks),
        pm: a.margins.phase_margin_deg,
        gm: a.margins.gain_margin_db,
        fc: a.margins.crossover_hz,
        bandwidth: bw,
        tracking,
        stable: a.closed_loop_stable,
    });
    Ok(())
}
