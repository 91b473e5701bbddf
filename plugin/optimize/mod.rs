//! Design-optimisation numerics (layer 1, no physics): a multi-objective search and global
//! sensitivity analysis over box-bounded real variables.
//!
//! - [`nsga2()`] — NSGA-II (Deb, Pratap, Agarwal & Meyarivan 2002) with Deb's constraint
//!   domination, simulated binary crossover and polynomial mutation (`variation`), the fast
//!   non-dominated sort and crowding distance (`sort`);
//! - [`hypervolume()`] — the exact dominated hypervolume (any number of objectives, by slicing;
//!   meant for 2 and 3);
//! - [`morris()`] — Morris (1991) elementary effects on a `p`-level grid, with Campolongo, Cariboni
//!   & Saltelli (2007)'s `μ*`;
//! - [`sobol()`] — Sobol' first-order and total indices from Saltelli sampling with the Saltelli
//!   et al. (2010) first-order and Jansen (1999) total estimators;
//! - [`Rng`] — the one seeded generator (xoshiro256** seeded by SplitMix64, `rng`).
//!
//! Every function is deterministic in its seed. The evaluations of one generation or one design
//! run in parallel on rayon with the feature `parallel` (sequentially without it) and give
//! bit-identical results either way: the points are drawn before any evaluation, on the calling
//! thread, evaluated independently and collected in index order; no random number is drawn
//! inside an evaluation.
//!
//! Each design function has a sharded form for a cluster: [`morris_design`] / [`sobol_design`]
//! give the points (evaluate them in any order, on any machine), and [`morris_from_values`] /
//! [`sobol_from_values`] turn the values, in design order, into the indices.
//!
//! # Limitations
//! Real, box-bounded variables only (no integer or categorical ones); objectives are minimised
//! (negate one to maximise). Constraints enter as one aggregated violation per point
//! ([`Evaluation::violation`]), not per constraint. Non-finite objectives or values are an error,
//! not an infeasible point: a caller that can produce them maps them to a violation first.

mod hypervolume;
mod morris;
mod nsga2;
mod rng;
mod sobol;
mod sort;
mod variation;

pub use hypervolume::hypervolume;
pub use morris::{morris, morris_design, morris_from_values, MorrisResult};
pub use nsga2::{nsga2, Individual, Nsga2Config};
pub use rng::Rng;
pub use sobol::{sobol, sobol_design, sobol_from_values, SobolResult};
pub use sort::{constraint_dominates, crowding_distance, fast_non_dominated_sort, non_dominated};

/// Box bounds of the decision variables: variable `i` lies in `[lower[i], upper[i]]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Bounds {
    /// Lower bound per variable (finite, below `upper`).
    pub lower: Vec<f64>,
    /// Upper bound per variable (finite, above `lower`).
    pub upper: Vec<f64>,
}

impl Bounds {
    /// Bounds from `(lower, upper)` pairs, one per variable (not checked here: see
    /// [`Bounds::validate`]).
    pub fn new(pairs: &[(f64, f64)]) -> Self {
        Self {
            lower: pairs.iter().map(|p| p.0).collect(),
            upper: pairs.iter().map(|p| p.1).collect(),
        }
    }

    /// The number of variables (the length of `lower`).
    pub fn len(&self) -> usize {
        self.lower.len()
    }

    /// Whether there are no variables.
    pub fn is_empty(&self) -> bool {
        self.lower.is_empty()
    }

    /// `upper[i] − lower[i]`.
    pub fn range(&self, i: usize) -> f64 {
        self.upper[i] - self.lower[i]
    }

    /// Checks the bounds: at least one variable, as many upper as lower values, each finite and
    /// `lower < upper`; the error names the first bad variable's index.
    pub fn validate(&self) -> Result<(), OptimizeError> {
        if self.lower.len() != self.upper.len() {
            return Err(OptimizeError::BoundsLength {
                lower: self.lower.len(),
                upper: self.upper.len(),
            });
        }
        if self.lower.is_empty() {
            return Err(OptimizeError::NoVariables);
        }
        for (index, (&lower, &upper)) in self.lower.iter().zip(&self.upper).enumerate() {
            if !lower.is_finite() || !upper.is_finite() {
                return Err(OptimizeError::NonFiniteBound {
                    index,
                    lower,
                    upper,
                });
            }
            if lower >= upper {
                return Err(OptimizeError::InvertedBound {
                    index,
                    lower,
                    upper,
                });
            }
        }
        Ok(())
    }

    /// The point at unit coordinates `u` (each in `[0, 1]`): `lower + u·(upper − lower)`.
    pub fn scale(&self, u: &[f64]) -> Vec<f64> {
        u.iter()
            .enumerate()
            .map(|(i, &ui)| self.lower[i] + ui * self.range(i))
            .collect()
    }
}

/// The outcome of one design: the objectives (minimised) and the constraint violation.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// Objective values, all minimised, finite, [`Problem::n_objectives`] of them.
    pub objectives: Vec<f64>,
    /// Aggregated constraint violation, `≥ 0`: the sum of the constraints' excesses; `0` is
    /// feasible.
    pub violation: f64,
}

impl Evaluation {
    /// A feasible evaluation with these objectives.
    pub fn feasible(objectives: Vec<f64>) -> Self {
        Self {
            objectives,
            violation: 0.0,
        }
    }

    /// Whether the violation is zero.
    pub fn is_feasible(&self) -> bool {
        self.violation <= 0.0
    }
}

/// A multi-objective problem over box-bounded variables.
pub trait Problem: Sync {
    /// The variables' bounds.
    fn bounds(&self) -> &Bounds;
    /// The number of objectives every [`Evaluation`] carries.
    fn n_objectives(&self) -> usize;
    /// Evaluates the design `x` (inside [`Problem::bounds`]). Called concurrently from several
    /// threads with the feature `parallel`: it must not depend on shared mutable state.
    fn evaluate(&self, x: &[f64]) -> Evaluation;
}

/// A bad input to the optimiser or a sensitivity analysis.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum OptimizeError {
    /// `lower` and `upper` differ in length.
    #[error("bounds: {lower} lower and {upper} upper values (one of each per variable)")]
    BoundsLength {
        /// Number of lower bounds.
        lower: usize,
        /// Number of upper bounds.
        upper: usize,
    },
    /// No decision variables.
    #[error("bounds: no variables")]
    NoVariables,
    /// A bound is NaN or infinite.
    #[error("bounds: variable {index}: bounds [{lower}, {upper}] must be finite")]
    NonFiniteBound {
        /// The variable's index.
        index: usize,
        /// Its lower bound.
        lower: f64,
        /// Its upper bound.
        upper: f64,
    },
    /// `lower ≥ upper` (empty or inverted interval).
    #[error("bounds: variable {index}: lower bound {lower} is not below upper bound {upper}")]
    InvertedBound {
        /// The variable's index.
        index: usize,
        /// Its lower bound.
        lower: f64,
        /// Its upper bound.
        upper: f64,
    },
    /// NSGA-II population zero.
    #[error("nsga2: population is 0")]
    ZeroPopulation,
    /// NSGA-II population odd or below 4 (offspring are made in pairs; a tournament needs two).
    #[error("nsga2: population {0} must be even and at least 4")]
    Population(usize),
    /// A crossover or mutation setting out of its domain.
    #[error("nsga2: {field} = {value} out of range ({expected})")]
    Setting {
        /// The [`Nsga2Config`] field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The allowed range.
        expected: &'static str,
    },
    /// The problem declares no objectives.
    #[error("problem: no objectives")]
    NoObjectives,
    /// An evaluation returned the wrong number of objectives (or a function the wrong number of
    /// outputs).
    #[error("point {point}: {got} objectives or outputs, expected {expected}")]
    ObjectiveCount {
        /// Index of the point in its generation or design.
        point: usize,
        /// The count expected (the problem's, or the first point's).
        expected: usize,
        /// The count returned.
        got: usize,
    },
    /// An objective or output is NaN or infinite.
    #[error("point {point}: objective or output {index} is {value} (must be finite)")]
    NonFiniteObjective {
        /// Index of the point in its generation or design.
        point: usize,
        /// Index of the objective or output.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A violation is negative or NaN.
    #[error("point {point}: constraint violation {value} (must be ≥ 0, +∞ allowed)")]
    Violation {
        /// Index of the point in its generation.
        point: usize,
        /// The value.
        value: f64,
    },
    /// A sample count too small for the estimator.
    #[error("{what}: {got} (at least {min})")]
    TooFew {
        /// The count: Morris `trajectories`, Sobol `samples`, or values.
        what: &'static str,
        /// Its value.
        got: usize,
        /// The minimum.
        min: usize,
    },
    /// Morris levels odd or below 2.
    #[error("morris: levels {0} must be even and at least 2")]
    Levels(usize),
    /// A design or its values of the wrong length.
    #[error("{what}: {got} points, expected {expected}")]
    DesignLength {
        /// Which list: `design`, `values` or a design point.
        what: &'static str,
        /// The length expected.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// Two consecutive points of a Morris trajectory do not differ in exactly one variable.
    #[error(
        "morris design: trajectory {trajectory}, step {step}: the points do not differ in \
         exactly one variable"
    )]
    NotATrajectory {
        /// The trajectory's index.
        trajectory: usize,
        /// The step in it (0 for its first and second points).
        step: usize,
    },
}

/// Checks one point's outputs: the count (`expected`, or the first point's) and finiteness.
pub(crate) fn check_outputs(
    point: usize,
    values: &[f64],
    expected: usize,
) -> Result<(), OptimizeError> {
    if values.len() != expected {
        return Err(OptimizeError::ObjectiveCount {
            point,
            expected,
            got: values.len(),
        });
    }
    if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(OptimizeError::NonFiniteObjective {
            point,
            index,
            value,
        });
    }
    Ok(())
}

/// Checks the values of a design: one per point, each with as many finite outputs as the first.
pub(crate) fn check_values(values: &[Vec<f64>], expected: usize) -> Result<usize, OptimizeError> {
    if values.len() != expected {
        return Err(OptimizeError::DesignLength {
            what: "values",
            expected,
            got: values.len(),
        });
    }
    let n_out = values.first().map_or(0, Vec::len);
    for (point, v) in values.iter().enumerate() {
        check_outputs(point, v, n_out)?;
    }
    Ok(n_out)
}

/// `f` at every point, in index order: on rayon with the feature `parallel`, sequentially
/// otherwise (the same values either way: each evaluation is independent).
pub(crate) fn evaluate_all<T, F>(points: &[Vec<f64>], f: F) -> Vec<T>
where
    T: Send,
    F: Fn(&[f64]) -> T + Sync,
{
    #[cfg(feature = "parallel")]
    {
        use rayon::iter::{IntoParallelRefIterator, ParallelIterator};
        points.par_iter().map(|x| f(x)).collect()
    }
    #[cfg(not(feature = "parallel"))]
    points.iter().map(|x| f(x)).collect()
}

#[cfg(test)]
mod tests {
    use super::{Bounds, OptimizeError};

    #[test]
    fn bounds_errors_name_the_variable() {
        let inverted = Bounds::new(&[(0.0, 1.0), (2.0, 2.0)]);
        assert!(matches!(
            inverted.validate(),
            Err(OptimizeError::InvertedBound { index: 1, .. })
        ));
        let nan = Bounds::new(&[(f64::NAN, 1.0)]);
        assert!(matches!(
            nan.validate(),
            Err(OptimizeError::NonFiniteBound { index: 0, .. })
        ));
        assert_eq!(Bounds::new(&[]).validate(), Err(OptimizeError::NoVariables));
        let ragged = Bounds {
            lower: vec![0.0],
            upper: vec![],
        };
        assert!(matches!(
            ragged.validate(),
            Err(OptimizeError::BoundsLength { lower: 1, upper: 0 })
        ));
    }
}
