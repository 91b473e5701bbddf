//! Pneumatic transmission line: one lumped resistance–capacitance–inertance element.
//!
//! # Equations (paper eq. 10–15, docs/model.md)
//! Cross-section `A = π·D²/4` \[m²\]. The state is the line mass flow `ṁ_L` [kg/s] from the inlet
//! node (pressure `P_in`) to the outlet node (`P_out`):
//!
//! ```text
//! d(ṁ_L)/dt = (A/L)·(P_in − P_out) − (A/L)·ΔP_f
//! ΔP_f = 32·μ·w·L/D² = 32·μ·ṁ_L·L/(ρ·A·D²),    ρ = P̄/(R·T),  P̄ = (P_in + P_out)/2
//! ```
//!
//! so `d(ṁ_L)/dt = (A/L)·(P_in − P_out) − ṁ_L/τ_f` with the friction time constant
//! `τ_f = ρ·D²/(32·μ)` \[s\]. The capacitance `A·L/(R·T)` is lumped into one of the end nodes
//! (docs/model.md: the slave end; see [`super::circuit::LineLump`]). In steady flow the pressure
//! drop is the Hagen–Poiseuille drop `ΔP = 32·μ·L·ṁ_L/(ρ·A·D²)`.
//!
//! # Source
//! Paper eq. 10–15 (after Krichel & Sawodny 2011); Hagen–Poiseuille laminar friction.
//!
//! # Limitations
//! One element per line: valid while the frequency of interest stays below about `4ν/A`
//! (paper eq. 11, ≈ 0.75 Hz for 4 mm); no wave propagation, no turbulent friction (valid for
//! Reynolds numbers below ≈ 2300), density taken at the mean of the end pressures. After a
//! large pressure step the lumped gas column's inertia can drain the node it flows out of down
//! to vacuum, which a real line (whose expansion wave travels at the speed of sound) would not;
//! the network then stalls the column and conserves the gas ([`super::network`]).

use super::dual::Scalar;
/// Cross-sectional area `π·D²/4` \[m²\] of a line of inner diameter `d` \[m\].
pub fn area(d: f64) -> f64 {
    std::f64::consts::PI * d * d / 4.0
}

/// Volume `A·L` \[m³\] of a line.
pub fn volume(d: f64, l: f64) -> f64 {
    area(d) * l
}

/// Friction time constant `τ_f = ρ·D²/(32·μ)` \[s\] at mean pressure `p_mean` \[Pa\].
pub fn friction_time_constant<S: Scalar>(d: f64, p_mean: S, rt: f64, mu: f64) -> S {
    p_mean * (d * d / (32.0 * mu * rt))
}

/// `d(ṁ_L)/dt` [kg/s²].
pub fn mass_flow_rate_derivative<S: Scalar>(
    d: f64,
    l: f64,
    p_in: S,
    p_out: S,
    mdot: S,
    rt: f64,
    mu: f64,
) -> S {
    let a = area(d);
    let tau = friction_time_constant(d, (p_in + p_out) * 0.5, rt, mu);
    (p_in - p_out) * (a / l) - mdot / tau
}

/// Hagen–Poiseuille pressure drop \[Pa\] for steady mass flow `mdot` [kg/s] at density `rho`.
pub fn poiseuille_drop(d: f64, l: f64, mdot: f64, rho: f64, mu: f64) -> f64 {
    32.0 * mu * mdot * l / (rho * area(d) * d * d)
}

/// Reynolds number of mass flow `mdot` [kg/s] in a line of diameter `d` \[m\]: `Re = 4ṁ/(π·D·μ)`.
pub fn reynolds(d: f64, mdot: f64, mu: f64) -> f64 {
    4.0 * mdot.abs() / (std::f64::consts::PI * d * mu)
}
