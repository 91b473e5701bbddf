//! The band of the distributed lines a rig leaves unset, chosen for a linear analysis from the
//! loop it is analysing: the smallest band of a geometric ladder whose margins agree with the
//! band below it to a stated accuracy.
//!
//! # Rule
//! A distributed line built for `f_max` has `N ∝ f_max·L` segments and terms up to `3·ω_max`
//! (`docs/lines.md`), so the model's order, and an analysis' O(n³) cost, grow with the band. The
//! loop's margins depend on the line near the gain crossover (≈ 2 Hz) and the phase crossover
//! (≈ 15–20 Hz on the shipped rigs), not on its 30 Hz end. So for a rig whose distributed lines
//! leave `max_frequency` out ([`crate::pneumatics::circuit::band_left_out`]), the analysis
//! builds the lines at `f_k = 2 Hz·1.5^k` (capped at the simulation's 30 Hz default) and stops at
//! the first `f_k` whose phase margin is within [`PHASE_MARGIN_TOL_DEG`] and gain margin within
//! [`GAIN_MARGIN_TOL_DB`] of `f_{k−1}`'s, at the scenario's gains and timing. The line's error
//! falls with the band, so the chosen band's error is below the difference it was tested
//! against. Lines with a band set in the rig, a scenario or code are never changed.
//!
//! # Limitations
//! The test is on the margins at the operating gains: a stability map far from them, or a
//! tracking bandwidth above the phase crossover, may need more (set `max_frequency` to decide
//! it). Simulations do not use this choice: they build such lines for 0–30 Hz.

use super::loops::Timing;
use super::AnalysisError;
use crate::pneumatics::circuit::{band_left_out, LineModel};
use crate::pneumatics::params::{Param, Source};
use crate::scenario::Scenario;

/// Largest change of the phase margin \[deg\] between two bands of the ladder still taken as
/// converged.
pub const PHASE_MARGIN_TOL_DEG: f64 = 0.01;
/// Largest change of the gain margin \[dB\] between two bands still taken as converged (0.05 dB
/// is 0.6 % of the loop gain at the phase crossover).
pub const GAIN_MARGIN_TOL_DB: f64 = 0.05;
/// First band of the ladder \[Hz\].
const FIRST_BAND_HZ: f64 = 2.0;
/// Ratio between consecutive bands.
const BAND_RATIO: f64 = 1.5;
/// Highest band \[Hz\]: the simulations' default for such lines.
const LAST_BAND_HZ: f64 = 30.0;

/// What [`resolve`] chose.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct BandChoice {
    /// The chosen band `f_max` \[Hz\].
    pub band_hz: f64,
    /// The lines it was given to (those whose rig left `max_frequency` out).
    pub lines: Vec<String>,
    /// States of the channel's linear model at that band.
    pub states: usize,
    /// The band it was compared with \[Hz\] (NaN when the ladder reached its end without
    /// converging, or started there).
    pub previous_band_hz: f64,
    /// `|ΔPM|` \[deg\] against the previous band.
    pub phase_margin_change_deg: f64,
    /// `|ΔGM|` \[dB\] against the previous band.
    pub gain_margin_change_db: f64,
}

/// `scenario` with every distributed line that leaves its band out given `band_hz` (source:
/// this module), and the names of those lines.
fn with_band(scenario: &Scenario, band_hz: f64) -> (Scenario, Vec<String>) {
    let mut sc = scenario.clone();
    let mut names = Vec::new();
    for l in &mut sc.circuit.lines {
        if let LineModel::Distributed { max_frequency } = &mut l.model {
            if band_left_out(max_frequency) {
                *max_frequency = Param::new(
                    band_hz,
                    Source::Derived(
                        "chosen by the linear analysis from its margins (analysis::line_band)",
                    ),
                );
                names.push(l.name.clone());
            }
        }
    }
    (sc, names)
}

/// The scenario a linear analysis of `scenario` should use, and what was chosen: unchanged
/// (`None`) when no distributed line leaves its band out; else the band chosen by the rule of the
/// module docs.
pub fn resolve(
    scenario: &Scenario,
    timing: Timing,
) -> Result<(Scenario, Option<BandChoice>), AnalysisError> {
    let (_, names) = with_band(scenario, LAST_BAND_HZ);
    if names.is_empty() {
        return Ok((scenario.clone(), None));
    }
    let mut band = FIRST_BAND_HZ;
    let mut prev: Option<(f64, f64, f64)> = None;
    loop {
        let (sc, _) = with_band(scenario, band);
        let l = super::stiffness_loop(&sc)?;
        let ctrl = &l.plant.network.controllers()[l.controller];
        let inner = l.inner(ctrl.kp, timing);
        let ev = inner.evaluator();
        let freqs = l.default_grid(timing);
        let h = ev.freq_responses(&freqs, 0, 0);
        let m = l.margins_with(&ev, &h, ctrl.ks, &freqs);
        let (pm, gm) = (m.phase_margin_deg, m.gain_margin_db);
        let diff = |a: f64, b: f64| {
            if a == b || (a.is_nan() && b.is_nan()) {
                0.0
            } else {
                (a - b).abs()
            }
        };
        let last = band >= LAST_BAND_HZ;
        if let Some((pb, ppm, pgm)) = prev {
            let (dp, dg) = (diff(pm, ppm), diff(gm, pgm));
            if (dp <= PHASE_MARGIN_TOL_DEG && dg <= GAIN_MARGIN_TOL_DB) || last {
                return Ok((
                    sc,
                    Some(BandChoice {
                        band_hz: band,
                        lines: names,
                        states: l.plant.lti.order(),
                        previous_band_hz: pb,
                        phase_margin_change_deg: dp,
                        gain_margin_change_db: dg,
                    }),
                ));
            }
        }
        prev = Some((band, pm, gm));
        band = (band * BAND_RATIO).min(LAST_BAND_HZ);
    }
}
