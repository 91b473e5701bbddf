//! Variance-based global sensitivity: Sobol' first-order and total indices (Sobol' 1993;
//! Homma & Saltelli 1996) by Saltelli sampling with the estimators of Saltelli, Annoni, Azzini,
//! Campolongo, Ratto & Tarantola, "Variance based sensitivity analysis of model output. Design
//! and estimator for the total sensitivity index", Comput. Phys. Commun. 181, 2010 (Table 2).
//!
//! **Indices.** For `Y = f(X₁, …, X_k)` with independent inputs uniform in their bounds,
//! `Sᵢ = V[E(Y|Xᵢ)]/V(Y)` (the share of variance `Xᵢ` explains alone) and
//! `S_Tᵢ = E[V(Y|X₋ᵢ)]/V(Y)` (its share with every interaction); `Σ Sᵢ ≤ 1`, `S_Tᵢ ≥ Sᵢ`, equal
//! for an additive `f`.
//!
//! **Design.** Two independent `N × k` sample matrices `A` and `B` and, per variable `i`, the
//! matrix `A_B⁽ⁱ⁾`: `A` with column `i` taken from `B`; `N(k + 2)` evaluations. The points are
//! ordered sample by sample: `A_j, B_j, A_B⁽¹⁾_j, …, A_B⁽ᵏ⁾_j`.
//!
//! **Estimators.** With `V` the variance of the `2N` values `f(A)`, `f(B)`:
//! `Sᵢ ≈ (1/N) Σⱼ f(B)ⱼ (f(A_B⁽ⁱ⁾)ⱼ − f(A)ⱼ) / V` (Saltelli 2010, Table 2 (b)) and
//! `S_Tᵢ ≈ (1/2N) Σⱼ (f(A)ⱼ − f(A_B⁽ⁱ⁾)ⱼ)² / V` (Jansen 1999; Table 2 (f)). Each is a mean of
//! `N` independent terms, so its standard error is the terms' sample standard deviation over
//! `√N` (divided by `V`; the error of `V` itself is second order): reported as
//! [`SobolResult::first_order_se`] and [`SobolResult::total_se`].
//!
//! # Limitations
//! Pseudo-random (Monte Carlo) samples from [`crate::optimize::Rng`], not a Sobol' low-discrepancy
//! sequence: the error falls as `N^{−1/2}`, not nearly `N^{−1}`. Independent uniform inputs
//! only. An output of zero variance gets every index 0 (no variable moves it). Small indices
//! can come out slightly negative (sampling error).

use crate::optimize::{check_values, evaluate_all, Bounds, OptimizeError, Rng};

/// Sobol' indices, each indexed `[output][variable]`.
#[derive(Clone, Debug, PartialEq)]
pub struct SobolResult {
    /// First-order indices `Sᵢ` (Saltelli 2010).
    pub first_order: Vec<Vec<f64>>,
    /// Total indices `S_Tᵢ` (Jansen).
    pub total: Vec<Vec<f64>>,
    /// Standard error of each `Sᵢ` (module doc).
    pub first_order_se: Vec<Vec<f64>>,
    /// Standard error of each `S_Tᵢ`.
    pub total_se: Vec<Vec<f64>>,
    /// The variance `V` of each output over `A` and `B`.
    pub variance: Vec<f64>,
    /// The base sample count `N`.
    pub samples: usize,
}

fn check(bounds: &Bounds, samples: usize) -> Result<(), OptimizeError> {
    bounds.validate()?;
    if samples < 2 {
        return Err(OptimizeError::TooFew {
            what: "sobol: samples",
            got: samples,
            min: 2,
        });
    }
    Ok(())
}

/// The Saltelli design (module doc): `samples · (k + 2)` points in the bounds' units, sample by
/// sample (`A_j, B_j, A_B⁽¹⁾_j, …`).
///
/// # Errors
/// Bad bounds or fewer than 2 samples.
pub fn sobol_design(
    bounds: &Bounds,
    samples: usize,
    seed: u64,
) -> Result<Vec<Vec<f64>>, OptimizeError> {
    check(bounds, samples)?;
    let k = bounds.len();
    let mut rng = Rng::new(seed);
    let mut design = Vec::with_capacity(samples * (k + 2));
    for _ in 0..samples {
        let a: Vec<f64> = (0..k).map(|_| rng.uniform()).collect();
        let b: Vec<f64> = (0..k).map(|_| rng.uniform()).collect();
        design.push(bounds.scale(&a));
        design.push(bounds.scale(&b));
        for i in 0..k {
            let mut ab = a.clone();
            ab[i] = b[i];
            design.push(bounds.scale(&ab));
        }
    }
    Ok(design)
}

/// Mean and standard error (sample standard deviation over `√n`) of `terms`.
fn mean_se(terms: &[f64]) -> (f64, f64) {
    #[expect(clippy::cast_precision_loss, reason = "a sample count")]
    let n = terms.len() as f64;
    let mean = terms.iter().sum::<f64>() / n;
    let var = terms.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// The Sobol' indices from the values of the [`sobol_design`] points of `bounds` with
/// `samples` base samples, in design order.
///
/// # Errors
/// Bad bounds, fewer than 2 samples, values not `samples · (k + 2)` of them, of equal length
/// and finite.
pub fn sobol_from_values(
    bounds: &Bounds,
    samples: usize,
    values: &[Vec<f64>],
) -> Result<SobolResult, OptimizeError> {
    check(bounds, samples)?;
    let k = bounds.len();
    let n_out = check_values(values, samples * (k + 2))?;
    let at = |j: usize, which: usize, o: usize| values[j * (k + 2) + which][o];
    let mut result = SobolResult {
        first_order: Vec::with_capacity(n_out),
        total: Vec::with_capacity(n_out),
        first_order_se: Vec::with_capacity(n_out),
        total_se: Vec::with_capacity(n_out),
        variance: Vec::with_capacity(n_out),
        samples,
    };
    for o in 0..n_out {
        let both: Vec<f64> = (0..samples)
            .flat_map(|j| [at(j, 0, o), at(j, 1, o)])
            .collect();
        #[expect(clippy::cast_precision_loss, reason = "a sample count")]
        let m = both.len() as f64;
        let mean = both.iter().sum::<f64>() / m;
        let v = both.iter().map(|y| (y - mean).powi(2)).sum::<f64>() / m;
        let scale = if v > 0.0 { 1.0 / v } else { 0.0 };
        let (mut s1, mut st, mut s1e, mut ste) = (vec![], vec![], vec![], vec![]);
        for i in 0..k {
            let first: Vec<f64> = (0..samples)
                .map(|j| at(j, 1, o) * (at(j, 2 + i, o) - at(j, 0, o)))
                .collect();
            let total: Vec<f64> = (0..samples)
                .map(|j| 0.5 * (at(j, 0, o) - at(j, 2 + i, o)).powi(2))
                .collect();
            let (f, fe) = mean_se(&first);
            let (t, te) = mean_se(&total);
            s1.push(f * scale);
            s1e.push(fe * scale);
            st.push(t * scale);
            ste.push(te * scale);
        }
        result.first_order.push(s1);
        result.total.push(st);
        result.first_order_se.push(s1e);
        result.total_se.push(ste);
        result.variance.push(v);
    }
    Ok(result)
}

/// Sobol' indices of `f` (module doc): [`sobol_design`], `f` at every point (in parallel with
/// the feature `parallel`), [`sobol_from_values`].
///
/// # Errors
/// As [`sobol_design`] and [`sobol_from_values`].
pub fn sobol(
    bounds: &Bounds,
    samples: usize,
    seed: u64,
    f: &(dyn Fn(&[f64]) -> Vec<f64> + Sync),
) -> Result<SobolResult, OptimizeError> {
    let design = sobol_design(bounds, samples, seed)?;
    let values = evaluate_all(&design, f);
    sobol_from_values(bounds, samples, &values)
}

#[cfg(test)]
mod tests {
    use super::{sobol, sobol_design};
    use crate::optimize::Bounds;

    /// A constant output has zero variance: every index is 0 (documented), not NaN.
    #[test]
    fn constant_output_gets_zero_indices() {
        let b = Bounds::new(&[(0.0, 1.0); 2]);
        let r = sobol(&b, 50, 1, &|x: &[f64]| vec![3.0, x[0]]).unwrap();
        assert_eq!(r.first_order[0], vec![0.0, 0.0]);
        assert_eq!(r.total[0], vec![0.0, 0.0]);
        assert_eq!(r.variance[0], 0.0);
        // The second output depends on x₀ alone: x₁'s indices are exactly 0.
        assert_eq!((r.first_order[1][1], r.total[1][1]), (0.0, 0.0));
    }

    /// The A_B⁽ⁱ⁾ rows equal A but in column i, which is B's.
    #[test]
    fn design_layout() {
        let b = Bounds::new(&[(0.0, 1.0), (10.0, 20.0)]);
        let d = sobol_design(&b, 3, 5).unwrap();
        assert_eq!(d.len(), 12);
        for j in 0..3 {
            let (a, bb, ab0, ab1) = (&d[4 * j], &d[4 * j + 1], &d[4 * j + 2], &d[4 * j + 3]);
            assert_eq!(ab0, &vec![bb[0], a[1]]);
            assert_eq!(ab1, &vec![a[0], bb[1]]);
            assert!((10.0..20.0).contains(&a[1]));
        }
    }
}
