//! Run health: the largest stable physics step of a rig, and the divergence monitor that stops
//! a run whose state leaves physical bounds (issue 14).
//!
//! # The stable step
//! The operator's hand acts on the master rod explicitly (its force is evaluated once per step
//! and held over the step's sub-steps, `coupling::system`), so the rod of mass `m_p` \[kg\]
//! under the hand spring `k_h` [N/m] and damper `B_h` [N·s/m] is stepped by symplectic Euler with
//! the one-step map
//! ```text
//! [x; v]ₙ₊₁ = M·[x; v]ₙ,   M = [[1 − Δt²·k_h/m_p, Δt·(1 − Δt·B_h/m_p)], [−Δt·k_h/m_p, 1 − Δt·B_h/m_p]]
//! ```
//! stable while its spectral radius is ≤ 1. [`stable_step`] finds the largest such `Δt` by
//! bisection (31 ms for the default hand on a 0.2 kg rod; Bevy's 1/60 s is inside). The gas
//! spring is implicit in every sub-step and sets no limit. The runner refuses a `physics_step`
//! above it unless the scenario sets `allow_unstable_step = true`; close to it the run is stable
//! but inaccurate (the explicit spring's phase error grows as `(Δt·ω)²`; see docs/coupling.md
//! for the errors at 1/60 s).
//!
//! # The monitor
//! Every step, [`check_row`] requires: all trace values finite; each cylinder coordinate inside
//! `[−tol, stroke + tol]` with `tol` = 2 % of the stroke (Rapier's end stops are soft by about a
//! millimetre); absolute pressures in `(0, 100·P_max]` with `P_max` the highest reservoir
//! pressure (a chamber squeezed to its dead volume reaches ≈ 60 × its pressure); piston speeds
//! below 50 m/s (ten times the fastest pneumatic cylinders). The first violation stops the run
//! and is reported with its time, quantity and likely cause.
//!
//! # Limitations
//! The stable step covers the explicit hand coupling only (contacts and user forces added by
//! game code are not known here). The state bounds do not see a run that stays inside them
//! while its integration creates energy; the energy balance ([`super::energy`]) does, and the
//! runner applies both.

use super::trace::TraceRow;
use crate::numeric::{bisect, Stop};

/// The largest physics step \[s\] for which the explicit hand spring `k_h` [N/m] and damper
/// `b_h` [N·s/m] acting on a rod of mass `m` \[kg\] are stable (module docs); ∞ without a hand.
pub fn stable_step(m: f64, k_h: f64, b_h: f64) -> f64 {
    if m.is_nan() || m <= 0.0 || (k_h <= 0.0 && b_h <= 0.0) {
        return f64::INFINITY;
    }
    let radius = |dt: f64| {
        let (a, b) = (1.0 - dt * dt * k_h / m, dt * (1.0 - dt * b_h / m));
        let (c, d) = (-dt * k_h / m, 1.0 - dt * b_h / m);
        let (tr, det) = (a + d, a * d - b * c);
        let disc = tr * tr - 4.0 * det;
        if disc >= 0.0 {
            let r = disc.sqrt();
            (0.5 * (tr + r)).abs().max((0.5 * (tr - r)).abs())
        } else {
            det.abs().sqrt()
        }
    };
    // The radius passes 1 once on the way up; bracket it and bisect.
    let (mut lo, mut hi) = (0.0, 1e-3);
    while radius(hi) <= 1.0 + 1e-12 {
        lo = hi;
        hi *= 2.0;
        if hi > 1e3 {
            return f64::INFINITY;
        }
    }
    bisect(lo, hi, |h| radius(h) <= 1.0 + 1e-12, Stop::Halvings(100)).0
}

/// A run that left physical bounds.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Divergence {
    /// Simulated time of the first violation \[s\].
    pub t_s: f64,
    /// What left its bounds (`x_master`, `p_m1`, …).
    pub quantity: String,
    /// Its value (SI).
    pub value: f64,
    /// The bound it broke, in words.
    pub bound: String,
    /// The likely cause.
    pub likely_cause: String,
}

/// The bounds [`check_row`] applies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// Master and slave strokes \[m\].
    pub strokes: [f64; 2],
    /// Highest reservoir pressure \[Pa\].
    pub p_max: f64,
}

/// The first bound `row` breaks, as `(quantity, value, bound)`.
pub fn check_row(row: &TraceRow, b: &Bounds) -> Option<(String, f64, String)> {
    if !row.all_finite() {
        return Some(("state".into(), f64::NAN, "every value finite".into()));
    }
    for (name, x, stroke) in [
        ("x_master", row.x_master_m, b.strokes[0]),
        ("x_slave", row.x_slave_m, b.strokes[1]),
    ] {
        let tol = 0.02 * stroke;
        if x < -tol || x > stroke + tol {
            return Some((
                name.into(),
                x,
                format!("inside the stroke [0, {stroke}] m ± {tol:.4} m"),
            ));
        }
    }
    for (name, p) in [
        ("p_m1", row.p_m1_pa),
        ("p_m2", row.p_m2_pa),
        ("p_s1", row.p_s1_pa),
        ("p_s2", row.p_s2_pa),
    ] {
        if !(p > 0.0 && p <= 100.0 * b.p_max) {
            return Some((name.into(), p, format!("in (0, {:e}] Pa", 100.0 * b.p_max)));
        }
    }
    for (name, v) in [("v_master", row.v_master_m_s), ("v_slave", row.v_slave_m_s)] {
        if v.abs() > 50.0 {
            return Some((name.into(), v, "|v| ≤ 50 m/s".into()));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stable_step_matches_the_undamped_closed_form_and_shrinks_with_damping() {
        // Undamped: symplectic Euler on a spring is stable for Δt·ω ≤ 2.
        let (m, k) = (0.2, 500.0);
        let dt = stable_step(m, k, 0.0);
        let expect = 2.0 * (m / k).sqrt();
        assert!((dt - expect).abs() < 1e-9 * expect, "{dt} vs {expect}");
        // Damper alone: stable for Δt·B/m ≤ 2.
        let dt = stable_step(m, 0.0, 5.0);
        assert!((dt - 2.0 * m / 5.0).abs() < 1e-9);
        // Both: smaller than either.
        let both = stable_step(m, k, 5.0);
        assert!(both < expect && both < 2.0 * m / 5.0, "{both}");
        assert_eq!(stable_step(m, 0.0, 0.0), f64::INFINITY);
    }
}
