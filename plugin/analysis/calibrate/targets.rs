//! Calibration targets: the metrics of the linear model a fit can aim at, and the paper's figures.

use super::{held_stiffness, tracking_bandwidth, CalibrationError, Scenario, Timing};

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
pub(super) fn eval_metrics(
    scenario: &Scenario,
    metrics: &[Metric],
    timing: Timing,
) -> Result<Vec<f64>, CalibrationError> {
    let l = crate::analysis::stiffness_loop(scenario)?;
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
