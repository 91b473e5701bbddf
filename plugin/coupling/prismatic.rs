//! Force generator on one Rapier prismatic joint (impulse or multibody).
//!
//! # What it applies
//! A pneumatic cylinder bound to a prismatic joint pushes the joint's child body (the rod) along
//! the joint axis with `F = A_p·(P_1 − P_2) − β·ẋ` \[N\] and the parent body (the barrel) with
//! `−F` (action = reaction), both along the same line of action through the rod's joint anchor,
//! so a barrel carried by a moving body feels exactly the reaction and no spurious torque.
//!
//! # What it hands Rapier
//! An explicit force pair (user forces on rod and barrel through the rod's joint anchor,
//! [`PrismaticForceGenerator::apply_explicit`]) and an implicit element solved by Rapier in
//! every sub-step `h` ([`PrismaticForceGenerator::set_implicit`]):
//! `F_k = −k·(q_k+1 − q_0 − h·v_0) − c·(q̇_k+1 − v_0)` \[N\], for an [`ImpulseJoint`] the `LinX`
//! motor in [`MotorModel::ForceBased`] mode, for a multibody joint
//! [`MultibodyJoint::set_spring`] plus the multibody's per-DoF damping. How the pneumatic force
//! is split between the two (the coupling scheme) is [`super::system`]'s; the derivation and
//! measured accuracy are in `docs/coupling.md`.
//!
//! # Limitations
//! The joint must have a translational `LinX` degree of freedom (URDF prismatic as built by
//! rapier3d-urdf). User forces on the rod and barrel are reset by the owning
//! [`super::PneumaticSystem`] each step; game code that adds its own forces to these bodies must
//! do so after [`super::PneumaticSystem::pre_step`].

use super::joint::{joint_parts, CouplingError, PrismaticJointHandle};
use super::seal_friction::SealFrictionJoint;
use rapier3d::prelude::*;

/// Joint coordinate and rate read from Rapier.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointSample {
    /// Joint coordinate `q` \[m\] along the joint axis (URDF convention: 0 at the joint origin).
    pub q: f64,
    /// Joint rate `q̇` [m/s].
    pub q_dot: f64,
    /// Joint axis in world coordinates (unit).
    pub axis: Vector,
    /// World position of the rod's joint anchor \[m\].
    pub anchor: Vector,
}

/// Binds one network cylinder to one prismatic joint.
#[derive(Clone, Debug, PartialEq)]
pub struct PrismaticForceGenerator {
    /// The joint.
    pub joint: PrismaticJointHandle,
    /// Parent body of the joint (carries the barrel).
    pub barrel: RigidBodyHandle,
    /// Child body of the joint (the rod).
    pub rod: RigidBodyHandle,
    /// Joint coordinate at cylinder coordinate `x = 0` (the lower limit) \[m\].
    pub q_min: f64,
    /// The seal friction element, when the cylinder has seal friction
    /// ([`super::seal_friction`]).
    pub friction: Option<SealFrictionJoint>,
}

impl PrismaticForceGenerator {
    /// The rod body's mass \[kg\] as Rapier steps it (its own inertial plus its colliders').
    /// Rapier folds the colliders in at the first step; a recomputed copy gives that value
    /// before it. NaN if the body is gone.
    pub fn rod_mass(&self, bodies: &RigidBodySet, colliders: &ColliderSet) -> f64 {
        bodies.get(self.rod).map_or(f64::NAN, |b| {
            let mut b = b.clone();
            b.recompute_mass_properties_from_colliders(colliders);
            b.mass() as f64
        })
    }

    /// Creates a generator, checking the joint exists and is prismatic along `LinX`.
    pub fn new(
        joint: PrismaticJointHandle,
        q_min: f64,
        bodies: &RigidBodySet,
        impulse_joints: &ImpulseJointSet,
        multibody_joints: &MultibodyJointSet,
    ) -> Result<Self, CouplingError> {
        let (data, barrel, rod) = joint_parts(joint, impulse_joints, multibody_joints)?;
        if data.locked_axes.contains(JointAxesMask::LIN_X) {
            return Err(CouplingError::NotPrismatic(joint));
        }
        for b in [barrel, rod] {
            if bodies.get(b).is_none() {
                return Err(CouplingError::MissingBody(b));
            }
        }
        Ok(Self {
            joint,
            barrel,
            rod,
            q_min,
            friction: None,
        })
    }

    /// Reads the joint coordinate, rate, axis and anchor.
    pub fn sample(
        &self,
        bodies: &RigidBodySet,
        impulse_joints: &ImpulseJointSet,
        multibody_joints: &MultibodyJointSet,
    ) -> Option<JointSample> {
        let rb1 = bodies.get(self.barrel)?;
        let rb2 = bodies.get(self.rod)?;
        let data = match self.joint {
            PrismaticJointHandle::Impulse(h) => impulse_joints.get(h)?.data,
            PrismaticJointHandle::Multibody(h) => {
                let (mb, id) = multibody_joints.get(h)?;
                mb.link(id)?.joint.data
            }
        };
        let f1 = *rb1.position() * data.local_frame1;
        let f2 = *rb2.position() * data.local_frame2;
        let axis = f1.rotation * Vector::X;
        let anchor = f2.translation;
        let (q, q_dot) = match self.joint {
            PrismaticJointHandle::Impulse(_) => {
                let q = (f2.translation - f1.translation).dot(axis) as f64;
                let v = (rb2.velocity_at_point(anchor) - rb1.velocity_at_point(anchor)).dot(axis);
                (q, v as f64)
            }
            PrismaticJointHandle::Multibody(h) => {
                let (mb, id) = multibody_joints.get(h)?;
                let link = mb.link(id)?;
                let q = link.joint.coords()[0] as f64;
                let v = mb.joint_velocity(link).get(0).copied().unwrap_or(0.0) as f64;
                (q, v)
            }
        };
        Some(JointSample {
            q,
            q_dot,
            axis,
            anchor,
        })
    }

    /// Applies the explicit force `f` \[N\] along the axis to the rod and `−f` to the barrel, on
    /// the line through the rod's joint anchor. Adds to the bodies' user forces.
    pub fn apply_explicit(&self, bodies: &mut RigidBodySet, s: &JointSample, f: f64) {
        let force = s.axis * f as Real;
        if let Some(rb) = bodies.get_mut(self.rod) {
            rb.add_force_at_point(force, s.anchor, true);
        }
        // Rapier ignores forces on a body that is not dynamic (a barrel fixed to the world); not
        // asking for it mutably spares its next step the re-processing of a user-modified body.
        if bodies.get(self.barrel).is_some_and(|rb| rb.is_dynamic()) {
            if let Some(rb) = bodies.get_mut(self.barrel) {
                rb.add_force_at_point(-force, s.anchor, true);
            }
        }
    }

    /// Hands Rapier the implicit element
    /// `F_k = −k·(q_k+1 − q_0 − h·v_0) − c·(q̇_k+1 − v_0)` \[N\], solved backward-Euler in every
    /// Rapier sub-step `k` of length `h` \[s\] (`q_k+1 = q_k + h·q̇_k+1`): `k` [N/m], `c` [N·s/m],
    /// `q_0` \[m\] in joint coordinates, `v_0` [m/s]. With `v_0 = 0` it is a plain spring–damper
    /// about `q_0`; with `k = c = 0` the motor is switched off.
    ///
    /// An impulse joint's `LinX` motor ([`MotorModel::ForceBased`], target position `q_0`,
    /// target velocity `v_0`) solves exactly this: its soft-constraint impulse is
    /// `h·[k·(q_k + h·(q̇_k+1 − v_0) − q_0) + c·(q̇_k+1 − v_0)]`. A multibody joint has a spring
    /// without target velocity and a damper on `q̇` alone, so the rest position becomes
    /// `q_0 + h·v_0` and the element needs `c·v_0` \[N\] on the force pair (rod +, barrel −):
    /// the returned value, which the caller applies ([`Self::apply_explicit`]); 0 for an
    /// impulse joint.
    #[allow(clippy::too_many_arguments)]
    #[must_use = "the returned force is part of the element and must be applied"]
    pub fn set_implicit(
        &self,
        impulse_joints: &mut ImpulseJointSet,
        multibody_joints: &mut MultibodyJointSet,
        q0: f64,
        v0: f64,
        h: f64,
        k: f64,
        c: f64,
    ) -> f64 {
        match self.joint {
            PrismaticJointHandle::Impulse(jh) => {
                if let Some(j) = impulse_joints.get_mut(jh, false) {
                    let max = if k == 0.0 && c == 0.0 { 0.0 } else { Real::MAX };
                    j.data
                        .set_motor_model(JointAxis::LinX, MotorModel::ForceBased)
                        .set_motor(
                            JointAxis::LinX,
                            q0 as Real,
                            v0 as Real,
                            k as Real,
                            c as Real,
                        )
                        .set_motor_max_force(JointAxis::LinX, max);
                }
                0.0
            }
            PrismaticJointHandle::Multibody(mh) => {
                if let Some((mb, id)) = multibody_joints.get_mut(mh) {
                    let dof = match mb.link(id) {
                        Some(l) => l.assembly_id(),
                        None => return 0.0,
                    };
                    if let Some(link) = mb.link_mut(id) {
                        link.joint.set_spring(0, k as Real, (q0 + h * v0) as Real);
                    }
                    if let Some(d) = mb.damping_mut().get_mut(dof) {
                        *d = c as Real;
                    }
                }
                c * v0
            }
        }
    }
}
