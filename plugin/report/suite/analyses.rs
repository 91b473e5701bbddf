//! The suite-wide analyses: the felt-stiffness sweep and the Z-width rows.

use super::{
    felt_stiffness, held_stiffness, log_grid, max_stable_ks, scenario, series,
    stable_stiffness_ranges, stiffness_loop, Drive, Environment, FeltPoint, Load, Obstacle,
    Profile, ReportError, Scenario, Source, SuiteError, Timing, ZWidthRow,
};
use rayon::iter::IntoParallelRefIterator;
use rayon::iter::ParallelIterator;

/// Felt stiffness against a spring plate of each stiffness in `k_env` [N/m], controller on and
/// off, from `base` (a rod-force scenario against one spring plate with two force holds; the
/// steady windows are the last 0.5 s of each hold of its table profile).
pub fn felt_stiffness_sweep(base: &Scenario, k_env: &[f64]) -> Result<Vec<FeltPoint>, SuiteError> {
    let Profile::Table { points } = &base.config.operator.profile else {
        return Err(ReportError::input(
            &base.file,
            "the sweep needs a table force profile",
        ));
    };
    if base.config.operator.drive != Drive::RodForce {
        return Err(ReportError::input(
            &base.file,
            "the sweep needs drive = \"rod_force\"",
        ));
    }
    // Holds: consecutive table points with equal values; windows end at the hold's end.
    let holds: Vec<(f64, f64)> = points
        .windows(2)
        .filter(|w| w[0][1] == w[1][1] && w[1][1] != 0.0)
        .map(|w| (w[1][0] - 0.5, w[1][0]))
        .collect();
    if holds.len() < 2 {
        return Err(ReportError::input(
            &base.file,
            "the sweep needs two force holds",
        ));
    }
    let (a, b) = (holds[0], holds[holds.len() - 1]);
    let cases: Vec<(f64, bool)> = k_env
        .iter()
        .flat_map(|&k| [(k, true), (k, false)])
        .collect();
    cases
        .par_iter()
        .map(|&(k, on)| {
            let mut sc = base.clone();
            for o in &mut sc.config.slave.obstacles {
                if let Obstacle::SpringPlate(plate) = o {
                    plate.stiffness = k;
                }
            }
            let ci = 0;
            let ctrl = sc
                .circuit
                .controllers
                .get_mut(ci)
                .ok_or_else(|| ReportError::input(&base.file, "no controller"))?;
            ctrl.enabled = on;
            let (kp, ks) = (ctrl.kp.value, ctrl.ks.value);
            let r = scenario::run(&sc, |_| {})?;
            let l = stiffness_loop(&sc)?;
            let kt = held_stiffness(&l, if on { kp } else { 0.0 }, ks);
            Ok(FeltPoint {
                k_env_n_per_m: k,
                controller: on,
                felt_n_per_m: felt_stiffness(&r.trace, a, b),
                series_n_per_m: series(kt, k),
            })
        })
        .collect()
}

/// The Z-width of `base` (hand holding the master) with its lines set to each of `lengths` \[m\].
pub fn zwidth_rows(base: &Scenario, lengths: &[f64]) -> Result<Vec<ZWidthRow>, SuiteError> {
    let mut k_grid: Vec<f64> = log_grid(10.0, 1e6, 6);
    k_grid.insert(0, 0.0);
    k_grid.push(f64::INFINITY);
    lengths
        .par_iter()
        .map(|&len| {
            let mut sc = base.clone();
            sc.set_parameter(
                "line.*.length",
                len,
                Source::Derived("suite: Z-width sweep"),
            );
            sc.check_parameters()?;
            let l = stiffness_loop(&sc)?;
            let c = &sc.circuit.controllers[l.controller];
            let hand = Load::Spring {
                stiffness: sc.hand.stiffness.value,
                damping: sc.hand.damping.value,
            };
            let max_ks = k_grid
                .iter()
                .map(|&k| {
                    let env = if k == 0.0 {
                        Environment::FREE
                    } else {
                        Environment::spring(k)
                    };
                    (
                        k,
                        max_stable_ks(&l, hand, &env, c.kp.value, Timing::Sampled, 1e5),
                    )
                })
                .collect();
            let finite: Vec<f64> = log_grid(10.0, 1e7, 10);
            Ok(ZWidthRow {
                line_length_m: len,
                max_ks,
                ranges_paper_gains: stable_stiffness_ranges(
                    &l,
                    hand,
                    c.kp.value,
                    c.ks.value,
                    Timing::Sampled,
                    &finite,
                    0.0,
                    0.0,
                ),
                ranges_high_gain: stable_stiffness_ranges(
                    &l,
                    hand,
                    c.kp.value,
                    2.5 * c.ks.value,
                    Timing::Sampled,
                    &finite,
                    0.0,
                    0.0,
                ),
            })
        })
        .collect()
}
