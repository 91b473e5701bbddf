//! Morris's elementary-effects screening (Morris, "Factorial sampling plans for preliminary
//! computational experiments", Technometrics 33(2), 1991), with the absolute mean `μ*` of
//! Campolongo, Cariboni & Saltelli ("An effective screening design for sensitivity analysis of
//! large models", Env. Modelling & Software 22, 2007).
//!
//! **Grid and step.** Each variable is mapped to the unit interval and takes the `p` levels
//! `{0, 1/(p−1), …, 1}` (`p` even); the step is `Δ = p / (2(p−1))`, so every level below
//! `1 − Δ` has its partner `Δ` above and all levels are sampled with equal probability.
//!
//! **Trajectory design** (Morris 1991, the orientation matrix `B* = (J x* + Δ/2·((2B − J)D* +
//! J))P*`): per trajectory, a base point `x*` with each coordinate drawn from the levels
//! `≤ 1 − Δ`, a random direction `dᵢ = ±1` per variable (start at `x*ᵢ` going up, or at
//! `x*ᵢ + Δ` going down) and a random order of the variables; the `k + 1` points of the
//! trajectory change one variable by `dᵢΔ` at a time. `r` trajectories cost `r(k + 1)`
//! evaluations.
//!
//! **Effects.** The elementary effect of variable `i` in trajectory `t`, in the variable's
//! range (unit-interval) scale, is `EEᵢᵗ = (f(x + Δeᵢ) − f(x)) / Δ`; over the `r` trajectories
//! `μᵢ = mean EEᵢ`, `μ*ᵢ = mean |EEᵢ|` and `σᵢ` the sample standard deviation (divisor `r − 1`).
//! For `f = Σ aᵢxᵢ` on ranges `Rᵢ`: `EEᵢ = aᵢRᵢ` on every trajectory, so `μ*ᵢ = |aᵢ|Rᵢ` and
//! `σᵢ = 0`; `σᵢ > 0` flags non-linearity or interaction, `μ*` ranks influence.
//!
//! # Limitations
//! A screening method: `μ*` ranks variables but is not a variance share (use
//! [`sobol()`](crate::optimize::sobol()) for that). Random trajectories, not Campolongo's optimised spread (maximum-distance
//! selection among many candidates), nor the radial design (Campolongo, Saltelli & Cariboni
//! 2011). Effects are finite differences of step `Δ` (≈ half the range), not derivatives.

use crate::optimize::{check_values, evaluate_all, Bounds, OptimizeError, Rng};

/// Morris statistics, each indexed `[output][variable]`.
#[derive(Clone, Debug, PartialEq)]
pub struct MorrisResult {
    /// Mean elementary effect `μ` (signed), in output units per variable range.
    pub mu: Vec<Vec<f64>>,
    /// Mean absolute elementary effect `μ*` (Campolongo 2007).
    pub mu_star: Vec<Vec<f64>>,
    /// Sample standard deviation `σ` of the elementary effects.
    pub sigma: Vec<Vec<f64>>,
    /// Number of trajectories `r`.
    pub trajectories: usize,
}

fn check(bounds: &Bounds, trajectories: usize, levels: usize) -> Result<(), OptimizeError> {
    bounds.validate()?;
    if trajectories < 2 {
        return Err(OptimizeError::TooFew {
            what: "morris: trajectories",
            got: trajectories,
            min: 2,
        });
    }
    if levels < 2 || !levels.is_multiple_of(2) {
        return Err(OptimizeError::Levels(levels));
    }
    Ok(())
}

/// The trajectory design (module doc): `trajectories · (k + 1)` points in the bounds' units,
/// trajectory by trajectory.
///
/// # Errors
/// Bad bounds, fewer than 2 trajectories, or `levels` odd or below 2.
pub fn morris_design(
    bounds: &Bounds,
    trajectories: usize,
    levels: usize,
    seed: u64,
) -> Result<Vec<Vec<f64>>, OptimizeError> {
    check(bounds, trajectories, levels)?;
    let k = bounds.len();
    #[expect(clippy::cast_precision_loss, reason = "a level count")]
    let p = levels as f64;
    let delta = p / (2.0 * (p - 1.0));
    let mut rng = Rng::new(seed);
    let mut design = Vec::with_capacity(trajectories * (k + 1));
    for _ in 0..trajectories {
        let mut u: Vec<f64> = (0..k)
            .map(|_| {
                #[expect(clippy::cast_precision_loss, reason = "a level index")]
                let base = rng.below(levels / 2) as f64 / (p - 1.0);
                if rng.coin() {
                    base
                } else {
                    base + delta
                }
            })
            .collect();
        let mut order: Vec<usize> = (0..k).collect();
        rng.shuffle(&mut order);
        design.push(bounds.scale(&u));
        for &i in &order {
            // The upper start (x* + Δ) steps down, the lower steps up.
            u[i] = if u[i] + delta <= 1.0 + 1e-12 {
                u[i] + delta
            } else {
                u[i] - delta
            };
            design.push(bounds.scale(&u));
        }
    }
    Ok(design)
}

/// The Morris statistics from the values `values[j]` of the design points `design[j]` (as
/// [`morris_design`] made them, in that order). The changed variable and the step of each pair
/// of consecutive points are read from the design itself.
///
/// # Errors
/// Bad bounds; a design not a whole number (≥ 2) of trajectories of `k + 1` points; values not
/// one per point, of equal and non-zero length and finite; consecutive points not differing in
/// exactly one variable.
pub fn morris_from_values(
    bounds: &Bounds,
    design: &[Vec<f64>],
    values: &[Vec<f64>],
) -> Result<MorrisResult, OptimizeError> {
    bounds.validate()?;
    let k = bounds.len();
    let r = design.len() / (k + 1);
    if r < 2 || !design.len().is_multiple_of(k + 1) {
        return Err(OptimizeError::DesignLength {
            what: "morris design",
            expected: r.max(2) * (k + 1),
            got: design.len(),
        });
    }
    let n_out = check_values(values, design.len())?;
    // effects[output][variable][trajectory]
    let mut effects = vec![vec![Vec::with_capacity(r); k]; n_out];
    for t in 0..r {
        for step in 0..k {
            let j = t * (k + 1) + step;
            let (a, b) = (&design[j], &design[j + 1]);
            let changed: Vec<usize> = (0..k).filter(|&i| a.get(i) != b.get(i)).collect();
            let (&[i], true) = (changed.as_slice(), a.len() == k && b.len() == k) else {
                return Err(OptimizeError::NotATrajectory {
                    trajectory: t,
                    step,
                });
            };
            let du = (b[i] - a[i]) / bounds.range(i);
            for (o, per_var) in effects.iter_mut().enumerate() {
                per_var[i].push((values[j + 1][o] - values[j][o]) / du);
            }
        }
    }
    // A trajectory changes each variable once; a hand-made design may not.
    if let Some(i) = (0..k).find(|&i| effects.first().is_some_and(|e| e[i].len() != r)) {
        return Err(OptimizeError::NotATrajectory {
            trajectory: 0,
            step: i,
        });
    }
    Ok(statistics(&effects, r))
}

fn statistics(effects: &[Vec<Vec<f64>>], r: usize) -> MorrisResult {
    #[expect(clippy::cast_precision_loss, reason = "a trajectory count")]
    let rf = r as f64;
    let stat = |g: &dyn Fn(&[f64]) -> f64| -> Vec<Vec<f64>> {
        effects
            .iter()
            .map(|per_var| per_var.iter().map(|e| g(e)).collect())
            .collect()
    };
    let mean = |e: &[f64]| e.iter().sum::<f64>() / rf;
    MorrisResult {
        mu: stat(&mean),
        mu_star: stat(&|e| e.iter().map(|v| v.abs()).sum::<f64>() / rf),
        sigma: stat(&|e| {
            let m = mean(e);
            (e.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (rf - 1.0)).sqrt()
        }),
        trajectories: r,
    }
}

/// Morris screening of `f` (module doc): [`morris_design`], `f` at every point (in parallel
/// with the feature `parallel`), [`morris_from_values`].
///
/// # Errors
/// As [`morris_design`] and [`morris_from_values`].
pub fn morris(
    bounds: &Bounds,
    trajectories: usize,
    levels: usize,
    seed: u64,
    f: &(dyn Fn(&[f64]) -> Vec<f64> + Sync),
) -> Result<MorrisResult, OptimizeError> {
    let design = morris_design(bounds, trajectories, levels, seed)?;
    let values = evaluate_all(&design, f);
    morris_from_values(bounds, &design, &values)
}

#[cfg(test)]
mod tests {
    use super::morris_design;
    use crate::optimize::{Bounds, OptimizeError};

    /// Every design point is on the 4-level grid of its variable, and consecutive points of a
    /// trajectory differ by exactly Δ = 4/6 in one unit coordinate.
    #[test]
    fn design_on_the_grid() {
        let b = Bounds::new(&[(0.0, 3.0), (0.0, 3.0), (0.0, 3.0)]);
        let d = morris_design(&b, 5, 4, 9).unwrap();
        assert_eq!(d.len(), 20);
        for p in &d {
            // levels 0, 1, 2, 3 on [0, 3]
            assert!(p.iter().all(|v| (v - v.round()).abs() < 1e-12), "{p:?}");
        }
        for t in 0..5 {
            for s in 0..3 {
                let (a, b) = (&d[t * 4 + s], &d[t * 4 + s + 1]);
                let diffs: Vec<f64> = a.iter().zip(b).map(|(x, y)| y - x).collect();
                let moved: Vec<&f64> = diffs.iter().filter(|v| **v != 0.0).collect();
                assert_eq!(moved.len(), 1);
                assert!((moved[0].abs() - 2.0).abs() < 1e-12);
            }
        }
        assert_eq!(morris_design(&b, 5, 3, 9), Err(OptimizeError::Levels(3)));
    }
}
