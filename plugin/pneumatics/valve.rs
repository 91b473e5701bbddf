//! Proportional valve orifice flow after ISO 6358, with flow reversal and a smooth laminar region.
//!
//! # Equations (paper eq. 8, docs/model.md)
//! Mass flow [kg/s] through an orifice from upstream `P_u` to downstream `P_d` (absolute Pa), at
//! relative opening `|x_v| ≤ 1`, sonic conductance `C` [m³/(Pa·s)], critical ratio `b`:
//!
//! ```text
//! ṁ = |x_v|·C·ρ_0·P_u·sqrt(T_0/T_u)·ψ(r),      r = P_d/P_u
//! ψ(r) = 1                                     r ≤ b        (choked)
//! ψ(r) = sqrt(1 − ((r − b)/(1 − b))²)          b < r ≤ r_l  (subsonic)
//! ψ(r) = laminar cubic (below)                 r_l < r ≤ 1
//! ```
//!
//! With `s = (1 − r)/(1 − b) ∈ [0, 1]` the subsonic branch is `ψ = sqrt(s·(2 − s))`, whose slope
//! `dψ/ds` is unbounded as `s → 0` (`P_d → P_u`). Below `s_l = (1 − r_l)/(1 − b)` it is replaced by
//! the odd cubic `ψ_lam(s) = a·s + c·s³` that matches value and slope at `s_l`:
//! `c = (ψ'(s_l) − ψ(s_l)/s_l)/(2·s_l²)`, `a = ψ(s_l)/s_l − c·s_l²`. So value and first
//! derivative are continuous at `s_l`; the flow is linear in `Δp` near `Δp = 0` (laminar, as
//! ISO 6358-3 models low pressure drops), with slope
//! `∂ṁ/∂Δp|₀ = |x_v|·C·ρ_0·sqrt(T_0/T)·a/(1 − b)`, the same on both sides of the reversal, so the
//! flow is C¹ through `Δp = 0` too. The cubic is monotone on `[0, s_l]` (its slope decreases from
//! `a` to `ψ'(s_l) > 0`).
//!
//! Flow reversal: when `P_d > P_u` the roles swap and the flow is negative.
//! Valve port mapping (3/2-way): `x_v > 0` connects supply → chamber, `x_v < 0` chamber → exhaust.
//!
//! # Regularisation error
//! For small `s_l`, `ψ ≈ sqrt(2s)` and the cubic is `ψ(s_l)·(5t − t³)/4` with `t = s/s_l`. The
//! largest difference, at `t ≈ 0.165`, is `0.201·ψ(s_l)`; with the default `r_l = 0.999`
//! (`s_l = 1.43e-3` at `b = 0.3`), that is at most `0.201·0.053 = 1.1 %` of the choked flow, and
//! only for pressure drops below `(1 − r_l)·P_u` (≈ 0.7 kPa at 7 bar). Outside the laminar
//! region the flow is the ISO 6358 formula exactly.
//!
//! # Source
//! ISO 6358-1:2013 (choked/subsonic flow with conductance `C` and critical ratio `b`); paper
//! eq. 8; reference conditions ISO 8778. Regularisation in the spirit of Modelica MSL's
//! `regRoot` / ISO 6358-3 laminar region.
//!
//! # Limitations
//! No spool overlap, leakage or dead band; `C` and `b` are taken as independent of opening; the
//! subsonic index is fixed at 0.5 (the original ISO 6358 ellipse). Isothermal upstream
//! temperature.

use super::dual::Scalar;
use super::params::{param_table, visit_table, Bound, Param, ParamVisitor, Source};

param_table! {
    /// ISO 6358 flow parameters of one valve path (same for supply and exhaust paths).
    #[derive(Clone, Debug, PartialEq)]
    pub struct ValveParams {
        params {
            /// Sonic conductance `C` at full opening [m³/(Pa·s)], in `(0, 1e-6]`: 1e-6 is
            /// 100 l/(bar·s), beyond the largest 2-inch-port valves (≈ 50 l/(bar·s)); the leak
            /// fault has the same ceiling. The paper's is 4.5e-9.
            sonic_conductance: "sonic_conductance", "m^3/(Pa*s)", Bound::PositiveAtMost(1e-6),
                Some("sonic_conductance"),
                Param::new(4.5e-9, Source::Paper("§6: 0.45 l/(bar·s) at full opening"));
            /// Critical pressure ratio `b` [-], in (0, 1).
            critical_ratio: "critical_ratio", "1", Bound::Open(0.0, 1.0), Some("critical_ratio"),
                Param::new(
                    0.3,
                    Source::Assumption(
                        "the value is lost in the extracted text; 0.3 is mid-range of the 0.2–0.4 that \
                         ISO 6358 catalogue data give for spool valves (Beater 2007, paper ref. [15])",
                    ),
                );
            /// Pressure ratio `r_l` above which the laminar cubic is used [-], in (b, 1).
            laminar_ratio: "laminar_ratio", "1", Bound::Open(0.0, 1.0), Some("laminar_ratio"),
                Param::new(
                    0.999,
                    Source::Assumption(
                        "numerical: laminar region for P_d/P_u > 0.999 keeps the flow slope finite \
                         (ISO 6358-3 treats low Δp as laminar); error bound in valve.rs",
                    ),
                );
        }
    }
}

impl ValveParams {
    /// Visits `prefix.{sonic_conductance,critical_ratio,laminar_ratio}`.
    pub fn visit_params(&mut self, prefix: &str, v: &mut dyn ParamVisitor) {
        visit_table(prefix, Self::PARAMS, self, v);
    }

    /// Precomputes the laminar-region coefficients. Requires `b < r_l < 1` (else the laminar
    /// region is clamped to a sensible width).
    pub fn flow_law(&self) -> FlowLaw {
        FlowLaw::new(
            self.sonic_conductance.value,
            self.critical_ratio.value,
            self.laminar_ratio.value,
        )
    }
}

/// ISO 6358 flow function with precomputed regularisation coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlowLaw {
    /// Sonic conductance `C` [m³/(Pa·s)].
    pub c: f64,
    /// Critical ratio `b` [-].
    pub b: f64,
    /// Laminar boundary in `s` units [-].
    pub s_l: f64,
    /// Linear coefficient of the laminar cubic [-].
    pub a: f64,
    /// Cubic coefficient of the laminar cubic [-].
    pub c3: f64,
}

/// The unregularised subsonic/choked flow function `ψ(r)` of ISO 6358 (`r = P_d/P_u ∈ [0, 1]`).
pub fn psi_iso(r: f64, b: f64) -> f64 {
    if r <= b {
        1.0
    } else {
        let z = (r - b) / (1.0 - b);
        (1.0 - z * z).max(0.0).sqrt()
    }
}

impl FlowLaw {
    /// Builds the law. `r_l` is forced into `[b + (1−b)/2, 1 − 1e-9]`-ish bounds if outside `(b, 1)`.
    pub fn new(c: f64, b: f64, r_l: f64) -> Self {
        let s_l = ((1.0 - r_l) / (1.0 - b)).clamp(1e-12, 1.0);
        // ψ(s) = sqrt(s(2-s)), ψ'(s) = (1-s)/sqrt(s(2-s)).
        let v = (s_l * (2.0 - s_l)).sqrt();
        let d = (1.0 - s_l) / v;
        let c3 = (d - v / s_l) / (2.0 * s_l * s_l);
        let a = v / s_l - c3 * s_l * s_l;
        Self { c, b, s_l, a, c3 }
    }

    /// Regularised `ψ` as a function of `s = (1 − r)/(1 − b) ≥ 0` (choked, 1, for `s ≥ 1`).
    pub fn psi_s<S: Scalar>(&self, s: S) -> S {
        if s.re() >= 1.0 {
            S::cst(1.0)
        } else if s.re() >= self.s_l {
            (s * (-s + 2.0)).sqrt()
        } else {
            s * (s * s * self.c3 + self.a)
        }
    }

    /// Signed mass flow [kg/s] from `p_a` to `p_b` (absolute Pa) at full opening, gas at
    /// temperature `t` \[K\], reference `rho0` [kg/m³], `t0` \[K\]. Negative when `p_b > p_a`.
    pub fn mass_flow<S: Scalar>(&self, p_a: S, p_b: S, rho0: f64, t0: f64, t: f64) -> S {
        self.mass_flow_with_gain(p_a, p_b, self.gain(rho0, t0, t))
    }

    /// `C·ρ_0·√(T_0/T)` \[kg/(s·Pa)\]: the factor of `P_u·ψ` in [`Self::mass_flow`] for gas at
    /// temperature `t` \[K\], reference `rho0` [kg/m³], `t0` \[K\] (a network computes it once).
    pub fn gain(&self, rho0: f64, t0: f64, t: f64) -> f64 {
        self.c * rho0 * (t0 / t).sqrt()
    }

    /// [`Self::mass_flow`] with its [`Self::gain`] `k` \[kg/(s·Pa)\] given: the same number to
    /// the last bit (the flow's sign is applied to `k` as an exact `±1` factor).
    #[inline]
    pub fn mass_flow_with_gain<S: Scalar>(&self, p_a: S, p_b: S, k: f64) -> S {
        let (pu, pd, sign) = if p_a.re() >= p_b.re() {
            (p_a, p_b, 1.0)
        } else {
            (p_b, p_a, -1.0)
        };
        if pu.re() <= 0.0 {
            return S::cst(0.0);
        }
        let s = (-(pd / pu) + 1.0) / (1.0 - self.b);
        pu * self.psi_s(s) * (sign * k)
    }
}

/// Mass flow [kg/s] *into* the port node of a 3/2-way valve at spool `x_v ∈ [−1, 1]`:
/// `x_v ≥ 0` supply → port, `x_v < 0` port → exhaust (negative). Reversal is handled by the
/// orifice law (e.g. a port above supply pressure vents into the supply).
#[allow(clippy::too_many_arguments)]
pub fn port_mass_flow<S: Scalar>(
    law: &FlowLaw,
    x_v: S,
    p_supply: f64,
    p_port: S,
    p_exhaust: f64,
    rho0: f64,
    t0: f64,
    t: f64,
) -> S {
    port_mass_flow_with_gain(law, x_v, p_supply, p_port, p_exhaust, law.gain(rho0, t0, t))
}

/// [`port_mass_flow`] with the flow law's [`FlowLaw::gain`] `k` \[kg/(s·Pa)\] given (the same
/// number to the last bit).
#[inline]
pub fn port_mass_flow_with_gain<S: Scalar>(
    law: &FlowLaw,
    x_v: S,
    p_supply: f64,
    p_port: S,
    p_exhaust: f64,
    k: f64,
) -> S {
    let x = x_v.clamp_c(-1.0, 1.0);
    if x.re() > 0.0 {
        x * law.mass_flow_with_gain(S::cst(p_supply), p_port, k)
    } else if x.re() < 0.0 {
        // −|x|·ṁ(port → exhaust)
        x * law.mass_flow_with_gain(p_port, S::cst(p_exhaust), k)
    } else {
        // Centred spool: the flow is zero and its derivative along x_v is one-sided. Use the
        // mean of both sides (at the bias pressure of eq. 17 they are equal by definition).
        let fill = law.mass_flow_with_gain(S::cst(p_supply), p_port, k);
        let vent = law.mass_flow_with_gain(p_port, S::cst(p_exhaust), k);
        x * ((fill + vent) * 0.5)
    }
}
