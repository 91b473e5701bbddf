//! Calibration: fit model parameters (by dotted name) so that figures of the linear analysis
//! (passive and closed-loop stiffness, margins, bandwidth, bias pressure) match target values,
//! e.g. the paper's 0.29 N/mm open-loop stiffness and ≈ 80° phase margin.
//!
//! # Method
//! Parameters `θ_j` are the values of dotted patterns (`reservoir.supply.pressure`,
//! `cylinder.*.dead_volume`; a `*` pattern sets every match to one value), applied to a clone
//! of the scenario's circuit and hand with the same [`ParamSetter`](crate::pneumatics::params::ParamSetter) walk as scenario overrides.
//! The bias pressure `P_eq` needs no extra step: when the circuit gives none, [`Network::new`]
//! solves paper eq. 17 from the (new) supply and exhaust pressures every time the model is
//! built; a `P_eq` set explicitly stays fixed.
//!
//! With metrics `m_i(θ)` and targets `t_i`, the weighted residuals are
//! `r_i = (m_i(θ) − t_i)/σ_i`, with `σ_i = |t_i|` by default (relative residuals, so that
//! N/mm and degrees weigh alike) or given, and the cost is `C = ½·Σ r_i²`. The unknowns are
//! `u_j = ln θ_j`, which keeps every parameter positive and makes the problem scale-free; `u`
//! is clamped to the parameter's [`Bound`] (intervals `(lo, hi)`, `[lo, hi]` or `(0, hi]` with
//! `lo > 0` by a relative `1e-9` inside). Levenberg–Marquardt with Marquardt's diagonal scaling:
//! `(JᵀJ + λ·diag(JᵀJ))·δ = −Jᵀr`, step accepted when it lowers `C`, `λ` updated from the
//! gain ratio by Nielsen's rule (the trust-region reading is Nocedal & Wright §10.3), at most
//! `ln 10` (one decade) per step in any parameter. Stops: cost below `1e-30` (every residual below round-off),
//! relative cost decrease `< 1e-12` on an accepted step, step `‖δ‖_∞ < 1e-10`, or
//! [`MAX_ITERATIONS`] trial steps (then `converged = false`). A trial point at which the model
//! cannot be built or a metric is undefined is a rejected step, not an error.
//!
//! The Jacobian `∂m_i/∂u_j` is by central differences in `u` with step [`FD_STEP`] `h = 1e-4`
//! (one-sided where a bound is within `h`). Finite differences are adequate here because the
//! metrics are outputs of a solver (ZOH, frequency responses, bisection of the crossover to
//! `~1e-14` in `ln f`), not the linearisation itself, which has exact dual-number Jacobians.
//! Step choice (Nocedal & Wright §8.1): the truncation error of a central difference is
//! `h²/6·|∂³m/∂u³|`, i.e. `≈ 2e-9·|m|` for metrics whose log-derivatives are O(1); the
//! round-off error is `ε_m·|m|/h` with `ε_m` the metrics' relative noise, measured on the
//! shipped 5 m rig from second differences at relative parameter steps of 1e-8: `2e-15` for
//! the stiffnesses and `P_eq`, `5e-13` for the phase margin and crossover, `6e-12` for the gain
//! margin (of a value near 1 dB). With `h = 1e-4` the round-off is at most `6e-8·|m|` and
//! `2e-11·|m|` for the stiffness, so every derivative is good to `~1e-7` of the metric or
//! better, near the optimum `h ≈ (3ε_m)^{1/3}` (`3e-4` for the gain margin, `2e-5` for the
//! stiffness).
//! The Jacobian only steers the iteration; the fixed point `r = 0` does not depend
//! on its accuracy.
//!
//! At the solution the report gives the elasticities `∂ln m_i/∂ln θ_j` (the same differences
//! divided by `m_i`) and the condition number of `JᵀJ` (weighted, in `ln θ`): large means the
//! targets barely distinguish some combination of parameters.
//!
//! # Source
//! K. Levenberg, Q. Appl. Math. 2 (1944) 164–168; D. W. Marquardt, "An algorithm for
//! least-squares estimation of nonlinear parameters", J. SIAM 11 (1963) 431–441;
//! J. Nocedal & S. J. Wright, *Numerical Optimization*, 2nd ed., Springer 2006, ch. 10
//! (nonlinear least squares) and §8.1 (finite-difference step); H. B. Nielsen, "Damping
//! parameter in Marquardt's method", IMM-REP-1999-05, DTU.
//!
//! # Limitations
//! - A local method: it finds the minimum nearest the start; a different start may give a
//!   different one.
//! - Identifiability: with fewer targets than parameters (reported as under-determined) the
//!   solution is one point on a manifold of equally good fits, chosen by the damping; with a
//!   large condition number the fit is ill-determined even when square. The elasticities show
//!   which parameters each target actually constrains.
//! - The metrics are those of the linear model about the equilibrium (see [`super::loops`]);
//!   the bandwidth is interpolated on the frequency grid, so it is continuous but only
//!   piecewise smooth in the parameters. A metric that is undefined (no gain crossover, no
//!   phase crossover: infinite gain margin) at the start is an error.
//! - A positive bound is open at 0, which `ln θ` never reaches: a parameter whose best value
//!   is 0 (or ∞) drifts one decade per step until a tolerance stops it, with its elasticities
//!   going to 0; the Markdown report flags it as not determined.
//! - Every match of a `*` pattern takes one value; matches that start with different values
//!   are rejected rather than silently equalised.
//!
//! [`Network::new`]: crate::pneumatics::Network::new

use super::loops::{held_stiffness, tracking_bandwidth, Timing};
use super::AnalysisError;
use crate::pneumatics::params::Source;
use crate::pneumatics::params::{name_matches, Bound, Param, ParamVisitor};
use crate::scenario::Scenario;
use nalgebra::{DMatrix, DVector};
use std::fmt::Write as _;
use std::path::Path;

/// Most trial steps (accepted or rejected) of one fit.
pub const MAX_ITERATIONS: usize = 50;
/// Finite-difference step in `ln θ` (relative step `1e-4`); see the module docs.
pub const FD_STEP: f64 = 1e-4;
/// Stop on an accepted step that lowers the cost by less than this fraction.
pub const COST_TOLERANCE: f64 = 1e-12;
/// Stop when the step `‖δ ln θ‖_∞` is below this.
pub const STEP_TOLERANCE: f64 = 1e-10;
/// Largest step in `ln θ` per iteration (one decade).
pub const MAX_LOG_STEP: f64 = std::f64::consts::LN_10;
/// Cost `½Σr²` below which the fit is exact to round-off (residuals `< ~1e-15`).
pub const COST_FLOOR: f64 = 1e-30;
/// The parameters `pneumatic-teleop calibrate` fits by default: supply pressure \[Pa\] and the
/// dead volume of every cylinder chamber \[m³\] (names of the shipped rigs).
pub const PAPER_FIT_PARAMS: [&str; 2] = ["reservoir.supply.pressure", "cylinder.*.dead_volume"];

const FIT_SOURCE: &str = "fitted by `calibrate` (Levenberg–Marquardt)";

/// Why a calibration cannot be done.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CalibrationError {
    /// A parameter pattern matches no model parameter.
    #[error(
        "{file}: parameter `{name}` matches no model parameter (see `pneumatic-teleop params`; \
         derived values such as controller.*.p_eq or link masses can only be fitted where the \
         circuit sets them)"
    )]
    UnknownParameter {
        /// Rig or scenario file.
        file: String,
        /// The dotted pattern.
        name: String,
    },
    /// A parameter pattern cannot be fitted as given.
    #[error("{file}: parameter `{name}`: {message}")]
    BadParameter {
        /// Rig or scenario file.
        file: String,
        /// The dotted pattern.
        name: String,
        /// What is wrong.
        message: String,
    },
    /// A metric name that is not one of [`Metric::ALL`].
    #[error("unknown metric `{name}` (known: {known})")]
    UnknownMetric {
        /// The name given.
        name: String,
        /// The known names, comma-separated.
        known: String,
    },
    /// A target that cannot be used (non-finite value, bad σ, malformed text).
    #[error("target `{target}`: {message}")]
    BadTarget {
        /// The target as given (`METRIC=VALUE[@SIGMA]` or the metric name).
        target: String,
        /// What is wrong.
        message: String,
    },
    /// Nothing to fit or nothing to fit to.
    #[error("{file}: {message}")]
    Empty {
        /// Rig or scenario file.
        file: String,
        /// What is missing.
        message: String,
    },
    /// The parameter values make an invalid circuit or break a bound.
    #[error("{file}: parameters: {message}")]
    InvalidValues {
        /// Rig or scenario file.
        file: String,
        /// What is wrong (names the parameter).
        message: String,
    },
    /// The linear model cannot be built.
    #[error(transparent)]
    Analysis(#[from] AnalysisError),
    /// A metric is not defined (NaN or infinite) at the parameter values.
    #[error("{file}: metric `{metric}` is undefined ({value}) at {at}")]
    MetricUndefined {
        /// Rig or scenario file.
        file: String,
        /// Metric name.
        metric: &'static str,
        /// The value computed.
        value: f64,
        /// The parameter values, `name = value` pairs.
        at: String,
    },
    /// A finite-difference column could not be formed (the model fails on both sides).
    #[error("{file}: finite difference of `{name}` at {value} failed: {message}")]
    FiniteDifference {
        /// Rig or scenario file.
        file: String,
        /// The parameter pattern.
        name: String,
        /// Its value \[SI\].
        value: f64,
        /// Why.
        message: String,
    },
}

/// A figure of the linear analysis, in the unit its name states.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Metric {
    /// Held-slave transmission stiffness with spools centred (`K_p = 0`) [N/mm].
    PassiveStiffness,
    /// Held-slave transmission stiffness at the scenario's `K_p`, `K_s` [N/mm].
    ClosedLoopStiffness,
    /// Phase margin of `L = −(K_s/A_p)·H` \[deg\].
    PhaseMargin,
    /// Gain margin of `L` \[dB\] (undefined when the phase never crosses −180°).
    GainMargin,
    /// Gain crossover frequency of the reported phase margin \[Hz\].
    CrossoverHz,
    /// Tracking bandwidth, `|x_s/x_m|` −3 dB with the master prescribed \[Hz\].
    BandwidthHz,
    /// Bias pressure `P_eq` \[bar\] absolute (paper eq. 17 unless the circuit sets it).
    BiasPressure,
}

impl Metric {
    /// Every metric, in the order of [`Self::name`]'s list.
    pub const ALL: [Metric; 7] = [
        Metric::PassiveStiffness,
        Metric::ClosedLoopStiffness,
        Metric::PhaseMargin,
        Metric::GainMargin,
        Metric::CrossoverHz,
        Metric::BandwidthHz,
        Metric::BiasPressure,
    ];

    /// The command-line name, with the unit: `passive_stiffness_n_per_mm`,
    /// `closed_loop_stiffness_n_per_mm`, `phase_margin_deg`, `gain_margin_db`,
    /// `crossover_hz`, `bandwidth_hz`, `p_eq_bar`.
    pub fn name(self) -> &'static str {
        match self {
            Metric::PassiveStiffness => "passive_stiffness_n_per_mm",
            Metric::ClosedLoopStiffness => "closed_loop_stiffness_n_per_mm",
            Metric::PhaseMargin => "phase_margin_deg",
            Metric::GainMargin => "gain_margin_db",
            Metric::CrossoverHz => "crossover_hz",
            Metric::BandwidthHz => "bandwidth_hz",
            Metric::BiasPressure => "p_eq_bar",
        }
    }

    /// The unit of the metric's values: `N/mm`, `deg`, `dB`, `Hz` or `bar`.
    pub fn unit(self) -> &'static str {
        match self {
            Metric::PassiveStiffness | Metric::ClosedLoopStiffness => "N/mm",
            Metric::PhaseMargin => "deg",
            Metric::GainMargin => "dB",
            Metric::CrossoverHz | Metric::BandwidthHz => "Hz",
            Metric::BiasPressure => "bar",
        }
    }

    /// The metric named `name` (exactly one of [`Self::name`]'s strings).
    pub fn parse(name: &str) -> Result<Self, CalibrationError> {
        let n = name.trim();
        Self::ALL
            .into_iter()
            .find(|m| m.name() == n)
            .ok_or_else(|| CalibrationError::UnknownMetric {
                name: n.to_string(),
                known: Self::ALL.map(Metric::name).join(", "),
            })
    }

    /// The metric for `scenario` at its own gains (`timing` for the margins, crossover and
    /// bandwidth; the stiffnesses are static and `P_eq` is timing-free), in [`Self::unit`].
    /// Errors if the model cannot be built or the value is undefined.
    pub fn eval(self, scenario: &Scenario, timing: Timing) -> Result<f64, CalibrationError> {
        Ok(eval_metrics(scenario, &[self], timing)?[0])
    }
}

impl std::fmt::Display for Metric {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl serde::Serialize for Metric {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// Every metric of `metrics` from one build of the linear model, in their units.
fn eval_metrics(
    scenario: &Scenario,
    metrics: &[Metric],
    timing: Timing,
) -> Result<Vec<f64>, CalibrationError> {
    let l = super::stiffness_loop(scenario)?;
    let ctrl = &l.plant.network.controllers()[l.controller];
    let (kp, ks, p_eq) = (ctrl.kp, ctrl.ks, ctrl.p_eq);
    let needs_margins = metrics.iter().any(|m| {
        matches!(
            m,
            Metric::PhaseMargin | Metric::GainMargin | Metric::CrossoverHz
        )
    });
    let margins = needs_margins.then(|| {
        let freqs = l.default_grid(timing);
        l.analyse(kp, ks, timing, &freqs).margins
    });
    let mut out = Vec::with_capacity(metrics.len());
    for &m in metrics {
        let v = match (m, &margins) {
            (Metric::PassiveStiffness, _) => held_stiffness(&l, 0.0, ks) * 1e-3,
            (Metric::ClosedLoopStiffness, _) => held_stiffness(&l, kp, ks) * 1e-3,
            (Metric::PhaseMargin, Some(g)) => g.phase_margin_deg,
            (Metric::GainMargin, Some(g)) => g.gain_margin_db,
            (Metric::CrossoverHz, Some(g)) => g.crossover_hz,
            (Metric::BandwidthHz, _) => tracking_bandwidth(&l, kp, ks, timing),
            (Metric::BiasPressure, _) => p_eq * 1e-5,
            (_, None) => f64::NAN, // unreachable: margins computed whenever needed
        };
        if !v.is_finite() {
            return Err(CalibrationError::MetricUndefined {
                file: scenario.file.clone(),
                metric: m.name(),
                value: v,
                at: "the scenario's parameter values".into(),
            });
        }
        out.push(v);
    }
    Ok(out)
}

/// A value a metric should take.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Target {
    /// Which metric.
    pub metric: Metric,
    /// Target value, in the metric's unit ([`Metric::unit`]).
    pub value: f64,
    /// Scale of its residual, in the metric's unit; `None` = `|value|` (relative residual).
    pub sigma: Option<f64>,
}

impl Target {
    /// Parses `METRIC=VALUE[@SIGMA]`, e.g. `passive_stiffness_n_per_mm=0.29` or
    /// `phase_margin_deg=80@5`. Values in the metric's unit; must be finite, `σ > 0`.
    pub fn parse(text: &str) -> Result<Self, CalibrationError> {
        let bad = |m: &str| CalibrationError::BadTarget {
            target: text.to_string(),
            message: m.to_string(),
        };
        let (name, rest) = text
            .split_once('=')
            .ok_or_else(|| bad("expected METRIC=VALUE[@SIGMA]"))?;
        let metric = Metric::parse(name)?;
        let (v, s) = match rest.split_once('@') {
            Some((v, s)) => (v, Some(s)),
            None => (rest, None),
        };
        let value: f64 = v
            .trim()
            .parse()
            .map_err(|_| bad(&format!("value `{}` is not a number", v.trim())))?;
        let sigma = match s {
            Some(s) => Some(
                s.trim()
                    .parse::<f64>()
                    .map_err(|_| bad(&format!("sigma `{}` is not a number", s.trim())))?,
            ),
            None => None,
        };
        let t = Self {
            metric,
            value,
            sigma,
        };
        t.sigma_checked()?;
        Ok(t)
    }

    /// The residual scale actually used [metric unit]: `sigma`, or `|value|`. Errors on a
    /// non-finite value, a non-finite or non-positive σ, or a zero target without σ.
    pub fn sigma_checked(&self) -> Result<f64, CalibrationError> {
        let bad = |m: String| CalibrationError::BadTarget {
            target: match self.sigma {
                Some(sg) => format!("{}={}@{sg}", self.metric.name(), self.value),
                None => format!("{}={}", self.metric.name(), self.value),
            },
            message: m,
        };
        if !self.value.is_finite() {
            return Err(bad(format!("value {} is not finite", self.value)));
        }
        match self.sigma {
            Some(s) if s.is_finite() && s > 0.0 => Ok(s),
            Some(s) => Err(bad(format!("sigma {s} must be finite and > 0"))),
            None if self.value != 0.0 => Ok(self.value.abs()),
            None => Err(bad(
                "a zero target needs an explicit sigma (METRIC=0@SIGMA)".into(),
            )),
        }
    }
}

/// The paper's figures (docs/model.md): open-loop transmission stiffness 0.29 N/mm (§5) and a
/// phase margin of 80° at `K_p` = 2.9 V/bar, `K_s` = 2.4 N/mm, both relative residuals.
pub fn paper_targets() -> Vec<Target> {
    vec![
        Target {
            metric: Metric::PassiveStiffness,
            value: 0.29,
            sigma: None,
        },
        Target {
            metric: Metric::PhaseMargin,
            value: 80.0,
            sigma: None,
        },
    ]
}

fn ser_bound<S: serde::Serializer>(b: &Bound, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(&b.describe())
}

/// A fitted parameter.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FitParam {
    /// Dotted pattern as given (`*` = one name segment).
    pub name: String,
    /// The concrete parameters it sets (all to [`Self::value`]).
    pub matches: Vec<String>,
    /// Value before the fit [`unit`](Self::unit).
    pub initial: f64,
    /// Fitted value [`unit`](Self::unit).
    pub value: f64,
    /// SI unit of the values.
    pub unit: &'static str,
    /// The parameter's physical bound.
    #[serde(serialize_with = "ser_bound")]
    pub bound: Bound,
    /// Whether the fitted value sits on the clamp of its bound.
    pub at_bound: bool,
}

/// One target before and after the fit.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TargetResult {
    /// Which metric.
    pub metric: Metric,
    /// Unit of `target`, `sigma`, `before`, `after`.
    pub unit: &'static str,
    /// Target value.
    pub target: f64,
    /// Residual scale used.
    pub sigma: f64,
    /// Metric at the initial parameters.
    pub before: f64,
    /// Metric at the fitted parameters.
    pub after: f64,
    /// Weighted residual `(after − target)/σ` [-].
    pub residual: f64,
}

/// Elasticities `∂ln m_i/∂ln θ_j` [-] at the fitted parameters.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Sensitivities {
    /// Row labels: metric names.
    pub metrics: Vec<&'static str>,
    /// Column labels: parameter patterns.
    pub params: Vec<String>,
    /// `elasticity[i][j] = ∂ln m_i/∂ln θ_j` (relative change of metric i per relative change
    /// of parameter j).
    pub elasticity: Vec<Vec<f64>>,
}

/// Why the iteration stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// Cost below [`COST_FLOOR`]: targets met to round-off.
    ExactFit,
    /// Relative cost decrease below [`COST_TOLERANCE`].
    CostTolerance,
    /// Step below [`STEP_TOLERANCE`].
    StepTolerance,
    /// [`MAX_ITERATIONS`] reached (not converged).
    MaxIterations,
}

/// The outcome of [`calibrate`].
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CalibrationReport {
    /// Rig or scenario file the fit started from.
    pub source: String,
    /// Controller timing of the metrics.
    pub timing: Timing,
    /// Fitted parameters.
    pub params: Vec<FitParam>,
    /// Targets before and after.
    pub targets: Vec<TargetResult>,
    /// Cost `½Σr²` [-] at the initial parameters.
    pub initial_cost: f64,
    /// Cost `½Σr²` [-] at the fitted parameters.
    pub final_cost: f64,
    /// Trial steps taken (accepted and rejected).
    pub iterations: usize,
    /// Model evaluations (each builds the linear model once).
    pub evaluations: usize,
    /// Whether a convergence test stopped the iteration (not the iteration limit).
    pub converged: bool,
    /// Which test stopped it.
    pub stop: StopReason,
    /// Fewer targets than parameters: the fit is one of many.
    pub underdetermined: bool,
    /// Elasticities at the fit.
    pub sensitivities: Sensitivities,
    /// Condition number of `JᵀJ` [-] (weighted residuals, `ln θ`) at the fit; `inf` when
    /// singular (under-determined or a parameter without effect; `null` in JSON).
    pub condition_number: f64,
}

/// The concrete parameters a pattern matches.
#[derive(Default)]
struct Matches<'a> {
    pattern: &'a str,
    hits: Vec<(String, f64, &'static str, Bound)>,
}

impl ParamVisitor for Matches<'_> {
    fn visit(&mut self, name: &str, unit: &'static str, bound: Bound, param: &mut Param) {
        if name_matches(self.pattern, name) {
            self.hits.push((name.to_string(), param.value, unit, bound));
        }
    }
}

/// A clone of `base` with each `(pattern, value)` applied to the circuit and hand (SI values,
/// every match of a pattern set), checked against the parameters' bounds and the circuit's
/// consistency rules. `base.config` is left as it is. The controller's `P_eq`, when the circuit
/// does not set it, follows from the new values when the model is built.
pub fn apply(base: &Scenario, values: &[(String, f64)]) -> Result<Scenario, CalibrationError> {
    let mut sc = base.clone();
    for (name, value) in values {
        if sc.set_parameter(name, *value, Source::Derived(FIT_SOURCE)) == 0 {
            return Err(CalibrationError::UnknownParameter {
                file: base.file.clone(),
                name: name.clone(),
            });
        }
    }
    sc.check_parameters()
        .map_err(|e| CalibrationError::InvalidValues {
            file: base.file.clone(),
            message: match e {
                crate::scenario::ScenarioError::Invalid { message, .. } => message,
                other => other.to_string(),
            },
        })?;
    Ok(sc)
}

/// A resolved fit parameter: pattern, matches, start, unit, bound, `ln θ` limits.
struct Resolved {
    name: String,
    matches: Vec<String>,
    initial: f64,
    unit: &'static str,
    bound: Bound,
    lo: f64,
    hi: f64,
}

fn resolve(base: &Scenario, params: &[String]) -> Result<Vec<Resolved>, CalibrationError> {
    let file = &base.file;
    let bad = |name: &str, message: String| CalibrationError::BadParameter {
        file: file.clone(),
        name: name.to_string(),
        message,
    };
    let mut out: Vec<Resolved> = Vec::new();
    let mut scratch = base.clone();
    for name in params {
        let mut m = Matches {
            pattern: name,
            hits: Vec::new(),
        };
        scratch.visit_params(&mut m);
        let Some((_, v0, unit, bound)) = m.hits.first().cloned() else {
            return Err(CalibrationError::UnknownParameter {
                file: file.clone(),
                name: name.clone(),
            });
        };
        let mut lo = f64::NEG_INFINITY;
        let mut hi = f64::INFINITY;
        for (n, v, u, b) in &m.hits {
            if (v - v0).abs() > 1e-12 * v0.abs() {
                return Err(bad(
                    name,
                    format!(
                        "its matches start from different values ({} = {v0}, {n} = {v}); fit \
                         them separately or set them equal first",
                        m.hits[0].0
                    ),
                ));
            }
            if *u != unit {
                return Err(bad(
                    name,
                    format!("its matches have different units ({unit}, {u})"),
                ));
            }
            let interval = match *b {
                Bound::Open(a, c) => Some((a, c)),
                // Closed bounds are clamped to the same relative 1e-9 inside their ends.
                Bound::Closed(a, c) => Some((a, c)),
                Bound::PositiveAtMost(c) => Some((0.0, c)),
                Bound::Positive | Bound::NonNegative => None,
            };
            if let Some((a, c)) = interval {
                if c <= 0.0 {
                    return Err(bad(
                        name,
                        format!("bound {} admits no positive value", b.describe()),
                    ));
                }
                if a > 0.0 {
                    lo = lo.max(a.ln() + 1e-9);
                }
                if c.is_finite() {
                    hi = hi.min(c.ln() - 1e-9);
                }
            }
        }
        if !(v0.is_finite() && v0 > 0.0) {
            return Err(bad(
                name,
                format!(
                    "initial value {v0} {unit}: fitting is in ln θ, so it must start finite \
                     and > 0"
                ),
            ));
        }
        if let Some(prev) = out
            .iter()
            .find(|r| r.matches.iter().any(|x| m.hits.iter().any(|h| &h.0 == x)))
        {
            return Err(bad(
                name,
                format!("sets the same parameters as `{}`", prev.name),
            ));
        }
        out.push(Resolved {
            name: name.clone(),
            matches: m.hits.into_iter().map(|h| h.0).collect(),
            initial: v0,
            unit,
            bound,
            lo,
            hi,
        });
    }
    Ok(out)
}

/// The least-squares problem in `u = ln θ`.
struct Problem<'a> {
    base: &'a Scenario,
    params: &'a [Resolved],
    metrics: Vec<Metric>,
    targets: Vec<f64>,
    sigmas: Vec<f64>,
    timing: Timing,
    evaluations: usize,
}

impl Problem<'_> {
    fn describe(&self, u: &[f64]) -> String {
        self.params
            .iter()
            .zip(u)
            .map(|(p, x)| format!("{} = {:e} {}", p.name, x.exp(), p.unit))
            .collect::<Vec<_>>()
            .join(", ")
    }

    fn metrics_at(&mut self, u: &[f64]) -> Result<Vec<f64>, CalibrationError> {
        self.evaluations += 1;
        let values: Vec<(String, f64)> = self
            .params
            .iter()
            .zip(u)
            .map(|(p, x)| (p.name.clone(), x.exp()))
            .collect();
        let sc = apply(self.base, &values)?;
        eval_metrics(&sc, &self.metrics, self.timing).map_err(|e| match e {
            CalibrationError::MetricUndefined {
                file,
                metric,
                value,
                ..
            } => CalibrationError::MetricUndefined {
                file,
                metric,
                value,
                at: self.describe(u),
            },
            other => other,
        })
    }

    fn residuals(&self, m: &[f64]) -> DVector<f64> {
        DVector::from_iterator(
            m.len(),
            m.iter()
                .zip(&self.targets)
                .zip(&self.sigmas)
                .map(|((m, t), s)| (m - t) / s),
        )
    }

    /// `∂m_i/∂u_j` by central differences (one-sided next to a bound).
    fn jacobian(&mut self, u: &[f64], m0: &[f64]) -> Result<DMatrix<f64>, CalibrationError> {
        let n = u.len();
        let mut jac = DMatrix::zeros(m0.len(), n);
        for j in 0..n {
            let (lo, hi) = (self.params[j].lo, self.params[j].hi);
            let mut at = |d: f64| -> Option<Result<Vec<f64>, CalibrationError>> {
                let x = u[j] + d;
                if x < lo || x > hi {
                    return None;
                }
                let mut v = u.to_vec();
                v[j] = x;
                Some(self.metrics_at(&v))
            };
            let plus = at(FD_STEP);
            let minus = at(-FD_STEP);
            let col: Vec<f64> = match (plus, minus) {
                (Some(Ok(p)), Some(Ok(q))) => p
                    .iter()
                    .zip(&q)
                    .map(|(a, b)| (a - b) / (2.0 * FD_STEP))
                    .collect(),
                (Some(Ok(p)), _) => p.iter().zip(m0).map(|(a, b)| (a - b) / FD_STEP).collect(),
                (_, Some(Ok(q))) => q.iter().zip(m0).map(|(a, b)| (b - a) / FD_STEP).collect(),
                (p, q) => {
                    let message = match p.or(q) {
                        Some(Err(e)) => e.to_string(),
                        _ => "both sides lie outside the parameter's bound".into(),
                    };
                    return Err(CalibrationError::FiniteDifference {
                        file: self.base.file.clone(),
                        name: self.params[j].name.clone(),
                        value: u[j].exp(),
                        message,
                    });
                }
            };
            for (i, c) in col.into_iter().enumerate() {
                jac[(i, j)] = c;
            }
        }
        Ok(jac)
    }

    fn weighted(&self, jac: &DMatrix<f64>) -> DMatrix<f64> {
        let mut w = jac.clone();
        for (i, s) in self.sigmas.iter().enumerate() {
            w.row_mut(i).scale_mut(1.0 / s);
        }
        w
    }
}

/// Fits the parameters `params` (dotted patterns, SI) of `base` so that the metrics of
/// `targets` (evaluated with `timing`) meet their values, by Levenberg–Marquardt in `ln θ`
/// (see the module docs). Works with fewer targets than parameters (flagged
/// [`CalibrationReport::underdetermined`]). Errors name the file and the parameter or target;
/// nothing panics on bad input.
pub fn calibrate(
    base: &Scenario,
    params: &[String],
    targets: &[Target],
    timing: Timing,
) -> Result<CalibrationReport, CalibrationError> {
    let file = base.file.clone();
    if params.is_empty() {
        return Err(CalibrationError::Empty {
            file,
            message: "no parameter to fit".into(),
        });
    }
    if targets.is_empty() {
        return Err(CalibrationError::Empty {
            file,
            message: "no target to fit to".into(),
        });
    }
    let sigmas = targets
        .iter()
        .map(Target::sigma_checked)
        .collect::<Result<Vec<_>, _>>()?;
    let resolved = resolve(base, params)?;
    let mut pb = Problem {
        base,
        params: &resolved,
        metrics: targets.iter().map(|t| t.metric).collect(),
        targets: targets.iter().map(|t| t.value).collect(),
        sigmas,
        timing,
        evaluations: 0,
    };
    let n = resolved.len();
    let mut u: Vec<f64> = resolved
        .iter()
        .map(|p| p.initial.ln().clamp(p.lo, p.hi))
        .collect();
    let m_initial = pb.metrics_at(&u)?;
    let mut m = m_initial.clone();
    let mut r = pb.residuals(&m);
    let initial_cost = 0.5 * r.norm_squared();
    let mut cost = initial_cost;
    let mut jac = pb.jacobian(&u, &m)?;
    let mut jac_fresh = true;
    let mut lambda: Option<f64> = None;
    let mut nu = 2.0;
    let mut iterations = 0;
    let mut stop = StopReason::MaxIterations;
    while iterations < MAX_ITERATIONS {
        if cost < COST_FLOOR {
            stop = StopReason::ExactFit;
            break;
        }
        if !jac_fresh {
            jac = pb.jacobian(&u, &m)?;
            jac_fresh = true;
        }
        iterations += 1;
        let jw = pb.weighted(&jac);
        let a = jw.transpose() * &jw;
        let g = jw.transpose() * &r;
        let max_diag = (0..n).map(|j| a[(j, j)]).fold(0.0, f64::max);
        let floor = if max_diag > 0.0 {
            1e-12 * max_diag
        } else {
            1e-30
        };
        let lam = *lambda.get_or_insert(1e-3 * max_diag.max(floor));
        let mut sys = a.clone();
        for j in 0..n {
            sys[(j, j)] += lam * a[(j, j)].max(floor);
        }
        let Some(chol) = sys.cholesky() else {
            lambda = Some(lam * nu);
            nu *= 2.0;
            continue;
        };
        let mut delta = chol.solve(&(-&g));
        let big = delta.amax();
        if big > MAX_LOG_STEP {
            delta *= MAX_LOG_STEP / big;
        }
        let u_new: Vec<f64> = (0..n)
            .map(|j| (u[j] + delta[j]).clamp(resolved[j].lo, resolved[j].hi))
            .collect();
        let step = DVector::from_iterator(n, (0..n).map(|j| u_new[j] - u[j]));
        if step.amax() < STEP_TOLERANCE {
            stop = StopReason::StepTolerance;
            break;
        }
        let predicted = -(g.dot(&step) + 0.5 * step.dot(&(&a * &step)));
        let trial = pb.metrics_at(&u_new).ok().map(|mn| {
            let rn = pb.residuals(&mn);
            let cn = 0.5 * rn.norm_squared();
            (mn, rn, cn)
        });
        match trial {
            Some((mn, rn, cn)) if cn < cost => {
                let decrease = cost - cn;
                if predicted > 0.0 {
                    let rho = decrease / predicted;
                    let f = (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3));
                    lambda = Some(lam * f);
                }
                nu = 2.0;
                u = u_new;
                m = mn;
                r = rn;
                let old = cost;
                cost = cn;
                jac_fresh = false;
                if decrease <= COST_TOLERANCE * old {
                    stop = StopReason::CostTolerance;
                    break;
                }
            }
            _ => {
                lambda = Some(lam * nu);
                nu *= 2.0;
            }
        }
    }
    if !jac_fresh {
        jac = pb.jacobian(&u, &m)?;
    }
    let jw = pb.weighted(&jac);
    let underdetermined = targets.len() < n;
    let condition_number = if underdetermined {
        f64::INFINITY
    } else {
        let sv = jw.clone().svd(false, false).singular_values;
        let (smax, smin) = (sv.max(), sv.min());
        if smin > 0.0 {
            (smax / smin).powi(2)
        } else {
            f64::INFINITY
        }
    };
    let sensitivities = Sensitivities {
        metrics: targets.iter().map(|t| t.metric.name()).collect(),
        params: resolved.iter().map(|p| p.name.clone()).collect(),
        elasticity: (0..targets.len())
            .map(|i| (0..n).map(|j| jac[(i, j)] / m[i]).collect())
            .collect(),
    };
    let params_out = resolved
        .iter()
        .zip(&u)
        .map(|(p, x)| FitParam {
            name: p.name.clone(),
            matches: p.matches.clone(),
            initial: p.initial,
            value: x.exp(),
            unit: p.unit,
            bound: p.bound,
            at_bound: *x <= p.lo || *x >= p.hi,
        })
        .collect();
    let targets_out = targets
        .iter()
        .enumerate()
        .map(|(i, t)| TargetResult {
            metric: t.metric,
            unit: t.metric.unit(),
            target: t.value,
            sigma: pb.sigmas[i],
            before: m_initial[i],
            after: m[i],
            residual: r[i],
        })
        .collect();
    Ok(CalibrationReport {
        source: base.file.clone(),
        timing,
        params: params_out,
        targets: targets_out,
        initial_cost,
        final_cost: cost,
        iterations,
        evaluations: pb.evaluations,
        converged: stop != StopReason::MaxIterations,
        stop,
        underdetermined,
        sensitivities,
        condition_number,
    })
}

/// `value` [SI `unit`] in an engineering unit for reading (bar, cm³, mm, mm², …), or `None`.
fn readable(value: f64, unit: &str) -> Option<String> {
    let (v, u) = match unit {
        "Pa" => (value * 1e-5, "bar"),
        "m^3" => (value * 1e6, "cm³"),
        "m" => (value * 1e3, "mm"),
        "m^2" => (value * 1e6, "mm²"),
        "N/m" => (value * 1e-3, "N/mm"),
        "V/Pa" => (value * 1e5, "V/bar"),
        "s" => (value * 1e3, "ms"),
        "rad/s" => (value / (2.0 * std::f64::consts::PI), "Hz"),
        "m^3/(Pa*s)" => (value * 1e8, "l/(bar·s)"),
        _ => return None,
    };
    Some(format!("{v:.5} {u}"))
}

impl CalibrationReport {
    /// The report as Markdown: summary, then tables of parameters (initial → fitted, unit),
    /// targets (before, after, target, residual) and elasticities.
    pub fn to_markdown(&self) -> String {
        let mut s = String::new();
        let timing = match self.timing {
            Timing::Continuous => "continuous",
            Timing::Sampled => "sampled",
        };
        let _ = writeln!(
            s,
            "# Calibration of `{}` ({timing} controller)\n",
            self.source
        );
        let _ = writeln!(
            s,
            "Levenberg–Marquardt in ln θ: {} trial steps, {} model evaluations, converged: {} \
             (stop: {}). Cost ½Σr²: {:.6e} → {:.6e}.",
            self.iterations,
            self.evaluations,
            if self.converged { "yes" } else { "no" },
            match self.stop {
                StopReason::ExactFit => "targets met to round-off",
                StopReason::CostTolerance => "relative cost change < 1e-12",
                StopReason::StepTolerance => "step < 1e-10",
                StopReason::MaxIterations => "iteration limit",
            },
            self.initial_cost,
            self.final_cost
        );
        if self.underdetermined {
            let _ = writeln!(
                s,
                "\n**Under-determined**: {} target(s) for {} parameters — this is one of many \
                 equally good fits (the one the damped iteration reaches from the start).",
                self.targets.len(),
                self.params.len()
            );
        }
        let _ = writeln!(s, "\n## Parameters\n");
        let _ = writeln!(
            s,
            "| parameter | unit | initial | fitted | fitted (readable) | fitted/initial | bound |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|");
        for p in &self.params {
            let _ = writeln!(
                s,
                "| `{}` | {} | {:.6e} | {:.6e} | {} | {:.4} | {}{} |",
                p.name,
                p.unit,
                p.initial,
                p.value,
                readable(p.value, p.unit).unwrap_or_default(),
                p.value / p.initial,
                p.bound.describe(),
                if p.at_bound { " (at bound)" } else { "" }
            );
        }
        let _ = writeln!(s, "\n## Targets\n");
        let _ = writeln!(
            s,
            "| metric | unit | before | after | target | σ | residual (after − target)/σ |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|");
        for t in &self.targets {
            let _ = writeln!(
                s,
                "| `{}` | {} | {:.6} | {:.6} | {} | {} | {:.3e} |",
                t.metric.name(),
                t.unit,
                t.before,
                t.after,
                t.target,
                t.sigma,
                t.residual
            );
        }
        let _ = writeln!(s, "\n## Elasticities ∂ln m/∂ln θ at the fit\n");
        let _ = write!(s, "| metric |");
        for p in &self.sensitivities.params {
            let _ = write!(s, " `{p}` |");
        }
        let _ = write!(s, "\n|---|");
        for _ in &self.sensitivities.params {
            let _ = write!(s, "---|");
        }
        let _ = writeln!(s);
        for (m, row) in self
            .sensitivities
            .metrics
            .iter()
            .zip(&self.sensitivities.elasticity)
        {
            let _ = write!(s, "| `{m}` |");
            for e in row {
                let _ = write!(s, " {e:.6} |");
            }
            let _ = writeln!(s);
        }
        for (j, p) in self.params.iter().enumerate() {
            let most = self
                .sensitivities
                .elasticity
                .iter()
                .map(|row| row[j].abs())
                .fold(0.0, f64::max);
            if most < 1e-6 {
                let _ = writeln!(
                    s,
                    "\n**`{}` is not determined**: no target responds to it at the fit \
                     (every |elasticity| < 1e-6); its value is where the iteration left it.",
                    p.name
                );
            }
        }
        let c = self.condition_number;
        let verdict = if !c.is_finite() {
            "singular: the targets do not determine every parameter"
        } else if c > 1e8 {
            "ill-conditioned: some parameter combination is barely determined"
        } else {
            "the targets determine the parameters"
        };
        let _ = writeln!(
            s,
            "\nCondition number of JᵀJ (weighted, ln θ): {c:.4e} — {verdict}."
        );
        s
    }
}

/// Writes the fitted values as a TOML `[parameters]` table (`"name" = value`, SI), the syntax
/// of a scenario's `[parameters]`, headed by comments naming `base_file`, the targets and
/// their residuals. Values are printed to round-trip exactly.
pub fn write_parameter_file(
    path: &Path,
    report: &CalibrationReport,
    base_file: &str,
) -> std::io::Result<()> {
    let mut s = String::new();
    let line = |t: &str| format!("# {}\n", t.replace('\n', " "));
    s += &line(&format!(
        "Calibrated by `pneumatic-teleop calibrate` from {base_file} ({} controller).",
        match report.timing {
            Timing::Continuous => "continuous",
            Timing::Sampled => "sampled",
        }
    ));
    let targets: Vec<String> = report
        .targets
        .iter()
        .map(|t| {
            format!(
                "{} = {} (fitted {:.6}, residual {:.3e})",
                t.metric.name(),
                t.target,
                t.after,
                t.residual
            )
        })
        .collect();
    s += &line(&format!("Targets: {}.", targets.join("; ")));
    s += &line(&format!(
        "Converged: {} after {} steps, cost {:.3e}{}. Paste into a scenario's [parameters] \
         (merge with keys already there).",
        report.converged,
        report.iterations,
        report.final_cost,
        if report.underdetermined {
            ", under-determined"
        } else {
            ""
        }
    ));
    s += "[parameters]\n";
    for p in &report.params {
        let unit = p.unit.replace('\n', " ");
        s += &format!("{:?} = {:e}  # {unit}\n", p.name, p.value);
    }
    std::fs::write(path, s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metric_names_round_trip_and_unknown_is_an_error() {
        for m in Metric::ALL {
            assert_eq!(Metric::parse(m.name()), Ok(m));
        }
        assert!(matches!(
            Metric::parse("stiffness"),
            Err(CalibrationError::UnknownMetric { .. })
        ));
    }

    #[test]
    fn target_parse_accepts_sigma_and_rejects_bad_text() {
        let t = Target::parse("phase_margin_deg=80@5").unwrap();
        assert_eq!(t.metric, Metric::PhaseMargin);
        assert_eq!((t.value, t.sigma), (80.0, Some(5.0)));
        assert_eq!(t.sigma_checked(), Ok(5.0));
        let t = Target::parse("passive_stiffness_n_per_mm=0.29").unwrap();
        assert_eq!(t.sigma_checked(), Ok(0.29));
        for bad in [
            "phase_margin_deg",
            "phase_margin_deg=x",
            "phase_margin_deg=inf",
            "phase_margin_deg=NaN",
            "phase_margin_deg=80@0",
            "phase_margin_deg=80@-1",
            "phase_margin_deg=0",
        ] {
            assert!(
                matches!(Target::parse(bad), Err(CalibrationError::BadTarget { .. })),
                "{bad}"
            );
        }
    }

    #[test]
    fn readable_units() {
        assert_eq!(readable(7.01325e5, "Pa").unwrap(), "7.01325 bar");
        assert_eq!(readable(5e-6, "m^3").unwrap(), "5.00000 cm³");
        assert!(readable(1.0, "1").is_none());
    }
}
