//! Stability of a one-parameter family of closed loops from the open loop's frequency response:
//! where the closed-loop poles cross the stability boundary as the outer gain grows
//! (D-decomposition), so a map row needs two eigenvalue decompositions instead of one per point.
//!
//! # Equations
//! The outer loop closes `ΔP_ref = k·y` around the inner model `(A_i, b, c)` with
//! `H(v) = c·(vI − A_i)⁻¹·b` (`v = s` or `z`), `k = K_s/A_p` [Pa/m]:
//! `det(vI − A_i − k·b·c) = det(vI − A_i)·(1 − k·H(v))`. A closed-loop pole lies on the
//! boundary (`v = jω`, or `v = e^{jωT}`) exactly when `k·H(v) = 1`: at a frequency where `H` is
//! real, for the gain `k* = 1/H`. So between two gains the number of closed-loop poles outside
//! the stable region changes only at those `k*`. As `k` passes `k*` the pole moves by
//! `dv/dk = −1/(k²·H'(v))` (implicit function of `1 − k·H(v) = 0`); with `H' = (dH/dω)/(dv/dω)`
//! its outward component has the sign of `−Im(dH/dω)` on both boundaries (the outward normal is
//! `+1` for `s = jω` and `z` for `z = e^{jωT}`). A crossing at `0 < ω < π/T` moves a conjugate
//! pair (count ±2); at `ω = 0` (and at `z = −1`) one real pole (±1), outward when
//! `−H'(0)` (`−H'(1)`; `+H'(−1)`) is positive.
//!
//! The count is anchored by one eigenvalue decomposition at the smallest gain of the row and
//! checked by a second at the largest; their lightly damped poles place extra frequencies where
//! `H` turns fastest. A crossing the grid still missed makes the count and an end disagree, and
//! the range is then split at further eigenvalue checks until every part agrees
//! ([`stable_along`]).
//!
//! # Source
//! Neimark's D-decomposition (Ackermann, *Robust Control*, 2nd ed., §3.4); the crossing
//! direction is the root-locus angle condition (Franklin, Powell & Emami-Naeini §5.2).
//!
//! # Limitations
//! A sampled grid cannot prove it found every crossing: two missed crossings of one pole that
//! cancel between two eigenvalue checks (a pole leaving and re-entering the stable region
//! between two checked gains, unresolved by the grid) would go unseen; the extra frequencies at
//! the end loops' lightly damped poles are there to make that unlikely. A gain exactly at a `k*`
//! is decided by the side of `k*` it is on in floating point, as an eigenvalue test would be by
//! round-off.

use super::lti::{phase_change, unstable_count, Domain, FreqEvaluator, Lti};
use nalgebra::Complex;

/// One gain at which a closed-loop pole is on the stability boundary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crossing {
    /// The gain `k* = 1/H` [units of `1/H`].
    pub gain: f64,
    /// Frequency of the boundary pole \[Hz\] (0 for a real pole through `s = 0` / `z = 1`,
    /// Nyquist for `z = −1`).
    pub freq_hz: f64,
    /// Change of the number of poles outside the stable region as the gain increases past
    /// `gain`: ±2 for a conjugate pair, ±1 for a real pole.
    pub delta: i32,
}

/// Bisection levels of a grid cell when locating a crossing (relative width 2⁻⁴⁰ of the cell).
const LEVELS: u32 = 40;

/// Every real-axis crossing of `H(f)` (`h(f)`, `vals` its samples on the ascending grid
/// `freqs`) with `1/H > 0`, plus the real crossings at `ω = 0` and (sampled) the Nyquist
/// frequency. `ev` evaluates `H` at a frequency variable for the end points and derivatives
/// (output 0, input 0).
pub fn crossings(
    ev: &FreqEvaluator,
    domain: Domain,
    freqs: &[f64],
    vals: &[Complex<f64>],
) -> Vec<Crossing> {
    let h = |f: f64| ev.freq_response(f, 0, 0);
    let mut out = Vec::new();
    let mut phase = vals.first().map_or(0.0, |z| z.arg().to_degrees());
    for i in 1..freqs.len() {
        let d = phase_change(&h, (freqs[i - 1], vals[i - 1]), (freqs[i], vals[i]), LEVELS);
        if !d.is_finite() {
            phase = vals[i].arg().to_degrees();
            continue;
        }
        let next = phase + d;
        locate(
            &h,
            (freqs[i - 1], vals[i - 1], phase),
            (freqs[i], vals[i], next),
            LEVELS,
            &mut out,
        );
        phase = next;
    }
    let mut keep = |v: Complex<f64>, dv: f64, sign: f64, freq_hz: f64| {
        // H real at a real v; the derivative along the real axis of v.
        let (a, b) = (
            ev.eval_at(v, 0, 0),
            ev.eval_at(Complex::new(v.re + dv, 0.0), 0, 0),
        );
        let c = ev.eval_at(Complex::new(v.re - dv, 0.0), 0, 0);
        let slope = (b.re - c.re) / (2.0 * dv);
        if a.re.is_finite() && a.re > 0.0 && slope.is_finite() && slope != 0.0 {
            out.push(Crossing {
                gain: 1.0 / a.re,
                freq_hz,
                delta: if sign * slope > 0.0 { 1 } else { -1 },
            });
        }
    };
    match domain {
        Domain::Continuous => {
            let dv = 1e-6 * (2.0 * std::f64::consts::PI * freqs.first().copied().unwrap_or(1e-3));
            keep(Complex::new(0.0, 0.0), dv, -1.0, 0.0);
        }
        Domain::Sampled(t) => {
            keep(Complex::new(1.0, 0.0), 1e-9, -1.0, 0.0);
            keep(Complex::new(-1.0, 0.0), 1e-9, 1.0, 0.5 / t);
        }
    }
    out
}

/// Finds the multiples of 180° the continuous phase passes between `a` and `b`
/// (`(f, H(f), unwrapped phase [deg])`) by bisection on `log f`, and records each as a crossing.
fn locate<F: Fn(f64) -> Complex<f64>>(
    h: &F,
    a: (f64, Complex<f64>, f64),
    b: (f64, Complex<f64>, f64),
    depth: u32,
    out: &mut Vec<Crossing>,
) {
    let (fa, za, pa) = a;
    let (fb, zb, pb) = b;
    let turns = (pb / 180.0).floor() - (pa / 180.0).floor();
    if turns == 0.0 {
        return;
    }
    if depth == 0 || turns.abs() == 1.0 && fb / fa - 1.0 < 1e-12 {
        let f = (fa * fb).sqrt();
        let z = if (za.im).abs() < (zb.im).abs() {
            za
        } else {
            zb
        };
        if z.re > 0.0 && z.re.is_finite() {
            // Outward motion has the sign of −Im(dH/dω), by a central difference.
            let eps = 1e-6;
            let dh = h(f * (1.0 + eps)) - h(f * (1.0 - eps));
            out.push(Crossing {
                gain: 1.0 / z.re,
                freq_hz: f,
                delta: if -dh.im > 0.0 { 2 } else { -2 },
            });
        }
        return;
    }
    let fm = (fa * fb).sqrt();
    let zm = h(fm);
    let pm = pa + phase_change(h, (fa, za), (fm, zm), LEVELS);
    if !pm.is_finite() {
        return;
    }
    locate(h, a, (fm, zm, pm), depth - 1, out);
    locate(h, (fm, zm, pm), b, depth - 1, out);
}

/// Stability along a row of gains ([`stable_along`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Along {
    /// Whether the closed loop at each gain (in the order given) is stable.
    pub stable: Vec<bool>,
    /// Whether the crossings decided the whole row from its two end gains' eigenvalues
    /// (`false`: the count disagreed with an end, and the row was split at eigenvalue checks
    /// until every part agreed; or a gain was not positive and each was decided by its own).
    pub by_crossings: bool,
    /// Eigenvalue decompositions used.
    pub eigen_decompositions: usize,
}

/// Stability of the closed loops `A_i + k·b·c` (`close(k)` builds one) for every gain of
/// `gains` (> 0, any order), from the crossings of `H` (`ev`, output 0 input 0, sampled as
/// `vals` on the ascending grid `freqs`).
///
/// The eigenvalues at the smallest and largest gain anchor and check the count. Their poles near
/// the boundary (lightly damped: within 5 % of their frequency) also place extra frequencies
/// around each, where `H` turns fastest, before the crossings are searched. Where the count
/// disagrees with an end's eigenvalues (a crossing the grid still missed) the gain range is
/// split at an eigenvalue check in the middle, until every part agrees or is one grid step.
pub fn stable_along(
    ev: &FreqEvaluator,
    freqs: &[f64],
    vals: &[Complex<f64>],
    gains: &[f64],
    close: &dyn Fn(f64) -> Lti,
    tol: f64,
) -> Along {
    let eigs = std::cell::Cell::new(0usize);
    let poles_of = |k: f64| {
        eigs.set(eigs.get() + 1);
        let cl = close(k);
        let p = cl.poles();
        (unstable_count(&p, cl.domain, tol) as i64, p, cl.domain)
    };
    let lo = gains.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = gains.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !(lo > 0.0 && hi.is_finite()) {
        // Empty, or a gain ≤ 0 or not finite: the crossings are of positive gains only.
        return Along {
            stable: gains.iter().map(|&k| poles_of(k).0 == 0).collect(),
            by_crossings: false,
            eigen_decompositions: eigs.get(),
        };
    }
    let (z_lo, p_lo, domain) = poles_of(lo);
    let (z_hi, p_hi, _) = if hi > lo {
        poles_of(hi)
    } else {
        (z_lo, p_lo.clone(), domain)
    };
    // The grid with extra frequencies around the end loops' lightly damped poles.
    let f_top = freqs.last().copied().unwrap_or(0.0);
    let f_bottom = freqs.first().copied().unwrap_or(0.0);
    let mut extra: Vec<f64> = Vec::new();
    for p in p_lo.iter().chain(&p_hi) {
        let (sigma, omega) = match domain {
            Domain::Continuous => (p.re, p.im),
            Domain::Sampled(t) => (p.norm().ln() / t, p.arg() / t),
        };
        let f = omega / (2.0 * std::f64::consts::PI);
        if f > f_bottom && f < f_top && sigma.abs() < 0.05 * omega {
            let w = sigma.abs().max(1e-9 * omega) / (2.0 * std::f64::consts::PI);
            for m in [-8.0, -4.0, -2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0, 4.0, 8.0] {
                let g = f + m * w;
                if g > f_bottom && g < f_top {
                    extra.push(g);
                }
            }
        }
    }
    let (grid, samples) = if extra.is_empty() {
        (freqs.to_vec(), vals.to_vec())
    } else {
        let extra_vals = ev.freq_responses(&extra, 0, 0);
        let mut all: Vec<(f64, Complex<f64>)> = freqs
            .iter()
            .copied()
            .zip(vals.iter().copied())
            .chain(extra.into_iter().zip(extra_vals))
            .collect();
        all.sort_by(|a, b| a.0.total_cmp(&b.0));
        all.dedup_by(|a, b| a.0 == b.0);
        all.into_iter().unzip()
    };
    let xs = crossings(ev, domain, &grid, &samples);
    // Gains in ascending order; the count between two anchored gains.
    let mut order: Vec<usize> = (0..gains.len()).collect();
    order.sort_by(|&a, &b| gains[a].total_cmp(&gains[b]));
    let g = |i: usize| gains[order[i]];
    let mut count: Vec<Option<i64>> = vec![None; gains.len()];
    let (first, last) = (0, gains.len() - 1);
    count[first] = Some(z_lo);
    count[last] = Some(z_hi);
    let mut by_crossings = true;
    let mut stack = vec![(first, last)];
    while let Some((a, b)) = stack.pop() {
        let (za, zb) = (count[a].unwrap_or(0), count[b].unwrap_or(0));
        let predicted = |k: f64| {
            za + xs
                .iter()
                .filter(|c| c.gain > g(a) && c.gain <= k)
                .map(|c| c.delta as i64)
                .sum::<i64>()
        };
        let inner: Vec<i64> = (a + 1..b).map(|i| predicted(g(i))).collect();
        if predicted(g(b)) == zb && inner.iter().all(|&z| z >= 0) {
            for (i, z) in (a + 1..b).zip(inner) {
                count[i] = Some(z);
            }
        } else if b > a + 1 {
            by_crossings = false;
            let m = (a + b) / 2;
            count[m] = Some(poles_of(g(m)).0);
            stack.push((a, m));
            stack.push((m, b));
        }
    }
    let mut stable = vec![false; gains.len()];
    for (i, &o) in order.iter().enumerate() {
        stable[o] = count[i] == Some(0);
    }
    Along {
        stable,
        by_crossings,
        eigen_decompositions: eigs.get(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    /// `(s + 1)³` with unit feedback gain k: the Routh boundary is `k = 8` (s = ±j√3) for
    /// negative feedback; here `1 − k·H` with `H = −1/(s+1)³`, so the same boundary at `k = 8`.
    #[test]
    fn triple_lag_boundary_is_routh_k_equal_eight() {
        // A companion form of (s+1)^3 = s^3 + 3s^2 + 3s + 1.
        let a = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, 0.0, 0.0, 1.0, -1.0, -3.0, -3.0]);
        let b = DMatrix::from_row_slice(3, 1, &[0.0, 0.0, -1.0]);
        let c = DMatrix::from_row_slice(1, 3, &[1.0, 0.0, 0.0]);
        let g = Lti {
            a: a.clone(),
            b: b.clone(),
            c: c.clone(),
            d: DMatrix::zeros(1, 1),
            domain: Domain::Continuous,
        };
        let ev = g.evaluator();
        let freqs = super::super::lti::log_grid(1e-3, 1e3, 80);
        let vals = ev.freq_responses(&freqs, 0, 0);
        let xs = crossings(&ev, Domain::Continuous, &freqs, &vals);
        let pair: Vec<_> = xs.iter().filter(|x| x.delta.abs() == 2).collect();
        assert_eq!(pair.len(), 1, "{xs:?}");
        // k* = 8 to the bisection's precision (2^-40 of a grid cell in log f).
        assert!((pair[0].gain - 8.0).abs() < 1e-6, "{xs:?}");
        assert!((pair[0].freq_hz - 3f64.sqrt() / (2.0 * std::f64::consts::PI)).abs() < 1e-6);
        assert_eq!(pair[0].delta, 2);
        let close = |k: f64| Lti {
            a: &a + k * &b * &c,
            ..g.clone()
        };
        let gains: Vec<f64> = (1..40).map(|i| i as f64 * 0.5).collect();
        let along = stable_along(&ev, &freqs, &vals, &gains, &close, 1e-9);
        assert_eq!(along.eigen_decompositions, 2);
        assert!(along.by_crossings);
        let by_eig: Vec<bool> = gains.iter().map(|&k| close(k).is_stable(1e-9)).collect();
        assert_eq!(along.stable, by_eig);
        assert!(by_eig[14] && !by_eig[16]); // k = 7.5 stable, k = 8.5 not
    }
}
