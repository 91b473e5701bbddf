//! Contact force between an end effector and its environment, from Rapier's contact impulses.
//!
//! # Measurement
//! For every contact pair involving one of the end effector's colliders (and a collider that is
//! not), the solver's accumulated normal impulse `Σλ·n` (Rapier: the impulse pushing collider 2
//! away from collider 1 along the manifold normal `n`) is turned into the force the end effector
//! exerts on the environment, `F = ±Σλ·n / Δt` \[N\], and projected on the slave axis.
//!
//! # Correction of the steady-load bias
//! This Rapier (TGS-soft with `n = num_solver_iterations` substeps) reports the accumulated
//! impulse of a steady load `(n + 1)/n` times too high. The reading is therefore scaled by
//! `n/(n + 1)` ([`impulse_bias_correction`]);
//! `tests/suite/rapier_coupling.rs::contact_sensor_reads_resting_weight` checks the corrected reading
//! against a resting body of known weight `m·g` for `n` = 1, 2, 4, 8.
//!
//! # Limitations
//! Normal impulses only (friction impulses on the end-effector face are not included).
//!
//! The `n/(n + 1)` correction is exact for a load that is steady from one step to the next,
//! not for transients. Rapier's accumulated impulse is the warm-start seed (the previous step's
//! last sub-step impulse, which the solver re-applies and counts again) plus this step's `n`
//! sub-step impulses, so the step's true impulse is `Σλ − seed`, which a stateless reading
//! cannot form. Measured (2026-12-25, a free 0.5 kg box, no gravity or friction, hitting a fixed
//! wall at 0.5 m/s, `dt` = 1 ms, `n` = 4, against the box's momentum change): the step the
//! contact starts (seed 0) reads 20 % low (0.195 against 0.244 N·s), the next step, whose seed
//! is the large impact impulse, reads 11× high (0.210 against 0.019 N·s), and the impact's total
//! reads 54 % high; `Σλ` minus the previous step's sum of `warmstart_impulse` matched the momentum
//! change to 1e-6 in every step, impact and steady push alike. So during impacts and fast load
//! changes this sensor's per-step force is biased, not just averaged over the step; steady
//! contact (the transparency figures) is exact.

use rapier3d::prelude::*;

/// Factor that turns Rapier's reported steady contact impulse into the physical one:
/// `n/(n + 1)` with `n` = `num_solver_iterations`.
pub fn impulse_bias_correction(params: &IntegrationParameters) -> f64 {
    let n = params.num_solver_iterations.max(1) as f64;
    n / (n + 1.0)
}

/// Reads the contact force an end effector exerts on everything it touches.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ContactSensor {
    /// Colliders of the end effector.
    pub colliders: Vec<ColliderHandle>,
}

impl ContactSensor {
    /// Net force \[N\] (world frame) the end effector exerts on the environment during the last
    /// step of length `params.dt`, bias-corrected.
    pub fn force(&self, narrow_phase: &NarrowPhase, params: &IntegrationParameters) -> Vector {
        let mut total = Vector::ZERO;
        for &c in &self.colliders {
            for pair in narrow_phase.contact_pairs_with(c) {
                let c1_ours = self.colliders.contains(&pair.collider1);
                let c2_ours = self.colliders.contains(&pair.collider2);
                if c1_ours == c2_ours {
                    continue; // internal pair (or not ours): no force on the environment
                }
                // Impulse on collider 2 is +Σλn; on collider 1 it is −Σλn.
                let imp = pair.total_impulse();
                total += if c1_ours { imp } else { -imp };
            }
        }
        let k = impulse_bias_correction(params) / params.dt as f64;
        total * k as Real
    }

    /// [`Self::force`] projected on `axis` (unit, world frame) \[N\].
    pub fn axial_force(
        &self,
        narrow_phase: &NarrowPhase,
        params: &IntegrationParameters,
        axis: Vector,
    ) -> f64 {
        self.force(narrow_phase, params).dot(axis) as f64
    }

    /// Whether any end-effector collider has an active contact with the environment.
    pub fn in_contact(&self, narrow_phase: &NarrowPhase) -> bool {
        self.colliders.iter().any(|&c| {
            narrow_phase.contact_pairs_with(c).any(|p| {
                self.colliders.contains(&p.collider1) != self.colliders.contains(&p.collider2)
                    && p.has_any_active_contact()
            })
        })
    }
}
