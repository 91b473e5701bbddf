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
use crate::analysis::map::{linspace, phase_margin_map};
use crate::analysis::{self, Timing};
use crate::scenario::{self, Scenario};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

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
    std::fs::create_dir_all(fig_dir)?;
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
    super::map_figure::plot_map(
        &fig_dir.join(format!("{prefix}fig7_phase_margin_map.png")),
        &map,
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

fn f(v: f64, digits: usize) -> String {
    if v.is_nan() {
        "—".into()
    } else if v.is_infinite() {
        "∞".into()
    } else {
        format!("{v:.digits$}")
    }
}

/// The markdown report for the documented set and, optionally, a calibrated one.
pub fn markdown(doc: &Reproduction, cal: Option<(&Reproduction, &str)>, fig_rel: &str) -> String {
    let mut s = String::new();
    let sets: Vec<&Reproduction> = std::iter::once(doc).chain(cal.map(|c| c.0)).collect();
    let _ = writeln!(
        s,
        "# Reproduction of Elmasry & Liermann (FPMC2013)\n\n\
         Generated by `pneumatic-teleop reproduce`; do not edit by hand. Every number below is \
         recomputed by that command: linear figures from the linearised model \
         (`pneumatic-teleop linearize`), simulated ones from headless Rapier runs (1 ms step, \
         impulse joints) of scenarios built on the embedded 5 m rig.\n"
    );
    let _ = writeln!(s, "Parameter sets:\n");
    let _ = writeln!(
        s,
        "- **documented**: the `fpmc2013` set, every value with its source \
         (`pneumatic-teleop params urdf/teleop_5m.urdf`)."
    );
    if let Some((c, how)) = cal {
        let _ = writeln!(s, "- **calibrated**: {how}. Overrides:");
        for (k, v) in &c.params {
            let _ = writeln!(s, "  - `{k}` = {v:.6e}");
        }
    }
    claims_table(&mut s, &sets);
    line_length_tables(&mut s, &sets);
    why_they_differ(&mut s, doc);
    figure_list(&mut s, &sets, &doc.name, fig_rel);
    s
}

/// The claims table: one row per claim of the paper, a column per parameter set.
fn claims_table(s: &mut String, sets: &[&Reproduction]) {
    let hdr = |s: &mut String| {
        let _ = write!(s, "\n| claim | paper |");
        for r in sets {
            let _ = write!(s, " {} |", r.name);
        }
        let _ = write!(s, " how computed |\n|---|---|");
        for _ in sets {
            let _ = write!(s, "---|");
        }
        let _ = writeln!(s, "---|");
    };
    hdr(s);
    let row = |s: &mut String,
               claim: &str,
               paper: &str,
               v: &dyn Fn(&Reproduction) -> String,
               how: &str| {
        let _ = write!(s, "| {claim} | {paper} |");
        for r in sets {
            let _ = write!(s, " {} |", v(r));
        }
        let _ = writeln!(s, " {how} |");
    };
    row(s, "open-loop (passive) stiffness, linear [N/mm]", "0.29 (§5), 0.23 (results)",
        &|r| f(r.passive_linear * 1e-3, 3),
        "slave held, spools centred: `F/x_m` of the linear model at DC (= `A_p²·P_eq·(1/V_1+1/V_2)`)");
    row(
        s,
        "open-loop stiffness, simulated [N/mm]",
        "0.23 (measured)",
        &|r| f(r.passive_sim * 1e-3, 3),
        "10 N ramp, controller off, slope of steady force over x_m − x_s",
    );
    row(
        s,
        "closed-loop stiffness, linear [N/mm]",
        "2.4",
        &|r| f(r.closed_linear * 1e-3, 3),
        "slave held, DC of the closed loop",
    );
    row(
        s,
        "closed-loop stiffness, simulated [N/mm]",
        "2.4 (Fig. 11)",
        &|r| f(r.closed_sim * 1e-3, 3),
        "10 N ramp, controller on (paper Fig. 11)",
    );
    row(
        s,
        "closed / open-loop ratio",
        "> 10 (2.4/0.23 ≈ 10.4)",
        &|r| f(r.closed_sim / r.passive_sim, 2),
        "simulated stiffnesses",
    );
    row(
        s,
        "phase margin at 2.9 V/bar, 2.4 N/mm [deg]",
        "≈ 80",
        &|r| {
            format!(
                "{} (continuous {})",
                f(r.pm_sampled, 1),
                f(r.pm_continuous, 1)
            )
        },
        "`L = −(K_s/A_p)·H`, 1 kHz ZOH; hand held (k_h, B_h), slave free",
    );
    row(
        s,
        "gain margin there [dB]",
        "—",
        &|r| f(r.gm_sampled, 2),
        "phase crossover nearest |L| = 1",
    );
    row(
        s,
        "crossover frequency [Hz]",
        "—",
        &|r| f(r.fc_sampled, 2),
        "|L| = 1",
    );
    for (i, lvl) in [60.0, 70.0, 80.0].iter().enumerate() {
        row(
            s,
            &format!("spread of K_p·K_s along the {lvl}° line"),
            "≈ 0 (hyperbola-like)",
            &|r| {
                r.product_spread.get(i).map_or("—".into(), |p| {
                    format!("{} % ({} pts)", f(p.1 * 100.0, 1), p.2)
                })
            },
            "(max − min)/mean of the product at the iso-line points of the map",
        );
    }
    row(
        s,
        "tracking error, 25 mm at 0.4 Hz, mean abs [mm]",
        "≈ 0.7 (simulated: 2/3), 2 (experiment)",
        &|r| {
            format!(
                "{} (K_s = 1.2: {})",
                f(r.tracking_mean_abs * 1e3, 3),
                f(r.tracking_mean_abs_ks12 * 1e3, 3)
            )
        },
        "hand-position drive, free slave, K_s = 2.4 N/mm (and 1.2)",
    );
    row(
        s,
        "tracking error RMS [mm]",
        "—",
        &|r| f(r.tracking_rms * 1e3, 3),
        "same run",
    );
    row(
        s,
        "error at rest [mm]",
        "0 (simulated), 0.6 (experiment)",
        &|r| f(r.error_at_rest * 1e3, 4),
        "12.5 mm move, then hold; steady x_m − x_s",
    );
}

/// The line-length table of each parameter set.
fn line_length_tables(s: &mut String, sets: &[&Reproduction]) {
    let _ = writeln!(s, "\n## Line length\n");
    for r in sets {
        let _ = writeln!(s, "\n{} set:\n\n| line [m] | passive stiffness [N/mm] | phase margin [deg] | gain margin [dB] | crossover [Hz] | tracking bandwidth [Hz] | tracking mean abs [mm] | closed loop stable |\n|---|---|---|---|---|---|---|---|", r.name);
        for l in &r.lines {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} |",
                f(l.length, 0),
                f(l.passive * 1e-3, 3),
                f(l.pm, 1),
                f(l.gm, 2),
                f(l.fc, 2),
                f(l.bandwidth, 2),
                f(l.tracking * 1e3, 3),
                l.stable
            );
        }
    }
}

/// Why the documented set differs from the paper's numbers (its own values inserted).
fn why_they_differ(s: &mut String, doc: &Reproduction) {
    let d = doc;
    let v_ratio = d.passive_linear / 290.0;
    let _ = writeln!(
        s,
        "\n## Why they differ\n\n\
         - **Open-loop stiffness** ({:.3} vs 0.29/0.23 N/mm). With the spools centred the gas of \
         each side is trapped, so the stiffness is exactly `A_p²·P_eq·(1/V_1 + 1/V_2)` (the linear \
         and the simulated values agree). It is set by `P_eq/V_side`, i.e. by the supply pressure \
         (P_eq ≈ 0.76·P_s at b = 0.3, eq. 17) and the dead volumes, neither of which the paper \
         gives (assumed: 7 bar abs, 5 cm³). Matching 0.29 N/mm needs `P_eq/V_side` {:.1}× smaller \
         than assumed — the calibrated set shows which values that takes.\n\
         - **Closed-loop stiffness** (2.4 N/mm) is reproduced exactly: in steady state the \
         proportional inner loop holds `P_mn = P_ref,n` with no leakage, so `F = K_s·(x_m − x_s)` \
         whatever the other parameters. The ratio to the open loop is therefore `K_s/k_passive` \
         and inherits the open-loop difference.\n\
         - **Phase margin** ({:.1}° vs ≈ 80°) depends on parameters the paper does not state: \
         spool bandwidth (assumed 100 Hz), piston mass (0.2 kg), the hand model (k_h, B_h) and \
         the volumes. The small gain margin ({:.2} dB, phase crossover at {:.1} Hz) comes from \
         the lightly damped slave gas-spring resonance there (viscous friction 0.33 N·s/m gives ζ ≈ 0.01); the \
         paper's experiments would add seal (Coulomb) friction, which damps it.\n\
         - **Constant-margin lines**: near the operating point (70° line) `K_p·K_s` varies by \
         {} along the line, so the hyperbola rule holds there; it does not hold at small margins \
         (where the resonance sets the boundary) or for K_p small enough that the spool lag no \
         longer matters.\n\
         - **Tracking error** ({:.3} mm vs ≈ 0.7 mm simulated, 2 mm measured). The model's only \
         friction is viscous; a free slave then needs almost no force, and the error is \
         `e ≈ (m_p·a + β·v)/K_s` plus the dynamic lag. A seal friction `F_c` adds `F_c/K_s` \
         (0.7 mm at 2.4 N/mm needs F_c ≈ 1.7 N), which docs/model.md does not include. At rest the \
         error is zero, as in the paper's simulation ({:.1e} mm).\n\
         - **Line length**: longer lines add volume (lower passive stiffness), move the slave \
         resonance down and lower the crossover and bandwidth; the tracking error grows with them.\n",
        d.passive_linear * 1e-3,
        v_ratio,
        d.pm_sampled,
        d.gm_sampled,
        d.f180_sampled,
        d.product_spread
            .get(1)
            .map_or("—".into(), |p| format!("{:.1} %", p.1 * 100.0)),
        d.tracking_mean_abs * 1e3,
        d.error_at_rest.abs() * 1e3,
    );
}

/// The figures of each set, with captions.
fn figure_list(s: &mut String, sets: &[&Reproduction], doc_name: &str, fig_rel: &str) {
    let _ = writeln!(s, "\n## Figures\n");
    for r in sets {
        let p = if r.name == doc_name {
            ""
        } else {
            "calibrated_"
        };
        let _ = writeln!(s, "{} set:\n", r.name);
        for (file, cap) in [
            (
                "fig7_phase_margin_map.png",
                "Fig. 7 analogue: phase margin over (K_p, K_s), sampled 1 kHz",
            ),
            (
                "bode_loop_gain.png",
                "Bode of the loop gain at the paper's gains",
            ),
            (
                "fig9_10_tracking.png",
                "Fig. 9/10 analogue: tracking 25 mm at 0.4 Hz",
            ),
            (
                "fig11_held_force.png",
                "Fig. 11 analogue: slave held, 10 N ramp",
            ),
        ] {
            let _ = writeln!(s, "![{cap}]({fig_rel}/{p}{file})\n\n*{cap}.*\n");
        }
    }
}
