//! Thermal cylinder chambers: the energy equation of the chamber gas with heat transfer to the
//! barrel wall, as a rig option (isothermal, the paper's assumption, by default).
//!
//! # Equations (SI; pressures absolute, temperatures in K)
//! A node holding a thermal chamber is two gas parcels at one pressure `P` \[Pa\]:
//! - the **chamber parcel**, volume `V_c(x)` \[m³\] (chamber plus dead volume, [`super::chamber`]),
//!   temperature `T_c` \[K\] (a state), exchanging heat with the wall at the gas temperature
//!   `T_w` = `gas.temperature`:
//!   `Q̇ = h·A_w·(T_w − T_c)` \[W\], `A_w = 2·A_p + π·D·V_c/A_p` \[m²\] (piston face, head face and
//!   the barrel over the chamber's equivalent length `V_c/A_p`), `D = √(4·A_p/π)` the bore;
//! - the **fixed parcel** `V_f` \[m³\] (the node's extra volume and lumped line volume), held at
//!   `T_w`: a 4 mm line's gas relaxes to its wall in ≈ 0.03 s (`ρ·c_v·d/(4·h_line)` with
//!   laminar `Nu = 3.66`), ten times faster than a chamber's. All flows into or out of the node
//!   (valves, lines, seal leaks) pass through it; between the two parcels the gas carries its
//!   upstream enthalpy `c_p·T_up`, `T_up = T_w` into the chamber, `T_c` out of it.
//!
//! With `ṁ` \[kg/s\] the node's net mass inflow, `m` \[kg\] its gas mass, `c_p = κ·R/(κ − 1)`:
//! ```text
//! P     = m·R / (V_f/T_w + V_c/T_c)                                         (ideal gas, both parcels)
//! (V_c + κ·V_f·T_up/T_w)·Ṗ = κ·R·T_up·ṁ + (κ − 1)·Q̇ − κ·P·V̇_c              (energy, chamber parcel)
//! ṁ_c   = ṁ − V_f·Ṗ/(R·T_w)                                                 (mass, fixed parcel)
//! Ṫ_c   = T_c·(Ṗ/P + V̇_c/V_c − ṁ_c/m_c),   m_c = P·V_c/(R·T_c)
//! ```
//! The second line is the first law for the chamber parcel, `dU_c/dt = c_p·T_up·ṁ_c + Q̇ − P·V̇_c`
//! with `U_c = P·V_c/(κ − 1)`, after eliminating `ṁ_c`; `T_up` is chosen by the sign of `ṁ_c`
//! (continuous: both choices agree where `ṁ_c = 0`). Limits: `h = 0` and `V_f = 0` give
//! `P·V_c^κ` constant for a closed chamber (adiabatic); `h → ∞` gives `T_c → T_w`, the
//! isothermal chamber of eq. 4–7 ([`super::chamber`]); `V_c → 0` leaves the isothermal node.
//! The chamber's thermal time constant is `τ = m_c·c_v/(h·A_w)` \[s\]; its gas-spring stiffness
//! for motions faster than `τ` is `κ·A_p²·P/(V_c + κ·V_f)` instead of `A_p²·P/(V_c + V_f)`.
//!
//! # Source
//! The energy equation of a pneumatic chamber of Richer & Hurmuzlu (2000), *A high performance
//! pneumatic force actuator system*, ASME J. Dyn. Syst. Meas. Control 122, eq. 4–8 (the paper's
//! model is its isothermal special case, FPMC2013 §3.2); Newton's law of cooling for the wall,
//! with the heat-transfer coefficient `h` a user parameter (it depends on the cylinder and its
//! speed; Carneiro & de Almeida, Proc. IMechE I 220 (2006), measured it for industrial
//! cylinders). Ideal gas with constant `c_p`, `c_v`.
//!
//! # Limitations
//! One uniform temperature per chamber (no stratification), a constant wall temperature
//! (`T_w` = the gas temperature: the barrel's heat capacity is taken as infinite), a constant
//! `h`; gas entering a thermal chamber arrives at `T_w` (the fixed parcel, or the port's wall
//! when the node has no fixed volume), also for seal leakage from the other chamber. The valve
//! flow law ([`super::valve`]) keeps `T_w` for its √(T_0/T_1) factor when gas leaves a hotter or
//! colder chamber (≈ 3 % of the flow per 20 K). A node may hold at most one thermal chamber.

use super::dual::Scalar;
use super::params::{visit_table, Bound, Param, ParamDef, ParamVisitor, Source};

/// Most heat-transfer coefficient accepted \[W/(m²·K)\]: 1e5, beyond forced convection of a gas
/// (a larger value is a unit error; the isothermal limit is reached far below it).
pub const MAX_HEAT_TRANSFER: f64 = 1e5;

/// Thermal model of a cylinder's two chambers.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum ChamberThermal {
    /// Isothermal gas at `gas.temperature` (the paper's model, eq. 4–7; the default).
    #[default]
    Isothermal,
    /// The energy equation with heat transfer to the wall (module docs).
    Energy {
        /// Heat-transfer coefficient `h` \[W/(m²·K)\], in `[0, 1e5]` ([`MAX_HEAT_TRANSFER`]);
        /// 0 = adiabatic chambers.
        heat_transfer: Param,
    },
}

impl ChamberThermal {
    /// The energy equation with heat-transfer coefficient `h` \[W/(m²·K)\].
    pub fn energy(h: f64) -> Self {
        Self::Energy {
            heat_transfer: Param::new(h, Source::Code),
        }
    }
    /// The heat-transfer coefficient \[W/(m²·K)\], `None` when isothermal.
    pub fn heat_transfer(&self) -> Option<f64> {
        match self {
            Self::Isothermal => None,
            Self::Energy { heat_transfer } => Some(heat_transfer.value),
        }
    }
    /// The parameter table of the thermal model: `heat_transfer` \[W/(m²·K)\], in
    /// `[0, 1e5]`, present with the energy equation only. The rig file's `<cylinder
    /// heat_transfer>` is required with `thermal="energy"` (no default).
    pub const PARAMS: &'static [ParamDef<Self>] = &[ParamDef {
        name: "heat_transfer",
        unit: "W/(m^2*K)",
        bound: Bound::Closed(0.0, MAX_HEAT_TRANSFER),
        attr: Some("heat_transfer"),
        default: None,
        field: |t| match t {
            Self::Isothermal => None,
            Self::Energy { heat_transfer } => Some(heat_transfer),
        },
    }];

    /// Visits `<prefix>.heat_transfer` when the chambers are thermal.
    pub fn visit_params(&mut self, prefix: &str, v: &mut dyn ParamVisitor) {
        visit_table(prefix, Self::PARAMS, self, v);
    }
}

/// Wall area `A_w = 2·A_p + π·D·V_c/A_p` \[m²\] of a chamber of volume `v_c` \[m³\] in a bore of
/// piston area `area` \[m²\].
pub fn wall_area<S: Scalar>(area: f64, v_c: S) -> S {
    let bore = (4.0 * area / std::f64::consts::PI).sqrt();
    v_c * (std::f64::consts::PI * bore / area) + 2.0 * area
}

/// Gas of a thermal node: `R` [J/(kg·K)], `κ` \[-\], wall temperature `T_w` \[K\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThermalGas {
    /// Specific gas constant `R` [J/(kg·K)].
    pub r: f64,
    /// Ratio of specific heats `κ` \[-\].
    pub kappa: f64,
    /// Wall (and supply, line) temperature `T_w` \[K\].
    pub t_wall: f64,
}

/// Pressure \[Pa\] of a node of gas mass `m` \[kg\] whose chamber parcel `v_c` \[m³\] is at `t_c`
/// \[K\] and fixed parcel `v_f` \[m³\] at `T_w`: `P = m·R/(V_f/T_w + V_c/T_c)`.
pub fn pressure<S: Scalar>(m: S, t_c: S, v_c: S, v_f: f64, g: &ThermalGas) -> S {
    m * g.r / (v_c / t_c + v_f / g.t_wall)
}

/// Rates of a thermal node, from [`rates`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThermalRates<S> {
    /// `Ṗ` \[Pa/s\].
    pub dp: S,
    /// `Ṫ_c` \[K/s\].
    pub dt_c: S,
    /// Mass flow into the chamber parcel `ṁ_c` \[kg/s\].
    pub dm_c: S,
    /// Wall heat into the chamber gas `Q̇` \[W\].
    pub heat: S,
    /// Enthalpy carried into the chamber parcel `c_p·T_up·ṁ_c` \[W\].
    pub enthalpy: S,
}

/// The state and inputs of a thermal node at one instant (the arguments of [`rates`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThermalNode<S> {
    /// Node pressure `P` \[Pa\].
    pub p: S,
    /// Chamber gas temperature `T_c` \[K\].
    pub t_c: S,
    /// Chamber volume `V_c` \[m³\].
    pub v_c: S,
    /// Its rate `V̇_c` [m³/s].
    pub dv_c: S,
    /// Fixed (isothermal) volume `V_f` \[m³\].
    pub v_f: f64,
    /// Net mass inflow of the node `ṁ` [kg/s].
    pub dm: S,
    /// Wall conductance `h·A_w` [W/K].
    pub ha: S,
}

/// The energy and mass balance of a thermal node (module docs).
pub fn rates<S: Scalar>(n: &ThermalNode<S>, g: &ThermalGas) -> ThermalRates<S> {
    let ThermalNode {
        p,
        t_c,
        v_c,
        dv_c,
        v_f,
        dm,
        ha,
    } = *n;
    let k = g.kappa;
    let heat = ha * (-t_c + g.t_wall);
    let solve = |t_up: S| {
        let denom = v_c + t_up * (k * v_f / g.t_wall);
        let dp = (t_up * dm * (k * g.r) + heat * (k - 1.0) - p * dv_c * k) / denom;
        let dm_c = dm - dp * (v_f / (g.r * g.t_wall));
        (dp, dm_c, t_up)
    };
    let (mut dp, mut dm_c, mut t_up) = solve(S::cst(g.t_wall));
    if dm_c.re() < 0.0 {
        (dp, dm_c, t_up) = solve(t_c);
    }
    let m_c = p * v_c / (t_c * g.r);
    let dt_c = t_c * (dp / p + dv_c / v_c - dm_c / m_c);
    ThermalRates {
        dp,
        dt_c,
        dm_c,
        heat,
        enthalpy: t_up * dm_c * (k * g.r / (k - 1.0)),
    }
}

/// Instantaneous (faster than the thermal time constant) `−∂P/∂V_c` \[Pa/m³\] of a thermal
/// node at constant gas mass and no heat flow: `κ·P/(V_c + κ·V_f·T_c/T_w)` (gas leaving the
/// compressed chamber at `T_c`).
pub fn adiabatic_bulk(p: f64, t_c: f64, v_c: f64, v_f: f64, g: &ThermalGas) -> f64 {
    g.kappa * p / (v_c + g.kappa * v_f * t_c / g.t_wall)
}

/// Fastest thermal relaxation rate \[1/s\] of a chamber of piston area `area` \[m²\] and dead
/// volume `v_dead` \[m³\] at pressure `p` \[Pa\] with coefficient `h` \[W/(m²·K)\]:
/// `h·A_w·(κ − 1)·T_w/(P·V_d)` = `1/τ` at the dead volume (the integrator keeps its RK4 sub-step
/// below 2/rate).
pub fn relaxation_rate(area: f64, v_dead: f64, p: f64, h: f64, g: &ThermalGas) -> f64 {
    h * wall_area(area, v_dead) * (g.kappa - 1.0) * g.t_wall / (p * v_dead)
}

#[cfg(test)]
mod tests {
    use super::*;

    const AIR: ThermalGas = ThermalGas {
        r: 287.05,
        kappa: 1.4,
        t_wall: 293.15,
    };

    #[test]
    fn a_closed_adiabatic_chamber_keeps_t_v_to_the_kappa_minus_one() {
        // V_f = 0, no flow, no heat: Ṫ/T = −(κ−1)·V̇/V and Ṗ/P = −κ·V̇/V exactly.
        let (p, t, v, dv) = (3e5, 310.0, 4e-5, 2e-5);
        let r = rates(
            &ThermalNode {
                p,
                t_c: t,
                v_c: v,
                dv_c: dv,
                v_f: 0.0,
                dm: 0.0,
                ha: 0.0,
            },
            &AIR,
        );
        assert!((r.dp / p + 1.4 * dv / v).abs() < 1e-12);
        assert!((r.dt_c / t + 0.4 * dv / v).abs() < 1e-12);
    }

    #[test]
    fn the_first_law_holds_for_the_chamber_parcel() {
        // dU_c/dt = (Ṗ·V_c + P·V̇_c)/(κ−1) must equal c_p·T_up·ṁ_c + Q̇ − P·V̇_c, in and out.
        for &(dm, dv) in &[(1e-4, -3e-5), (-2e-4, 1e-5), (0.0, 4e-5)] {
            let (p, t, v, vf) = (4e5, 330.0, 5e-5, 6e-5);
            let r = rates(
                &ThermalNode {
                    p,
                    t_c: t,
                    v_c: v,
                    dv_c: dv,
                    v_f: vf,
                    dm,
                    ha: 0.02,
                },
                &AIR,
            );
            let du = (r.dp * v + p * dv) / 0.4;
            let rhs = r.enthalpy + r.heat - p * dv;
            assert!(
                (du - rhs).abs() <= 1e-9 * rhs.abs().max(1.0),
                "{du} vs {rhs}"
            );
            // The fixed parcel at T_w takes the rest of the mass: V_f·Ṗ/(R·T_w) + ṁ_c = ṁ.
            assert!((vf * r.dp / (287.05 * 293.15) + r.dm_c - dm).abs() < 1e-15);
        }
    }
}
