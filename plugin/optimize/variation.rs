//! NSGA-II's variation operators on real variables inside bounds `[y_l, y_u]`.
//!
//! **Simulated binary crossover** (SBX; Deb & Agrawal, "Simulated binary crossover for
//! continuous search space", Complex Systems 9, 1995), in the bounded form of Deb's NSGA-II
//! reference code (Deb & Goyal 1996 revision): per variable, with probability ½, for parents
//! `y₁ < y₂` and one uniform `u`, on each side
//! `β = 1 + 2·(y₁ − y_l)/(y₂ − y₁)` (resp. `1 + 2·(y_u − y₂)/(y₂ − y₁)`), `α = 2 − β^−(η+1)`,
//! `β_q = (u·α)^{1/(η+1)}` if `u ≤ 1/α`, else `(1/(2 − u·α))^{1/(η+1)}`, and
//! `c₁ = ½·((y₁ + y₂) − β_q·(y₂ − y₁))`, `c₂ = ½·((y₁ + y₂) + β_q·(y₂ − y₁))`, each clamped to
//! the bounds and swapped between the children with probability ½. The spread factor's density
//! `∝ β^η` near 1 mimics single-point crossover of binary strings: a large `η` keeps the
//! children near the parents.
//!
//! **Polynomial mutation** (Deb & Agrawal 1995; Deb & Goyal 1996, bounded): per variable with
//! probability `p_m`, with `δ₁ = (y − y_l)/(y_u − y_l)`, `δ₂ = (y_u − y)/(y_u − y_l)` and a
//! uniform `u`: `δ_q = (2u + (1 − 2u)(1 − δ₁)^{η+1})^{1/(η+1)} − 1` if `u < ½`, else
//! `1 − (2(1 − u) + 2(u − ½)(1 − δ₂)^{η+1})^{1/(η+1)}`; `y ← y + δ_q·(y_u − y_l)`, clamped.
//!
//! # Limitations
//! Real variables only; parents closer than `1e-14` are copied unchanged (the spread is
//! undefined).

use crate::optimize::{Bounds, Rng};

/// SBX of `p1` and `p2` (module doc): two children.
pub(crate) fn sbx(
    p1: &[f64],
    p2: &[f64],
    bounds: &Bounds,
    eta: f64,
    rng: &mut Rng,
) -> (Vec<f64>, Vec<f64>) {
    let mut c1 = p1.to_vec();
    let mut c2 = p2.to_vec();
    let exponent = 1.0 / (eta + 1.0);
    for i in 0..p1.len() {
        if !rng.coin() || (p1[i] - p2[i]).abs() <= 1e-14 {
            continue;
        }
        let (yl, yu) = (bounds.lower[i], bounds.upper[i]);
        let (y1, y2) = (p1[i].min(p2[i]), p1[i].max(p2[i]));
        let u = rng.uniform();
        let beta_q = |beta: f64| {
            let alpha = 2.0 - beta.powf(-(eta + 1.0));
            if u <= 1.0 / alpha {
                (u * alpha).powf(exponent)
            } else {
                (1.0 / (2.0 - u * alpha)).powf(exponent)
            }
        };
        let d = y2 - y1;
        let bq1 = beta_q(1.0 + 2.0 * (y1 - yl) / d);
        let bq2 = beta_q(1.0 + 2.0 * (yu - y2) / d);
        let a = (0.5 * ((y1 + y2) - bq1 * d)).clamp(yl, yu);
        let b = (0.5 * ((y1 + y2) + bq2 * d)).clamp(yl, yu);
        if rng.coin() {
            c1[i] = b;
            c2[i] = a;
        } else {
            c1[i] = a;
            c2[i] = b;
        }
    }
    (c1, c2)
}

/// Polynomial mutation of `x` in place, each variable with probability `p_m` (module doc).
pub(crate) fn polynomial_mutation(
    x: &mut [f64],
    bounds: &Bounds,
    eta: f64,
    pm: f64,
    rng: &mut Rng,
) {
    let exponent = 1.0 / (eta + 1.0);
    for (i, y) in x.iter_mut().enumerate() {
        if rng.uniform() >= pm {
            continue;
        }
        let (yl, yu) = (bounds.lower[i], bounds.upper[i]);
        let span = yu - yl;
        let d1 = (*y - yl) / span;
        let d2 = (yu - *y) / span;
        let u = rng.uniform();
        let dq = if u < 0.5 {
            let v = 2.0 * u + (1.0 - 2.0 * u) * (1.0 - d1).powf(eta + 1.0);
            v.powf(exponent) - 1.0
        } else {
            let v = 2.0 * (1.0 - u) + 2.0 * (u - 0.5) * (1.0 - d2).powf(eta + 1.0);
            1.0 - v.powf(exponent)
        };
        *y = (*y + dq * span).clamp(yl, yu);
    }
}

#[cfg(test)]
mod tests {
    use super::{polynomial_mutation, sbx};
    use crate::optimize::{Bounds, Rng};

    /// SBX preserves the parents' mean per variable when neither child is clamped
    /// (`c₁ + c₂ = y₁ + y₂` when `β_q` is the same on both sides, i.e. the parents sit centrally
    /// in wide bounds), and children stay in bounds.
    #[test]
    fn sbx_children_in_bounds_and_mean_preserving() {
        let bounds = Bounds::new(&[(-1000.0, 1000.0); 4]);
        let mut rng = Rng::new(7);
        let p1 = [-0.5, 0.2, 0.0, 1.0];
        let p2 = [0.5, -0.2, 0.3, -1.0];
        for _ in 0..200 {
            let (c1, c2) = sbx(&p1, &p2, &bounds, 15.0, &mut rng);
            for i in 0..4 {
                // Sides differ by ≤ 2·1e-3 in β on 1000-wide bounds: β^−16 ≈ 0, so α = 2 on
                // both and β_q is equal: the mean holds to rounding.
                assert!((c1[i] + c2[i] - p1[i] - p2[i]).abs() < 1e-12);
            }
        }
        let tight = Bounds::new(&[(0.0, 1.0); 2]);
        for _ in 0..200 {
            let (c1, c2) = sbx(&[0.01, 0.99], &[0.9, 0.02], &tight, 2.0, &mut rng);
            assert!(c1.iter().chain(&c2).all(|v| (0.0..=1.0).contains(v)));
        }
    }

    /// Mutation with probability 1 moves every variable but keeps it in bounds.
    #[test]
    fn mutation_stays_in_bounds() {
        let bounds = Bounds::new(&[(0.0, 1.0); 3]);
        let mut rng = Rng::new(3);
        for _ in 0..500 {
            let mut x = vec![0.0, 0.5, 1.0];
            polynomial_mutation(&mut x, &bounds, 20.0, 1.0, &mut rng);
            assert!(x.iter().all(|v| (0.0..=1.0).contains(v)), "{x:?}");
        }
    }
}
