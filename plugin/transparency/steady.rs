//! Steady-state transparency figures and position tracking, from traces.
//!
//! # Definitions (SI)
//! - steady force ratio `r = mean(F_hand)/mean(F_contact)` [-] over a window (ideal: 1);
//! - felt stiffness `K_felt = ΔF_hand/Δx_m` [N/m] between two steady windows: the stiffness the
//!   operator feels at the master. Against an environment of stiffness `K_e` through a
//!   transmission of stiffness `K_t` (the controller's `K_s`, or the passive gas spring) the
//!   steady state is two springs in series, `K_felt = K_t·K_e/(K_t + K_e)` ([`series`]);
//! - tracking error `e = x_m − x_s` \[m\]: mean absolute, RMS and maximum over a window, and the
//!   mean absolute error *at rest* (rows where both pistons move slower than a threshold), the
//!   paper's two figures (§6: 2 mm moving, 0.6 mm at rest in the experiment).
//!
//! # Source
//! Paper §5–6 (transmission stiffness, tracking error); series springs: Hooke.
//!
//! # Limitations
//! Windows must lie in steady states the caller knows of (these functions average, they do not
//! detect settling).

use crate::scenario::TraceRow;

fn window(rows: &[TraceRow], t0: f64, t1: f64) -> impl Iterator<Item = &TraceRow> {
    rows.iter().filter(move |r| r.t_s >= t0 && r.t_s <= t1)
}

/// Mean of `y` over the rows in `[t0, t1]` \[s\] (NaN if none).
pub fn window_mean(rows: &[TraceRow], t0: f64, t1: f64, y: impl Fn(&TraceRow) -> f64) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for r in window(rows, t0, t1) {
        s += y(r);
        n += 1;
    }
    if n == 0 {
        f64::NAN
    } else {
        s / n as f64
    }
}

/// Steady force ratio `mean(F_hand)/mean(F_contact)` over `[t0, t1]` \[s\]; `None` without
/// contact (mean contact force below 0.01 N).
pub fn steady_ratio(rows: &[TraceRow], t0: f64, t1: f64) -> Option<f64> {
    let fh = window_mean(rows, t0, t1, |r| r.f_hand_n);
    let fc = window_mean(rows, t0, t1, |r| r.f_contact_n);
    (fc.abs() > 0.01).then_some(fh / fc)
}

/// Felt stiffness `ΔF_hand/Δx_m` [N/m] between the steady windows `a` and `b` ([s, s]).
pub fn felt_stiffness(rows: &[TraceRow], a: (f64, f64), b: (f64, f64)) -> f64 {
    let f = |w: (f64, f64)| window_mean(rows, w.0, w.1, |r| r.f_hand_n);
    let x = |w: (f64, f64)| window_mean(rows, w.0, w.1, |r| r.x_master_m);
    (f(b) - f(a)) / (x(b) - x(a))
}

/// Two springs in series [N/m]: `k_1·k_2/(k_1 + k_2)` (an infinite one drops out).
pub fn series(k1: f64, k2: f64) -> f64 {
    if k1.is_infinite() {
        k2
    } else if k2.is_infinite() {
        k1
    } else {
        k1 * k2 / (k1 + k2)
    }
}

/// Tracking error of `x_m − x_s` \[m\].
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrackingError {
    /// Mean absolute error \[m\].
    pub mean_abs_m: f64,
    /// RMS error \[m\].
    pub rms_m: f64,
    /// Largest absolute error \[m\].
    pub max_abs_m: f64,
    /// Mean absolute error over the rows at rest \[m\] (NaN if none).
    pub at_rest_mean_abs_m: f64,
    /// Fraction of the rows at rest [-].
    pub at_rest_fraction: f64,
}

/// Tracking error over the rows in `[t0, t1]` \[s\]; a row is *at rest* when both pistons move
/// slower than `rest_speed` [m/s].
pub fn tracking_error(rows: &[TraceRow], t0: f64, t1: f64, rest_speed: f64) -> TrackingError {
    let (mut n, mut sa, mut sq, mut mx) = (0usize, 0.0, 0.0, 0.0f64);
    let (mut nr, mut sr) = (0usize, 0.0);
    for r in window(rows, t0, t1) {
        let e = r.x_master_m - r.x_slave_m;
        n += 1;
        sa += e.abs();
        sq += e * e;
        mx = mx.max(e.abs());
        if r.v_master_m_s.abs() < rest_speed && r.v_slave_m_s.abs() < rest_speed {
            nr += 1;
            sr += e.abs();
        }
    }
    if n == 0 {
        return TrackingError {
            at_rest_mean_abs_m: f64::NAN,
            ..Default::default()
        };
    }
    TrackingError {
        mean_abs_m: sa / n as f64,
        rms_m: (sq / n as f64).sqrt(),
        max_abs_m: mx,
        at_rest_mean_abs_m: if nr > 0 { sr / nr as f64 } else { f64::NAN },
        at_rest_fraction: nr as f64 / n as f64,
    }
}
