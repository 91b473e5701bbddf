//! The plugin's core use, with no URDF and no scenario: a Rapier world of your own with two
//! prismatic joints (master and slave cylinder rods on fixed barrels), the paper's pneumatic
//! circuit built in code (`CircuitSpec::fpmc2013_channel`) attached to them, and the step
//! bracketed by `PneumaticSystem::pre_step` / `post_step` around `PhysicsPipeline::step`. The
//! operator's hand (a spring–damper, position-driven) pushes the master 40 mm forward; the slave
//! follows through the air until it meets a wall, and the hand then feels the wall's force.
//!
//! ```sh
//! cargo run --release --example own_rapier_world
//! ```
//!
//! It prints the felt and the contact force over time and, at the end, their steady values,
//! which agree (no flow, centred spools: one pressure difference acts on both pistons).

use pneumatic_teleop::coupling::ContactSensor;
use pneumatic_teleop::prelude::*;
use rapier3d::prelude::*;

/// Stroke of the `fpmc2013` cylinders [m].
const STROKE: f32 = 0.275;
/// World x of both barrels' chamber-1 end [m]; the rods' joint coordinate `q` is measured from it.
const BARREL_X: f32 = -0.3375;
/// Front face of the slave's end effector in the rod frame [m].
const EE_FRONT: f32 = 0.43;

#[expect(
    clippy::too_many_lines,
    reason = "an example's main reads top to bottom: the world, the rig, the step loop, the readout"
)]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    let mut impulse_joints = ImpulseJointSet::new();
    let mut multibody_joints = MultibodyJointSet::new();

    // Two cylinders: a fixed barrel and a 0.2 kg rod on a prismatic joint along world x,
    // limited to the stroke, starting at mid-stroke. Only the slave's end effector collides.
    let mut cylinder = |y: f32, end_effector: bool| {
        let barrel =
            bodies.insert(RigidBodyBuilder::fixed().translation(Vector::new(BARREL_X, y, 0.3)));
        let rod = bodies.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(BARREL_X + 0.5 * STROKE, y, 0.3))
                .additional_mass_properties(MassProperties::new(
                    Vector::new(0.2, 0.0, 0.0),
                    0.2,
                    Vector::new(1e-5, 2.7e-3, 2.7e-3),
                )),
        );
        let joint = PrismaticJointBuilder::new(Vector::X)
            .limits([0.0, STROKE])
            .build();
        let handle = impulse_joints.insert(barrel, rod, joint, true);
        let collider = end_effector.then(|| {
            colliders.insert_with_parent(
                ColliderBuilder::cuboid(0.015, 0.03, 0.03)
                    .translation(Vector::new(EE_FRONT - 0.015, 0.0, 0.0))
                    .density(0.0),
                rod,
                &mut bodies,
            )
        });
        (PrismaticJointHandle::Impulse(handle), collider)
    };
    let (master_joint, _) = cylinder(0.25, false);
    let (slave_joint, ee) = cylinder(-0.25, true);
    // A wall the slave meets 15 mm ahead of mid-stroke.
    let q_wall = 0.5 * STROKE + 0.015;
    let wall_face = BARREL_X + q_wall + EE_FRONT;
    colliders.insert(
        ColliderBuilder::cuboid(0.05, 0.1, 0.1).translation(Vector::new(
            wall_face + 0.05,
            -0.25,
            0.3,
        )),
    );

    // The pneumatics: the paper's circuit, compiled, on the two joints (q = 0 at x = 0).
    let network = Network::new(&CircuitSpec::fpmc2013_channel("master", "slave"))?;
    let generators = [master_joint, slave_joint]
        .into_iter()
        .map(|j| PrismaticForceGenerator::new(j, 0.0, &bodies, &impulse_joints, &multibody_joints))
        .collect::<Result<Vec<_>, _>>()?;
    let mut system = PneumaticSystem::new(
        network,
        generators,
        &bodies,
        &impulse_joints,
        &multibody_joints,
    )
    .ok_or("the joints could not be read")?;
    let mut sensor = ContactSensor::new(ee.into_iter().collect());
    let hand = HandParams::fpmc2013();

    let params = IntegrationParameters {
        dt: 1e-3,
        ..Default::default()
    };
    let mut pipeline = PhysicsPipeline::new();
    let mut islands = IslandManager::new();
    let mut broad_phase = DefaultBroadPhase::new();
    let mut narrow_phase = NarrowPhase::new();
    let mut ccd = CCDSolver::new();
    let gravity = Vector::new(0.0, 0.0, -9.81);
    let x0 = 0.5 * STROKE as f64;
    // The hand ramps 40 mm forward over 1 s, then holds [m, m/s].
    let hand_at = |t: f64| {
        if t < 1.0 {
            (x0 + 0.04 * t, 0.04)
        } else {
            (x0 + 0.04, 0.0)
        }
    };
    let (mut felt, mut contact) = (0.0, 0.0);
    let steps = 4000;
    for k in 0..steps {
        let t = k as f64 * params.dt as f64;
        system.pre_step(
            &params,
            &mut bodies,
            &mut impulse_joints,
            &mut multibody_joints,
        );
        // The hand's force at the scheme's kick time, with the rod's predicted kick state.
        let (x_h, v_h) = hand_at(t + system.kick_time());
        let f = system.hand_force_at_kick(0, &hand, x_h, v_h);
        system.add_rod_load(
            &mut bodies,
            &mut impulse_joints,
            &mut multibody_joints,
            0,
            f,
            0.0,
            0.0,
            0.0,
        );
        pipeline.step(
            gravity,
            &params,
            &mut islands,
            &mut broad_phase,
            &mut narrow_phase,
            &mut bodies,
            &mut colliders,
            &mut impulse_joints,
            &mut multibody_joints,
            &mut ccd,
            &(),
            &(),
        );
        system.post_step(&bodies, &impulse_joints, &multibody_joints);
        // What the operator feels at the end of the step, and what the wall pushes back with.
        let t1 = t + params.dt as f64;
        let (x_h, v_h) = hand_at(t1);
        felt = system.hand_force_at_end(0, &hand, x_h, v_h);
        // Once after every Rapier step: the step's contact impulse, transients included.
        sensor.after_step(&narrow_phase, &colliders, &params);
        contact = sensor.step_axial_force(system.end[1].axis);
        if (k + 1) % 500 == 0 {
            println!(
                "t = {t1:.1} s   master {:.2} mm   slave {:.2} mm   felt {felt:7.3} N   contact {contact:7.3} N",
                1e3 * system.positions()[0],
                1e3 * system.positions()[1],
            );
        }
    }
    println!(
        "steady: felt {felt:.4} N, contact {contact:.4} N, |felt − contact|/contact = {:.2e}",
        (felt - contact).abs() / contact.abs()
    );
    Ok(())
}
