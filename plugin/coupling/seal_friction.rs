//! Seal friction on a prismatic joint as an implicit Coulomb element in Rapier.
//!
//! # What it hands Rapier
//! A second joint between the cylinder's barrel and rod ([`GenericJoint`] with no locked axis,
//! in the [`ImpulseJointSet`], frames copied from the prismatic joint so that its `LinX` is the
//! cylinder axis) whose `LinX` motor asks for zero relative velocity with a very stiff damper
//! and a force bound `F_s(v_n)` — the Stribeck curve of
//! [`crate::pneumatics::seal_friction::SealFriction`] at the step's start velocity. Rapier
//! solves it as a velocity constraint with impulse in `[−F_s·h, F_s·h]` every sub-step `h`:
//! - sliding, the bound is active and the rod feels exactly `F_s(v_n)` against its motion (the
//!   constraint removes velocity towards zero and never reverses it);
//! - at rest, the constraint holds the rod with whatever force below `F_b` its other loads need
//!   (stiction, no chatter: there is no sign switch to integrate);
//! - the reaction acts on the barrel (it is a joint between the two bodies).
//!
//! The viscous part `β·v` stays in the pneumatic force ([`super::system`]).
//!
//! # Limitations
//! The bound lags by one step (Stribeck curve at `v_n`); in the decreasing part of the curve a
//! lag of `F_s'·a·Δt` in force. Rapier's solver treats the friction joint and the prismatic
//! joint's motor (the gas spring) as separate constraints on one degree of freedom, solved one
//! after the other in each sub-step. Impulse joints only carry it: a multibody rig gets the
//! friction joint as an impulse joint between its two links (Rapier supports that mix).

use super::joint::{joint_parts, CouplingError, PrismaticJointHandle};
use crate::pneumatics::seal_friction::SealFriction;
use rapier3d::prelude::*;

/// Damping of the velocity lock [N·s/m]: large enough that the lock is rigid for any rod mass
/// and sub-step used here (`D·h/m` ≥ 1e4 for m ≤ 10 kg, h ≥ 0.1 ms), small enough to keep the
/// f32 constraint well conditioned.
const LOCK_DAMPING: f64 = 1e9;

/// The friction joint of one cylinder.
#[derive(Clone, Debug, PartialEq)]
pub struct SealFrictionJoint {
    /// The extra joint between barrel and rod.
    pub handle: ImpulseJointHandle,
    /// The friction law.
    pub law: SealFriction,
}

impl SealFrictionJoint {
    /// Inserts the friction joint beside the prismatic joint `joint` (frames copied from it).
    pub fn insert(
        joint: PrismaticJointHandle,
        law: SealFriction,
        impulse_joints: &mut ImpulseJointSet,
        multibody_joints: &MultibodyJointSet,
    ) -> Result<Self, CouplingError> {
        let (data, barrel, rod) = joint_parts(joint, impulse_joints, multibody_joints)?;
        let friction = GenericJointBuilder::new(JointAxesMask::empty())
            .local_frame1(data.local_frame1)
            .local_frame2(data.local_frame2)
            .contacts_enabled(false)
            .motor_model(JointAxis::LinX, MotorModel::ForceBased)
            .motor_velocity(JointAxis::LinX, 0.0, LOCK_DAMPING as Real)
            .motor_max_force(JointAxis::LinX, law.magnitude(0.0) as Real)
            .build();
        let handle = impulse_joints.insert(barrel, rod, friction, true);
        Ok(Self { handle, law })
    }

    /// Sets this step's force bound from the rod's start velocity `v` [m/s]: `F_s(v)` \[N\].
    pub fn pre_step(&self, impulse_joints: &mut ImpulseJointSet, v: f64) {
        let f = self.law.magnitude(v) as Real;
        // Touch the joint only when the bound changes (at rest and beyond the Stribeck
        // region it is constant): `get_mut` marks the joint modified for Rapier.
        let same = impulse_joints
            .get(self.handle)
            .is_some_and(|j| j.data.motors[JointAxis::LinX as usize].max_force == f);
        if !same {
            if let Some(j) = impulse_joints.get_mut(self.handle, false) {
                j.data.set_motor_max_force(JointAxis::LinX, f);
            }
        }
    }

    /// The friction force \[N\] on the rod along the joint's +x in the last sub-step of the
    /// last step, from the constraint's impulse over the sub-step `h` \[s\] (negative while the
    /// rod slides towards +x). Rapier's joint impulse is the one on the parent (barrel).
    pub fn force(&self, impulse_joints: &ImpulseJointSet, h: f64) -> f64 {
        impulse_joints.get(self.handle).map_or(0.0, |j| {
            -(j.data.motors[JointAxis::LinX as usize].impulse as f64) / h
        })
    }
}
