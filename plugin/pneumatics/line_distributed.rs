//! Distributed pneumatic line with frequency-dependent friction and heat transfer: a ladder of
//! segments whose series and shunt elements carry the exact laminar line's own partial-fraction
//! terms (time domain, ordinary network elements).
//!
//! # Equations (SI; per unit length, about the mean density `ρ̄ = P̄/(R·T)`)
//! The exact laminar line ([`super::line_exact`]) has, with `F(k) = 2·I₁(k)/(k·I₀(k))`,
//! series admittance `(A/(ρ̄·s))·(1 − F(r·sqrt(s/ν)))` and shunt admittance
//! `(A·s/(ρ̄·c²))·(1 + (κ − 1)·F(r·sqrt(σ·s/ν)))`. `F` is meromorphic with the partial
//! fractions (Mittag-Leffler; `j_k` the zeros of the Bessel function `J₀`)
//! ```text
//! F(r·sqrt(s·τ₀)) = Σ_k w_k/(1 + s·c_k·τ₀),   w_k = 4/j_k²,  c_k = 1/j_k²,
//! Σ_k w_k = 1,   Σ_k w_k·c_k = Σ 4/j_k⁴ = 1/8
//! ```
//! with `τ₀ = r²/ν` (viscous) or `σ·r²/ν` (thermal). Hence, exactly,
//! ```text
//! series:  ṁ = Σ_k ṁ_k,   dṁ_k/dt = w_k·(A/Δx)·(P_a − P_b) − ṁ_k/(c_k·τ₀)        [kg/s²]
//! shunt:   a node of volume Δx·A/κ (adiabatic), and per term a side node of volume
//!          Δx·A·(κ − 1)·w_k/κ joined to it by a conductance
//!          G_k = V_k/(R·T·c_k·τ₀,thermal) = V_k·μ/(c_k·σ·r²·P̄)                      [kg/(s·Pa)]
//! ```
//! Each series term is a lumped line element (paper eq. 13 form) of inertance `Δx/(A·w_k)` and
//! time constant `c_k·τ₀`; their sum is the steady Hagen–Poiseuille drop (`Σ w_k·c_k·τ₀ =
//! r²/(8ν) = τ_f`) and the inertance `Δx/A` at high frequency. Each side node is the heat the
//! gas exchanges with the wall: at low frequency every side node follows the main node and the
//! segment is isothermal (total volume `Δx·A`); at high frequency they are frozen and it is
//! adiabatic (`Δx·A/κ`). Total gas mass is the sum over main and side nodes.
//!
//! # Truncation and discretisation (stated accuracy)
//! For a band up to `f_max` (`ω_max = 2π·f_max`):
//! - the terms with `1/(c_k·τ₀) ≤ 3·ω_max` are kept exactly; the rest are one remainder term
//!   whose weight and first moment are the exact remainders `1 − Σ w_k` and `1/8 − Σ w_k·c_k`,
//!   so the steady friction, the static compliance and the high-frequency inertance are exact;
//! - the line is `N = ceil(ω_max·L/(0.15·c))` segments (`c = sqrt(κ·R·T)`: at most 0.15 rad of
//!   acoustic phase per segment), laid out symmetrically: half a series element, `N` times
//!   (node, series element), the last series element also a half — the end nodes receive no
//!   line volume.
//!
//! Measured (`tests/suite/distributed_line.rs`, `docs/lines.md`): against the exact line, the
//! blocked-end `P₂/P₁` and `Q₁/P₁` and the open-end `Q₂/Q₁` and `P₁/Q₁` within 1.6 % of the
//! exact magnitude and 1.0° (max over a 600-point grid on 0.05–30 Hz) for 4 mm lines of 5, 10
//! and 15 m at `P̄` = 5.3 bar, `f_max` = 30 Hz.
//!
//! # Source
//! Nichols (1962) and Stecki & Davis (1986) for the exact line; the partial fractions of
//! `J₁/J₀` (Watson, *Bessel Functions*, §15.41; `Σ j_k⁻² = 1/4`, `Σ j_k⁻⁴ = 1/32`, the
//! Rayleigh sums); zeros of `J₀` from Abramowitz & Stegun Table 9.5 and McMahon's expansion
//! (A&S 9.5.12).
//!
//! # Limitations
//! Linear in the heat exchange (the side nodes model small temperature excursions about the
//! wall temperature) and laminar; no mean-flow (convective) terms; the term set is chosen at
//! one reference pressure (the circuit's highest) while each term's time constant follows the
//! local mean pressure. Cost: `N·(1 + n_thermal) + (N + 1)·n_viscous` states per line (≈ 1 000
//! for 15 m at 30 Hz), so `max_frequency` is the knob between accuracy band and cost.

use nalgebra::Complex;

/// Zeros `j_k` of the Bessel function `J₀`, `k = 1..=10` (A&S Table 9.5); beyond, McMahon.
const J0_ZEROS: [f64; 10] = [
    2.404_825_557_695_773,
    5.520_078_110_286_311,
    8.653_727_912_911_013,
    11.791_534_439_014_28,
    14.930_917_708_487_79,
    18.071_063_967_910_92,
    21.211_636_629_879_26,
    24.352_471_530_749_3,
    27.493_479_132_040_25,
    30.634_606_468_431_98,
];

/// Acoustic phase per segment the rule allows \[rad\] (second-order ladder error ≈ θ²/24).
pub const PHASE_PER_SEGMENT: f64 = 0.15;
/// Terms kept exactly: those with `1/(c_k·τ₀)` up to this multiple of `ω_max`.
pub const TERM_BANDWIDTH_FACTOR: f64 = 3.0;

/// The `k`-th zero (1-based) of `J₀`: the table, then McMahon's expansion (A&S 9.5.12, four
/// terms; its error is below 1e-12 for `k > 10`).
pub fn j0_zero(k: usize) -> f64 {
    if (1..=J0_ZEROS.len()).contains(&k) {
        return J0_ZEROS[k - 1];
    }
    let b = (k as f64 - 0.25) * std::f64::consts::PI;
    let e = 8.0 * b;
    b + 1.0 / e - 124.0 / (3.0 * e.powi(3)) + 120_928.0 / (15.0 * e.powi(5))
        - 401_743_168.0 / (105.0 * e.powi(7))
}

/// One partial-fraction term: weight `w` \[-\] and time constant `c·τ₀` as the factor `c` \[-\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Term {
    /// Weight `w_k` \[-\] (the terms' weights sum to 1).
    pub weight: f64,
    /// Time-constant factor `c_k` \[-\]: the term's time constant is `c_k·τ₀`.
    pub tau_factor: f64,
}

/// The kept terms of `F` for `τ₀` \[s\] and band `ω_max` [rad/s], plus the moment-matched
/// remainder (last entry).
pub fn terms(tau0: f64, omega_max: f64) -> Vec<Term> {
    let mut out = Vec::new();
    let (mut sum_w, mut sum_wc) = (0.0, 0.0);
    let mut k = 1;
    loop {
        let j = j0_zero(k);
        let (w, c) = (4.0 / (j * j), 1.0 / (j * j));
        if k > 1 && 1.0 / (c * tau0) > TERM_BANDWIDTH_FACTOR * omega_max {
            break;
        }
        out.push(Term {
            weight: w,
            tau_factor: c,
        });
        sum_w += w;
        sum_wc += w * c;
        k += 1;
        if k > 10_000 {
            break;
        }
    }
    let w_r = 1.0 - sum_w;
    let wc_r = 0.125 - sum_wc;
    if w_r > 0.0 && wc_r > 0.0 {
        out.push(Term {
            weight: w_r,
            tau_factor: wc_r / w_r,
        });
    }
    out
}

/// The layout of one distributed line: segment count and the two term sets.
#[derive(Clone, Debug, PartialEq)]
pub struct Design {
    /// Number of segments `N` (main nodes).
    pub segments: usize,
    /// Friction terms (series branches per series element).
    pub viscous: Vec<Term>,
    /// Heat-transfer terms (side nodes per main node).
    pub thermal: Vec<Term>,
}

/// Gas and geometry a [`Design`] is made for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineGas {
    /// `R·T` [J/kg].
    pub rt: f64,
    /// Dynamic viscosity `μ` [Pa·s].
    pub mu: f64,
    /// Ratio of specific heats `κ` \[-\].
    pub kappa: f64,
    /// Prandtl number `σ` \[-\].
    pub prandtl: f64,
}

impl Design {
    /// The design for a line of diameter `d` \[m\] and length `l` \[m\] in `gas`, terms chosen
    /// at reference pressure `p_ref` \[Pa\], for the band up to `f_max` \[Hz\]; `segments`
    /// overrides the segment rule.
    pub fn new(
        d: f64,
        l: f64,
        gas: &LineGas,
        p_ref: f64,
        f_max: f64,
        segments: Option<usize>,
    ) -> Self {
        let omega = 2.0 * std::f64::consts::PI * f_max;
        let c = (gas.kappa * gas.rt).sqrt();
        let n = segments.unwrap_or_else(|| {
            ((omega * l / (PHASE_PER_SEGMENT * c)).ceil() as usize).clamp(2, 4096)
        });
        let tau_v = viscous_tau0(d, p_ref, gas);
        Self {
            segments: n,
            viscous: terms(tau_v, omega),
            thermal: terms(tau_v * gas.prandtl, omega),
        }
    }

    /// Number of states this line adds to the network: main and side nodes, series branches.
    pub fn num_states(&self) -> usize {
        self.segments * (1 + self.thermal.len()) + (self.segments + 1) * self.viscous.len()
    }
}

/// Viscous time constant `τ₀ = r²/ν = r²·P̄/(μ·R·T)` \[s\] at mean pressure `p` \[Pa\].
pub fn viscous_tau0(d: f64, p: f64, gas: &LineGas) -> f64 {
    let r = 0.5 * d;
    r * r * p / (gas.mu * gas.rt)
}

/// Conductance `G_k = V_k·μ/(c_k·σ·r²·P̄)` [kg/(s·Pa)] between a main node and its side node of
/// (effective) volume `v_side` \[m³\], at mean pressure `p` \[Pa\]: `V_k/(R·T)` over the term's
/// thermal time constant.
pub fn heat_conductance<S: super::dual::Scalar>(
    v_side: f64,
    tau_factor: f64,
    d: f64,
    p: S,
    gas: &LineGas,
) -> S {
    let r = 0.5 * d;
    S::cst(v_side * gas.mu / (tau_factor * gas.prandtl * r * r)) / p
}

/// The transfer matrix `[[a, b], [c, d]]` (`[P₁; Q₁] = M·[P₂; Q₂]`, volumetric flow) of the
/// linearised ladder the network builds for `design`, about `line`'s mean state, at `s`: the
/// element this module puts into the time domain, in closed form for comparison with
/// [`super::line_exact::LineState::transfer_matrix`].
pub fn transfer_matrix(
    line: &super::line_exact::LineState,
    design: &Design,
    s: Complex<f64>,
) -> [[Complex<f64>; 2]; 2] {
    let gas = LineGas {
        rt: line.rt,
        mu: line.mu,
        kappa: line.kappa,
        prandtl: line.prandtl,
    };
    let r = 0.5 * line.diameter;
    let a = std::f64::consts::PI * r * r;
    let rho = line.p_mean / line.rt;
    let tau_v = viscous_tau0(line.diameter, line.p_mean, &gas);
    let tau_t = tau_v * line.prandtl;
    let one = Complex::new(1.0, 0.0);
    // Series admittance per length (volumetric): (A/ρ̄)·Σ w·c·τ₀/(1 + s·c·τ₀).
    let y_series: Complex<f64> = design
        .viscous
        .iter()
        .map(|t| {
            one * (a / rho * t.weight * t.tau_factor * tau_v) / (one + s * t.tau_factor * tau_v)
        })
        .sum();
    let z = one / y_series;
    let f_t: Complex<f64> = design
        .thermal
        .iter()
        .map(|t| one * t.weight / (one + s * t.tau_factor * tau_t))
        .sum();
    let y = s * (a / (rho * line.kappa * line.rt)) * (one + f_t * (line.kappa - 1.0));
    let dx = line.length / design.segments as f64;
    let mul = |m: [[Complex<f64>; 2]; 2], n: [[Complex<f64>; 2]; 2]| {
        [
            [
                m[0][0] * n[0][0] + m[0][1] * n[1][0],
                m[0][0] * n[0][1] + m[0][1] * n[1][1],
            ],
            [
                m[1][0] * n[0][0] + m[1][1] * n[1][0],
                m[1][0] * n[0][1] + m[1][1] * n[1][1],
            ],
        ]
    };
    let zero = Complex::new(0.0, 0.0);
    let series = |zz: Complex<f64>| [[one, zz], [zero, one]];
    let shunt = |yy: Complex<f64>| [[one, zero], [yy, one]];
    let mut m = series(z * (0.5 * dx));
    for i in 0..design.segments {
        m = mul(m, shunt(y * dx));
        let len = if i + 1 == design.segments {
            0.5 * dx
        } else {
            dx
        };
        m = mul(m, series(z * len));
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_zero_table_meets_mcmahon_and_the_rayleigh_sums() {
        // McMahon's four-term expansion against the tabulated zeros: its error falls like
        // k⁻⁹; at k = 5..10 it is below 1e-9 (A&S 9.5.12).
        for k in 5..=10 {
            let b = (k as f64 - 0.25) * std::f64::consts::PI;
            let e = 8.0 * b;
            let mc = b + 1.0 / e - 124.0 / (3.0 * e.powi(3)) + 120_928.0 / (15.0 * e.powi(5))
                - 401_743_168.0 / (105.0 * e.powi(7));
            assert!((mc - J0_ZEROS[k - 1]).abs() < 1e-9, "k {k}: {mc}");
        }
        // Rayleigh sums Σ j⁻² = 1/4, Σ j⁻⁴ = 1/32; the tails beyond K = 200 000 are
        // ≈ 1/(π²K) and ≈ 1/(3π⁴K³): the first one is added, the second is negligible.
        let kmax = 200_000usize;
        let (mut s2, mut s4) = (0.0, 0.0);
        for k in (1..=kmax).rev() {
            let j = j0_zero(k);
            s2 += 1.0 / (j * j);
            s4 += 1.0 / j.powi(4);
        }
        s2 += 1.0 / (std::f64::consts::PI.powi(2) * kmax as f64);
        assert!((s2 - 0.25).abs() < 1e-9, "{s2}");
        assert!((s4 - 1.0 / 32.0).abs() < 1e-14, "{s4}");
    }

    #[test]
    fn the_partial_fractions_reproduce_the_bessel_factor() {
        // Σ w_k/(1 + s·c_k·τ₀) with a huge band (every term below 1e6·ω exact) is F itself:
        // F(r·sqrt(s·τ₀/r²)) = F(sqrt(s·τ₀)) at τ₀ = 1, s = jω for ω = 1..300.
        for omega in [1.0, 10.0, 100.0, 300.0] {
            let s = Complex::new(0.0, omega);
            let ts = terms(1.0, 1e6 * omega);
            let sum: Complex<f64> = ts
                .iter()
                .map(|t| Complex::new(t.weight, 0.0) / (Complex::new(1.0, 0.0) + s * t.tau_factor))
                .sum();
            let f = super::super::line_exact::bessel_factor(s.sqrt());
            // The remainder term's error is of order ω²·Σ_{k>K} w·c² ≈ 1e-12 here.
            assert!(
                (sum - f).norm() < 1e-9 * f.norm(),
                "ω {omega}: {sum} vs {f}"
            );
        }
    }

    #[test]
    fn the_remainder_keeps_both_moments() {
        let ts = terms(1.4, 2.0 * std::f64::consts::PI * 30.0);
        let w: f64 = ts.iter().map(|t| t.weight).sum();
        let wc: f64 = ts.iter().map(|t| t.weight * t.tau_factor).sum();
        assert!(
            (w - 1.0).abs() < 1e-15 && (wc - 0.125).abs() < 1e-15,
            "{w} {wc}"
        );
    }
}
