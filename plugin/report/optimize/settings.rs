//! The spec's settings tables: `[metrics]`, `[search]`, `[sensitivity]`, with their defaults
//! and checks.

use super::spec::SpecError;

/// Settings of the metrics that need more than the design.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricSettings {
    /// Environment stiffnesses [N/m] of `felt_stiffness_error` (finite, > 0).
    #[serde(default = "default_environments")]
    pub environments_n_per_m: Vec<f64>,
    /// Frequency \[Hz\] of `tracking_error` (the paper's Fig. 9 hand motion: 0.4 Hz).
    #[serde(default = "default_tracking_hz")]
    pub tracking_frequency_hz: f64,
}

fn default_environments() -> Vec<f64> {
    vec![200.0, 1000.0, 5000.0]
}

fn default_tracking_hz() -> f64 {
    0.4
}

impl Default for MetricSettings {
    fn default() -> Self {
        Self {
            environments_n_per_m: default_environments(),
            tracking_frequency_hz: default_tracking_hz(),
        }
    }
}

/// NSGA-II settings.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SearchSettings {
    /// Population size (even, 4 ..= 10000).
    #[serde(default = "default_population")]
    pub population: usize,
    /// Generations (1 ..= 100000).
    #[serde(default = "default_generations")]
    pub generations: usize,
    /// Seed of the search (a shard's island adds its index).
    #[serde(default = "default_seed")]
    pub seed: u64,
}

fn default_population() -> usize {
    40
}

fn default_generations() -> usize {
    25
}

fn default_seed() -> u64 {
    1
}

impl Default for SearchSettings {
    fn default() -> Self {
        Self {
            population: default_population(),
            generations: default_generations(),
            seed: default_seed(),
        }
    }
}

/// Global sensitivity method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// No sensitivity study.
    None,
    /// Morris elementary effects.
    Morris,
    /// Sobol indices (Saltelli sampling).
    Sobol,
}

/// Sensitivity settings.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensitivitySettings {
    /// The method.
    #[serde(default = "default_method")]
    pub method: Method,
    /// Morris trajectories (2 ..= 10000).
    #[serde(default = "default_trajectories")]
    pub trajectories: usize,
    /// Morris grid levels (even, 2 ..= 100).
    #[serde(default = "default_levels")]
    pub levels: usize,
    /// Sobol base samples (2 ..= 100000).
    #[serde(default = "default_samples")]
    pub samples: usize,
    /// Seed of the sampling design.
    #[serde(default = "default_seed")]
    pub seed: u64,
}

fn default_method() -> Method {
    Method::Morris
}

fn default_trajectories() -> usize {
    10
}

fn default_levels() -> usize {
    4
}

fn default_samples() -> usize {
    64
}

impl Default for SensitivitySettings {
    fn default() -> Self {
        Self {
            method: default_method(),
            trajectories: default_trajectories(),
            levels: default_levels(),
            samples: default_samples(),
            seed: default_seed(),
        }
    }
}

/// Checks the settings' values (`file` names the spec in the errors).
pub(super) fn check_settings(
    file: &str,
    m: &MetricSettings,
    s: &SearchSettings,
    z: &SensitivitySettings,
) -> Result<(), SpecError> {
    let value = |key: &str, message: String| SpecError::Value {
        file: file.to_string(),
        key: key.to_string(),
        message,
    };
    if m.environments_n_per_m.is_empty() {
        return Err(value("metrics.environments_n_per_m", "empty".into()));
    }
    for (i, k) in m.environments_n_per_m.iter().enumerate() {
        if !(k.is_finite() && *k > 0.0) {
            return Err(value(
                &format!("metrics.environments_n_per_m[{i}]"),
                format!("{k}: must be finite and > 0 N/m"),
            ));
        }
    }
    let f = m.tracking_frequency_hz;
    if !(f.is_finite() && f > 0.0 && f <= 1e3) {
        return Err(value(
            "metrics.tracking_frequency_hz",
            format!("{f}: must be in (0, 1000] Hz"),
        ));
    }
    if !(4..=10_000).contains(&s.population) || !s.population.is_multiple_of(2) {
        return Err(value(
            "search.population",
            format!("{}: must be even, 4 ..= 10000", s.population),
        ));
    }
    if !(1..=100_000).contains(&s.generations) {
        return Err(value(
            "search.generations",
            format!("{}: must be in 1 ..= 100000", s.generations),
        ));
    }
    if !(2..=10_000).contains(&z.trajectories) {
        return Err(value(
            "sensitivity.trajectories",
            format!("{}: must be in 2 ..= 10000", z.trajectories),
        ));
    }
    if !(2..=100).contains(&z.levels) || !z.levels.is_multiple_of(2) {
        return Err(value(
            "sensitivity.levels",
            format!("{}: must be even, 2 ..= 100", z.levels),
        ));
    }
    if !(2..=100_000).contains(&z.samples) {
        return Err(value(
            "sensitivity.samples",
            format!("{}: must be in 2 ..= 100000", z.samples),
        ));
    }
    Ok(())
}
