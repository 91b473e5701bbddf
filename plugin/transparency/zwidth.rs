//! Z-width: the range of environments the teleoperator can touch stably, and the range of
//! impedances it renders (Colgate & Brown 1994).
//!
//! # Model
//! The linear rig model ([`crate::analysis::plant`]) about docs/model.md's equilibrium with the master
//! held by the operator's hand (spring–damper `k_h`, `B_h` to ground, eq. 1) and the slave in
//! contact with a linear environment ([`Environment`]):
//!
//! ```text
//! (m_p + m_e)·ẍ_s = A_p·(P_s1 − P_s2) − β·ẋ_s − K_e·(x_s − x_s0) − b_e·ẋ_s     \[N\]
//! ```
//!
//! `K_e = 0` is the free slave, `K_e = ∞` the rigid wall (the slave held: no slave states).
//! The controller's loops are closed at `(K_p, K_s)` ([`crate::analysis::loops`]), continuous
//! or sampled at its period. Stability is read from the closed-loop poles.
//!
//! - [`max_stable_ks`]: the largest `K_s` [N/m] such that every `K_s' ∈ (0, K_s]` is stable
//!   against the environment (the first crossing from below, bisected);
//! - [`stable_stiffness_ranges`]: at fixed gains, the intervals of `K_e` [N/m] that are stable;
//! - [`rendered_range`]: `|Z_t|` [N·s/m] over frequency with the slave free (the least impedance
//!   the operator can feel) and held (the most), the classical Z-width band.
//!
//! # Source
//! J. E. Colgate, J. M. Brown, "Factors affecting the Z-width of a haptic display", ICRA 1994;
//! model and controller: paper §3–5, docs/model.md.
//!
//! # Limitations
//! Linear, persistent contact: loss of contact (the slave bouncing off) and the contact
//! compliance of the physics engine are not modelled. The environment is a spring–damper–mass
//! along the slave axis; friction (a box) is not an impedance and is not covered.

pub use super::environment::{environment_loop, Environment};
use crate::analysis::loops::{StiffnessLoop, Timing};
use crate::analysis::plant::Load;
use crate::numeric::{bisect, Stop};

/// Whether the closed loop at `(kp [V/Pa], ks [N/m])` is stable with the master held by `hand`
/// and the slave on `env`.
pub fn is_stable(
    template: &StiffnessLoop,
    hand: Load,
    env: &Environment,
    kp: f64,
    ks: f64,
    timing: Timing,
) -> bool {
    environment_loop(template, hand, env)
        .map(|l| {
            l.closed(kp, ks, timing)
                .is_stable(crate::analysis::loops::STABILITY_TOL)
        })
        .unwrap_or(false)
}

/// The largest `K_s` [N/m] up to `ks_max` below which the loop is stable for every `K_s`
/// (`f64::INFINITY` if stable up to `ks_max`; 0 if unstable already at `ks_max·1e-3`).
/// Scans 60 log-spaced gains from `ks_max·1e-3`, then bisects the first crossing to 1e-4
/// relative.
pub fn max_stable_ks(
    template: &StiffnessLoop,
    hand: Load,
    env: &Environment,
    kp: f64,
    timing: Timing,
    ks_max: f64,
) -> f64 {
    let Some(l) = environment_loop(template, hand, env) else {
        return f64::NAN;
    };
    let inner = l.inner(kp, timing);
    let stable = |ks: f64| {
        l.close_outer(&inner, ks)
            .is_stable(crate::analysis::loops::STABILITY_TOL)
    };
    let n = 60;
    let lo0 = ks_max * 1e-3;
    if !stable(lo0) {
        return 0.0;
    }
    let mut prev = lo0;
    for i in 1..=n {
        let ks = lo0 * (ks_max / lo0).powf(i as f64 / n as f64);
        if !stable(ks) {
            // To 1e-4 relative width (about 10 halvings from the grid's 12 % step; the
            // cap is never reached).
            let stop = Stop::Relative {
                rel: 1e-4,
                max: 200,
            };
            return bisect(prev, ks, &stable, stop).0;
        }
        prev = ks;
    }
    f64::INFINITY
}

/// Stable intervals `[K_lo, K_hi]` of environment stiffness [N/m] on `grid` (ascending,
/// finite and > 0) at fixed gains; `rigid` tells whether the rigid wall is stable too.
/// Interval ends are grid points (the resolution is the grid's).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StiffnessRanges {
    /// Stable intervals [N/m].
    pub stable: Vec<(f64, f64)>,
    /// Whether the free slave (`K_e = 0`) is stable.
    pub free: bool,
    /// Whether the rigid wall is stable.
    pub rigid: bool,
}

/// See [`StiffnessRanges`]. Environments are springs with `damping` [N·s/m] and `mass` \[kg\].
#[allow(clippy::too_many_arguments)]
pub fn stable_stiffness_ranges(
    template: &StiffnessLoop,
    hand: Load,
    kp: f64,
    ks: f64,
    timing: Timing,
    grid: &[f64],
    damping: f64,
    mass: f64,
) -> StiffnessRanges {
    let st = |k: f64| {
        is_stable(
            template,
            hand,
            &Environment {
                stiffness: k,
                damping,
                mass,
            },
            kp,
            ks,
            timing,
        )
    };
    let mut stable = Vec::new();
    let mut open: Option<f64> = None;
    let mut last = f64::NAN;
    for &k in grid {
        if st(k) {
            if open.is_none() {
                open = Some(k);
            }
            last = k;
        } else if let Some(a) = open.take() {
            stable.push((a, last));
        }
    }
    if let Some(a) = open {
        stable.push((a, last));
    }
    StiffnessRanges {
        stable,
        free: st(0.0),
        rigid: st(f64::INFINITY),
    }
}

/// `|Z_t|` [N·s/m] at each of `freqs` \[Hz\] with the slave free (lower edge of the rendered band)
/// and held rigidly (upper edge), at gains `(kp, ks)`: `(f, |Z_t,free|, |Z_t,rigid|)`.
pub fn rendered_range(
    template: &StiffnessLoop,
    kp: f64,
    ks: f64,
    timing: Timing,
    freqs: &[f64],
) -> Vec<(f64, f64, f64)> {
    let free = super::impedance::predicted_zt(template, &Environment::FREE, kp, ks, timing, freqs);
    let rigid =
        super::impedance::predicted_zt(template, &Environment::RIGID, kp, ks, timing, freqs);
    freqs
        .iter()
        .zip(free.iter().zip(&rigid))
        .map(|(&f, (a, b))| (f, a.norm(), b.norm()))
        .collect()
}
