//! Valve null offset and underlap leakage; cylinder seal leakage across the piston and to
//! ambient. All off by default (the paper's simulation has none of them).
//!
//! # Equations (SI, pressures absolute)
//! **Valve** (3/2-way, spool `x_v ∈ [−1, 1]` as in [`super::valve`]):
//! - *Null offset* `x_0` \[-\]: the metering edges sit as if the spool were displaced by `x_0`,
//!   so the flow is that of `x = x_v + x_0`. With `u = 0` V the spool centres (eq. 9) and the
//!   valve still passes `x_0`'s flow: a centred spool fills (`x_0 > 0`) or vents the port.
//! - *Underlap* `ε` \[-\] (fraction of full opening): both edges are open by `ε` at centre,
//!   ```text
//!   a_s = clamp(x + ε, 0, 1),   a_e = clamp(ε − x, 0, 1)
//!   ṁ_port = a_s·ṁ(P_s → P) − a_e·ṁ(P → P_T)            [kg/s]
//!   ```
//!   with `ṁ(·)` the ISO 6358 flow of the fully open valve ([`super::valve::FlowLaw`]). For
//!   `ε = 0` this is the zero-lap law of paper eq. 8. At centre the port settles where both
//!   edges pass the same flow — the bias pressure of eq. 17 whatever `ε` — while the valve
//!   bleeds `ε·ṁ(P_s → P_eq)` from supply to exhaust.
//!
//! **Cylinder seals** (isothermal laminar flow through a narrow gap; Hagen–Poiseuille for a
//! slit of circumference `π·D`, height `h`, length `L`, with the density `P/(R·T)` varying
//! along it):
//! ```text
//! ṁ_a→b = C_l·(P_a² − P_b²)/(2·μ·R·T),    C_l = π·D·h³/(12·L)   [m³]
//! ```
//! - *across the piston*: chamber 1 → chamber 2 with coefficient `C_p`;
//! - *to ambient* (rod seal): each chamber → ambient `P_amb` (the circuit's lowest reservoir
//!   pressure) with coefficient `C_a`.
//!
//! A gap of `h` = 5 µm, `D` = 23 mm, `L` = 5 mm gives `C_l` ≈ 1.5e-16 m³: at 6 bar against
//! 1 bar, `ṁ` ≈ 1e-9 kg/s.
//!
//! # Source
//! Null offset and lap: the standard critical-centre / underlap valve description (e.g.
//! Beater, *Pneumatic Drives*, Springer 2007, §5; Hopsan's 4/3 valve with overlap). Gap flow:
//! laminar slit flow (Hagen–Poiseuille) with isothermal density, as in Beater §3. The paper (§6)
//! names "cylinder leakages and incorrect valve offset" as the cause of its 0.6 mm error at rest.
//!
//! # Limitations
//! Underlap is symmetric (the same `ε` on both edges) and the underlap flow uses the same
//! sonic conductance per unit opening as the main opening; overlap (negative lap, a dead band)
//! is not modelled. Seal gaps are laminar (valid while the gap Reynolds number is small, i.e.
//! for the µm clearances of pneumatic seals) and constant (no dependence on rod speed or
//! pressure-driven seal deformation).

use super::dual::Scalar;
use super::params::{param_table, visit_table, Bound, Param, ParamVisitor, Source};
use super::valve::{self, FlowLaw};

/// The source of an ideal valve's zero offset and underlap.
const IDEAL_VALVE: Source =
    Source::Assumption("ideal valve (paper eq. 8): no null offset, zero-lap");

param_table! {
    /// A valve's departures from the ideal zero-lap, zero-offset valve.
    #[derive(Clone, Debug, PartialEq)]
    pub struct ValveImperfections {
        params {
            /// Null offset `x_0` \[-\] (fraction of full opening), in `(−1, 1)`; 0 = none.
            null_offset: "null_offset", "1", Bound::Open(-1.0, 1.0), Some("null_offset"),
                Param::new(0.0, IDEAL_VALVE);
            /// Underlap `ε` \[-\] (fraction of full opening open at centre), in `[0, 1]`;
            /// 0 = zero-lap.
            underlap: "underlap", "1", Bound::Closed(0.0, 1.0), Some("underlap"),
                Param::new(0.0, IDEAL_VALVE);
        }
    }
}

impl ValveImperfections {
    /// The ideal valve: no offset, zero-lap (the paper's model).
    pub fn none() -> Self {
        Self::with_defaults()
    }

    /// Whether the valve is the ideal one (the network then uses paper eq. 8 unchanged).
    pub fn is_ideal(&self) -> bool {
        self.null_offset.value == 0.0 && self.underlap.value == 0.0
    }

    /// Visits `prefix.{null_offset,underlap}`.
    pub fn visit_params(&mut self, prefix: &str, v: &mut dyn ParamVisitor) {
        visit_table(prefix, Self::PARAMS, self, v);
    }
}

/// The bound of a seal's gap coefficient `π·D·h³/(12·L)` \[m³\], `[0, 1]`. Physically a 1 mm
/// gap around the largest piston (1 m², D = 1.13 m) over a 1 mm seal gives 3e-7 (a 5 µm gap on
/// a 23 mm bore 2.5e-14); the ceiling is 1 because the model tests probe the (linear) law with
/// a unit coefficient. It still refuses the typos of 1e20 and beyond.
pub const SEAL_GAP: Bound = Bound::Closed(0.0, 1.0);

/// The source of tight cylinder seals.
const TIGHT_SEALS: Source = Source::Assumption("no seal leakage (paper §3.2)");

param_table! {
    /// A cylinder's seal leakage coefficients (attributes of `<cylinder>`).
    #[derive(Clone, Debug, PartialEq)]
    pub struct CylinderLeakage {
        params {
            /// Gap coefficient across the piston `C_p` \[m³\], in `[0, 1]`
            /// ([`SEAL_GAP`]; chamber 1 ↔ chamber 2).
            piston: "piston_leakage", "m^3", SEAL_GAP, Some("piston_leakage"),
                Param::new(0.0, TIGHT_SEALS);
            /// Gap coefficient of each chamber to ambient `C_a` \[m³\], in `[0, 1]`
            /// ([`SEAL_GAP`]; rod and end seals).
            ambient: "ambient_leakage", "m^3", SEAL_GAP, Some("ambient_leakage"),
                Param::new(0.0, TIGHT_SEALS);
        }
    }
}

impl CylinderLeakage {
    /// Tight seals (the paper's model).
    pub fn none() -> Self {
        Self::with_defaults()
    }

    /// Visits `prefix.{piston_leakage,ambient_leakage}`.
    pub fn visit_params(&mut self, prefix: &str, v: &mut dyn ParamVisitor) {
        visit_table(prefix, Self::PARAMS, self, v);
    }
}

/// Laminar gap mass flow [kg/s] from pressure `p_a` to `p_b` \[Pa\] through a gap of coefficient
/// `c_l` \[m³\]: `c_l·(p_a² − p_b²)/(2·μ·R·T)`, `mu` [Pa·s], `rt` = `R·T` [J/kg].
pub fn gap_mass_flow<S: Scalar>(c_l: f64, p_a: S, p_b: S, mu: f64, rt: f64) -> S {
    (p_a * p_a - p_b * p_b) * (c_l / (2.0 * mu * rt))
}

/// Mass flow [kg/s] into the port node of a valve with null offset `x0` and underlap `eps`
/// (module docs) at spool `x_v`, with the flow law's [`FlowLaw::gain`] `k` \[kg/(s·Pa)\] (a
/// network computes it once for its gas); the other arguments as [`valve::port_mass_flow`].
/// With `eps = 0` it is [`valve::port_mass_flow_with_gain`] at `x_v + x0`.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn port_mass_flow<S: Scalar>(
    law: &FlowLaw,
    x_v: S,
    x0: f64,
    eps: f64,
    p_supply: f64,
    p_port: S,
    p_exhaust: f64,
    k: f64,
) -> S {
    let x = x_v + x0;
    if eps == 0.0 {
        return valve::port_mass_flow_with_gain(law, x, p_supply, p_port, p_exhaust, k);
    }
    let a_s = (x + eps).clamp_c(0.0, 1.0);
    let a_e = (-x + eps).clamp_c(0.0, 1.0);
    a_s * law.mass_flow_with_gain(S::cst(p_supply), p_port, k)
        - a_e * law.mass_flow_with_gain(p_port, S::cst(p_exhaust), k)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gap_flow_is_antisymmetric_and_matches_the_slit_formula() {
        // π·D·h³/(12·L) for D = 23 mm, h = 5 µm, L = 5 mm; 6 bar → 1 bar in air at 20 °C.
        let c = std::f64::consts::PI * 0.023 * 5e-6f64.powi(3) / (12.0 * 5e-3);
        let (mu, rt) = (1.81e-5, 287.05 * 293.15);
        let m = gap_mass_flow(c, 6e5, 1e5, mu, rt);
        let expect = c * (6e5f64 * 6e5 - 1e5 * 1e5) / (2.0 * mu * rt);
        assert!((m - expect).abs() <= 1e-15 * expect.abs());
        assert_eq!(gap_mass_flow(c, 1e5, 6e5, mu, rt), -m);
        assert_eq!(gap_mass_flow(c, 3e5, 3e5, mu, rt), 0.0);
    }
}
