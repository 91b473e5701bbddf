//! Design optimisation (issue 28, the paper's future work): Pareto fronts of transparency
//! against stability over the mechanical design and the gains, the most influential parameters
//! ranked, the best designs verified on the nonlinear Rapier rig.
//!
//! - [`spec`]: the TOML spec (rig, variables by dotted parameter name, objectives,
//!   constraints, search, sensitivity, verification), checked with typed errors naming the key;
//! - [`metrics`]: the named metrics of a design on the linear model;
//! - [`RigProblem`]: the spec as a [`crate::optimize::Problem`] for NSGA-II
//!   ([`crate::optimize::nsga2`], in parallel with a progress callback);
//! - [`verify`]: the best designs re-simulated on Rapier next to the linear predictions;
//! - [`part`]: a shard's part (`--shard K/N`: an island of the search with its own seed and
//!   every `N`-th point of the sensitivity design) and the merge of parts;
//! - [`mod@write`]: pareto.csv, pareto.png, sensitivity.csv, sensitivity.png, report.md.
//!
//! The search runs in *search coordinates*: a variable's value, or its `log10` for
//! `scale = "log"` ([`spec::Variable::to_search`]). Objectives are minimised (a maximised metric
//! is negated); a constraint's violation is its excess relative to its limit (`|limit|`, or 1
//! for a zero limit), summed; a design whose model cannot be built or whose objective is
//! undefined gets an infinite violation (and objectives [`PENALTY`]) so that every feasible
//! design dominates it.
//!
//! Layering: the report layer (it runs scenarios and draws figures); the pure algorithms are
//! [`crate::optimize`].

mod figure;
pub mod metrics;
pub mod part;
mod settings;
pub mod spec;
pub mod verify;
pub mod write;

pub use metrics::{evaluate, Metric, MetricContext};
pub use spec::{Sense, Spec, SpecError};

use crate::optimize::{Bounds, Evaluation, Problem};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The objective value of a design whose model or metric is undefined (finite, as NSGA-II
/// requires; its violation is infinite).
pub const PENALTY: f64 = 1e30;

/// Why an optimisation cannot be run or merged.
#[derive(Debug, thiserror::Error)]
pub enum OptimizeError {
    /// A bad spec.
    #[error(transparent)]
    Spec(#[from] SpecError),
    /// The search or sensitivity algorithm refused its input.
    #[error("optimize: {0}")]
    Algorithm(#[from] crate::optimize::OptimizeError),
    /// A design's values cannot be applied to a scenario.
    #[error(transparent)]
    Calibration(#[from] crate::analysis::calibrate::CalibrationError),
    /// The linear model cannot be built.
    #[error(transparent)]
    Analysis(#[from] crate::analysis::AnalysisError),
    /// A verification run failed.
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
    /// An input that cannot be used.
    #[error("{0}")]
    Input(String),
    /// Shards' parts that cannot be merged.
    #[error(transparent)]
    Shard(#[from] crate::report::shard::ShardError),
    /// An output could not be written.
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
    /// A figure could not be drawn.
    #[error(transparent)]
    Plot(#[from] crate::report::PlotError),
}

/// The spec as an optimisation problem over the search coordinates.
pub struct RigProblem<'a> {
    spec: &'a Spec,
    bounds: Bounds,
    metrics: Vec<Metric>,
    ctx: MetricContext,
    evaluations: AtomicUsize,
}

/// One design evaluated: values, every needed metric, objectives and violation.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DesignEval {
    /// Variable values, SI (the spec's order).
    pub values: Vec<f64>,
    /// [`Spec::metrics_needed`]'s values, in their units (NaN: undefined).
    pub metrics: Vec<f64>,
    /// Objectives as minimised (a maximised metric negated; [`PENALTY`] if undefined).
    pub objectives: Vec<f64>,
    /// Constraint violation (0 feasible, +∞ model or objective undefined).
    pub violation: f64,
}

impl<'a> RigProblem<'a> {
    /// The problem of `spec`.
    pub fn new(spec: &'a Spec) -> Self {
        let bounds = Bounds {
            lower: spec
                .variables
                .iter()
                .map(|v| v.to_search(v.lower))
                .collect(),
            upper: spec
                .variables
                .iter()
                .map(|v| v.to_search(v.upper))
                .collect(),
        };
        Self {
            spec,
            bounds,
            metrics: spec.metrics_needed(),
            ctx: MetricContext {
                timing: spec.timing,
                environments_n_per_m: spec.metrics.environments_n_per_m.clone(),
                tracking_frequency_hz: spec.metrics.tracking_frequency_hz,
            },
            evaluations: AtomicUsize::new(0),
        }
    }

    /// The metrics evaluated per design ([`Spec::metrics_needed`]).
    pub fn metrics(&self) -> &[Metric] {
        &self.metrics
    }

    /// How many designs have been evaluated.
    pub fn evaluations(&self) -> usize {
        self.evaluations.load(Ordering::Relaxed)
    }

    /// The variable values \[SI\] of search point `u`.
    pub fn values(&self, u: &[f64]) -> Vec<f64> {
        self.spec
            .variables
            .iter()
            .zip(u)
            .map(|(v, &x)| v.from_search(x))
            .collect()
    }

    /// The metric values of the design with variable values `values` \[SI\] (NaN where undefined
    /// or the model cannot be built).
    pub fn metric_values(&self, values: &[f64]) -> Vec<f64> {
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        let pairs: Vec<(String, f64)> = self
            .spec
            .variables
            .iter()
            .map(|v| v.name.clone())
            .zip(values.iter().copied())
            .collect();
        crate::analysis::calibrate::apply(&self.spec.base, &pairs)
            .ok()
            .and_then(|sc| evaluate(&sc, &self.metrics, &self.ctx).ok())
            .unwrap_or_else(|| vec![f64::NAN; self.metrics.len()])
    }

    /// The full evaluation of search point `u`.
    pub fn design(&self, u: &[f64]) -> DesignEval {
        let values = self.values(u);
        let metrics = self.metric_values(&values);
        let at = |m: Metric| {
            self.metrics
                .iter()
                .position(|&x| x == m)
                .map_or(f64::NAN, |i| metrics[i])
        };
        let mut violation = 0.0;
        let objectives = self
            .spec
            .objectives
            .iter()
            .map(|o| {
                let v = at(o.metric);
                if !v.is_finite() {
                    violation = f64::INFINITY;
                    return PENALTY;
                }
                match o.sense {
                    Sense::Minimize => v,
                    Sense::Maximize => -v,
                }
            })
            .collect();
        for c in &self.spec.constraints {
            let v = at(c.metric);
            let excess =
                |limit: f64, d: f64| (d.max(0.0)) / if limit == 0.0 { 1.0 } else { limit.abs() };
            if v.is_nan() {
                violation = f64::INFINITY;
                continue;
            }
            if let Some(lo) = c.min {
                violation += excess(lo, lo - v);
            }
            if let Some(hi) = c.max {
                violation += excess(hi, v - hi);
            }
        }
        DesignEval {
            values,
            metrics,
            objectives,
            violation,
        }
    }
}

impl Problem for RigProblem<'_> {
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }

    fn n_objectives(&self) -> usize {
        self.spec.objectives.len()
    }

    fn evaluate(&self, x: &[f64]) -> Evaluation {
        let d = self.design(x);
        Evaluation {
            objectives: d.objectives,
            violation: d.violation,
        }
    }
}
