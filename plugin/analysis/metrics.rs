//! The named metrics of a design, all from the linear model about docs/model.md's equilibrium
//! (`analysis`, `transparency`), at the design's own gains: one list and one evaluator for the
//! design optimiser (`report::optimize`, every metric) and the calibration
//! ([`crate::analysis::calibrate`], the smooth ones of [`Metric::CALIBRATION`]).
//!
//! | name | unit | what |
//! |---|---|---|
//! | `passive_stiffness_n_per_mm` | N/mm | held-slave transmission stiffness, spools centred (`K_p = 0`) |
//! | `closed_loop_stiffness_n_per_mm` | N/mm | the same at the design's `K_p`, `K_s` |
//! | `phase_margin_deg` | deg | phase margin of `L = −(K_s/A_p)·H` (NaN without gain crossover) |
//! | `gain_margin_db` | dB | gain margin of `L` (+∞ without phase crossover) |
//! | `crossover_hz` | Hz | gain crossover of that phase margin |
//! | `bandwidth_hz` | Hz | tracking bandwidth, `|x_s/x_m|` −3 dB, master prescribed |
//! | `p_eq_bar` | bar | bias pressure `P_eq` (paper eq. 17) |
//! | `stable` | 1 | 1 if the closed loop (hand on the master, slave free) is stable, else 0 |
//! | `z_width_n_per_mm` | N/mm | largest environment stiffness `K_e` with every `K_e' ≤ K_e` stable (grid 10 N/m … 1e7 N/m, 4 per decade; 1e4 N/mm = the whole grid and the rigid wall) |
//! | `felt_stiffness_error` | 1 | `max_e |K_felt,e − K_e|/K_e` over the spec's environments, `K_felt = K_t·K_e/(K_t + K_e)` (the transmission `K_t` in series with the environment, as `soft_plate_5m.toml` describes) |
//! | `tracking_error` | 1 | `|1 − x_s/x_m|` at the spec's tracking frequency (the error amplitude per unit master amplitude) |
//! | `air_at_rest_nl_per_min` | Nl/min | supply flow with the spools centred and every valve port at `P_eq`: `Σ_v a_s·ṁ(P_supply → P_eq)/ρ₀`, `a_s = clamp(x₀ + ε, 0, 1)` (null offset `x₀`, underlap `ε`, `pneumatics::leakage`), normal litres of ISO 8778 (`ρ₀` the gas's) |
//!
//! # Limitations
//! Linear about one operating point (mid-stroke, `P_eq`): saturation, contact loss and seal
//! friction's stick–slip are not in these figures (the nonlinear verification is, `verify`).
//! `air_at_rest` takes the ports at `P_eq`; with a null offset the port settles elsewhere, and
//! cylinder seal leaks are not counted.

use crate::analysis::loops::{held_stiffness, tracking_bandwidth, tracking_response};
use crate::analysis::{Load, StiffnessLoop, Timing};
use crate::scenario::Scenario;
use crate::transparency::steady::series;
use crate::transparency::zwidth::stable_stiffness_ranges;

/// A metric of a design.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Metric {
    /// Held-slave stiffness with the spools centred [N/mm].
    PassiveStiffness,
    /// Held-slave stiffness at the design's gains [N/mm].
    ClosedLoopStiffness,
    /// Phase margin \[deg\].
    PhaseMargin,
    /// Gain margin \[dB\].
    GainMargin,
    /// Gain crossover \[Hz\].
    CrossoverHz,
    /// Tracking bandwidth \[Hz\].
    BandwidthHz,
    /// Bias pressure \[bar\].
    BiasPressure,
    /// Closed-loop stability, 1 or 0.
    Stable,
    /// Z-width: largest stable environment stiffness [N/mm].
    ZWidth,
    /// Felt-stiffness error over the environments [-].
    FeltStiffnessError,
    /// Tracking error amplitude ratio [-].
    TrackingError,
    /// Supply flow at rest [Nl/min].
    AirAtRest,
}

impl Metric {
    /// The metrics a calibration can fit (smooth in the parameters and needing no
    /// [`MetricContext`] beyond the timing), in the calibration's order.
    /// They are the first seven of [`Self::ALL`].
    pub const CALIBRATION: [Metric; 7] = {
        let a = Self::ALL;
        [a[0], a[1], a[2], a[3], a[4], a[5], a[6]]
    };

    /// Every metric.
    pub const ALL: [Metric; 12] = [
        Metric::PassiveStiffness,
        Metric::ClosedLoopStiffness,
        Metric::PhaseMargin,
        Metric::GainMargin,
        Metric::CrossoverHz,
        Metric::BandwidthHz,
        Metric::BiasPressure,
        Metric::Stable,
        Metric::ZWidth,
        Metric::FeltStiffnessError,
        Metric::TrackingError,
        Metric::AirAtRest,
    ];

    /// The spec's name, with the unit.
    pub fn name(self) -> &'static str {
        match self {
            Metric::PassiveStiffness => "passive_stiffness_n_per_mm",
            Metric::ClosedLoopStiffness => "closed_loop_stiffness_n_per_mm",
            Metric::PhaseMargin => "phase_margin_deg",
            Metric::GainMargin => "gain_margin_db",
            Metric::CrossoverHz => "crossover_hz",
            Metric::BandwidthHz => "bandwidth_hz",
            Metric::BiasPressure => "p_eq_bar",
            Metric::Stable => "stable",
            Metric::ZWidth => "z_width_n_per_mm",
            Metric::FeltStiffnessError => "felt_stiffness_error",
            Metric::TrackingError => "tracking_error",
            Metric::AirAtRest => "air_at_rest_nl_per_min",
        }
    }

    /// The unit of the metric's values: `N/mm`, `deg`, `dB`, `Hz`, `bar`, `Nl/min` or `1`
    /// (a flag or a ratio).
    pub fn unit(self) -> &'static str {
        match self {
            Metric::PassiveStiffness | Metric::ClosedLoopStiffness | Metric::ZWidth => "N/mm",
            Metric::PhaseMargin => "deg",
            Metric::GainMargin => "dB",
            Metric::CrossoverHz | Metric::BandwidthHz => "Hz",
            Metric::BiasPressure => "bar",
            Metric::AirAtRest => "Nl/min",
            Metric::Stable | Metric::FeltStiffnessError | Metric::TrackingError => "1",
        }
    }

    /// The metric named `name` (one of [`Self::name`]'s strings, surrounding blanks ignored).
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name.trim())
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

impl<'de> serde::Deserialize<'de> for Metric {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        Self::parse(&s).ok_or_else(|| serde::de::Error::custom(format!("unknown metric `{s}`")))
    }
}

/// The Z-width grid [N/m]: 10 N/m to 1e7 N/m, 4 points per decade.
fn zwidth_grid() -> Vec<f64> {
    crate::analysis::lti::log_grid(10.0, 1e7, 4)
}

/// The largest value `z_width_n_per_mm` takes: the whole grid stable and the rigid wall too.
pub const ZWIDTH_CAP_N_PER_MM: f64 = 1e4;

/// Settings the metrics need besides the design.
#[derive(Clone, Debug, PartialEq)]
pub struct MetricContext {
    /// Controller timing.
    pub timing: Timing,
    /// Environments of `felt_stiffness_error` [N/m].
    pub environments_n_per_m: Vec<f64>,
    /// Frequency of `tracking_error` \[Hz\].
    pub tracking_frequency_hz: f64,
}

/// The values of `metrics` for scenario `sc` (a design applied) on its stiffness loop `l`
/// (built from `sc` by the caller: [`crate::analysis::stiffness_loop`], after the optimiser's
/// line-band choice), in their units; a metric the model leaves undefined is NaN (a margin
/// without crossover) or +∞ (gain margin without phase crossover). The margins and the held
/// stiffness are computed once however many metrics need them.
pub fn evaluate_on(
    sc: &Scenario,
    l: &StiffnessLoop,
    metrics: &[Metric],
    ctx: &MetricContext,
) -> Vec<f64> {
    let ctrl = &l.plant.network.controllers()[l.controller];
    let (kp, ks, p_eq) = (ctrl.kp, ctrl.ks, ctrl.p_eq);
    let needs = |ms: &[Metric]| metrics.iter().any(|m| ms.contains(m));
    let analysis = needs(&[
        Metric::PhaseMargin,
        Metric::GainMargin,
        Metric::CrossoverHz,
        Metric::Stable,
    ])
    .then(|| {
        let freqs = l.default_grid(ctx.timing);
        l.analyse(kp, ks, ctx.timing, &freqs)
    });
    let held = needs(&[Metric::ClosedLoopStiffness, Metric::FeltStiffnessError])
        .then(|| held_stiffness(l, kp, ks));
    let mut out = Vec::with_capacity(metrics.len());
    for &m in metrics {
        let a = analysis.as_ref();
        let v = match m {
            Metric::PassiveStiffness => held_stiffness(l, 0.0, ks) * 1e-3,
            Metric::ClosedLoopStiffness => held.unwrap_or(f64::NAN) * 1e-3,
            Metric::PhaseMargin => a.map_or(f64::NAN, |a| a.margins.phase_margin_deg),
            Metric::GainMargin => a.map_or(f64::NAN, |a| a.margins.gain_margin_db),
            Metric::CrossoverHz => a.map_or(f64::NAN, |a| a.margins.crossover_hz),
            Metric::Stable => a.map_or(f64::NAN, |a| f64::from(u8::from(a.closed_loop_stable))),
            Metric::BandwidthHz => tracking_bandwidth(l, kp, ks, ctx.timing),
            Metric::BiasPressure => p_eq * 1e-5,
            Metric::ZWidth => z_width(sc, l, kp, ks, ctx.timing),
            Metric::FeltStiffnessError => {
                felt_error(held.unwrap_or(f64::NAN), &ctx.environments_n_per_m)
            }
            Metric::TrackingError => {
                let g = tracking_response(l, kp, ks, ctx.timing, ctx.tracking_frequency_hz);
                (nalgebra::Complex::new(1.0, 0.0) - g).norm()
            }
            Metric::AirAtRest => air_at_rest(sc, p_eq),
        };
        out.push(v);
    }
    out
}

/// `max_e |series(K_t, K_e) − K_e|/K_e` over `envs` [N/m] (`K_t` [N/m]).
pub fn felt_error(k_t: f64, envs: &[f64]) -> f64 {
    envs.iter()
        .map(|&k| (series(k_t, k) - k).abs() / k)
        .fold(f64::NAN, f64::max)
}

/// See the module table: `z_width_n_per_mm`.
fn z_width(sc: &Scenario, l: &StiffnessLoop, kp: f64, ks: f64, timing: Timing) -> f64 {
    let hand = Load::Spring {
        stiffness: sc.hand.stiffness.value,
        damping: sc.hand.damping.value,
    };
    let grid = zwidth_grid();
    let r = stable_stiffness_ranges(l, hand, kp, ks, timing, &grid, 0.0, 0.0);
    match r.stable.first() {
        Some(&(lo, hi)) if r.free && lo == grid[0] => {
            if hi == grid[grid.len() - 1] && r.rigid {
                ZWIDTH_CAP_N_PER_MM
            } else {
                hi * 1e-3
            }
        }
        _ => 0.0,
    }
}

/// See the module table: `air_at_rest_nl_per_min`.
fn air_at_rest(sc: &Scenario, p_eq: f64) -> f64 {
    let c = &sc.circuit;
    let gas = &c.gas;
    let mut mdot = 0.0;
    for v in &c.valves {
        let Some(supply) = c.reservoirs.iter().find(|r| r.name == v.supply) else {
            continue;
        };
        let a_s =
            (v.imperfections.null_offset.value + v.imperfections.underlap.value).clamp(0.0, 1.0);
        let law = v.flow.flow_law();
        mdot += a_s
            * law.mass_flow(
                supply.pressure.value,
                p_eq,
                gas.rho0.value,
                gas.t0.value,
                gas.temperature.value,
            );
    }
    mdot / gas.rho0.value * 6e4
}
