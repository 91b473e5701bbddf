//! Cylinder chamber: isothermal ideal gas in a volume that the piston sweeps, with dead volume.
//!
//! # Equations (paper eq. 4–7, docs/model.md)
//! - Volumes \[m³\]: `V_1 = V_d + A_p·x`, `V_2 = V_d + A_p·(l_cyl − x)`, with `x` clamped to
//!   `[0, l_cyl]` so neither volume drops below the dead volume `V_d` at the end stops.
//! - State is the gas mass `m` \[kg\]; pressure `P = m·R·T/V` \[Pa\]. Differentiating gives exactly
//!   the paper's `Ṗ_1 = (R·T/V_1)·ṁ_1 − P_1·A_p·ẋ/V_1` (and the `+` sign for chamber 2), but
//!   mass is conserved to round-off and Boyle's law holds exactly at any piston position.
//! - Gas-spring stiffness at constant mass (used by the Rapier coupling):
//!   `∂(A_p·(P_1 − P_2))/∂x = −A_p²·(P_1/V_1 + P_2/V_2)` [N/m].
//!
//! # Source
//! Paper §3.2, eq. 4–7 (after Richer & Hurmuzlu 1999).
//!
//! # Limitations
//! Isothermal (see [`super::gas`]; [`super::thermal`] is the energy-equation option); the
//! dead volume is constant; seal leakage is [`super::leakage`].

use super::dual::Scalar;
/// Which end of the cylinder a chamber is at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChamberSide {
    /// At `x = 0`; its pressure pushes towards +x.
    One,
    /// At `x = l_cyl`; its pressure pushes towards −x.
    Two,
}

/// Chamber volume \[m³\] at cylinder coordinate `x` \[m\] (clamped to `[0, stroke]`).
pub fn volume<S: Scalar>(side: ChamberSide, area: f64, dead_volume: f64, stroke: f64, x: S) -> S {
    let x = x.clamp_c(0.0, stroke);
    match side {
        ChamberSide::One => x * area + dead_volume,
        ChamberSide::Two => (-x + stroke) * area + dead_volume,
    }
}

/// Rate of change of the chamber volume [m³/s] for piston velocity `v` [m/s] at `x` \[m\].
/// Zero at (or beyond) the end stop the piston is pressing into.
pub fn volume_rate(side: ChamberSide, area: f64, stroke: f64, x: f64, v: f64) -> f64 {
    let clamped = (x <= 0.0 && v < 0.0) || (x >= stroke && v > 0.0);
    if clamped {
        return 0.0;
    }
    match side {
        ChamberSide::One => area * v,
        ChamberSide::Two => -area * v,
    }
}

/// Ideal-gas pressure \[Pa\] of mass `m` \[kg\] in volume `v` \[m³\] at `R·T` = `rt` [J/kg].
pub fn pressure<S: Scalar>(m: S, v: S, rt: f64) -> S {
    m * rt / v
}

/// Gas mass \[kg\] at pressure `p` \[Pa\] in volume `v` \[m³\].
pub fn mass(p: f64, v: f64, rt: f64) -> f64 {
    p * v / rt
}

/// Isothermal gas-spring stiffness of a double-acting cylinder [N/m] at constant gas mass:
/// `A_p²·(P_1/V_1 + P_2/V_2)`. Volumes are those of the whole nodes the chambers belong to.
pub fn gas_spring_stiffness(area: f64, p1: f64, v1: f64, p2: f64, v2: f64) -> f64 {
    area * area * (p1 / v1 + p2 / v2)
}
