//! Export of the linear model and the phase-margin map: JSON, CSV and the Fig. 7 contour plot.

use super::loops::{held_stiffness, tracking_bandwidth, Timing};
use super::lti::Margins;
use super::map::MapPoint;
use super::plant::Named;
use super::AnalysisError;
use crate::output::{self, OutputError};
use crate::scenario::Scenario;
use std::io::Write;
use std::path::Path;

/// A linear model as exported by `pneumatic-teleop linearize --json`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Linearization {
    /// Scenario or rig file.
    pub source: String,
    /// `continuous` or `sampled`.
    pub timing: Timing,
    /// Sample period of `A`, `B` when sampled \[s\] (the control period), else 0.
    pub sample_period_s: f64,
    /// State matrix, row-major (`A`, or `Φ` when sampled); empty unless asked for
    /// ([`linearization_with`]'s `matrices`: `Φ` of a large plant is a dense matrix exponential).
    pub a: Vec<Vec<f64>>,
    /// Input matrix, row-major (`B`, or `Γ`). `Γ` holds every input over the period: exact for
    /// the valve voltages (the controller holds them), a model of a stepwise force or motion
    /// for the others; the library's responses to a continuously moving prescribed master are
    /// the sampled-data response instead (`StiffnessLoop::sampled_motion_response`,
    /// docs/analysis.md).
    pub b: Vec<Vec<f64>>,
    /// Output matrix, row-major.
    pub c: Vec<Vec<f64>>,
    /// Feed-through, row-major.
    pub d: Vec<Vec<f64>>,
    /// States with units.
    pub states: Vec<Named>,
    /// Inputs with units (valve voltages, rod forces).
    pub inputs: Vec<Named>,
    /// Outputs with units (sensors, cylinder coordinates).
    pub outputs: Vec<Named>,
    /// Operating point `z₀`, in the units of `states`.
    pub operating_point: Vec<f64>,
    /// Bias pressure `P_eq` \[Pa\] (every node at the operating point).
    pub p_eq_pa: f64,
    /// Scaled residual `|f(z₀)|` [1/s].
    pub residual: f64,
    /// Inner gain [V/Pa].
    pub kp_v_per_pa: f64,
    /// Outer gain [N/m].
    pub ks_n_per_m: f64,
    /// Control period \[s\].
    pub period_s: f64,
    /// Margins of `L = −(K_s/A_p)·H` at these gains.
    #[serde(serialize_with = "ser_margins")]
    pub margins: Margins,
    /// Closed-loop stability at these gains.
    pub closed_loop_stable: bool,
    /// Closed-loop poles `[re, im]` (`s` [1/s] or `z`) of the model analysed: with
    /// `model_reduction` set, the reduced model's (Ritz values: the poles that carry the
    /// response approximate the full model's, `super::reduce` says how well).
    pub closed_loop_poles: Vec<[f64; 2]>,
    /// The plant reduction the margins, poles and bandwidth were computed on
    /// ([`super::reduce`]; orders and the measured error), `None` for the full plant.
    pub model_reduction: Option<super::reduce::ReductionInfo>,
    /// Held-slave transmission stiffness with the controller [N/m].
    pub closed_loop_stiffness_n_per_m: f64,
    /// Held-slave stiffness with spools centred (passive) [N/m].
    pub passive_stiffness_n_per_m: f64,
    /// Tracking bandwidth `|x_s/x_m|` −3 dB \[Hz\].
    pub bandwidth_hz: f64,
    /// The band chosen for distributed lines whose rig leaves `max_frequency` out
    /// ([`super::line_band`]); `None` when there are none.
    pub line_band: Option<super::line_band::BandChoice>,
}

fn ser_margins<S: serde::Serializer>(m: &Margins, s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeStruct;
    let f = |v: f64| if v.is_finite() { Some(v) } else { None };
    let mut st = s.serialize_struct("Margins", 4)?;
    st.serialize_field("phase_margin_deg", &f(m.phase_margin_deg))?;
    st.serialize_field("crossover_hz", &f(m.crossover_hz))?;
    st.serialize_field("gain_margin_db", &f(m.gain_margin_db))?;
    st.serialize_field("phase_crossover_hz", &f(m.phase_crossover_hz))?;
    st.end()
}

fn rows(m: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect()
}

/// The linear model of `scenario` and what it gives at the scenario's gains.
pub fn linearization(scenario: &Scenario, timing: Timing) -> Result<Linearization, AnalysisError> {
    linearization_with(scenario, timing, true, &mut |_, _| {})
}

/// [`linearization`] reporting its progress: `progress(fraction done, stage just finished)`;
/// with `matrices` false the state-space matrices are left empty (the figures only).
pub fn linearization_with(
    scenario: &Scenario,
    timing: Timing,
    matrices: bool,
    progress: &mut (dyn FnMut(f64, &str) + Send),
) -> Result<Linearization, AnalysisError> {
    let (scenario, line_band) = super::line_band::resolve(scenario, timing)?;
    let scenario = &scenario;
    progress(0.05, "line band");
    let l = super::stiffness_loop(scenario)?;
    progress(0.15, "linear model");
    let ctrl = l.plant.network.controllers()[l.controller].clone();
    let (kp, ks) = (ctrl.kp, ctrl.ks);
    let freqs = l.default_grid(timing);
    // The loaded loop's margins and poles, and the held and prescribed-master plants (each
    // re-linearised, the latter discretised again when sampled), are independent.
    // Each finished part adds its share to the fraction done (the two run concurrently).
    let progress = std::sync::Mutex::new((0.15, progress));
    let step = |share: f64, what: &str| {
        if let Ok(mut g) = progress.lock() {
            g.0 += share;
            let done = g.0;
            (g.1)(done, what);
        }
    };
    let (an, (closed_loop_stiffness_n_per_m, passive_stiffness_n_per_m, bandwidth_hz)) =
        super::join(
            || {
                let an = l.analyse(kp, ks, timing, &freqs);
                step(0.5, "margins and poles");
                an
            },
            || {
                let held = (held_stiffness(&l, kp, ks), held_stiffness(&l, 0.0, ks));
                step(0.05, "stiffness");
                let bw = tracking_bandwidth(&l, kp, ks, timing);
                step(0.3, "bandwidth");
                (held.0, held.1, bw)
            },
        );
    let empty = || nalgebra::DMatrix::zeros(0, 0);
    let lti = match (matrices, timing) {
        (false, _) => super::lti::Lti {
            a: empty(),
            b: empty(),
            c: empty(),
            d: empty(),
            domain: l.plant.lti.domain,
        },
        (true, Timing::Continuous) => l.plant.lti.clone(),
        (true, Timing::Sampled) => l.plant.lti.zoh(l.period),
    };
    Ok(Linearization {
        source: scenario.file.clone(),
        timing,
        sample_period_s: if timing == Timing::Sampled {
            l.period
        } else {
            0.0
        },
        a: rows(&lti.a),
        b: rows(&lti.b),
        c: rows(&lti.c),
        d: rows(&lti.d),
        states: l.plant.states.clone(),
        inputs: l.plant.inputs.clone(),
        outputs: l.plant.outputs.clone(),
        operating_point: l.plant.z0.clone(),
        p_eq_pa: ctrl.p_eq,
        residual: l.plant.residual,
        kp_v_per_pa: kp,
        ks_n_per_m: ks,
        period_s: l.period,
        margins: an.margins,
        closed_loop_stable: an.closed_loop_stable,
        closed_loop_poles: an.poles.iter().map(|z| [z.re, z.im]).collect(),
        model_reduction: l.reduction().map(|r| r.info.clone()),
        closed_loop_stiffness_n_per_m,
        passive_stiffness_n_per_m,
        bandwidth_hz,
        line_band,
    })
}

/// Writes the map as CSV with columns `kp_v_per_bar, ks_n_per_mm, phase_margin_deg,
/// gain_margin_db, crossover_hz, closed_loop_stable` (empty cell: undefined; `inf`: no phase
/// crossover), atomically ([`crate::output`]).
///
/// # Errors
/// [`OutputError`] naming `path`.
pub fn write_map_csv(path: &Path, map: &[Vec<MapPoint>]) -> Result<(), OutputError> {
    output::write_file(path, |w| write_map_csv_to(w, map))
}

/// [`write_map_csv`] into any writer.
pub fn write_map_csv_to<W: Write>(w: W, map: &[Vec<MapPoint>]) -> std::io::Result<()> {
    let mut w = crate::output::csv_writer(w);
    w.write_record([
        "kp_v_per_bar",
        "ks_n_per_mm",
        "phase_margin_deg",
        "gain_margin_db",
        "crossover_hz",
        "closed_loop_stable",
    ])?;
    let f = |v: f64| {
        if v.is_nan() {
            String::new()
        } else if v.is_infinite() {
            if v > 0.0 { "inf" } else { "-inf" }.to_string()
        } else {
            format!("{v:.6}")
        }
    };
    for p in map.iter().flatten() {
        w.write_record([
            format!("{:.6}", p.kp * 1e5),
            format!("{:.6}", p.ks * 1e-3),
            f(p.phase_margin_deg),
            f(p.gain_margin_db),
            f(p.crossover_hz),
            p.closed_loop_stable.to_string(),
        ])?;
    }
    w.flush()
}

/// Writes the located contours of a map ([`super::map::map_contours`]) as CSV: one row per
/// polyline point, `curve` (`stability_boundary`, `phase_margin_<level>deg` for an iso-line,
/// `phase_margin_jump_<level>deg` where the margin jumps past the level), `line` (the polyline's
/// index within its curve; a closed one repeats its first point), `kp_v_per_bar`,
/// `ks_n_per_mm` (the units of `stability.csv`, 9 decimals: the points are located to `2⁻²⁰`
/// of a cell).
pub fn write_contours_csv_to<W: Write>(
    w: W,
    contours: &super::map::MapContours,
) -> std::io::Result<()> {
    let mut w = crate::output::csv_writer(w);
    w.write_record(["curve", "line", "kp_v_per_bar", "ks_n_per_mm"])?;
    let mut curves: Vec<(String, &[Vec<super::contour::Point>])> =
        vec![("stability_boundary".into(), &contours.boundary.lines)];
    for (level, c) in &contours.iso {
        curves.push((format!("phase_margin_{level}deg"), &c.lines));
        curves.push((format!("phase_margin_jump_{level}deg"), &c.jumps));
    }
    for (name, lines) in curves {
        for (k, line) in lines.iter().enumerate() {
            for (kp, ks) in line {
                w.write_record([
                    name.clone(),
                    k.to_string(),
                    format!("{:.9}", kp * 1e5),
                    format!("{:.9}", ks * 1e-3),
                ])?;
            }
        }
    }
    w.flush()
}
