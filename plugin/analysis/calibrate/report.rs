//! The calibration report (values, residuals, sensitivities, identifiability), its Markdown
//! and the fitted parameter file.

use super::{Bound, Metric, Path, Timing};
use std::fmt::Write;

pub(super) fn ser_bound<S: serde::Serializer>(b: &Bound, s: S) -> Result<S::Ok, S::Error> {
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
    /// Cost below [`COST_FLOOR`](super::COST_FLOOR): targets met to round-off.
    ExactFit,
    /// Relative cost decrease below [`COST_TOLERANCE`](super::COST_TOLERANCE).
    CostTolerance,
    /// Step below [`STEP_TOLERANCE`](super::STEP_TOLERANCE).
    StepTolerance,
    /// [`MAX_ITERATIONS`](super::MAX_ITERATIONS) reached (not converged).
    MaxIterations,
}

/// The outcome of [`calibrate`](super::calibrate).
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

/// `value` [SI `unit`] in an engineering unit for reading (bar, cm³, mm, mm², …), or `None`.
pub(super) fn readable(value: f64, unit: &str) -> Option<String> {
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
    #[expect(
        clippy::too_many_lines,
        reason = "straight-line report text, its sections in document order"
    )]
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
/// their residuals. Values are printed to round-trip exactly. Written atomically
/// ([`crate::output`]); an error names `path`.
pub fn write_parameter_file(
    path: &Path,
    report: &CalibrationReport,
    base_file: &str,
) -> Result<(), crate::output::OutputError> {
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
    crate::output::write_bytes(path, s)
}
