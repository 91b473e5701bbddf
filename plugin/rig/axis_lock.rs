//! World-mounted prismatic joints as locked body axes (issue 25).
//!
//! # What it does
//! A prismatic joint whose parent body is fixed (a barrel mounted on the world) and whose axis
//! is a world coordinate axis `e_k` leaves its child (the rod) exactly one motion: translation
//! along `e_k`, with the orientation and the two other coordinates it has at build time. Rapier
//! can hold that without a constraint: [`LockedAxes`] zero the body's inverse mass along the
//! two other world axes and its inverse inertia about all three, so no force, gravity or contact
//! impulse moves them (`effective_inv_mass`, `effective_world_inv_inertia`; the velocities
//! stay exactly 0 there and the positions exactly where they were). The joint then keeps only
//! the rows of its own axis — the `LinX` motor (the cylinder's implicit element,
//! `coupling::prismatic`) and the stroke limit — instead of those two plus five locked rows.
//!
//! The motion is the prismatic joint's, with the off-axis error a solved constraint leaves
//! (≈ its bias' residual, 1e-8 m on the shipped rig) replaced by exactly zero. The joint
//! constraints were half of the rig's bare Rapier step (`docs/performance.md`, "The bare
//! Rapier step"); with the locks two rows per cylinder remain.
//!
//! # When it applies
//! Impulse joints only ([`super::build::JointMode::Impulse`]; a multibody joint has no locked
//! rows to begin with): the joint is a prismatic along its local X
//! ([`JointAxesMask::LOCKED_PRISMATIC_AXES`] locked), its parent body is fixed, its child is
//! dynamic, and its world axis deviates from a coordinate axis by at most
//! [`AXIS_ALIGNMENT_TOLERANCE`] in each off-axis component (the rounding of an f32 rotation by
//! multiples of π/2 is ≈ 4e-8). Any other joint (a gantry's carriage on a moving carriage, a
//! skewed axis) stays a full joint.
//!
//! # Limitations
//! The locks are world-frame: a copy of the rig posed by a rotation after building (the Bevy
//! plugin's game-step mode) carries them only where the rotated axis is again a coordinate axis
//! ([`AxisLock::locks_for_axis`]) and restores the full joint elsewhere
//! ([`AxisLock::restore_joint`]).
//! An off-axis force on the rod is carried by the locks, so it appears in no joint impulse (the
//! rig reads none).

use rapier3d::prelude::*;

/// The largest off-axis component of a world-aligned joint axis (unit vector) \[1\]. Motion
/// along the true axis `a` then differs from motion along the coordinate axis by at most this
/// times the stroke off the line (2.75e-7 m on a 0.275 m stroke), and in `q` by its square.
pub const AXIS_ALIGNMENT_TOLERANCE: f32 = 1e-6;

/// One prismatic joint held by locked axes of its child body.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AxisLock {
    /// The joint, now with only its axis's rows (motor and limit).
    pub joint: ImpulseJointHandle,
    /// The child body (the rod) whose axes are locked.
    pub body: RigidBodyHandle,
    /// The world coordinate axis the joint moves along (0 = x, 1 = y, 2 = z).
    pub axis: usize,
    /// The axes locked on the body: every rotation and the two off-axis translations.
    pub locked: LockedAxes,
}

impl AxisLock {
    /// The body locks that leave only translation along world axis `k` (0, 1, 2).
    pub fn locks_for_axis(k: usize) -> LockedAxes {
        let off_axis = [
            LockedAxes::TRANSLATION_LOCKED_X,
            LockedAxes::TRANSLATION_LOCKED_Y,
            LockedAxes::TRANSLATION_LOCKED_Z,
        ]
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != k)
        .fold(LockedAxes::empty(), |acc, (_, l)| acc | *l);
        LockedAxes::ROTATION_LOCKED | off_axis
    }

    /// The joint data with its prismatic locks put back, for a copy of the rig that does not
    /// carry the body's world-frame locks.
    pub fn restore_joint(data: &GenericJoint) -> GenericJoint {
        let mut d = *data;
        d.locked_axes |= JointAxesMask::LOCKED_PRISMATIC_AXES;
        d
    }
}

/// The world coordinate axis (0, 1, 2) that unit vector `a` lies along, if its off-axis
/// components are within [`AXIS_ALIGNMENT_TOLERANCE`].
pub fn world_axis(a: Vector) -> Option<usize> {
    let c = [a.x.abs(), a.y.abs(), a.z.abs()];
    let k = (0..3).find(|&k| c[k] >= 1.0 - AXIS_ALIGNMENT_TOLERANCE)?;
    (0..3)
        .filter(|&j| j != k)
        .all(|j| c[j] <= AXIS_ALIGNMENT_TOLERANCE)
        .then_some(k)
}

/// Whether `h` is a prismatic impulse joint that can be held by axis locks (module doc).
fn lockable(
    h: ImpulseJointHandle,
    bodies: &RigidBodySet,
    joints: &ImpulseJointSet,
) -> Option<usize> {
    let j = joints.get(h)?;
    if j.data.locked_axes != JointAxesMask::LOCKED_PRISMATIC_AXES {
        return None;
    }
    let (b1, b2) = (bodies.get(j.body1())?, bodies.get(j.body2())?);
    if !b1.is_fixed() || !b2.is_dynamic() || !b2.locked_axes().is_empty() {
        return None;
    }
    // Another joint holding the same child (not a tree) keeps the full constraint.
    let child = j.body2();
    if joints
        .attached_joints(child)
        .any(|(_, _, other, o)| other != h && o.body2() == child)
    {
        return None;
    }
    let frame1 = *b1.position() * j.data.local_frame1;
    world_axis(frame1.rotation * Vector::X)
}

/// Locks every joint of `candidates` that qualifies (module doc) and returns the locks made.
pub fn lock_world_mounted(
    candidates: &[ImpulseJointHandle],
    bodies: &mut RigidBodySet,
    joints: &mut ImpulseJointSet,
) -> Vec<AxisLock> {
    let mut made = Vec::new();
    for &h in candidates {
        let Some(k) = lockable(h, bodies, joints) else {
            continue;
        };
        let locked = AxisLock::locks_for_axis(k);
        let Some(j) = joints.get_mut(h, true) else {
            continue;
        };
        j.data.locked_axes = JointAxesMask::empty();
        let body = j.body2();
        if let Some(rb) = bodies.get_mut(body) {
            rb.set_locked_axes(locked, true);
        }
        made.push(AxisLock {
            joint: h,
            body,
            axis: k,
            locked,
        });
    }
    made
}
