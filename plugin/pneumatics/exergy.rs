//! Available energy (exergy) of the gas, for the run's energy balance (issue 14).
//!
//! Every element of the model except the reservoirs, the operator and gravity is passive: valves
//! and leaks throttle, lines and seals rub, wall heat flows down a temperature difference,
//! contacts are inelastic. So the energy the rig can still give back, counted against an
//! environment at the ambient pressure `P_0` \[Pa\] and the wall temperature `T_0` \[K\], can
//! only grow by what the ports deliver. This module gives the gas's share of that stored energy
//! and the rate at which a reservoir delivers it; `scenario::energy` closes the balance.
//!
//! # Equations (SI)
//! A parcel of ideal gas of mass `m` \[kg\], volume `V` \[m³\] and temperature `T` \[K\], density
//! `ρ = m/V`, `ρ_0 = P_0/(R·T_0)` (Bejan, *Advanced Engineering Thermodynamics*, ch. 3: the
//! non-flow exergy `U − U_0 − T_0·(S − S_0) + P_0·(V − V_0)`):
//! ```text
//! X = m·c_v·(T − T_0) − m·T_0·c_v·ln(T/T_0) + m·R·T_0·ln(ρ/ρ_0) + P_0·V − m·R·T_0      [J]
//!   = P·V·ln(P/P_0) − (P − P_0)·V                         (isothermal parcel, T = T_0)
//! ```
//! `X ≥ 0`, zero only at `(P_0, T_0)`. With `T = T_0` held, `∂X/∂m = R·T_0·ln(P/P_0)` and
//! `∂X/∂V = −(P − P_0)`, so an isothermal node obeys
//! `dX/dt = Σ ψ_in·ṁ_in − ψ·ṁ_out − (P − P_0)·V̇ − (what its throttles destroy)`.
//! Gas from a reservoir at `P_r`, `T_0` carries the flow exergy
//! ```text
//! ψ_r = R·T_0·ln(P_r/P_0)      [J/kg]
//! ```
//! (zero for the exhaust and ambient, which are at `P_0`). A line element's gas column of mass
//! flow `ṁ` \[kg/s\], length `L`, area `A`, inertance weight `w` and mean density `ρ̄` holds the
//! kinetic energy `K = L·ṁ²/(2·w·A·ρ̄)` \[J\] (`d/dt` of it is the `ṁ·ΔP/ρ̄` of paper eq. 13 less
//! its friction).
//!
//! # Source
//! Exergy of a closed ideal-gas system and flow exergy: Bejan (2016), ch. 3; Kotas, *The Exergy
//! Method of Thermal Plant Analysis* (1985), eq. 2.11 and 2.21. The pneumatic use: Cai & Kagawa,
//! "Air power", Trans. JSME (2002), defining pneumatic energy as the isothermal exergy above.
//!
//! # Limitations
//! The model's own equations are not exactly exergy-consistent where the paper linearises: the
//! line (eq. 13) is driven by `ΔP/ρ̄` where the gas carries `R·T·ln(P_in/P_out)` (they differ
//! by `(ΔP/P̄)³/12` of the transported energy), and the column's kinetic energy changes with `ρ̄`
//! without a matching term; both are far below the balance's tolerance (`scenario::energy`).

/// Exergy \[J\] of an ideal-gas parcel of mass `m` \[kg\] and volume `v` \[m³\] at temperature
/// `t` \[K\], against the dead state `p0` \[Pa\], `t0` \[K\], for gas constant `r` [J/(kg·K)] and
/// ratio of specific heats `kappa` (module docs). Zero for an empty parcel.
pub fn parcel(m: f64, v: f64, t: f64, p0: f64, t0: f64, r: f64, kappa: f64) -> f64 {
    if m <= 0.0 || v <= 0.0 {
        return p0 * v.max(0.0);
    }
    let cv = r / (kappa - 1.0);
    let rho0 = p0 / (r * t0);
    let rho = m / v;
    let thermal = if t == t0 {
        0.0
    } else {
        m * cv * (t - t0) - m * t0 * cv * (t / t0).ln()
    };
    thermal + m * r * t0 * (rho / rho0).ln() + p0 * v - m * r * t0
}

/// Flow exergy `ψ = R·T_0·ln(P/P_0)` [J/kg] of gas leaving a reservoir at `p` \[Pa\] and `T_0`,
/// with `rt0 = R·T_0` [J/kg].
pub fn reservoir_flow(p: f64, p0: f64, rt0: f64) -> f64 {
    rt0 * (p / p0).ln()
}

/// Kinetic energy `L·ṁ²/(2·w·A·ρ̄)` \[J\] of a line element's gas column (module docs).
pub fn column_kinetic(l: f64, area: f64, weight: f64, mdot: f64, rho_mean: f64) -> f64 {
    if rho_mean <= 0.0 {
        return 0.0;
    }
    l * mdot * mdot / (2.0 * weight * area * rho_mean)
}

#[cfg(test)]
mod tests {
    use super::*;

    const R: f64 = 287.05;
    const T0: f64 = 293.15;
    const P0: f64 = 1.013e5;

    #[test]
    fn the_isothermal_parcel_is_p_v_ln_p_minus_the_pressure_work() {
        let (p, v) = (6e5, 1e-4);
        let m = p * v / (R * T0);
        let x = parcel(m, v, T0, P0, T0, R, 1.4);
        let expect = p * v * (p / P0).ln() - (p - P0) * v;
        assert!((x - expect).abs() < 1e-12 * expect, "{x} vs {expect}");
        // Zero at the dead state, positive either side of it.
        let m0 = P0 * v / (R * T0);
        assert!(parcel(m0, v, T0, P0, T0, R, 1.4).abs() < 1e-12);
        assert!(parcel(0.5 * m0, v, T0, P0, T0, R, 1.4) > 0.0);
        assert!(parcel(m0, v, 1.2 * T0, P0, T0, R, 1.4) > 0.0);
        assert!(parcel(m0, v, 0.8 * T0, P0, T0, R, 1.4) > 0.0);
    }

    #[test]
    fn the_derivatives_are_the_flow_exergy_and_the_gauge_pressure() {
        // ∂X/∂m at fixed V and T_0 is R·T_0·ln(P/P_0); ∂X/∂V is −(P − P_0); central differences
        // with relative steps 1e-6 are exact to ≈ 1e-10 of the value.
        let (m, v) = (5e-4, 1e-4);
        let p = m * R * T0 / v;
        let f = |m: f64, v: f64| parcel(m, v, T0, P0, T0, R, 1.4);
        let dm = 1e-6 * m;
        let dxdm = (f(m + dm, v) - f(m - dm, v)) / (2.0 * dm);
        let psi = reservoir_flow(p, P0, R * T0);
        assert!((dxdm - psi).abs() < 1e-7 * psi.abs(), "{dxdm} vs {psi}");
        let dv = 1e-6 * v;
        let dxdv = (f(m, v + dv) - f(m, v - dv)) / (2.0 * dv);
        assert!((dxdv + (p - P0)).abs() < 1e-6 * p, "{dxdv}");
    }

    #[test]
    fn a_reversible_adiabatic_compression_stores_its_work() {
        // Closed parcel, P·V^κ constant: dX = −(P − P_0)·dV exactly (no exergy destroyed).
        // Integrate the work by Simpson's rule on 2000 intervals (error ≈ 1e-13 relative).
        let kappa = 1.4;
        let (p1, v1) = (3e5, 2e-4);
        let m = p1 * v1 / (R * T0);
        let v2 = 0.5 * v1;
        let state = |v: f64| {
            let p = p1 * (v1 / v).powf(kappa);
            (p, p * v / (m * R))
        };
        let n = 2000;
        let h = (v2 - v1) / n as f64;
        let mut work = 0.0;
        for i in 0..=n {
            let v = v1 + i as f64 * h;
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            work += w * (state(v).0 - P0);
        }
        let work_in = -work * h / 3.0;
        let (_, t1) = state(v1);
        let (_, t2) = state(v2);
        let dx = parcel(m, v2, t2, P0, T0, R, kappa) - parcel(m, v1, t1, P0, T0, R, kappa);
        assert!((dx - work_in).abs() < 1e-9 * work_in, "{dx} vs {work_in}");
    }
}
