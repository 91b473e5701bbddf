//! Cascaded position→pressure stiffness controller and its bias pressure `P_eq`.
//!
//! # Equations (paper §4–5, Fig. 5/6, eq. 17; docs/model.md)
//! Sampled every `T_c` \[s\] with zero-order hold (the voltages are held between samples):
//!
//! ```text
//! outer:  ΔP_ref = K_s·(x_m − x_s)/A_p                 \[Pa\]   (K_s [N/m], x \[m\], A_p \[m²\])
//! split:  P_ref,1 = P_eq − ΔP_ref/2,  P_ref,2 = P_eq + ΔP_ref/2
//! inner:  u_n = clamp(K_p·(P_ref,n − P_mn), ±u_max)   \[V\]    (K_p [V/Pa])
//! ```
//!
//! With the slave held and a force `F` on the master, the steady state is
//! `F = A_p·ΔP_ref = K_s·(x_m − x_s)`: the transmission stiffness is `K_s`.
//!
//! Bias pressure (eq. 17): the chamber pressure at which equal and opposite spool openings give
//! equal filling and venting flow, `ṁ(P_s → P_eq) = ṁ(P_eq → P_T)`. The left side falls and
//! the right side rises monotonically in `P_eq` on `(P_T, P_s)`, so the root is unique; it is
//! found by bisection to 1e-9 relative.
//!
//! Disabled (passive / safety-fallback mode): `u_n = 0`, the spools return to centre and the
//! lines become closed gas springs.
//!
//! # Source
//! Paper §4–5 and eq. 17; the 1 kHz sampling of the experiment (§6).
//!
//! # Limitations
//! Ideal sensors (no noise, bias, quantisation or delay beyond the sample-and-hold).

use super::valve::FlowLaw;
use crate::numeric::{bisect, Stop};

/// Largest inner-loop gain `K_p` [V/Pa] (1e5 V/bar): a pressure error of 5 Pa (5e-5 bar, below
/// the resolution of any pressure sensor for the rig's range) already drives the valve to its
/// `u_max` = 5 V (`SpoolParams::max_voltage`), and the full supply span of at most
/// [`MAX_PRESSURE`](super::params::MAX_PRESSURE) = 1e8 Pa asks 1e8 V, twenty million times
/// the valve's input range. Above it the inner loop is a bang-bang switch, not the linear loop
/// the analysis assumes (and at 1e20 its loop gain is numerical noise). The paper's 2.9 V/bar
/// is 34 000 times smaller.
pub const MAX_KP: f64 = 1.0;

/// Largest outer stiffness gain `K_s` \[N/m\] (1e5 N/mm = 100 N/µm, the axial stiffness `E·A/L`
/// of a steel bar of 1 cm² section 0.2 mm long): stiffer than any element of a pneumatic rig
/// — its gas springs `2·A_p²·P/V_d` reach 7e6 N/m only on the shipped piston at 1000 bar —
/// and 2000 times the stiffest hand
/// ([`MAX_HAND_STIFFNESS`](super::hand::MAX_HAND_STIFFNESS)), which cannot feel the
/// difference above it. The paper's 2.4 N/mm is 40 000 times smaller.
pub const MAX_KS: f64 = 1e8;

/// Solves paper eq. 17 for the bias pressure `P_eq` \[Pa\] between exhaust `p_t` and supply `p_s`
/// (absolute Pa) with the valve's flow law. Returns `None` unless `0 < p_t < p_s` and finite.
pub fn bias_pressure(law: &FlowLaw, p_s: f64, p_t: f64) -> Option<f64> {
    if !(p_s.is_finite() && p_t.is_finite() && p_t > 0.0 && p_s > p_t) {
        return None;
    }
    // Any common reference state cancels; use ρ0 = 1, T0 = T = 1.
    let g = |p: f64| law.mass_flow(p_s, p, 1.0, 1.0, 1.0) - law.mass_flow(p, p_t, 1.0, 1.0, 1.0);
    let stop = Stop::Relative {
        rel: 1e-9,
        max: 200,
    };
    let (lo, hi) = bisect(p_t, p_s, |p| g(p) > 0.0, stop);
    Some(0.5 * (lo + hi))
}

/// The controller law at one sample: returns the (unclamped) voltages `[u_1, u_2]` \[V\].
///
/// `x_m`, `x_s` \[m\] cylinder coordinates; `p` \[Pa\] the two measured master pressures;
/// `area` \[m²\]; `kp` [V/Pa]; `ks` [N/m]; `p_eq` \[Pa\].
pub fn stiffness_law(
    x_m: f64,
    x_s: f64,
    p: [f64; 2],
    area: f64,
    kp: f64,
    ks: f64,
    p_eq: f64,
) -> [f64; 2] {
    let dp_ref = ks * (x_m - x_s) / area;
    let p_ref = [p_eq - 0.5 * dp_ref, p_eq + 0.5 * dp_ref];
    [kp * (p_ref[0] - p[0]), kp * (p_ref[1] - p[1])]
}
