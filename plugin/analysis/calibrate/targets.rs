//! Calibration targets: the metrics of the linear model a fit can aim at, and the paper's figures.

use super::{CalibrationError, Scenario, Timing};

/// A figure of the linear analysis, in the unit its name states (one list with the design
/// optimiser's: [`crate::analysis::metrics`]; a calibration takes [`Metric::CALIBRATION`]).
pub use crate::analysis::metrics::Metric;

impl Metric {
    /// The calibration metric named `name` (exactly one of [`Self::name`]'s strings among
    /// [`Self::CALIBRATION`]).
    pub fn parse_calibration(name: &str) -> Result<Self, CalibrationError> {
        let n = name.trim();
        Self::CALIBRATION
            .into_iter()
            .find(|m| m.name() == n)
            .ok_or_else(|| CalibrationError::UnknownMetric {
                name: n.to_string(),
                known: Self::CALIBRATION.map(Metric::name).join(", "),
            })
    }

    /// The metric for `scenario` at its own gains (`timing` for the margins, crossover and
    /// bandwidth; the stiffnesses are static and `P_eq` is timing-free), in [`Self::unit`].
    /// Errors if the model cannot be built or the value is undefined.
    pub fn eval(self, scenario: &Scenario, timing: Timing) -> Result<f64, CalibrationError> {
        Ok(eval_metrics(scenario, &[self], timing)?[0])
    }
}

/// Every metric of `metrics` from one build of the linear model, in their units.
pub(super) fn eval_metrics(
    scenario: &Scenario,
    metrics: &[Metric],
    timing: Timing,
) -> Result<Vec<f64>, CalibrationError> {
    let l = crate::analysis::stiffness_loop(scenario)?;
    let ctx = crate::analysis::metrics::MetricContext {
        timing,
        // Neither is read by the calibration's metrics (`Metric::CALIBRATION`).
        environments_n_per_m: Vec::new(),
        tracking_frequency_hz: 0.0,
    };
    let values = crate::analysis::metrics::evaluate_on(scenario, &l, metrics, &ctx);
    for (&m, &v) in metrics.iter().zip(&values) {
        if !v.is_finite() {
            return Err(CalibrationError::MetricUndefined {
                file: scenario.file.clone(),
                metric: m.name(),
                value: v,
                at: "the scenario's parameter values".into(),
            });
        }
    }
    Ok(values)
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
        let metric = Metric::parse_calibration(name)?;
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
