//! The optimisation spec (TOML): the rig, the decision variables by dotted parameter name with
//! their bounds, the objectives and constraints by metric name, the search, the sensitivity
//! study and the nonlinear verification. Every value is checked when the spec is loaded; a bad
//! one is a [`SpecError`] naming the file and the key (`variable[1].upper`,
//! `objective[0].metric`, …). Values are SI, as the parameter listing (`pneumatic-teleop
//! params`) prints them.

use super::metrics::Metric;
use super::settings::check_settings;
pub use super::settings::{Method, MetricSettings, SearchSettings, SensitivitySettings};
use crate::analysis::Timing;
use crate::pneumatics::params::{name_matches, Param, ParamVisitor};
use crate::scenario::Scenario;
use std::path::{Path, PathBuf};

/// Why a spec cannot be used. Every variant names the spec file and the key.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    /// The file cannot be read or is not TOML of the spec's shape (unknown key, wrong type).
    #[error("{file}: {message}")]
    Read {
        /// The spec file.
        file: String,
        /// The reader's message (it names the key).
        message: String,
    },
    /// A variable's name matches no model parameter of the rig.
    #[error(
        "{file}: {key}: `{name}` matches no parameter of the rig (see `pneumatic-teleop params`)"
    )]
    UnknownParameter {
        /// The spec file.
        file: String,
        /// The key, `variable[i].name`.
        key: String,
        /// The dotted name given.
        name: String,
    },
    /// A metric name that is not one of [`Metric::ALL`].
    #[error("{file}: {key}: unknown metric `{name}` (known: {known})")]
    UnknownMetric {
        /// The spec file.
        file: String,
        /// The key, `objective[i].metric` or `constraint[i].metric`.
        key: String,
        /// The name given.
        name: String,
        /// The known names, comma-separated.
        known: String,
    },
    /// Bounds that are empty, inverted, not finite or outside the parameter's own bound.
    #[error("{file}: {key}: {message}")]
    Bounds {
        /// The spec file.
        file: String,
        /// The key (`variable[i].lower`, `variable[i].upper`).
        key: String,
        /// What is wrong.
        message: String,
    },
    /// Any other value that cannot be used.
    #[error("{file}: {key}: {message}")]
    Value {
        /// The spec file.
        file: String,
        /// The key.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// The rig or a verification scenario cannot be loaded.
    #[error("{file}: {key}: {source}")]
    Scenario {
        /// The spec file.
        file: String,
        /// The key naming the file (`rig`, `verify.wall`, …).
        key: String,
        /// The loader's error.
        #[source]
        source: Box<crate::scenario::ScenarioError>,
    },
}

/// The TOML text as read (every table `deny_unknown_fields`).
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Raw {
    rig: String,
    #[serde(default)]
    timing: Option<String>,
    #[serde(default)]
    variable: Vec<RawVariable>,
    #[serde(default)]
    objective: Vec<RawObjective>,
    #[serde(default)]
    constraint: Vec<RawConstraint>,
    #[serde(default)]
    metrics: MetricSettings,
    #[serde(default)]
    search: SearchSettings,
    #[serde(default)]
    sensitivity: SensitivitySettings,
    #[serde(default)]
    verify: RawVerify,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVariable {
    name: String,
    lower: f64,
    upper: f64,
    #[serde(default)]
    scale: Option<String>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObjective {
    metric: String,
    sense: String,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConstraint {
    metric: String,
    #[serde(default)]
    min: Option<f64>,
    #[serde(default)]
    max: Option<f64>,
}

#[derive(serde::Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawVerify {
    #[serde(default)]
    count: Option<usize>,
    #[serde(default)]
    wall: Option<String>,
    #[serde(default)]
    tracking: Option<String>,
    #[serde(default)]
    impact: Option<String>,
}

/// How a variable is searched: its value, or its logarithm (for ranges over decades).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scale {
    /// The value itself.
    Linear,
    /// `log10` of the value (both bounds > 0).
    Log,
}

/// One decision variable.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Variable {
    /// Dotted parameter pattern (`*` = one segment, every match set to the one value).
    pub name: String,
    /// Lower bound, SI.
    pub lower: f64,
    /// Upper bound, SI.
    pub upper: f64,
    /// Search scale.
    pub scale: Scale,
    /// The parameter's unit (from its table).
    pub unit: String,
    /// The base rig's value, SI.
    pub base: f64,
}

impl Variable {
    /// The search coordinate of `value` (the value, or its `log10`).
    pub fn to_search(&self, value: f64) -> f64 {
        match self.scale {
            Scale::Linear => value,
            Scale::Log => value.log10(),
        }
    }

    /// The value of search coordinate `u`.
    pub fn from_search(&self, u: f64) -> f64 {
        match self.scale {
            Scale::Linear => u,
            Scale::Log => 10f64.powf(u),
        }
    }
}

/// Minimise or maximise.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sense {
    /// Smaller is better.
    Minimize,
    /// Larger is better.
    Maximize,
}

/// One objective.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Objective {
    /// The metric.
    pub metric: Metric,
    /// Its direction.
    pub sense: Sense,
}

/// One constraint, `min ≤ metric ≤ max` (either end optional, at least one given).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Constraint {
    /// The metric.
    pub metric: Metric,
    /// Lower limit, in the metric's unit.
    pub min: Option<f64>,
    /// Upper limit, in the metric's unit.
    pub max: Option<f64>,
}

/// The nonlinear verification: how many designs, and the shipped scenarios to run them on.
#[derive(Clone, Debug, Default)]
pub struct Verify {
    /// How many designs of the front to re-simulate (0: none).
    pub count: usize,
    /// Wall scenario (steady push: felt stiffness), loaded.
    pub wall: Option<(PathBuf, Scenario)>,
    /// Free tracking scenario (sine hand motion: amplitude ratio, growth).
    pub tracking: Option<(PathBuf, Scenario)>,
    /// Impact scenario (approach, impact, hold: settling, growth).
    pub impact: Option<(PathBuf, Scenario)>,
}

/// A checked spec.
#[derive(Clone, Debug)]
pub struct Spec {
    /// The spec file, as given.
    pub file: String,
    /// The rig or scenario path (resolved against the spec's folder).
    pub rig_path: PathBuf,
    /// The base scenario (the rig wrapped in a hand-held, free-slave scenario if a `.urdf`).
    pub base: Scenario,
    /// Controller timing of the linear metrics.
    pub timing: Timing,
    /// Decision variables.
    pub variables: Vec<Variable>,
    /// Objectives (at least one).
    pub objectives: Vec<Objective>,
    /// Constraints.
    pub constraints: Vec<Constraint>,
    /// Metric settings.
    pub metrics: MetricSettings,
    /// Search settings.
    pub search: SearchSettings,
    /// Sensitivity settings.
    pub sensitivity: SensitivitySettings,
    /// Verification.
    pub verify: Verify,
}

/// The first match of `pattern` among the scenario's parameters: `(value, unit, every match
/// starts equal)`.
struct FirstMatch<'a> {
    pattern: &'a str,
    found: Option<(f64, &'static str)>,
    equal: bool,
}

impl ParamVisitor for FirstMatch<'_> {
    fn visit(
        &mut self,
        name: &str,
        unit: &'static str,
        _bound: crate::pneumatics::params::Bound,
        p: &mut Param,
    ) {
        if name_matches(self.pattern, name) {
            match self.found {
                None => self.found = Some((p.value, unit)),
                Some((v, _)) => self.equal &= (v - p.value).abs() <= 1e-12 * v.abs(),
            }
        }
    }
}

impl Spec {
    /// Loads and checks the spec at `path`.
    pub fn from_file(path: &Path) -> Result<Self, SpecError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| SpecError::Read {
            file: file.clone(),
            message: e.to_string(),
        })?;
        Self::from_str(&text, &file, path.parent().unwrap_or(Path::new(".")))
    }

    /// Parses and checks spec `text` (file name `file`, relative paths against `dir`).
    pub fn from_str(text: &str, file: &str, dir: &Path) -> Result<Self, SpecError> {
        let raw: Raw = toml::from_str(text).map_err(|e| SpecError::Read {
            file: file.to_string(),
            message: e.to_string(),
        })?;
        let value = |key: &str, message: String| SpecError::Value {
            file: file.to_string(),
            key: key.to_string(),
            message,
        };
        let load = |key: &str, rel: &str| {
            let p = dir.join(rel);
            Scenario::from_rig_or_scenario_file(&p)
                .map(|s| (p, s))
                .map_err(|e| SpecError::Scenario {
                    file: file.to_string(),
                    key: key.to_string(),
                    source: Box::new(e),
                })
        };
        let (rig_path, base) = load("rig", &raw.rig)?;
        let timing = match raw.timing.as_deref() {
            None | Some("sampled") => Timing::Sampled,
            Some("continuous") => Timing::Continuous,
            Some(t) => {
                return Err(value(
                    "timing",
                    format!("`{t}`: expected \"sampled\" or \"continuous\""),
                ))
            }
        };
        let variables = raw
            .variable
            .iter()
            .enumerate()
            .map(|(i, v)| check_variable(file, i, v, &base))
            .collect::<Result<Vec<_>, _>>()?;
        if variables.is_empty() {
            return Err(value(
                "variable",
                "no [[variable]]: nothing to optimise".into(),
            ));
        }
        let objectives = raw
            .objective
            .iter()
            .enumerate()
            .map(|(i, o)| check_objective(file, i, o))
            .collect::<Result<Vec<_>, _>>()?;
        if objectives.is_empty() {
            return Err(value("objective", "no [[objective]]".into()));
        }
        let constraints = raw
            .constraint
            .iter()
            .enumerate()
            .map(|(i, c)| check_constraint(file, i, c))
            .collect::<Result<Vec<_>, _>>()?;
        check_settings(file, &raw.metrics, &raw.search, &raw.sensitivity)?;
        let count = raw.verify.count.unwrap_or(0);
        if count > 100 {
            return Err(value(
                "verify.count",
                format!("{count}: at most 100 designs"),
            ));
        }
        let opt = |key: &str, p: &Option<String>| p.as_deref().map(|r| load(key, r)).transpose();
        let verify = Verify {
            count,
            wall: opt("verify.wall", &raw.verify.wall)?,
            tracking: opt("verify.tracking", &raw.verify.tracking)?,
            impact: opt("verify.impact", &raw.verify.impact)?,
        };
        Ok(Self {
            file: file.to_string(),
            rig_path,
            base,
            timing,
            variables,
            objectives,
            constraints,
            metrics: raw.metrics,
            search: raw.search,
            sensitivity: raw.sensitivity,
            verify,
        })
    }

    /// Every metric the objectives and constraints name, each once, in their order.
    pub fn metrics_needed(&self) -> Vec<Metric> {
        let mut v: Vec<Metric> = Vec::new();
        let all = self.objectives.iter().map(|o| o.metric);
        for m in all.chain(self.constraints.iter().map(|c| c.metric)) {
            if !v.contains(&m) {
                v.push(m);
            }
        }
        v
    }
}

fn parse_metric(file: &str, key: &str, name: &str) -> Result<Metric, SpecError> {
    Metric::parse(name).ok_or_else(|| SpecError::UnknownMetric {
        file: file.to_string(),
        key: key.to_string(),
        name: name.to_string(),
        known: Metric::ALL.map(Metric::name).join(", "),
    })
}

fn check_variable(
    file: &str,
    i: usize,
    v: &RawVariable,
    base: &Scenario,
) -> Result<Variable, SpecError> {
    let key = format!("variable[{i}]");
    let bounds = |k: &str, message: String| SpecError::Bounds {
        file: file.to_string(),
        key: format!("{key}.{k}"),
        message,
    };
    let mut m = FirstMatch {
        pattern: &v.name,
        found: None,
        equal: true,
    };
    base.clone().visit_params(&mut m);
    let Some((value, unit)) = m.found else {
        return Err(SpecError::UnknownParameter {
            file: file.to_string(),
            key: format!("{key}.name"),
            name: v.name.clone(),
        });
    };
    if !m.equal {
        return Err(SpecError::Value {
            file: file.to_string(),
            key: format!("{key}.name"),
            message: format!(
                "the matches of `{}` start from different values; name them one by one",
                v.name
            ),
        });
    }
    if !v.lower.is_finite() {
        return Err(bounds("lower", format!("{} is not finite", v.lower)));
    }
    if !v.upper.is_finite() {
        return Err(bounds("upper", format!("{} is not finite", v.upper)));
    }
    if v.upper <= v.lower {
        return Err(bounds(
            "upper",
            format!(
                "{} is not above lower = {}: the interval is empty or inverted",
                v.upper, v.lower
            ),
        ));
    }
    let scale = match v.scale.as_deref() {
        None | Some("linear") => Scale::Linear,
        Some("log") => Scale::Log,
        Some(s) => {
            return Err(SpecError::Value {
                file: file.to_string(),
                key: format!("{key}.scale"),
                message: format!("`{s}`: expected \"linear\" or \"log\""),
            })
        }
    };
    if scale == Scale::Log && v.lower <= 0.0 {
        return Err(bounds(
            "lower",
            format!("{}: a log scale needs bounds > 0", v.lower),
        ));
    }
    // Both ends must be admissible values of the parameter (its table's bound and the
    // circuit's rules).
    for (k, x) in [("lower", v.lower), ("upper", v.upper)] {
        crate::analysis::calibrate::apply(base, &[(v.name.clone(), x)])
            .map_err(|e| bounds(k, format!("{x} {unit}: {e}")))?;
    }
    Ok(Variable {
        name: v.name.clone(),
        lower: v.lower,
        upper: v.upper,
        scale,
        unit: unit.to_string(),
        base: value,
    })
}

fn check_constraint(file: &str, i: usize, c: &RawConstraint) -> Result<Constraint, SpecError> {
    let key = format!("constraint[{i}]");
    let metric = parse_metric(file, &format!("{key}.metric"), &c.metric)?;
    let value = |k: &str, message: String| SpecError::Value {
        file: file.to_string(),
        key: format!("{key}.{k}"),
        message,
    };
    if c.min.is_none() && c.max.is_none() {
        return Err(value("min", "a constraint needs min, max or both".into()));
    }
    for (k, x) in [("min", c.min), ("max", c.max)] {
        if let Some(x) = x {
            if !x.is_finite() {
                return Err(value(k, format!("{x} is not finite")));
            }
        }
    }
    if let (Some(a), Some(b)) = (c.min, c.max) {
        if b < a {
            return Err(value("max", format!("{b} is below min = {a}")));
        }
    }
    Ok(Constraint {
        metric,
        min: c.min,
        max: c.max,
    })
}

fn check_objective(file: &str, i: usize, o: &RawObjective) -> Result<Objective, SpecError> {
    let key = format!("objective[{i}]");
    let metric = parse_metric(file, &format!("{key}.metric"), &o.metric)?;
    let sense = match o.sense.as_str() {
        "minimize" | "minimise" => Sense::Minimize,
        "maximize" | "maximise" => Sense::Maximize,
        s => {
            return Err(SpecError::Value {
                file: file.to_string(),
                key: format!("{key}.sense"),
                message: format!("`{s}`: expected \"minimize\" or \"maximize\""),
            })
        }
    };
    Ok(Objective { metric, sense })
}
