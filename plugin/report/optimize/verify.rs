//! Nonlinear verification: a design re-simulated on the Rapier rig (shipped scenarios with the
//! design's values as overrides) next to what the linear model predicts for it.
//!
//! # What is compared
//! - **wall** (hand ramp, slave against a rigid wall): felt stiffness measured
//!   `K_felt = mean(F_hand)/mean(x_m − x_s)` over the last 0.5 s (the steady push) against the
//!   linear held-slave stiffness `K_t` at the design's gains (`closed_loop_stiffness`). At rest
//!   the positions are aligned (both start at mid-stroke with the gas at `P_eq`), so the force
//!   is `K_t` times the master's advance over the blocked slave.
//! - **tracking** (free slave, sine hand motion at `f`): the amplitude ratio `|x_s/x_m|` at `f`,
//!   least squares of `c + a·sin + b·cos` over the second half of the run, against
//!   `|G(f)|` of `analysis::loops::tracking_response` (the slave's response to the master's
//!   motion, whatever drives the master).
//! - **growth** (tracking and impact runs): the residual of the same fit of `x_s` over a window
//!   at the start of the run (`[0, 0.25]` s, before an unstable mode has grown from round-off)
//!   and over its last second. The design *grows* when the divergence monitor stopped any run
//!   or the tracking run's late residual RMS is above [`GROWTH_FLOOR_M`] and ten times the
//!   early one. The impact run's residual of `x_s` about its mean over the same two windows is
//!   reported (its last second follows the hand's return, so a slow settling shows there too). The linear model calls a design
//!   unstable when a closed-loop pole is outside the stability boundary (`stable = 0`).
//!
//! # Tolerances (stated, measured on the shipped 5 m rig at the paper's gains)
//! [`FELT_TOLERANCE`] and [`RATIO_TOLERANCE`]: the linear figures are about mid-stroke at
//! `P_eq`; the wall run pushes at 22.5 mm ahead of mid-stroke with a few bar of pressure
//! difference, so the chambers' volumes and pressures differ from the linearisation's by
//! some percent (docs/model.md), and the sampled controller and Rapier's 1 ms step add their
//! own. See docs/optimization.md for the measured errors.
//!
//! # Limitations
//! The scenarios must be of the spec's rig (the design's names are applied to them; a name
//! they lack is an error). Seal friction (if the rig has it) makes the tracking ratio
//! amplitude-dependent, which the linear model does not see.

use crate::analysis::loops::{held_stiffness, tracking_response};
use crate::analysis::{self, Timing};
use crate::scenario::config::Profile;
use crate::scenario::{run, Scenario, TraceRow};

/// Relative tolerance of the wall's felt stiffness against the linear `K_t` (20 %).
pub const FELT_TOLERANCE: f64 = 0.2;
/// Relative tolerance of the tracking amplitude ratio against `|G(f)|` (5 %).
pub const RATIO_TOLERANCE: f64 = 0.05;
/// Smallest late residual RMS \[m\] that counts as growth: 0.2 mm, 1.6 % of the tracking
/// scenario's 12.5 mm amplitude and far above a stable run's µm-level harmonics.
pub const GROWTH_FLOOR_M: f64 = 2e-4;

/// One scenario's comparison; `None` fields were not measured (no such scenario in the spec).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Verification {
    /// The design's variable values, SI.
    pub values: Vec<f64>,
    /// Linear: closed loop stable.
    pub linear_stable: bool,
    /// Linear held-slave stiffness [N/m].
    pub predicted_felt_n_per_m: f64,
    /// Rapier wall run's felt stiffness [N/m].
    pub wall_felt_n_per_m: Option<f64>,
    /// Linear tracking amplitude ratio at the tracking scenario's frequency.
    pub predicted_ratio: Option<f64>,
    /// Rapier tracking run's amplitude ratio.
    pub tracking_ratio: Option<f64>,
    /// Tracking run: `(early, late)` residual RMS \[m\].
    pub tracking_residual_m: Option<(f64, f64)>,
    /// Impact run: `(early, late)` residual RMS \[m\].
    pub impact_residual_m: Option<(f64, f64)>,
    /// Whether any Rapier run grew (see the module doc).
    pub grows: bool,
    /// Divergence messages of runs the monitor stopped.
    pub diverged: Vec<String>,
}

impl Verification {
    /// Whether the Rapier runs agree with the linear model within the stated tolerances:
    /// a stable design's felt stiffness and ratio within tolerance and no growth; an unstable
    /// one grows.
    pub fn agrees(&self) -> bool {
        if !self.linear_stable {
            return self.grows;
        }
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
        let felt = self
            .wall_felt_n_per_m
            .is_none_or(|k| rel(k, self.predicted_felt_n_per_m) <= FELT_TOLERANCE);
        let ratio = match (self.tracking_ratio, self.predicted_ratio) {
            (Some(m), Some(p)) => rel(m, p) <= RATIO_TOLERANCE,
            _ => true,
        };
        felt && ratio && !self.grows
    }
}

/// Least squares of `c + a·sin(ωt) + b·cos(ωt)` to `y` over rows with `t ∈ [t0, t1]`:
/// `(amplitude √(a² + b²), residual RMS)`; `None` with fewer than 4 rows.
pub fn sine_fit(
    rows: &[TraceRow],
    t0: f64,
    t1: f64,
    f: f64,
    y: impl Fn(&TraceRow) -> f64,
) -> Option<(f64, f64)> {
    let w = 2.0 * std::f64::consts::PI * f;
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.t_s >= t0 && r.t_s <= t1)
        .map(|r| (r.t_s, y(r)))
        .collect();
    if pts.len() < 4 {
        return None;
    }
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut atb = nalgebra::Vector3::<f64>::zeros();
    let basis = |t: f64| nalgebra::Vector3::new(1.0, (w * t).sin(), (w * t).cos());
    for &(t, v) in &pts {
        let b = basis(t);
        ata += b * b.transpose();
        atb += b * v;
    }
    let c = ata.lu().solve(&atb)?;
    let ss: f64 = pts
        .iter()
        .map(|&(t, v)| (v - basis(t).dot(&c)).powi(2))
        .sum();
    Some((c[1].hypot(c[2]), (ss / pts.len() as f64).sqrt()))
}

/// A run of `sc`: its trace, or the divergence message when the monitor stopped it (its
/// partial trace kept).
fn run_checked(
    sc: &Scenario,
) -> Result<(Vec<TraceRow>, Option<String>), crate::scenario::ScenarioError> {
    let r = run(sc, |_| {})?;
    let d = r.summary.divergence.as_ref().map(|d| {
        format!(
            "{}: {} = {:e} at t = {:.3} s ({})",
            sc.file, d.quantity, d.value, d.t_s, d.bound
        )
    });
    Ok((r.trace, d))
}

/// `(early, late)` residual RMS of `x_s` about a sine at `f` (see the module doc).
fn growth(rows: &[TraceRow], f: f64) -> (f64, f64) {
    let end = rows.last().map_or(0.0, |r| r.t_s);
    let early = sine_fit(rows, 0.0, 0.25, f, |r| r.x_slave_m).map_or(0.0, |x| x.1);
    let late = sine_fit(rows, (end - 1.0).max(0.0), end, f, |r| r.x_slave_m)
        .map_or(f64::INFINITY, |x| x.1);
    (early, late)
}

/// RMS of `x_s` about its mean over `[t0, t1]` \[m\] (0 without rows).
fn rms_about_mean(rows: &[TraceRow], t0: f64, t1: f64) -> f64 {
    let xs: Vec<f64> = rows
        .iter()
        .filter(|r| r.t_s >= t0 && r.t_s <= t1)
        .map(|r| r.x_slave_m)
        .collect();
    if xs.is_empty() {
        return 0.0;
    }
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    (xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt()
}

fn grew(g: (f64, f64)) -> bool {
    !g.1.is_finite() || (g.1 > GROWTH_FLOOR_M && g.1 > 10.0 * g.0)
}

/// The verification of one design: `values` of `names` applied to `base` (the linear
/// prediction) and to each of `wall`, `tracking`, `impact` (the Rapier runs).
pub fn verify_design(
    names: &[String],
    values: &[f64],
    base: &Scenario,
    timing: Timing,
    scenarios: [Option<&Scenario>; 3],
) -> Result<Verification, super::OptimizeError> {
    let design: Vec<(String, f64)> = names.iter().cloned().zip(values.iter().copied()).collect();
    let apply = |sc: &Scenario| crate::analysis::calibrate::apply(sc, &design);
    let sc = apply(base)?;
    let (sc, _) = analysis::line_band::resolve(&sc, timing)?;
    let l = analysis::stiffness_loop(&sc)?;
    let ctrl = &l.plant.network.controllers()[l.controller];
    let (kp, ks) = (ctrl.kp, ctrl.ks);
    let freqs = l.default_grid(timing);
    let mut v = Verification {
        values: values.to_vec(),
        linear_stable: l.analyse(kp, ks, timing, &freqs).closed_loop_stable,
        predicted_felt_n_per_m: held_stiffness(&l, kp, ks),
        ..Verification::default()
    };
    let [wall, tracking, impact] = scenarios;
    if let Some(w) = wall {
        let (rows, d) = run_checked(&apply(w)?)?;
        let end = rows.last().map_or(0.0, |r| r.t_s);
        let f = crate::transparency::steady::window_mean(&rows, end - 0.5, end, |r| r.f_hand_n);
        let dx = crate::transparency::steady::window_mean(&rows, end - 0.5, end, |r| {
            r.x_master_m - r.x_slave_m
        });
        v.wall_felt_n_per_m = Some(f / dx);
        v.diverged.extend(d);
    }
    if let Some(t) = tracking {
        let f = match t.config.operator.profile {
            Profile::Sine { frequency, .. } => frequency,
            _ => {
                return Err(super::OptimizeError::Input(format!(
                    "{}: the tracking verification needs a sine profile",
                    t.file
                )))
            }
        };
        let (rows, d) = run_checked(&apply(t)?)?;
        let end = rows.last().map_or(0.0, |r| r.t_s);
        let xs = sine_fit(&rows, end / 2.0, end, f, |r| r.x_slave_m);
        let xm = sine_fit(&rows, end / 2.0, end, f, |r| r.x_master_m);
        if let (Some(s), Some(m)) = (xs, xm) {
            v.tracking_ratio = Some(s.0 / m.0);
        }
        v.predicted_ratio = Some(tracking_response(&l, kp, ks, timing, f).norm());
        let g = growth(&rows, f);
        v.grows |= grew(g) || d.is_some();
        v.tracking_residual_m = Some(g);
        v.diverged.extend(d);
    }
    if let Some(i) = impact {
        let (rows, d) = run_checked(&apply(i)?)?;
        let end = rows.last().map_or(0.0, |r| r.t_s);
        let g = (
            rms_about_mean(&rows, 0.0, 0.25),
            rms_about_mean(&rows, end - 1.0, end),
        );
        v.grows |= d.is_some();
        v.impact_residual_m = Some(g);
        v.diverged.extend(d);
    }
    Ok(v)
}
