//! World-mounted prismatic joints held by locked body axes (`rig::axis_lock`, issue 25): which
//! joints qualify, and that a locked rod moves as an ideal prismatic joint moves it.

use pneumatic_teleop::rig::axis_lock::{lock_world_mounted, world_axis, AxisLock};
use pneumatic_teleop::rig::build::{build_rig, JointMode};
use pneumatic_teleop::rig::urdf::load_rig_file;
use rapier3d::prelude::*;
use std::collections::HashMap;

fn built(file: &str, mode: JointMode) -> (PhysicsWorld, pneumatic_teleop::rig::build::RigInstance) {
    let path = format!("{}/urdf/{file}", env!("CARGO_MANIFEST_DIR"));
    let desc = load_rig_file(std::path::Path::new(&path)).unwrap();
    let mut w = PhysicsWorld::new();
    let inst = build_rig(
        &desc,
        &desc.circuit,
        mode,
        &HashMap::new(),
        &mut w.bodies,
        &mut w.colliders,
        &mut w.impulse_joints,
        &mut w.multibody_joints,
    )
    .unwrap();
    (w, inst)
}

/// The shipped rigs: every cylinder on a world-mounted barrel is held by locks (the paper's rig:
/// both, along world x); a gantry's carriages on moving carriages keep their full joints; the
/// multibody build makes none.
#[test]
fn world_mounted_slides_are_held_by_body_locks_and_the_others_by_joints() {
    let expected = [
        ("teleop_5m.urdf", 2),
        ("teleop_15m_distributed.urdf", 2),
        // x slides on the world-mounted frames; the y (and z) slides ride the x carriage.
        ("gantry_xy_5m.urdf", 2),
        ("gantry_xyz_5m.urdf", 2),
    ];
    for (file, n) in expected {
        let (w, inst) = built(file, JointMode::Impulse);
        assert_eq!(inst.axis_locks.len(), n, "{file}");
        for l in &inst.axis_locks {
            let j = w.impulse_joints.get(l.joint).unwrap();
            assert!(
                j.data.locked_axes.is_empty(),
                "{file}: joint keeps locked rows"
            );
            let b1 = &w.bodies[j.body1()];
            assert!(b1.is_fixed(), "{file}: parent not fixed");
            let axis = (*b1.position() * j.data.local_frame1).rotation * Vector::X;
            assert_eq!(world_axis(axis), Some(l.axis), "{file}");
            assert_eq!(
                w.bodies[l.body].locked_axes(),
                AxisLock::locks_for_axis(l.axis)
            );
        }
        // Every prismatic joint not locked still has all five locked rows.
        let locked: Vec<_> = inst.axis_locks.iter().map(|l| l.joint).collect();
        let full = w
            .impulse_joints
            .iter()
            .filter(|(h, j)| {
                !locked.contains(h) && j.data.locked_axes == JointAxesMask::LOCKED_PRISMATIC_AXES
            })
            .count();
        let prismatic_generators = inst.system.generators.len();
        assert_eq!(full + n, prismatic_generators, "{file}");
        let (_, mb) = built(file, JointMode::Multibody);
        assert!(mb.axis_locks.is_empty(), "{file}: multibody");
    }
}

/// A fixed barrel and a rod on a prismatic joint along `axis_rot · X`, with limits ±`limit` m.
fn slide(
    axis_rot: Rotation,
    limit: f32,
    barrel_fixed: bool,
) -> (PhysicsWorld, RigidBodyHandle, ImpulseJointHandle) {
    let mut w = PhysicsWorld::new();
    w.integration_parameters.dt = 1e-3;
    let barrel = w.bodies.insert(if barrel_fixed {
        RigidBodyBuilder::fixed()
    } else {
        RigidBodyBuilder::dynamic().additional_mass(1.0)
    });
    let rod = w.bodies.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(0.0, 0.0, 0.3))
            .additional_mass_properties(MassProperties::new(
                Vector::ZERO,
                0.2,
                Vector::new(1e-5, 2.7e-3, 2.7e-3),
            ))
            .can_sleep(false),
    );
    let joint = PrismaticJointBuilder::new(axis_rot * Vector::X)
        .local_anchor2(Vector::new(0.0, 0.0, -0.3))
        .limits([-limit, limit]);
    let j = w.impulse_joints.insert(barrel, rod, joint, true);
    (w, rod, j)
}

/// Steps `w` `n` times with gravity and a constant force and torque on `rod` (Rapier keeps
/// user forces until reset).
fn push(w: &mut PhysicsWorld, rod: RigidBodyHandle, force: Vector, n: usize) {
    w.gravity = Vector::new(0.0, 0.0, -9.81);
    let rb = &mut w.bodies[rod];
    rb.add_force(force, true);
    rb.add_torque(Vector::new(0.3, -0.2, 0.1), true);
    for _ in 0..n {
        w.step();
    }
}

/// The locked rod under a force with off-axis parts, gravity and a torque: its orientation and
/// off-axis coordinates stay bit for bit where they were (the locks zero the inverse mass and
/// inertia there), and along the axis it moves as Rapier's sub-stepped symplectic Euler moves a
/// free point mass, `x_K = a·h²·K(K+1)/2` after `K` sub-steps of `h` with `a = F_x/m`. Bound
/// 1e-5 relative: f32 accumulation over 800 sub-steps (about 800 · 6e-8); the bound is 100×
/// below the gap to the continuous `a·t²/2` (1/K = 1.25e-3), so it tells them apart.
#[test]
fn a_locked_rod_moves_only_along_its_axis_as_a_point_mass() {
    let (mut w, rod, j) = slide(Rotation::IDENTITY, 10.0, true);
    let locks = lock_world_mounted(&[j], &mut w.bodies, &mut w.impulse_joints);
    assert_eq!(locks.len(), 1);
    let p0 = *w.bodies[rod].position();
    let (fx, m, steps) = (0.5_f32, 0.2_f32, 200);
    push(&mut w, rod, Vector::new(fx, 3.0, -2.0), steps);
    let p = *w.bodies[rod].position();
    assert_eq!(p.rotation, p0.rotation);
    assert_eq!(
        (p.translation.y, p.translation.z),
        (p0.translation.y, p0.translation.z)
    );
    let k = (steps * w.integration_parameters.num_solver_iterations) as f64;
    let h =
        w.integration_parameters.dt as f64 / w.integration_parameters.num_solver_iterations as f64;
    let want = (fx / m) as f64 * h * h * k * (k + 1.0) / 2.0;
    let got = (p.translation.x - p0.translation.x) as f64;
    assert!((got - want).abs() <= 1e-5 * want, "x {got} vs {want}");
}

/// The joint that remains (no locked rows) still carries the stroke limit: pushed at 20 N into
/// the upper limit 0.05 m, the rod rests there within Rapier's allowed linear error
/// (`normalized_allowed_linear_error · length_unit`, the limit's soft margin) and with zero
/// axial velocity to within what one step of 100 m/s² leaves before the limit's impulse.
#[test]
fn a_locked_rod_still_stops_at_its_stroke_limit() {
    let (mut w, rod, j) = slide(Rotation::IDENTITY, 0.05, true);
    assert_eq!(
        lock_world_mounted(&[j], &mut w.bodies, &mut w.impulse_joints).len(),
        1
    );
    push(&mut w, rod, Vector::new(20.0, 0.0, 0.0), 1000);
    let x = w.bodies[rod].translation().x;
    let allowed = w.integration_parameters.normalized_allowed_linear_error
        * w.integration_parameters.length_unit;
    assert!((x - 0.05).abs() <= allowed, "x = {x}, allowed {allowed}");
    let v = w.bodies[rod].linvel().x;
    assert!(v.abs() <= 100.0 * w.integration_parameters.dt, "v = {v}");
}

/// Only joints whose motion a lock can express are locked: a skewed axis (30° about z) or a
/// barrel that can itself move keeps the full joint.
#[test]
fn skewed_or_carried_slides_keep_their_joints() {
    for (rot, fixed) in [
        (Rotation::from_rotation_z(std::f32::consts::FRAC_PI_6), true),
        (Rotation::IDENTITY, false),
    ] {
        let (mut w, rod, j) = slide(rot, 1.0, fixed);
        assert!(lock_world_mounted(&[j], &mut w.bodies, &mut w.impulse_joints).is_empty());
        assert_eq!(
            w.impulse_joints.get(j).unwrap().data.locked_axes,
            JointAxesMask::LOCKED_PRISMATIC_AXES
        );
        assert!(w.bodies[rod].locked_axes().is_empty());
    }
    // A rotation by π/2 maps x onto y: that axis is a world axis again (f32 rounding ≈ 4e-8).
    let (mut w, rod, j) = slide(
        Rotation::from_rotation_z(std::f32::consts::FRAC_PI_2),
        1.0,
        true,
    );
    let locks = lock_world_mounted(&[j], &mut w.bodies, &mut w.impulse_joints);
    assert_eq!(locks.iter().map(|l| l.axis).collect::<Vec<_>>(), vec![1]);
    assert_eq!(w.bodies[rod].locked_axes(), AxisLock::locks_for_axis(1));
}
