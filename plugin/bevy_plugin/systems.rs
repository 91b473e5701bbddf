//! The plugin's fixed-step systems, in order (see [`super::PneumaticTeleopSystems`]):
//!
//! 1. [`bind_rigs`] — once per rig, after bevy_rapier has created its bodies, colliders and
//!    joints: maps the link and collider entities to Rapier handles and builds the
//!    [`PrismaticForceGenerator`]s and the [`PneumaticSystem`] (library code, unchanged);
//! 2. [`drive_scripts`] — [`ScriptedOperator`] → [`OperatorInput`];
//! 3. [`pre_step`] — [`PneumaticSystem::pre_step`] (explicit pressure forces, implicit gas
//!    spring on the joint motor) and the operator's force on the master rod
//!    ([`PneumaticSystem::add_rod_force`]);
//! 4. bevy_rapier's `StepSimulation`;
//! 5. [`post_step`] — [`PneumaticSystem::post_step`] (network integrated along the piston path
//!    over the step bevy_rapier just took), the force-driven hand, the contact force
//!    ([`ContactSensor`]) and the reflected mirrors ([`TeleopReadout`], [`Cylinders`], …).
//!
//! This is the headless runner's step ([`crate::scenario::runner`]) with bevy_rapier's context
//! components in place of a `PhysicsWorld`.

use super::components::*;
use crate::coupling::{
    ContactSensor, PneumaticSystem, PrismaticForceGenerator, PrismaticJointHandle,
};
use crate::scenario::config::Drive;
use bevy::prelude::*;
use bevy_rapier3d::plugin::context::{
    DefaultRapierContext, RapierContextColliders, RapierContextEntityLink, RapierContextJoints,
    RapierContextSimulation, RapierRigidBodySet,
};
use bevy_rapier3d::plugin::{RapierConfiguration, TimestepMode};

/// Which Rapier context a rig lives in: the one its first link is linked to, else the default.
fn context_of(
    rig: &TeleopRig,
    links: &Query<&RapierContextEntityLink>,
    default: &Query<Entity, With<DefaultRapierContext>>,
) -> Option<Entity> {
    rig.links
        .iter()
        .find_map(|(_, e)| links.get(*e).ok().map(|l| l.0))
        .or_else(|| default.single().ok())
}

/// Binds every not-yet-bound rig whose bodies, colliders and joints bevy_rapier has created:
/// inserts [`TeleopRigState`] on success, [`TeleopBindError`] when a joint cannot carry its
/// cylinder or the system cannot read them (query it to report the failure).
#[allow(clippy::type_complexity)]
pub fn bind_rigs(
    mut commands: Commands,
    rigs: Query<
        (Entity, &TeleopRig, Option<&HandParameters>),
        (Without<TeleopRigState>, Without<TeleopBindError>),
    >,
    timestep: Option<Res<TimestepMode>>,
    ctx_links: Query<&RapierContextEntityLink>,
    default_ctx: Query<Entity, With<DefaultRapierContext>>,
    contexts: Query<(
        &RapierRigidBodySet,
        &RapierContextJoints,
        &RapierContextColliders,
    )>,
) {
    for (entity, rig, hand) in &rigs {
        let Some(ctx) = context_of(rig, &ctx_links, &default_ctx) else {
            continue;
        };
        let Ok((bodies, joints, colliders)) = contexts.get(ctx) else {
            continue;
        };
        let mut generators = Vec::new();
        for c in &rig.cylinders {
            let Some(&jh) = joints.entity2impulse_joint().get(&c.joint_entity) else {
                break; // not created yet: try again next step
            };
            match PrismaticForceGenerator::new(
                PrismaticJointHandle::Impulse(jh),
                c.q_min,
                &bodies.bodies,
                &joints.impulse_joints,
                &joints.multibody_joints,
            ) {
                Ok(g) => generators.push(g),
                Err(source) => {
                    let e = TeleopBindError::Joint {
                        robot: rig.robot_name.clone(),
                        cylinder: c.name.clone(),
                        source,
                    };
                    log::error!("pneumatic_teleop: {e}");
                    commands.entity(entity).insert(e);
                    break;
                }
            }
        }
        let sensor: Option<Vec<_>> = rig
            .channel
            .end_effector_colliders
            .iter()
            .map(|e| colliders.entity2collider().get(e).copied())
            .collect();
        let (Some(sensor), true) = (sensor, generators.len() == rig.cylinders.len()) else {
            continue; // not created yet (or failed above)
        };
        let mut network = rig.network.clone();
        if let Some(h) = rig.pneumatic_substep {
            network.h_max = h;
        }
        match PneumaticSystem::new(
            network,
            generators,
            &bodies.bodies,
            &joints.impulse_joints,
            &joints.multibody_joints,
        ) {
            Some(sys) => {
                // The explicit hand coupling's stable step against the fixed physics step.
                let dt = match timestep.as_deref() {
                    Some(TimestepMode::Fixed { dt, substeps }) => {
                        (*dt as f64) / (*substeps).max(1) as f64
                    }
                    _ => 0.0,
                };
                let m_rod = sys
                    .generators
                    .get(rig.channel.master)
                    .map_or(f64::NAN, |g| {
                        g.rod_mass(&bodies.bodies, &colliders.colliders)
                    });
                let hand =
                    hand.map_or_else(crate::pneumatics::HandParams::fpmc2013, |h| h.0.clone());
                let limit = crate::scenario::divergence::stable_step(
                    m_rod,
                    hand.stiffness.value,
                    hand.damping.value,
                );
                if dt > limit {
                    let e = TeleopBindError::UnstableStep {
                        robot: rig.robot_name.clone(),
                        dt,
                        limit,
                    };
                    log::error!("pneumatic_teleop: {e}");
                    commands.entity(entity).insert(e);
                    continue;
                }
                let x_m = sys.positions()[rig.channel.master];
                commands.entity(entity).insert(TeleopRigState::new(
                    sys,
                    ContactSensor { colliders: sensor },
                    x_m,
                ));
            }
            None => {
                let e = TeleopBindError::System {
                    robot: rig.robot_name.clone(),
                    count: rig.cylinders.len(),
                };
                log::error!("pneumatic_teleop: {e}");
                commands.entity(entity).insert(e);
            }
        }
    }
}

/// Evaluates each [`ScriptedOperator`] at the rig's time and writes [`OperatorInput`].
pub fn drive_scripts(mut rigs: Query<(&TeleopRigState, &ScriptedOperator, &mut OperatorInput)>) {
    for (rig, script, mut input) in &mut rigs {
        let t = rig.time;
        *input = match script.drive {
            Drive::HandPosition => {
                let (x_h, v_h) = script.profile.eval(t, rig.x_master_initial);
                OperatorInput::HandPosition { x_h, v_h }
            }
            Drive::HandForce => OperatorInput::HandForce {
                force: script.profile.eval(t, 0.0).0,
            },
            Drive::RodForce => OperatorInput::RodForce {
                force: script.profile.eval(t, 0.0).0,
            },
        };
    }
}

/// Step 1 of the bracket: [`PneumaticSystem::pre_step`] and the operator's force.
// Long (85 lines) on purpose: step 1 of the bracket for every rig: pre_step, then the operator's
// load at the kick time; one pass over the rig's components.
pub fn pre_step(
    mut rigs: Query<(
        &TeleopRig,
        &mut TeleopRigState,
        &OperatorInput,
        &HandParameters,
        Option<&ScriptedOperator>,
    )>,
    ctx_links: Query<&RapierContextEntityLink>,
    default_ctx: Query<Entity, With<DefaultRapierContext>>,
    mut contexts: Query<(
        &mut RapierRigidBodySet,
        &mut RapierContextJoints,
        &RapierContextSimulation,
        &RapierConfiguration,
    )>,
    mode: Res<TimestepMode>,
    time: Res<Time>,
) {
    for (desc, mut rig, input, hand, script) in &mut rigs {
        let Some(ctx) = context_of(desc, &ctx_links, &default_ctx) else {
            continue;
        };
        let Ok((mut bodies, mut joints, sim, config)) = contexts.get_mut(ctx) else {
            continue;
        };
        if !config.physics_pipeline_active {
            continue;
        }
        let rig = &mut *rig;
        let sys = &mut rig.system;
        let joints = &mut *joints;
        // bevy_rapier writes this step's dt into its parameters inside StepSimulation; take
        // it from the timestep mode now (Fixed), or the fixed schedule's period (Variable).
        let mut params = sim.integration_parameters;
        params.dt = match *mode {
            TimestepMode::Fixed { dt, .. } => dt,
            _ => time.delta_secs(),
        };
        sys.pre_step(
            &params,
            &mut bodies.bodies,
            &mut joints.impulse_joints,
            &mut joints.multibody_joints,
        );
        let m = desc.channel.master;
        let s = sys.start[m];
        let x_m = s.q - sys.generators[m].q_min;
        rig.x_master_start = x_m;
        // Explicit operator load at the scheme's kick time, the rod's state predicted there
        // (see `PneumaticSystem::kick_state`); the input's rate carries the hand forward.
        let tau = sys.kick_time();
        let model: &crate::pneumatics::HandParams = hand;
        let (f, x_h) = match *input {
            OperatorInput::HandPosition { x_h, v_h } => {
                (sys.hand_force_at_kick(m, model, x_h + v_h * tau, v_h), x_h)
            }
            OperatorInput::HandForce { force } => {
                let (xk, vk) = sys.hand_at_kick(m, model, force, rig.hand_state);
                (sys.hand_force_at_kick(m, model, xk, vk), rig.hand_state.0)
            }
            OperatorInput::RodForce { force } => (force, x_m),
            OperatorInput::Released => (0.0, x_m),
        };
        if !matches!(input, OperatorInput::HandForce { .. }) {
            // Keep the force-driven hand where the master is, ready for a switch of drive.
            rig.hand_state = (x_h, 0.0);
        }
        let f_dist = script
            .and_then(|s| s.disturbance.as_ref())
            .map_or(0.0, |p| p.eval(rig.time + tau, 0.0).0);
        // The input is sampled once per step: a jump in it is not known here (jump 0).
        sys.add_rod_load(
            &mut bodies.bodies,
            &mut joints.impulse_joints,
            &mut joints.multibody_joints,
            m,
            f + f_dist,
            0.0,
            0.0,
            0.0,
        );
        rig.applied = (f, x_h);
    }
}

/// Step 3 of the bracket: [`PneumaticSystem::post_step`], the force-driven hand, the contact
/// force and the reflected mirrors.
// Long (92 lines) on purpose: step 3 of the bracket for every rig: read the joints, integrate the
// network, advance the hand, fill the readout components; one pass over the rig's components.
#[allow(clippy::type_complexity)]
pub fn post_step(
    mut rigs: Query<(
        &TeleopRig,
        &mut TeleopRigState,
        &OperatorInput,
        &HandParameters,
        &mut TeleopReadout,
        &mut Cylinders,
        &mut Valves,
        &mut Lines,
        &mut Controllers,
    )>,
    ctx_links: Query<&RapierContextEntityLink>,
    default_ctx: Query<Entity, With<DefaultRapierContext>>,
    contexts: Query<(
        &RapierRigidBodySet,
        &RapierContextJoints,
        &RapierContextSimulation,
        &RapierConfiguration,
    )>,
) {
    for (desc, mut rig, input, hand, mut readout, mut cyl, mut valves, mut lines, mut ctrls) in
        &mut rigs
    {
        let Some(ctx) = context_of(desc, &ctx_links, &default_ctx) else {
            continue;
        };
        let Ok((bodies, joints, sim, config)) = contexts.get(ctx) else {
            continue;
        };
        if !config.physics_pipeline_active {
            continue;
        }
        let rig = &mut *rig;
        let sys = &mut rig.system;
        // The step bevy_rapier just took (TimestepMode::Fixed with one substep).
        let params = &sim.integration_parameters;
        let dt = params.dt as f64;
        sys.post_step(
            &bodies.bodies,
            &joints.impulse_joints,
            &joints.multibody_joints,
            dt,
        );
        let m = desc.channel.master;
        if let OperatorInput::HandForce { force } = *input {
            let x_m0 = rig.x_master_start;
            let v_path = (sys.positions()[m] - x_m0) / dt;
            let (xh, vh) = rig.hand_state;
            rig.hand_state = hand.step_force_driven(force, xh, vh, x_m0, v_path, dt);
        }
        rig.time += dt;
        rig.steps += 1;
        // The felt force at the end of the step (what the readout's time says).
        let x_m1 = sys.positions()[m];
        let model: &crate::pneumatics::HandParams = hand;
        rig.applied = match *input {
            OperatorInput::HandPosition { x_h, v_h } => {
                let xh = x_h + v_h * dt;
                (sys.hand_force_at_end(m, model, xh, v_h), xh)
            }
            OperatorInput::HandForce { .. } => {
                let (xh, vh) = rig.hand_state;
                (sys.hand_force_at_end(m, model, xh, vh), xh)
            }
            OperatorInput::RodForce { force } => (force, x_m1),
            OperatorInput::Released => (0.0, x_m1),
        };
        let sl = desc.channel.slave;
        let axis = sys.end[sl].axis;
        let n = desc.channel.nodes;
        let p = |i: usize| sys.node_pressure(i);
        *readout = TeleopReadout {
            time: rig.time,
            felt_force: rig.applied.0,
            contact_force: rig.sensor.axial_force(&sim.narrow_phase, params, axis),
            in_contact: rig.sensor.in_contact(&sim.narrow_phase),
            x_hand: rig.applied.1,
            x_master: sys.positions()[m],
            x_slave: sys.positions()[sl],
            v_master: sys.velocity(m),
            v_slave: sys.velocity(sl),
            p_master_1: p(n[0]),
            p_master_2: p(n[1]),
            p_slave_1: p(n[2]),
            p_slave_2: p(n[3]),
            slave_rod_force: sys.rod_force(sl),
            gas_mass: sys.network.total_mass(&sys.state),
        };
        mirror(sys, &mut cyl, &mut valves, &mut lines, &mut ctrls);
    }
}

/// Copies the network state into the reflected mirror components.
fn mirror(
    sys: &PneumaticSystem,
    cyl: &mut Cylinders,
    valves: &mut Valves,
    lines: &mut Lines,
    ctrls: &mut Controllers,
) {
    let net = &sys.network;
    let spec = net.spec();
    let x = sys.positions();
    cyl.0 = spec
        .cylinders
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let [n1, n2] = net.cylinder_nodes(i);
            CylinderState {
                name: c.name.clone(),
                x: x[i],
                v: sys.velocity(i),
                p1: sys.node_pressure(n1),
                p2: sys.node_pressure(n2),
                force: sys.rod_force(i),
                stiffness: sys.stiffness[i],
            }
        })
        .collect();
    valves.0 = spec
        .valves
        .iter()
        .enumerate()
        .map(|(i, v)| ValveState {
            name: v.name.clone(),
            spool: sys.state.spools[i].x,
            voltage: sys.state.voltage[i],
            mass_flow: net.valve_flow(&sys.state, i, x),
        })
        .collect();
    let node = |name: &str| spec.nodes.iter().position(|n| n.name == name);
    lines.0 = spec
        .lines
        .iter()
        .enumerate()
        .map(|(i, l)| LineState {
            name: l.name.clone(),
            mass_flow: net.line_inlet_flow(&sys.state, i),
            p_from: node(&l.from).map_or(f64::NAN, |n| sys.node_pressure(n)),
            p_to: node(&l.to).map_or(f64::NAN, |n| sys.node_pressure(n)),
        })
        .collect();
    ctrls.0 = spec
        .controllers
        .iter()
        .zip(net.controllers())
        .map(|(c, r)| ControllerState {
            name: c.name.clone(),
            enabled: r.enabled,
            kp: r.kp,
            ks: r.ks,
            p_eq: r.p_eq,
            period: r.period,
        })
        .collect();
}
