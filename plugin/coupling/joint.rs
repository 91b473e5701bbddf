//! A Rapier prismatic joint as the coupling addresses it: in which joint set it lives, its parent
//! (barrel) and child (rod) bodies, and the errors of binding to it. Shared by the force
//! generator ([`super::prismatic`]) and the seal-friction element ([`super::seal_friction`]),
//! which both act on the same joint.

use rapier3d::prelude::*;

/// Which joint set a prismatic joint lives in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PrismaticJointHandle {
    /// A joint of the [`ImpulseJointSet`].
    Impulse(ImpulseJointHandle),
    /// A joint of the [`MultibodyJointSet`].
    Multibody(MultibodyJointHandle),
}

/// Errors when binding or reading a joint.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CouplingError {
    /// The joint handle does not resolve.
    #[error("joint handle {0:?} not found in the joint sets")]
    MissingJoint(PrismaticJointHandle),
    /// A body handle does not resolve.
    #[error("body {0:?} not found")]
    MissingBody(RigidBodyHandle),
    /// The joint has no free linear X axis.
    #[error("joint {0:?} is not prismatic along its local X axis")]
    NotPrismatic(PrismaticJointHandle),
}

/// A prismatic joint's data and its parent (barrel) and child (rod) bodies, from either set.
pub(crate) fn joint_parts(
    joint: PrismaticJointHandle,
    impulse_joints: &ImpulseJointSet,
    multibody_joints: &MultibodyJointSet,
) -> Result<(GenericJoint, RigidBodyHandle, RigidBodyHandle), CouplingError> {
    match joint {
        PrismaticJointHandle::Impulse(h) => {
            let j = impulse_joints
                .get(h)
                .ok_or(CouplingError::MissingJoint(joint))?;
            Ok((j.data, j.body1(), j.body2()))
        }
        PrismaticJointHandle::Multibody(h) => {
            let (mb, link_id) = multibody_joints
                .get(h)
                .ok_or(CouplingError::MissingJoint(joint))?;
            let link = mb.link(link_id).ok_or(CouplingError::MissingJoint(joint))?;
            let parent = link
                .parent_id()
                .and_then(|p| mb.link(p))
                .ok_or(CouplingError::MissingJoint(joint))?;
            Ok((
                link.joint.data,
                parent.rigid_body_handle(),
                link.rigid_body_handle(),
            ))
        }
    }
}
