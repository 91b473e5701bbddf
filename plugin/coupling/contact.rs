//! Contact force between an end effector and its environment, from Rapier's contact impulses.
//!
//! # Measurement
//! For every contact pair involving one of the end effector's colliders (and a collider that is
//! not), the solver's accumulated normal impulse `Σλ·n` (Rapier: the impulse pushing collider 2
//! away from collider 1 along the manifold normal `n`) is turned into the force the end effector
//! exerts on the environment, `F = ±Σλ·n / Δt` \[N\], and projected on the slave axis.
//!
//! # The step's impulse: the warm-start seed subtracted
//! This Rapier (TGS-soft with `n = num_solver_iterations` sub-steps) reports per contact point
//! the accumulated impulse `Σλ = seed + λ_1 + … + λ_n`: the warm-start seed (the previous
//! step's last sub-step impulse `λ_n(t − Δt)`, re-applied at the step's start and counted
//! again) plus the step's own `n` sub-step impulses. The impulse the contact transmitted during
//! the step is `Σλ − seed`. [`ContactSensor::after_step`] forms exactly that through
//! [`ImpulseMeter`] (`super::multirate::impulse`, which the Bevy plugin's multirate stepping
//! also meters with): per contact pair, the `Σ warmstart_impulse·n` the previous step left is
//! subtracted from this step's `Σ impulse·n` (a pair new this step has seed 0). Called once
//! after every Rapier step, it reads impacts and steady loads alike:
//! `tests/suite/rapier_coupling.rs` checks it against a free box's momentum change through an
//! impact and a steady push (`contact_sensor_reads_the_impulse_of_an_impact`), and against a
//! resting body of known weight `m·g` for `n` = 1, 2, 4, 8.
//!
//! The stateless [`ContactSensor::force`] instead scales `Σλ` by `n/(n + 1)`
//! ([`impulse_bias_correction`]), which is exact only for a load that is steady from one step
//! to the next. Measured (2026-12-25, a free 0.5 kg box, no gravity or friction, hitting a fixed
//! wall at 0.5 m/s, `Δt` = 1 ms, `n` = 4, against the box's momentum change): the step the
//! contact starts (seed 0) reads 20 % low (0.195 against 0.244 N·s), the next step, whose seed
//! is the large impact impulse, 11× high (0.210 against 0.019 N·s), the impact's total 54 %
//! high; the seed-subtracted reading matched the momentum change to 1e-6 in every step.
//!
//! # Limitations
//! Normal impulses only (friction impulses on the end-effector face are not included). The seed
//! is taken per pair ([`ImpulseMeter`]'s limitations: a point the narrow phase drops while it
//! still carries an impulse is subtracted without having been applied). A sensor whose
//! `after_step` missed a step subtracts a stale seed in the next.

use super::multirate::ImpulseMeter;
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
    /// The step-by-step meter of the transmitted impulses (warm starts subtracted); its `tool`
    /// is [`Self::colliders`] without repeats (a changed list makes a new meter).
    meter: ImpulseMeter,
    /// Length \[s\] of the step the meter last read.
    dt: f64,
}

impl ContactSensor {
    /// A sensor on the end effector's `colliders`, with no step read yet.
    pub fn new(colliders: Vec<ColliderHandle>) -> Self {
        Self {
            meter: ImpulseMeter::new(colliders.clone()),
            colliders,
            dt: 0.0,
        }
    }

    /// Reads the step Rapier has just taken (`colliders` are the world's): the impulse the end
    /// effector transmitted during it, `Σλ − seed` per contact pair (module docs), kept for
    /// [`Self::step_force`]. Call once after every Rapier step of the world the colliders are
    /// in, before the next one; allocation-free once the pair count has been seen.
    pub fn after_step(
        &mut self,
        narrow_phase: &NarrowPhase,
        colliders: &ColliderSet,
        params: &IntegrationParameters,
    ) {
        // The meter's list and ours hold the same colliders (as sets: the meter drops repeats).
        let tool = &self.meter.tool;
        let same = self.colliders.iter().all(|c| tool.contains(c))
            && tool.iter().all(|c| self.colliders.contains(c));
        if !same {
            // Colliders set or changed after `new` (or a `Default` sensor): meter those.
            *self = Self::new(std::mem::take(&mut self.colliders));
        }
        self.meter.after_step(narrow_phase, colliders);
        self.dt = params.dt as f64;
    }

    /// The force \[N\] (world frame) the end effector exerted on the environment during the
    /// step last read by [`Self::after_step`] (zero before the first).
    pub fn step_force(&self) -> Vector {
        if self.dt > 0.0 {
            self.meter.force_of(&self.colliders, self.dt)
        } else {
            Vector::ZERO
        }
    }

    /// [`Self::step_force`] projected on `axis` (unit, world frame) \[N\].
    pub fn step_axial_force(&self, axis: Vector) -> f64 {
        self.step_force().dot(axis) as f64
    }

    /// Net force \[N\] (world frame) the end effector exerts on the environment during the last
    /// step of length `params.dt`, from Rapier's accumulated impulses scaled by `n/(n + 1)`:
    /// exact for a steady load only (module docs); stateless. [`Self::after_step`] reads
    /// transients too.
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
