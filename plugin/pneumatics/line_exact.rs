//! The exact linear model of a laminar, dissipative transmission line (frequency domain), the
//! yardstick for the lumped line of [`super::line`].
//!
//! # Equations (SI; small perturbations about a mean pressure `P̄` \[Pa\] and temperature `T`)
//! A circular line of radius `r = D/2` \[m\], length `L` \[m\], cross-section `A = π·r²`; mean
//! density `ρ̄ = P̄/(R·T)`, kinematic viscosity `ν = μ/ρ̄` [m²/s], Prandtl number `σ`, ratio of
//! specific heats `κ`, adiabatic speed of sound `c = sqrt(κ·R·T)`. With the Laplace variable
//! `s` and `F(k) = 2·I₁(k)/(k·I₀(k))` (modified Bessel functions of complex argument):
//! ```text
//! series impedance per length   Z(s) = (ρ̄·s/A) / (1 − F(r·sqrt(s/ν)))          [Pa·s/m⁴]
//! shunt admittance per length   Y(s) = (A·s/(ρ̄·c²))·(1 + (κ − 1)·F(r·sqrt(σ·s/ν)))  [m⁴/(Pa·s·m²)]
//! Γ = sqrt(Z·Y),  Z_c = sqrt(Z/Y)
//! [P₁; Q₁] = [cosh ΓL, Z_c·sinh ΓL; sinh ΓL/Z_c, cosh ΓL]·[P₂; Q₂]    (Q volumetric, 1 → 2)
//! ```
//! Limits: `s → 0`, `Z → 8μ/(π·r⁴)` (Hagen–Poiseuille) and `Y → A·s/(ρ̄·R·T)` (isothermal
//! compliance); `s → ∞`, `Z → ρ̄·s/A` (inertance) and `Y → A·s/(ρ̄·c²)` (adiabatic). The
//! viscous factor is the unsteady laminar friction of the Womersley profile, the thermal one
//! the heat exchange with an isothermal wall.
//!
//! The lumped line of [`super::line`] (paper eq. 10–14) is the first-order truncation: one
//! series element `(L/A)·(s + 1/τ_f)` (mass-flow form) with the isothermal capacitance `A·L/(R·T)`
//! at one end. [`lumped_blocked_transfer`] and [`segmented_blocked_transfer`] give its (and an
//! `N`-segment version's) blocked-end pressure transfer for comparison.
//!
//! # Source
//! Nichols, "The linear properties of pneumatic transmission lines", ISA Transactions 1(1),
//! 1962; Stecki & Davis, "Fluid transmission lines — distributed parameter models", Proc.
//! IMechE 200(A4), 1986 (the dissipative model, viscous and thermal); Bessel functions by power
//! series (|k| < 25) and the ratio of their Hankel asymptotic expansions above (Abramowitz &
//! Stegun 9.7.1).
//!
//! # Limitations
//! Linear (small amplitude) about one mean state; laminar; rigid, isothermal wall; no mean
//! flow. Frequency domain only: it gives transfer functions, not a time-domain element.

use nalgebra::Complex;

/// `F(k) = 2·I₁(k)/(k·I₀(k))` for complex `k` (→ 1 − k²/8 for small `k`, → 2/k for large).
///
/// Power series for `|k| < 25` or `Re k < 20`, else the ratio of the Hankel expansions (whose
/// neglected `e^{−2k}` part is then below 1e-17). The lines' arguments lie on `arg k = π/4`.
pub fn bessel_factor(k: Complex<f64>) -> Complex<f64> {
    if k.norm() < 25.0 || k.re < 20.0 {
        bessel_factor_series(k)
    } else {
        bessel_factor_asymptotic(k)
    }
}

fn bessel_factor_series(k: Complex<f64>) -> Complex<f64> {
    {
        // Power series: I₀ = Σ (k²/4)^m/(m!)², I₁ = (k/2)·Σ (k²/4)^m/(m!·(m+1)!).
        let q = k * k * 0.25;
        let (mut i0, mut i1) = (Complex::new(0.0, 0.0), Complex::new(0.0, 0.0));
        let mut t0 = Complex::new(1.0, 0.0); // (q^m)/(m!)²
        let mut t1 = Complex::new(1.0, 0.0); // (q^m)/(m!(m+1)!)
        for m in 0..200 {
            i0 += t0;
            i1 += t1;
            let mf = m as f64;
            t0 = t0 * q / ((mf + 1.0) * (mf + 1.0));
            t1 = t1 * q / ((mf + 1.0) * (mf + 2.0));
            if t0.norm() < 1e-17 * i0.norm() && t1.norm() < 1e-17 * i1.norm() {
                break;
            }
        }
        // 2·I₁/(k·I₀) = 2·(k/2)·Σ₁/(k·Σ₀) = Σ₁/Σ₀.
        i1 / i0
    }
}

fn bessel_factor_asymptotic(k: Complex<f64>) -> Complex<f64> {
    {
        // Hankel expansions I_ν(k) ~ e^k/sqrt(2πk)·Σ (−1)^j·a_j(ν)/k^j,
        // a_j(ν) = Π_{i=1..j} (4ν² − (2i − 1)²)/(j!·8^j); their ratio, 12 terms each (the terms
        // still fall at |k| ≥ 25, to ≈ 1e-16 of the first).
        let u = Complex::new(1.0, 0.0) / k;
        let series = |nu2: f64| {
            let (mut sum, mut a, mut up) = (Complex::new(1.0, 0.0), 1.0, Complex::new(1.0, 0.0));
            for j in 1..=12 {
                let jf = j as f64;
                a *= (4.0 * nu2 - (2.0 * jf - 1.0).powi(2)) / (jf * 8.0);
                up *= -u;
                sum += up * a;
            }
            sum
        };
        series(1.0) / series(0.0) * 2.0 * u
    }
}

/// Gas and geometry of one line about its mean state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineState {
    /// Inner diameter `D` \[m\].
    pub diameter: f64,
    /// Length `L` \[m\].
    pub length: f64,
    /// Mean absolute pressure `P̄` \[Pa\].
    pub p_mean: f64,
    /// `R·T` [J/kg].
    pub rt: f64,
    /// Dynamic viscosity `μ` [Pa·s].
    pub mu: f64,
    /// Ratio of specific heats `κ` \[-\] (1.4 for air).
    pub kappa: f64,
    /// Prandtl number `σ` \[-\] (0.71 for air).
    pub prandtl: f64,
}

impl LineState {
    fn radius(&self) -> f64 {
        0.5 * self.diameter
    }
    fn area(&self) -> f64 {
        super::line::area(self.diameter)
    }
    fn rho(&self) -> f64 {
        self.p_mean / self.rt
    }
    /// Series impedance per unit length `Z(s)` [Pa·s/m⁴] (volumetric flow).
    pub fn series_impedance(&self, s: Complex<f64>) -> Complex<f64> {
        let nu = self.mu / self.rho();
        let k = (s / nu).sqrt() * self.radius();
        s * (self.rho() / self.area()) / (Complex::new(1.0, 0.0) - bessel_factor(k))
    }
    /// Shunt admittance per unit length `Y(s)` [m⁴/(Pa·s)/m] (volumetric flow).
    pub fn shunt_admittance(&self, s: Complex<f64>) -> Complex<f64> {
        let nu = self.mu / self.rho();
        let k = (s * self.prandtl / nu).sqrt() * self.radius();
        let c2 = self.kappa * self.rt;
        s * (self.area() / (self.rho() * c2))
            * (Complex::new(1.0, 0.0) + bessel_factor(k) * (self.kappa - 1.0))
    }
    /// The transfer matrix `[[a, b], [c, d]]`: `[P₁; Q₁] = M·[P₂; Q₂]` at `s`.
    pub fn transfer_matrix(&self, s: Complex<f64>) -> [[Complex<f64>; 2]; 2] {
        let (z, y) = (self.series_impedance(s), self.shunt_admittance(s));
        let gl = (z * y).sqrt() * self.length;
        let zc = (z / y).sqrt();
        [[gl.cosh(), zc * gl.sinh()], [gl.sinh() / zc, gl.cosh()]]
    }
    /// Exact blocked-end pressure transfer `P₂/P₁` (outlet closed, `Q₂ = 0`) at `s`.
    pub fn blocked_transfer(&self, s: Complex<f64>) -> Complex<f64> {
        Complex::new(1.0, 0.0) / self.transfer_matrix(s)[0][0]
    }
}

/// The lumped line of [`super::line`] with its capacitance at the closed outlet: blocked-end
/// `P₂/P₁ = 1/(1 + (L·C/A)·s·(s + 1/τ_f))`, `C = A·L/(R·T)`, `τ_f = ρ̄·D²/(32·μ)`.
pub fn lumped_blocked_transfer(l: &LineState, s: Complex<f64>) -> Complex<f64> {
    segmented_blocked_transfer(l, 1, s)
}

/// `n` lumped segments in a chain (each a series element `(L/n)/A·(s + 1/τ_f)` followed by the
/// isothermal capacitance `A·(L/n)/(R·T)`), outlet closed: `P₂/P₁` at `s`. `n = 1` is the
/// paper's single element.
pub fn segmented_blocked_transfer(l: &LineState, n: usize, s: Complex<f64>) -> Complex<f64> {
    let n = n.max(1);
    let seg = l.length / n as f64;
    let tau = super::line::friction_time_constant(l.diameter, l.p_mean, l.rt, l.mu);
    // Mass-flow form: P drop = (seg/A)·(s + 1/τ)·ṁ, node: ṁ_in − ṁ_out = C·s·P.
    let zs = (s + 1.0 / tau) * (seg / l.area());
    let yc = s * (l.area() * seg / l.rt);
    // Chain from the closed end: [P; ṁ] at the outlet is [1; 0].
    let (mut p, mut m) = (Complex::new(1.0, 0.0), Complex::new(0.0, 0.0));
    for _ in 0..n {
        m += yc * p; // the segment's capacitance at its downstream node
        p += zs * m; // the series element upstream of it
    }
    Complex::new(1.0, 0.0) / p
}

#[cfg(test)]
mod tests {
    use super::*;

    fn air(length: f64) -> LineState {
        LineState {
            diameter: 0.004,
            length,
            p_mean: 5.3e5,
            rt: 287.05 * 293.15,
            mu: 1.81e-5,
            kappa: 1.4,
            prandtl: 0.71,
        }
    }

    #[test]
    fn bessel_factor_series_and_asymptote_agree_where_they_meet() {
        // Both branches at |k| = 25: they agree to the power series' rounding (it loses ≈ 2
        // digits to cancellation off the real axis there) and the asymptotic truncation
        // (12 terms, ≈ 1e-16). Real k = 25 against mpmath: 0.0783833162792413.
        for arg in [0.0, 0.5, std::f64::consts::FRAC_PI_4] {
            let dir = Complex::from_polar(1.0, arg);
            let a = bessel_factor_series(dir * 25.0);
            let b = bessel_factor_asymptotic(dir * 25.0);
            assert!((a - b).norm() < 1e-10 * a.norm(), "arg {arg}: {a} vs {b}");
            if arg == std::f64::consts::FRAC_PI_4 {
                // mpmath: 0.0565805241986283 − 0.0549572606361451i.
                let mp = Complex::new(0.056_580_524_198_628_3, -0.054_957_260_636_145_1);
                assert!((a - mp).norm() < 1e-12, "{a}");
            }
        }
        let real = bessel_factor(Complex::new(25.0, 0.0)).re;
        assert!((real - 0.078_383_316_279_241_3).abs() < 1e-14, "{real}");
        // Small k: F = 1 − k²/8 + k⁴/48 − …
        let k = Complex::new(1e-3, 1e-3);
        let f = bessel_factor(k);
        assert!((f - (Complex::new(1.0, 0.0) - k * k / 8.0)).norm() < 1e-12);
    }

    #[test]
    fn low_frequency_limits_are_poiseuille_and_isothermal() {
        let l = air(5.0);
        // At 1e-5 Hz the first corrections, |s|·r²/(6ν) (viscous) and (κ − 1)·|k_t|²/(8κ)
        // (thermal), are ≈ 1.5e-6 and 2e-6: inside the 1e-5 bounds.
        let s = Complex::new(0.0, 2.0 * std::f64::consts::PI * 1e-5);
        let z = l.series_impedance(s);
        let r = 0.002f64;
        let poiseuille = 8.0 * l.mu / (std::f64::consts::PI * r.powi(4));
        assert!((z.re - poiseuille).abs() < 1e-5 * poiseuille);
        let y = l.shunt_admittance(s);
        let iso = s * (l.area() / (l.rho() * l.rt));
        assert!((y - iso).norm() < 1e-5 * iso.norm());
        // And the whole line: at 0.01 Hz exact and lumped blocked transfers both ≈ 1.
        let s = Complex::new(0.0, 2.0 * std::f64::consts::PI * 0.01);
        let (e, p) = (l.blocked_transfer(s), lumped_blocked_transfer(&l, s));
        assert!((e - p).norm() < 1e-4, "{e} vs {p}");
    }

    #[test]
    fn a_lossless_limit_gives_the_acoustic_quarter_wave_resonance() {
        // μ → 0: Γ → s/c (adiabatic), P₂/P₁ = 1/cos(ωL/c), infinite at ωL/c = π/2.
        let mut l = air(10.0);
        l.mu = 1e-12;
        let c = (l.kappa * l.rt).sqrt();
        let f_quarter = c / (4.0 * l.length);
        let s = Complex::new(0.0, 2.0 * std::f64::consts::PI * 0.5 * f_quarter);
        let e = l.blocked_transfer(s);
        let expect = 1.0 / (std::f64::consts::FRAC_PI_4).cos();
        assert!(
            (e.re - expect).abs() < 1e-3 * expect && e.im.abs() < 1e-3,
            "{e}"
        );
    }

    #[test]
    fn many_segments_converge_to_the_isothermal_frictional_line_not_the_exact_one() {
        // With frequency-independent friction and isothermal capacitance, N → ∞ segments tend
        // to the telegraph line with Z = (ρ̄/A)(s + 1/τ_f), Y = A·s/(ρ̄RT): compare N = 400 with
        // that closed form, 1/cosh(L·sqrt(Z·Y)), at 2 Hz on 15 m.
        let l = air(15.0);
        let s = Complex::new(0.0, 2.0 * std::f64::consts::PI * 2.0);
        let tau = super::super::line::friction_time_constant(l.diameter, l.p_mean, l.rt, l.mu);
        let z = (s + 1.0 / tau) * (l.rho() / l.area());
        let y = s * (l.area() / (l.rho() * l.rt));
        let telegraph = Complex::new(1.0, 0.0) / ((z * y).sqrt() * l.length).cosh();
        let seg = segmented_blocked_transfer(&l, 400, s);
        // Second-order convergence in 1/N of the ladder: (ΓL/N)² ≈ 1e-5.
        assert!(
            (seg - telegraph).norm() < 1e-3 * telegraph.norm(),
            "{seg} vs {telegraph}"
        );
    }
}
