//! A shard of an optimisation and the merge of shards (`optimize --shard K/N`, `merge`).
//!
//! Island model: shard `K` runs the whole NSGA-II search with its own seed
//! ([`island_seed`]: the spec's seed for `K = 0`, so one shard is the unsharded run) and keeps
//! its final population; the merge takes the union of the populations and its feasible
//! non-dominated set (Deb's constraint domination, [`crate::optimize::non_dominated`]). The
//! sensitivity design is split by index (point `j` is shard `j mod N`'s), so the merged
//! indices are exactly the unsharded run's. The nonlinear verification runs at the merge, on
//! the merged front. A single run is one shard `0/1` merged in memory: the same code.

use super::spec::{Method, Spec};
use super::verify::{verify_design, Verification};
use super::{DesignEval, OptimizeError, RigProblem};
use crate::optimize::{
    morris_design, morris_from_values, non_dominated, nsga2, sobol_design, sobol_from_values,
    Evaluation, Individual, Nsga2Config,
};
use crate::scenario::provenance::Provenance;
#[cfg(feature = "parallel")]
use rayon::prelude::*;

/// One member of a shard's final population, in search coordinates.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Member {
    /// Search coordinates.
    pub x: Vec<f64>,
    /// Objectives as minimised.
    pub objectives: Vec<f64>,
    /// Constraint violation.
    pub violation: f64,
}

/// What one shard computed (written as `optimize-shard-K-of-N.toml`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OptimizePart {
    /// This shard, `0..count`.
    pub shard: usize,
    /// Number of shards.
    pub count: usize,
    /// What the shard's job read and was asked.
    pub provenance: Provenance,
    /// The spec file as the job named it (`merge` loads it again and checks it against the
    /// provenance).
    pub spec: String,
    /// The variables' names (the job's identity besides the provenance).
    pub variables: Vec<String>,
    /// The island's seed.
    pub seed: u64,
    /// The island's final population.
    pub population: Vec<Member>,
    /// Points of the whole sensitivity design.
    pub design_points: usize,
    /// This shard's sensitivity points: `(index in the design, metric values)`.
    pub sensitivity: Vec<(usize, Vec<f64>)>,
}

/// What an optimisation job reads: the spec file, its rig and its verification scenarios,
/// each with its BLAKE3 (a part's [`Provenance`]; `merge` recomputes it from the files).
pub fn provenance(spec: &Spec, path: &std::path::Path) -> Result<Provenance, OptimizeError> {
    let mut p = Provenance::new("command=optimize");
    p.add_file(&spec.file, path)?;
    let shown = |q: &std::path::Path| q.display().to_string();
    p.add_scenario(&shown(&spec.rig_path), &spec.rig_path, &spec.base)?;
    let v = &spec.verify;
    for (q, sc) in [&v.wall, &v.tracking, &v.impact].into_iter().flatten() {
        p.add_scenario(&shown(q), q, sc)?;
    }
    Ok(p)
}

/// The seed of island `k` of a search seeded `seed` (`seed` itself for `k = 0` and a seed
/// below 2⁶³), kept to 63 bits: TOML's integers, in which the part records it, are `i64`.
pub fn island_seed(seed: u64, k: usize) -> u64 {
    seed.wrapping_add((k as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)) & (u64::MAX >> 1)
}

/// The sensitivity design of `spec` in search coordinates (empty for `method = "none"`).
pub fn sensitivity_design(
    spec: &Spec,
    problem: &RigProblem,
) -> Result<Vec<Vec<f64>>, OptimizeError> {
    use crate::optimize::Problem;
    let s = &spec.sensitivity;
    Ok(match s.method {
        Method::None => Vec::new(),
        Method::Morris => morris_design(problem.bounds(), s.trajectories, s.levels, s.seed)?,
        Method::Sobol => sobol_design(problem.bounds(), s.samples, s.seed)?,
    })
}

/// `f` over `items`, in parallel with the feature `parallel`, results in order.
fn map_all<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    #[cfg(feature = "parallel")]
    {
        items.par_iter().map(&f).collect()
    }
    #[cfg(not(feature = "parallel"))]
    {
        items.iter().map(f).collect()
    }
}

/// Runs shard `index` of `count` of `spec`: its island's search and its share of the
/// sensitivity design. `progress` gets the fraction done.
pub fn run_shard(
    spec: &Spec,
    index: usize,
    count: usize,
    provenance: Provenance,
    progress: &(dyn Fn(f64) + Sync),
) -> Result<OptimizePart, OptimizeError> {
    let problem = RigProblem::new(spec);
    let design = sensitivity_design(spec, &problem)?;
    let mine: Vec<usize> = (0..design.len()).filter(|j| j % count == index).collect();
    let gens = spec.search.generations.max(1) as f64;
    let share = if mine.is_empty() { 1.0 } else { 0.5 };
    let config = Nsga2Config {
        population: spec.search.population,
        generations: spec.search.generations,
        seed: island_seed(spec.search.seed, index),
        ..Nsga2Config::default()
    };
    let pop = nsga2(&problem, &config, &|done, _| {
        progress(share * done as f64 / gens)
    })?;
    let done = AtomicCount::default();
    let n = mine.len().max(1) as f64;
    let sensitivity = map_all(&mine, |&j| {
        let v = problem.metric_values(&problem.values(&design[j]));
        progress(share + (1.0 - share) * done.tick() / n);
        (j, v)
    });
    Ok(OptimizePart {
        shard: index,
        count,
        provenance,
        spec: spec.file.clone(),
        variables: spec.variables.iter().map(|v| v.name.clone()).collect(),
        seed: config.seed,
        population: pop
            .into_iter()
            .map(|i| Member {
                x: i.x,
                objectives: i.evaluation.objectives,
                violation: i.evaluation.violation,
            })
            .collect(),
        design_points: design.len(),
        sensitivity,
    })
}

/// A thread-safe counter for progress.
#[derive(Default)]
struct AtomicCount(std::sync::atomic::AtomicUsize);

impl AtomicCount {
    fn tick(&self) -> f64 {
        (self.0.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1) as f64
    }
}

/// The global sensitivity table: per statistic, `[output][variable]`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Sensitivity {
    /// The method.
    pub method: Method,
    /// The outputs analysed (metrics finite over the whole design).
    pub outputs: Vec<super::Metric>,
    /// Metrics left out because some design point leaves them undefined.
    pub dropped: Vec<super::Metric>,
    /// `(statistic, values[output][variable])`: Morris `mu_star`, `mu`, `sigma` (output units
    /// per variable range, in search coordinates); Sobol `total`, `first_order`. The first is
    /// the ranking one.
    pub statistics: Vec<(String, Vec<Vec<f64>>)>,
    /// Design points evaluated.
    pub points: usize,
}

/// What an optimisation gives.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The feasible non-dominated designs, sorted by the first objective.
    pub front: Vec<DesignEval>,
    /// Designs in the merged populations.
    pub population: usize,
    /// Islands (shards) merged.
    pub islands: usize,
    /// The sensitivity study.
    pub sensitivity: Option<Sensitivity>,
    /// The verified designs (indices into `front`) with their comparisons.
    pub verifications: Vec<(usize, Verification)>,
}

/// The merged outcome of `parts` (one job's, every shard once: [`crate::report::shard`]
/// checks that when they are read from files), with the verification of `spec.verify.count`
/// designs of the front when `verify` is set.
pub fn assemble(
    spec: &Spec,
    parts: &[OptimizePart],
    verify: bool,
) -> Result<Outcome, OptimizeError> {
    let problem = RigProblem::new(spec);
    let members: Vec<Individual> = parts
        .iter()
        .flat_map(|p| &p.population)
        .map(|m| Individual {
            x: m.x.clone(),
            evaluation: Evaluation {
                objectives: m.objectives.clone(),
                violation: m.violation,
            },
            rank: 0,
            crowding: 0.0,
        })
        .collect();
    let mut idx = non_dominated(&members);
    // One design per distinct point (islands and generations repeat elites).
    idx.sort_by(|&a, &b| {
        members[a]
            .x
            .partial_cmp(&members[b].x)
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    idx.dedup_by(|a, b| members[*a].x == members[*b].x);
    let mut front: Vec<DesignEval> = map_all(&idx, |&i| problem.design(&members[i].x));
    front.sort_by(|a, b| {
        a.objectives
            .partial_cmp(&b.objectives)
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let sensitivity = merge_sensitivity(spec, &problem, parts)?;
    let verifications = if verify {
        verify_front(spec, &front)?
    } else {
        Vec::new()
    };
    Ok(Outcome {
        front,
        population: members.len(),
        islands: parts.len(),
        sensitivity,
        verifications,
    })
}

/// Indices of `n` designs spread along a front of `len` (both ends included).
pub fn spread(len: usize, n: usize) -> Vec<usize> {
    match (len, n) {
        (0, _) | (_, 0) => Vec::new(),
        (_, 1) => vec![0],
        _ if n >= len => (0..len).collect(),
        _ => {
            let mut v: Vec<usize> = (0..n)
                .map(|i| ((i as f64) * (len - 1) as f64 / (n - 1) as f64).round() as usize)
                .collect();
            v.dedup();
            v
        }
    }
}

fn verify_front(
    spec: &Spec,
    front: &[DesignEval],
) -> Result<Vec<(usize, Verification)>, OptimizeError> {
    let names: Vec<String> = spec.variables.iter().map(|v| v.name.clone()).collect();
    let v = &spec.verify;
    let scenarios = [
        v.wall.as_ref().map(|s| &s.1),
        v.tracking.as_ref().map(|s| &s.1),
        v.impact.as_ref().map(|s| &s.1),
    ];
    let picks = spread(front.len(), v.count);
    map_all(&picks, |&i| {
        verify_design(&names, &front[i].values, &spec.base, spec.timing, scenarios).map(|r| (i, r))
    })
    .into_iter()
    .collect()
}

fn merge_sensitivity(
    spec: &Spec,
    problem: &RigProblem,
    parts: &[OptimizePart],
) -> Result<Option<Sensitivity>, OptimizeError> {
    use crate::optimize::Problem;
    let design = sensitivity_design(spec, problem)?;
    if design.is_empty() {
        return Ok(None);
    }
    let mut values: Vec<Option<Vec<f64>>> = vec![None; design.len()];
    for p in parts {
        for (j, v) in &p.sensitivity {
            if let Some(slot) = values.get_mut(*j) {
                *slot = Some(v.clone());
            }
        }
    }
    let values: Vec<Vec<f64>> = values
        .into_iter()
        .enumerate()
        .map(|(j, v)| {
            v.ok_or_else(|| {
                OptimizeError::Input(format!("no shard holds sensitivity design point {j}"))
            })
        })
        .collect::<Result<_, _>>()?;
    let metrics = problem.metrics();
    let keep: Vec<usize> = (0..metrics.len())
        .filter(|&o| {
            values
                .iter()
                .all(|v| v.get(o).is_some_and(|x| x.is_finite()))
        })
        .collect();
    let dropped = (0..metrics.len())
        .filter(|o| !keep.contains(o))
        .map(|o| metrics[o])
        .collect();
    let outputs: Vec<super::Metric> = keep.iter().map(|&o| metrics[o]).collect();
    let kept: Vec<Vec<f64>> = values
        .iter()
        .map(|v| keep.iter().map(|&o| v[o]).collect())
        .collect();
    let statistics = if keep.is_empty() {
        Vec::new()
    } else {
        match spec.sensitivity.method {
            Method::None => Vec::new(),
            Method::Morris => {
                let r = morris_from_values(problem.bounds(), &design, &kept)?;
                vec![
                    ("mu_star".to_string(), r.mu_star),
                    ("mu".to_string(), r.mu),
                    ("sigma".to_string(), r.sigma),
                ]
            }
            Method::Sobol => {
                let r = sobol_from_values(problem.bounds(), spec.sensitivity.samples, &kept)?;
                vec![
                    ("total".to_string(), r.total),
                    ("first_order".to_string(), r.first_order),
                ]
            }
        }
    };
    Ok(Some(Sensitivity {
        method: spec.sensitivity.method,
        outputs,
        dropped,
        statistics,
        points: design.len(),
    }))
}

impl crate::report::shard::ShardPart for OptimizePart {
    const PREFIX: &'static str = "optimize-";
    fn shard(&self) -> (usize, usize) {
        (self.shard, self.count)
    }
    fn provenance(&self) -> &Provenance {
        &self.provenance
    }
    fn check(&self) -> Result<(), (String, String)> {
        let k = self.variables.len();
        for (i, m) in self.population.iter().enumerate() {
            if m.x.len() != k {
                return Err((
                    format!("population[{i}].x"),
                    format!("{} values for {k} variables", m.x.len()),
                ));
            }
        }
        for (i, (j, _)) in self.sensitivity.iter().enumerate() {
            if *j >= self.design_points || j % self.count != self.shard {
                return Err((
                    format!("sensitivity[{i}]"),
                    format!(
                        "design point {j} is not shard {}/{}'s of {}",
                        self.shard, self.count, self.design_points
                    ),
                ));
            }
        }
        Ok(())
    }
    fn identity(&self) -> Vec<(&'static str, String)> {
        vec![
            ("spec", self.spec.clone()),
            ("variables", format!("{:?}", self.variables)),
            ("design_points", self.design_points.to_string()),
        ]
    }
}
