//! A Rapier run of a scenario compared with the Rapier-free reference ([`crate::reference`]).
//!
//! Error figure (issue 12): for each compared quantity, the largest absolute deviation between
//! the Rapier run and the reference over the whole run (start transient included), at every
//! physics step, divided by the motion amplitude, which is half the reference's peak-to-peak
//! of that quantity over the run. Not an RMS.

use super::runner::{Scenario, Simulation};
use super::ScenarioError;

/// One error figure: `max |rapier − reference|` and the reference's half peak-to-peak.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ErrorFigure {
    /// Largest absolute deviation over the run [unit of the quantity].
    pub max_abs: f64,
    /// Half the reference's peak-to-peak over the run [unit of the quantity].
    pub amplitude: f64,
    /// Index of the compared sample where the largest deviation occurs.
    pub at_sample: usize,
}

impl ErrorFigure {
    /// `max_abs / amplitude` [-].
    pub fn relative(&self) -> f64 {
        self.max_abs / self.amplitude
    }

    fn from(a: &[f64], b: &[f64]) -> Self {
        let (at_sample, max_abs) = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .enumerate()
            .fold(
                (0, 0.0),
                |(bi, bv), (i, v)| if v > bv { (i, v) } else { (bi, bv) },
            );
        let (lo, hi) = b
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
                (l.min(v), h.max(v))
            });
        Self {
            max_abs,
            amplitude: 0.5 * (hi - lo),
            at_sample,
        }
    }
}

/// The comparison of one run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReferenceComparison {
    /// Master position \[m\].
    pub master: ErrorFigure,
    /// Slave position \[m\].
    pub slave: ErrorFigure,
    /// Force on the master rod from the operator \[N\].
    pub felt: ErrorFigure,
    /// Number of compared samples.
    pub samples: usize,
}

/// Runs `scenario` in Rapier and in the reference (RK4 step `h_ref` \[s\]) side by side and
/// compares every physics step. `wall_stiffness` [N/m] is the reference's wall (if any).
pub fn compare_with_reference(
    scenario: &Scenario,
    h_ref: f64,
    wall_stiffness: f64,
) -> Result<ReferenceComparison, ScenarioError> {
    let mut sim = Simulation::new(scenario)?;
    let mut reference = sim.reference(wall_stiffness)?;
    reference.h = h_ref;
    let dt = scenario.config.physics_step;
    let n = (scenario.config.duration / dt).round() as usize;
    let mut a = [
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    ];
    let mut b = [
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    ];
    for _ in 0..n {
        let row = sim.step();
        reference.advance_to(row.t_s);
        let r = reference.sample();
        a[0].push(row.x_master_m);
        a[1].push(row.x_slave_m);
        a[2].push(row.f_hand_n);
        b[0].push(r.x_master);
        b[1].push(r.x_slave);
        b[2].push(r.f_hand);
    }
    Ok(ReferenceComparison {
        master: ErrorFigure::from(&a[0], &b[0]),
        slave: ErrorFigure::from(&a[1], &b[1]),
        felt: ErrorFigure::from(&a[2], &b[2]),
        samples: n,
    })
}
