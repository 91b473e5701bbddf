//! Stability margins of a loop gain `L(f)` from its samples on a frequency grid.
//!
//! Margins of a loop gain `L` (negative feedback, closed loop `L/(1 + L)`): at each gain
//! crossover `|L(jω_c)| = 1` the phase margin is `180° + ∠L(jω_c)` (wrapped to (−180°, 180°]);
//! the reported one is the smallest over all crossovers. At each phase crossover
//! `∠L = −180° (mod 360°)` the gain margin is `−20·log10|L|` \[dB\]; the reported one is the
//! crossing nearest to `|L| = 1` (infinite when the phase never crosses). The phase is unwrapped
//! along a logarithmic frequency grid from the lowest frequency (a grid step that turns the phase
//! by more than 45° is bisected until it does not, so lightly damped resonances are followed),
//! and every crossing is refined by bisection on `log ω`.
//!
//! # Source
//! Franklin, Powell & Emami-Naeini, *Feedback Control of Dynamic Systems*, §6.4.
//!
//! # Limitations
//! Margins come from a sampled frequency grid: a crossing between two grid points whose `|L|`
//! (or phase) goes out and back within one grid cell is missed; the default grid has 80 points
//! per decade. Margins describe the loop only where the closed loop is stable.

use crate::numeric::{bisect, Stop};
use nalgebra::Complex;

/// Stability margins of a loop gain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Margins {
    /// Phase margin \[deg\] (NaN: `|L|` never crosses 1 on the grid).
    pub phase_margin_deg: f64,
    /// Gain crossover frequency \[Hz\] of the reported phase margin (NaN if none).
    pub crossover_hz: f64,
    /// Gain margin \[dB\] (+∞: the phase never crosses −180°).
    pub gain_margin_db: f64,
    /// Phase crossover frequency \[Hz\] of the reported gain margin (NaN if none).
    pub phase_crossover_hz: f64,
}

/// Continuous phase \[deg\] of `g` along the sequence, starting from the principal value.
pub fn unwrap_phase(g: &[Complex<f64>]) -> Vec<f64> {
    let mut out = Vec::with_capacity(g.len());
    let mut prev: Option<f64> = None;
    for z in g {
        let a = z.arg().to_degrees();
        let p = match prev {
            None => a,
            Some(p) => a + 360.0 * ((p - a) / 360.0).round(),
        };
        out.push(p);
        prev = Some(p);
    }
    out
}

/// Most evaluations of `l` one [`phase_change`] makes. A pole or zero pair is followed down one
/// half per level (about two evaluations per level, 80 at 40 levels); only a loop gain that
/// is numerical noise (gains of 1e20 and more, issue 27) turns by ≥ 45° in *both* halves at
/// every level, which without a cap is 2⁴⁰ evaluations — a hang. Past the cap the rest of
/// the interval takes the principal difference.
pub const MAX_PHASE_EVALUATIONS: u32 = 4096;

/// Continuous phase change \[deg\] of `l` from `(f0, z0)` to `(f1, z1)`: the principal difference
/// when it is small (< 45°), else the sum over the two halves of the interval (bisected on
/// `log f`, at most `depth` levels deep and [`MAX_PHASE_EVALUATIONS`] evaluations). A lightly
/// damped pole or zero pair turns the phase by ±180° within a fraction of a grid cell; the
/// plain nearest-branch unwrap cannot tell −180° from +180° there, the refined one follows the
/// function.
pub fn phase_change<F: Fn(f64) -> Complex<f64> + ?Sized>(
    l: &F,
    a: (f64, Complex<f64>),
    b: (f64, Complex<f64>),
    depth: u32,
) -> f64 {
    let mut budget = MAX_PHASE_EVALUATIONS;
    phase_change_within(l, a, b, depth, &mut budget)
}

/// [`phase_change`] spending at most `budget` evaluations of `l` (decremented).
fn phase_change_within<F: Fn(f64) -> Complex<f64> + ?Sized>(
    l: &F,
    (f0, z0): (f64, Complex<f64>),
    (f1, z1): (f64, Complex<f64>),
    depth: u32,
    budget: &mut u32,
) -> f64 {
    let d = (z1 / z0).arg().to_degrees();
    if d.abs() < 45.0 || depth == 0 || !d.is_finite() || *budget == 0 {
        return d;
    }
    *budget -= 1;
    let fm = (f0 * f1).sqrt();
    let zm = l(fm);
    phase_change_within(l, (f0, z0), (fm, zm), depth - 1, budget)
        + phase_change_within(l, (fm, zm), (f1, z1), depth - 1, budget)
}

/// [`unwrap_phase`] with every grid step resolved by [`phase_change`] (`vals[i] = l(freqs[i])`).
pub fn unwrap_phase_refined<F: Fn(f64) -> Complex<f64> + ?Sized>(
    l: &F,
    freqs: &[f64],
    vals: &[Complex<f64>],
) -> Vec<f64> {
    let mut out = Vec::with_capacity(vals.len());
    for i in 0..vals.len() {
        let p = match out.last() {
            None => vals[0].arg().to_degrees(),
            Some(&prev) => {
                prev + phase_change(l, (freqs[i - 1], vals[i - 1]), (freqs[i], vals[i]), 40)
            }
        };
        out.push(p);
    }
    out
}

/// Margins of the loop gain `l(f)` (a function of frequency \[Hz\]) over `freqs` (ascending).
/// See the module docs for the definitions.
pub fn margins<F: Fn(f64) -> Complex<f64>>(l: F, freqs: &[f64]) -> Margins {
    let vals: Vec<Complex<f64>> = freqs.iter().map(|&f| l(f)).collect();
    margins_from_samples(&l, freqs, &vals)
}

/// [`margins`] when `l` was already evaluated at `freqs` (`vals[i] = l(freqs[i])`); `l` is only
/// called to refine crossings.
pub fn margins_from_samples<F: Fn(f64) -> Complex<f64>>(
    l: &F,
    freqs: &[f64],
    vals: &[Complex<f64>],
) -> Margins {
    let phase = unwrap_phase_refined(l, freqs, vals);
    let mut out = Margins {
        phase_margin_deg: f64::NAN,
        crossover_hz: f64::NAN,
        gain_margin_db: f64::INFINITY,
        phase_crossover_hz: f64::NAN,
    };
    // Bisection on log f between two grid points for a sign change of g.
    let refine = |f0: f64, f1: f64, g: &dyn Fn(f64) -> f64| -> f64 {
        let ga = g(f0);
        let same_side = |m: f64| (g(m.exp()) > 0.0) == (ga > 0.0);
        let (a, b) = bisect(f0.ln(), f1.ln(), same_side, Stop::Halvings(40));
        (0.5 * (a + b)).exp()
    };
    let wrap = |p: f64| {
        let mut x = (p + 180.0).rem_euclid(360.0) - 180.0;
        if x <= -180.0 {
            x += 360.0;
        }
        x
    };
    // Gain crossover: Illinois (modified regula falsi) on log f for ln|L| = 0, which is smooth
    // between two grid points; converges in a handful of evaluations where bisection takes 40.
    let root = |f0: f64, f1: f64, g: &dyn Fn(f64) -> f64| -> f64 {
        let (mut a, mut b) = (f0.ln(), f1.ln());
        let (mut ga, mut gb) = (g(f0), g(f1));
        if !(ga.is_finite() && gb.is_finite()) || ga * gb > 0.0 {
            return refine(f0, f1, g);
        }
        let mut side = 0;
        for _ in 0..60 {
            if ga == 0.0 {
                return a.exp();
            }
            if gb == 0.0 || (b - a).abs() <= 1e-14 * a.abs().max(1.0) {
                break;
            }
            let m = (a * gb - b * ga) / (gb - ga);
            let gm = g(m.exp());
            if !gm.is_finite() {
                return refine(f0, f1, g);
            }
            if gm.abs() < 1e-14 {
                return m.exp();
            }
            if (gm > 0.0) == (gb > 0.0) {
                b = m;
                gb = gm;
                if side == -1 {
                    ga *= 0.5;
                }
                side = -1;
            } else {
                a = m;
                ga = gm;
                if side == 1 {
                    gb *= 0.5;
                }
                side = 1;
            }
        }
        if ga.abs() < gb.abs() {
            a.exp()
        } else {
            b.exp()
        }
    };
    let mut best_gm_dist = f64::INFINITY;
    for i in 0..freqs.len().saturating_sub(1) {
        let (m0, m1) = (vals[i].norm(), vals[i + 1].norm());
        if !(m0.is_finite() && m1.is_finite()) {
            continue;
        }
        // Gain crossover.
        if (m0 - 1.0) * (m1 - 1.0) < 0.0 || (m0 == 1.0 && i == 0) {
            let fc = root(freqs[i], freqs[i + 1], &|f| l(f).norm().ln());
            let p = phase[i] + phase_change(l, (freqs[i], vals[i]), (fc, l(fc)), 40);
            let pm = wrap(180.0 + p);
            if out.phase_margin_deg.is_nan() || pm < out.phase_margin_deg {
                out.phase_margin_deg = pm;
                out.crossover_hz = fc;
            }
        }
        // Phase crossover: (phase + 180) crosses a multiple of 360.
        let k0 = ((phase[i] + 180.0) / 360.0).floor();
        let k1 = ((phase[i + 1] + 180.0) / 360.0).floor();
        if k0 != k1 {
            let target = 360.0 * k0.max(k1) - 180.0;
            let (p0, f0, z0) = (phase[i], freqs[i], vals[i]);
            let fp = refine(freqs[i], freqs[i + 1], &|f| {
                p0 + phase_change(l, (f0, z0), (f, l(f)), 40) - target
            });
            let mag = l(fp).norm();
            let gm = -20.0 * mag.log10();
            if gm.abs() < best_gm_dist {
                best_gm_dist = gm.abs();
                out.gain_margin_db = gm;
                out.phase_crossover_hz = fp;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::lti::tests::siso;
    use crate::analysis::lti::{log_grid, Domain, Lti};
    use std::f64::consts::PI;

    // L(s) = K/(s(τs + 1)): ω_c solves K = ω_c·sqrt(1 + τ²ω_c²), PM = 90° − atan(τω_c), no
    // phase crossover (GM = ∞). The bisection resolves ω_c to ~1e-12 relative, so the margin
    // agrees to 1e-6°.
    #[test]
    fn margins_of_integrator_with_lag_match_closed_form() {
        let (k, tau) = (50.0, 0.02);
        // States: x1 = y, x2 = ẏ; τÿ + ẏ = K·u.
        let sys = siso(
            &[0.0, 1.0, 0.0, -1.0 / tau],
            &[0.0, k / tau],
            &[1.0, 0.0],
            2,
            Domain::Continuous,
        );
        let m = margins(|f| sys.freq_response(f, 0, 0), &log_grid(0.01, 1e3, 80));
        // Closed form: τ²ω⁴ + ω² − K² = 0.
        let w2 = (-1.0 + (1.0 + 4.0 * tau * tau * k * k).sqrt()) / (2.0 * tau * tau);
        let wc = w2.sqrt();
        let pm = 90.0 - (tau * wc).atan().to_degrees();
        assert!((m.crossover_hz - wc / (2.0 * PI)).abs() < 1e-9 * wc);
        assert!((m.phase_margin_deg - pm).abs() < 1e-6, "{m:?} vs {pm}");
        assert!(m.gain_margin_db.is_infinite());
    }

    // L(s) = K/(s(τs + 1)²): phase −180° at ω = 1/τ where |L| = Kτ/2, so GM = 20·log10(2/(Kτ)).
    #[test]
    fn gain_margin_of_triple_lag_matches_closed_form() {
        let (k, tau) = (20.0, 0.05);
        // y''' τ² + 2τ y'' + y' = K u
        let sys = siso(
            &[
                0.0,
                1.0,
                0.0,
                0.0,
                0.0,
                1.0,
                0.0,
                -1.0 / (tau * tau),
                -2.0 / tau,
            ],
            &[0.0, 0.0, k / (tau * tau)],
            &[1.0, 0.0, 0.0],
            3,
            Domain::Continuous,
        );
        let m = margins(|f| sys.freq_response(f, 0, 0), &log_grid(0.01, 1e3, 80));
        let gm = 20.0 * (2.0 / (k * tau)).log10();
        assert!((m.gain_margin_db - gm).abs() < 1e-6, "{m:?} vs {gm}");
        assert!((m.phase_crossover_hz - 1.0 / (tau * 2.0 * PI)).abs() < 1e-8);
        // Closed loop s(τs+1)² + K: stable iff Kτ < 2 (Routh), here Kτ = 1.
        let a_cl = &sys.a - &sys.b * &sys.c;
        let cl = Lti {
            a: a_cl,
            ..sys.clone()
        };
        assert!(cl.is_stable(1e-9));
    }

    // Regression: a grid step that turns the phase by more than 180° (here a pure delay
    // e^{−j2πfτ}, τ = 1 ms, on a coarse 20-per-decade grid: up to −220° per step near 5 kHz).
    // The nearest-branch unwrap reads −220° as +140°; the refined one bisects until each piece
    // turns by < 45° and must return the exact phase −360°·f·τ at every grid point (round-off
    // only: 1e-6°).
    #[test]
    fn refined_unwrap_follows_more_than_half_a_turn_per_grid_step() {
        let tau = 1e-3;
        let l = |f: f64| Complex::from_polar(1.0, -2.0 * PI * f * tau);
        let freqs = log_grid(1.0, 5e3, 20);
        let vals: Vec<Complex<f64>> = freqs.iter().map(|&f| l(f)).collect();
        let refined = unwrap_phase_refined(&l, &freqs, &vals);
        for (f, p) in freqs.iter().zip(&refined) {
            assert!((p + 360.0 * f * tau).abs() < 1e-6, "{f} Hz: {p}°");
        }
        // The plain unwrap is wrong here: that is what the refinement is for.
        let plain = unwrap_phase(&vals);
        assert!((plain.last().unwrap() + 360.0 * 5e3 * tau).abs() > 180.0);
    }
}
