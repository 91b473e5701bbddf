//! Working gas: ideal gas, isothermal, with the ISO 8778 reference state for valve flow.
//!
//! # Equations
//! - Ideal gas law: `P·V = m·R·T` (P \[Pa\] absolute, V \[m³\], m \[kg\], R [J/(kg·K)], T \[K\]).
//! - Density: `ρ = P/(R·T)` [kg/m³].
//!
//! # Source
//! Paper §3.2 (assumptions of Richer & Hurmuzlu 1999: ideal gas, homogeneous pressure and
//! temperature, isothermal). Reference conditions of ISO 8778 (`ρ_0` = 1.185 kg/m³,
//! `T_0` = 293.15 K) for the ISO 6358 flow equation.
//!
//! # Limitations
//! Isothermal: compression heating is ignored, which under-predicts the gas-spring stiffness of
//! fast motions by up to the ratio of specific heats (κ = 1.4, the adiabatic limit); thermal
//! chambers ([`super::thermal`]) are the option that models it. The viscosity
//! is constant (no temperature dependence).

use super::params::{Bound, Param, ParamVisitor, Source};

/// Gas properties. All SI.
#[derive(Clone, Debug, PartialEq)]
pub struct Gas {
    /// Specific gas constant `R` [J/(kg·K)].
    pub r: Param,
    /// Gas temperature `T` \[K\] (isothermal).
    pub temperature: Param,
    /// Dynamic viscosity `μ` [Pa·s].
    pub viscosity: Param,
    /// ISO 8778 reference density `ρ_0` [kg/m³].
    pub rho0: Param,
    /// ISO 8778 reference temperature `T_0` \[K\].
    pub t0: Param,
    /// Ratio of specific heats `κ = c_p/c_v` \[-\], in `(1, 1.7)`; used where heat exchange
    /// is modelled (distributed lines, [`super::line_distributed`]).
    pub kappa: Param,
    /// Prandtl number `σ = μ·c_p/λ` \[-\]; used by the distributed line's heat exchange.
    pub prandtl: Param,
}

impl Default for Gas {
    fn default() -> Self {
        Self {
            r: Param::new(287.05, Source::Standard("dry air, R = 287.05 J/(kg·K)")),
            temperature: Param::new(
                293.15,
                Source::Assumption("isothermal at 20 °C (paper §3.2: isothermal operation)"),
            ),
            viscosity: Param::new(1.81e-5, Source::Standard("air at 20 °C, μ = 1.81e-5 Pa·s")),
            rho0: Param::new(
                1.185,
                Source::Standard("ISO 8778 reference density 1.185 kg/m³"),
            ),
            t0: Param::new(
                293.15,
                Source::Standard("ISO 8778 reference temperature 293.15 K"),
            ),
            kappa: Param::new(
                1.4,
                Source::Standard("dry air, κ = 1.40 (diatomic ideal gas)"),
            ),
            prandtl: Param::new(0.71, Source::Standard("air at 20 °C, Pr = 0.71")),
        }
    }
}

impl Gas {
    /// `R·T` [J/kg] = [m²/s²].
    pub fn rt(&self) -> f64 {
        self.r.value * self.temperature.value
    }
    /// Density at pressure `p` \[Pa\]: `ρ = p/(R·T)` [kg/m³].
    pub fn density(&self, p: f64) -> f64 {
        p / self.rt()
    }
    /// Visits the gas parameters (`gas.*`).
    pub fn visit_params(&mut self, v: &mut dyn ParamVisitor) {
        v.visit("gas.r", "J/(kg*K)", Bound::Positive, &mut self.r);
        v.visit(
            "gas.temperature",
            "K",
            Bound::Positive,
            &mut self.temperature,
        );
        v.visit(
            "gas.viscosity",
            "Pa*s",
            Bound::Positive,
            &mut self.viscosity,
        );
        v.visit("gas.rho0", "kg/m^3", Bound::Positive, &mut self.rho0);
        v.visit("gas.t0", "K", Bound::Positive, &mut self.t0);
        v.visit("gas.kappa", "1", Bound::Open(1.0, 1.7), &mut self.kappa);
        v.visit("gas.prandtl", "1", Bound::Positive, &mut self.prandtl);
    }
}
