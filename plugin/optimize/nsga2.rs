//! NSGA-II, the elitist non-dominated sorting genetic algorithm (Deb, Pratap, Agarwal &
//! Meyarivan, IEEE TEC 6(2), 2002, §III.C), with Deb's constraint handling (§VI).
//!
//! A population `P₀` of `N` points drawn uniformly in the bounds is evaluated and ranked
//! (fast non-dominated sort and crowding distance, `sort`). Each generation `t`:
//! 1. `N` parents are picked by binary tournament on the crowded comparison `≺ₙ` (lower rank
//!    wins; same rank, larger crowding distance wins; a tie goes to the first drawn);
//! 2. consecutive pairs make two children each: SBX with probability `p_c` (else copies), then
//!    polynomial mutation of each variable with probability `1/n` (`variation`);
//! 3. the `N` children `Q_t` are evaluated (in parallel with the feature `parallel`);
//! 4. `R_t = P_t ∪ Q_t` is sorted into fronts; whole fronts fill `P_{t+1}` while they fit, and
//!    the front that does not fit contributes its members of largest crowding distance.
//!
//! All random draws happen on the calling thread before the evaluations of a generation, so a
//! seed gives the same run with or without `parallel`.
//!
//! # Limitations
//! A fixed generation count (no convergence test). The final population is returned, not an
//! archive of every non-dominated point seen: a front finer than `N` points is represented by
//! `N` of them. Crowding in objective space only (no decision-space diversity).

use crate::optimize::sort::{crowding_distance, fast_non_dominated_sort};
use crate::optimize::variation::{polynomial_mutation, sbx};
use crate::optimize::{check_outputs, evaluate_all, Evaluation, OptimizeError, Problem, Rng};

/// The settings of [`nsga2()`].
#[derive(Clone, Debug, PartialEq)]
pub struct Nsga2Config {
    /// Population size `N` (even, ≥ 4).
    pub population: usize,
    /// Number of generations (0 returns the ranked initial population).
    pub generations: usize,
    /// Seed of the [`Rng`].
    pub seed: u64,
    /// SBX distribution index `η_c` (≥ 0; larger keeps children nearer their parents).
    pub crossover_eta: f64,
    /// Polynomial-mutation distribution index `η_m` (≥ 0).
    pub mutation_eta: f64,
    /// Probability that a pair of parents is crossed (in `[0, 1]`).
    pub crossover_probability: f64,
}

impl Default for Nsga2Config {
    /// Deb et al. (2002)'s settings: `N = 100`, 100 generations, `η_c = 15` (the paper: 20),
    /// `η_m = 20`, `p_c = 0.9`; seed 1.
    fn default() -> Self {
        Self {
            population: 100,
            generations: 100,
            seed: 1,
            crossover_eta: 15.0,
            mutation_eta: 20.0,
            crossover_probability: 0.9,
        }
    }
}

/// A member of the population: the design, its evaluation, its front (0 is non-dominated) and
/// its crowding distance in that front (`+∞` at the front's extremes).
#[derive(Clone, Debug, PartialEq)]
pub struct Individual {
    /// The design variables.
    pub x: Vec<f64>,
    /// Its objectives and violation.
    pub evaluation: Evaluation,
    /// Its non-domination rank in the final population (0 = first front).
    pub rank: usize,
    /// Its crowding distance in its front.
    pub crowding: f64,
}

impl Nsga2Config {
    fn validate(&self) -> Result<(), OptimizeError> {
        if self.population == 0 {
            return Err(OptimizeError::ZeroPopulation);
        }
        if self.population < 4 || !self.population.is_multiple_of(2) {
            return Err(OptimizeError::Population(self.population));
        }
        let settings = [
            ("crossover_eta", self.crossover_eta, "finite, ≥ 0"),
            ("mutation_eta", self.mutation_eta, "finite, ≥ 0"),
        ];
        for (field, value, expected) in settings {
            if !(value.is_finite() && value >= 0.0) {
                return Err(OptimizeError::Setting {
                    field,
                    value,
                    expected,
                });
            }
        }
        let pc = self.crossover_probability;
        if !(0.0..=1.0).contains(&pc) {
            return Err(OptimizeError::Setting {
                field: "crossover_probability",
                value: pc,
                expected: "[0, 1]",
            });
        }
        Ok(())
    }
}

/// Runs NSGA-II (module doc) on `problem` and returns the final population, ranked; calls
/// `progress(done, total)` after the initial population (`done = 0`) and after each
/// generation.
///
/// # Errors
/// Bad bounds, a bad [`Nsga2Config`], a problem without objectives, or an evaluation with the
/// wrong number of objectives, a non-finite objective or a negative/NaN violation.
pub fn nsga2<P: Problem>(
    problem: &P,
    config: &Nsga2Config,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<Individual>, OptimizeError> {
    let bounds = problem.bounds();
    bounds.validate()?;
    config.validate()?;
    let n_obj = problem.n_objectives();
    if n_obj == 0 {
        return Err(OptimizeError::NoObjectives);
    }
    let n = config.population;
    let mut rng = Rng::new(config.seed);
    let initial: Vec<Vec<f64>> = (0..n)
        .map(|_| {
            let u: Vec<f64> = (0..bounds.len()).map(|_| rng.uniform()).collect();
            bounds.scale(&u)
        })
        .collect();
    let mut population = rank(evaluate(problem, initial, n_obj)?, n);
    progress(0, config.generations);
    #[expect(clippy::cast_precision_loss, reason = "a variable count")]
    let pm = 1.0 / bounds.len() as f64;
    for generation in 0..config.generations {
        let mut children = Vec::with_capacity(n);
        while children.len() < n {
            let a = &population[tournament(&population, &mut rng)].x;
            let b = &population[tournament(&population, &mut rng)].x;
            let (mut c1, mut c2) = if rng.uniform() < config.crossover_probability {
                sbx(a, b, bounds, config.crossover_eta, &mut rng)
            } else {
                (a.clone(), b.clone())
            };
            polynomial_mutation(&mut c1, bounds, config.mutation_eta, pm, &mut rng);
            polynomial_mutation(&mut c2, bounds, config.mutation_eta, pm, &mut rng);
            children.push(c1);
            children.push(c2);
        }
        let mut merged = evaluate(problem, children, n_obj)?;
        merged.splice(0..0, population.into_iter().map(|p| (p.x, p.evaluation)));
        population = rank(merged, n);
        progress(generation + 1, config.generations);
    }
    Ok(population)
}

/// Evaluates `points` (index order) and checks each evaluation.
fn evaluate<P: Problem>(
    problem: &P,
    points: Vec<Vec<f64>>,
    n_obj: usize,
) -> Result<Vec<(Vec<f64>, Evaluation)>, OptimizeError> {
    let evals = evaluate_all(&points, |x| problem.evaluate(x));
    for (point, e) in evals.iter().enumerate() {
        check_outputs(point, &e.objectives, n_obj)?;
        if e.violation.is_nan() || e.violation < 0.0 {
            return Err(OptimizeError::Violation {
                point,
                value: e.violation,
            });
        }
    }
    Ok(points.into_iter().zip(evals).collect())
}

/// Environmental selection (module doc, step 4): the best `n` of `pool` by front then crowding
/// distance, each with its rank and crowding distance.
fn rank(pool: Vec<(Vec<f64>, Evaluation)>, n: usize) -> Vec<Individual> {
    let evals: Vec<&Evaluation> = pool.iter().map(|p| &p.1).collect();
    let fronts = fast_non_dominated_sort(&evals);
    let objectives: Vec<&[f64]> = pool.iter().map(|p| p.1.objectives.as_slice()).collect();
    let mut chosen: Vec<(usize, usize, f64)> = Vec::with_capacity(n);
    for (r, front) in fronts.iter().enumerate() {
        if chosen.len() >= n {
            break;
        }
        let distance = crowding_distance(&objectives, front);
        let mut members: Vec<(usize, usize, f64)> = front
            .iter()
            .zip(&distance)
            .map(|(&i, &d)| (i, r, d))
            .collect();
        if chosen.len() + members.len() > n {
            // Largest distance first; stable, so ties keep index order.
            members.sort_by(|a, b| b.2.total_cmp(&a.2));
            members.truncate(n - chosen.len());
        }
        chosen.extend(members);
    }
    let mut slots: Vec<Option<(Vec<f64>, Evaluation)>> = pool.into_iter().map(Some).collect();
    chosen
        .into_iter()
        .filter_map(|(i, r, d)| {
            slots[i].take().map(|(x, evaluation)| Individual {
                x,
                evaluation,
                rank: r,
                crowding: d,
            })
        })
        .collect()
}

/// Binary tournament on the crowded comparison: the index of the winner of two random members.
fn tournament(population: &[Individual], rng: &mut Rng) -> usize {
    let a = rng.below(population.len());
    let b = rng.below(population.len());
    let (pa, pb) = (&population[a], &population[b]);
    if pb.rank < pa.rank || (pb.rank == pa.rank && pb.crowding > pa.crowding) {
        b
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::{nsga2, Nsga2Config};
    use crate::optimize::{Bounds, Evaluation, OptimizeError, Problem};

    struct Schaffer(Bounds);
    impl Problem for Schaffer {
        fn bounds(&self) -> &Bounds {
            &self.0
        }
        fn n_objectives(&self) -> usize {
            2
        }
        fn evaluate(&self, x: &[f64]) -> Evaluation {
            Evaluation::feasible(vec![x[0] * x[0], (x[0] - 2.0).powi(2)])
        }
    }

    /// Schaffer's SCH (Deb et al. 2002, Table I): the Pareto set is x ∈ [0, 2]; a point
    /// `2 + ε` (or `−ε`) is dominated by any point in `[2 − ε, 2]` (`[0, ε]`). With 40 members
    /// spread over [0, 2] (spacing ≈ 2/39 ≈ 0.051) an extreme member can stay outside by at most
    /// about one spacing, so after 50 generations all are rank 0 and within 0.06 of [0, 2].
    #[test]
    fn schaffer_converges_to_its_pareto_set() {
        let p = Schaffer(Bounds::new(&[(-10.0, 10.0)]));
        let config = Nsga2Config {
            population: 40,
            generations: 50,
            ..Nsga2Config::default()
        };
        let pop = nsga2(&p, &config, &|_, _| {}).unwrap();
        assert_eq!(pop.len(), 40);
        for ind in &pop {
            assert!((-0.06..=2.06).contains(&ind.x[0]), "{:?}", ind.x);
            assert_eq!(ind.rank, 0);
        }
    }

    #[test]
    fn bad_populations_are_typed_errors() {
        let p = Schaffer(Bounds::new(&[(-10.0, 10.0)]));
        for (population, err) in [
            (0, OptimizeError::ZeroPopulation),
            (5, OptimizeError::Population(5)),
            (2, OptimizeError::Population(2)),
        ] {
            let config = Nsga2Config {
                population,
                ..Nsga2Config::default()
            };
            assert_eq!(nsga2(&p, &config, &|_, _| {}), Err(err));
        }
    }
}
