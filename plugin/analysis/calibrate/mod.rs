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

use super::loops::Timing;
use super::AnalysisError;
use crate::pneumatics::params::Source;
use crate::pneumatics::params::{name_matches, Bound, Param, ParamVisitor};
use crate::scenario::Scenario;
use nalgebra::{DMatrix, DVector};
use std::path::Path;

mod fit;
mod report;
mod targets;
pub use fit::*;
pub use report::*;
pub use targets::*;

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
    /// A metric name that is not one of [`Metric::CALIBRATION`].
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metric_names_round_trip_and_unknown_is_an_error() {
        for m in Metric::CALIBRATION {
            assert_eq!(Metric::parse_calibration(m.name()), Ok(m));
        }
        assert!(matches!(
            Metric::parse_calibration("stiffness"),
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
