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

use super::params::{param_table, visit_table, Bound, Param, ParamVisitor, Source};

/// Gas temperatures accepted \[K\], `[100, 1000]`, for `T` and `T_0`. Below 100 K air at the
/// rig's pressures condenses (nitrogen saturates at ≈ 100 K at 7.5 bar, oxygen above that) and
/// the ideal-gas law is off by ≈ 10 % before it does; at a few kelvin the model is
/// meaningless. Above 1000 K the constant κ = 1.4 and the constant viscosity are wrong by 5 %
/// and 2.5× (Sutherland), and no seal or line of a pneumatic rig survives (NBR ≤ 400 K).
pub const GAS_TEMPERATURE: Bound = Bound::Closed(100.0, 1000.0);

/// Specific gas constants accepted \[J/(kg·K)\], `[50, 5000]`: `R = R_u/M` of real gases runs
/// from ≈ 57 (sulphur hexafluoride, M = 146 g/mol; heavy refrigerants such as R-134a 81.5) to
/// 4124 (hydrogen, the lightest); air is 287.05. Outside it no gas has that molar mass: 1e-6
/// would be a gas of 8e6 kg/mol, a unit error.
pub const GAS_CONSTANT: Bound = Bound::Closed(50.0, 5000.0);

/// Dynamic viscosities accepted \[Pa·s\], `[1e-6, 1e-4]`: gases between [`GAS_TEMPERATURE`]'s
/// ends lie within it (hydrogen at 100 K 4.2e-6, air at 1000 K 4.2e-5, air at 20 °C
/// 1.81e-5); a liquid's (water 1e-3) or a typo's is refused.
pub const GAS_VISCOSITY: Bound = Bound::Closed(1e-6, 1e-4);

param_table! {
    /// Gas properties. All SI.
    #[derive(Clone, Debug, PartialEq)]
    pub struct Gas {
        params {
            /// Specific gas constant `R` [J/(kg·K)], in \[50, 5000\] ([`GAS_CONSTANT`]).
            r: "r", "J/(kg*K)", GAS_CONSTANT, Some("r"),
                Param::new(287.05, Source::Standard("dry air, R = 287.05 J/(kg·K)"));
            /// Gas temperature `T` \[K\] (isothermal), in \[100, 1000\] ([`GAS_TEMPERATURE`]).
            temperature: "temperature", "K", GAS_TEMPERATURE, Some("temperature"),
                Param::new(
                    293.15,
                    Source::Assumption("isothermal at 20 °C (paper §3.2: isothermal operation)"),
                );
            /// Dynamic viscosity `μ` [Pa·s], in \[1e-6, 1e-4\] ([`GAS_VISCOSITY`]).
            viscosity: "viscosity", "Pa*s", GAS_VISCOSITY, Some("viscosity"),
                Param::new(1.81e-5, Source::Standard("air at 20 °C, μ = 1.81e-5 Pa·s"));
            /// ISO 8778 reference density `ρ_0` [kg/m³], in \[0.05, 10\]: the density at the
            /// reference state (1 bar, 20 °C) of the gases [`GAS_CONSTANT`] admits, hydrogen
            /// 0.083 to sulphur hexafluoride 6.0.
            rho0: "rho0", "kg/m^3", Bound::Closed(0.05, 10.0), Some("rho0"),
                Param::new(1.185, Source::Standard("ISO 8778 reference density 1.185 kg/m³"));
            /// ISO 8778 reference temperature `T_0` \[K\], in \[100, 1000\] ([`GAS_TEMPERATURE`]).
            t0: "t0", "K", GAS_TEMPERATURE, Some("t0"),
                Param::new(293.15, Source::Standard("ISO 8778 reference temperature 293.15 K"));
            /// Ratio of specific heats `κ = c_p/c_v` \[-\], in `(1, 1.7)`; used where heat
            /// exchange is modelled (distributed lines, [`super::line_distributed`]). Not read
            /// from the rig file.
            kappa: "kappa", "1", Bound::Open(1.0, 1.7), None,
                Param::new(1.4, Source::Standard("dry air, κ = 1.40 (diatomic ideal gas)"));
            /// Prandtl number `σ = μ·c_p/λ` \[-\], in \[0.1, 2\]: gases lie between ≈ 0.2
            /// (helium–xenon mixtures) and ≈ 1 (steam; air 0.71), liquids far above; used by
            /// the distributed line's heat exchange. Not read from the rig file.
            prandtl: "prandtl", "1", Bound::Closed(0.1, 2.0), None,
                Param::new(0.71, Source::Standard("air at 20 °C, Pr = 0.71"));
        }
    }
}

impl Default for Gas {
    fn default() -> Self {
        Self::with_defaults()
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
        visit_table("gas", Self::PARAMS, self, v);
    }
}
