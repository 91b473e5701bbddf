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
use super::multirate::RigWorld;
use crate::coupling::{
    ContactSensor, PneumaticSystem, PrismaticForceGenerator, PrismaticJointHandle,
};
use crate::scenario::config::{Drive, OperatorConfig};
use crate::scenario::operator::live;
use bevy::prelude::*;
use bevy_rapier3d::plugin::context::{
    DefaultRapierContext, RapierContextColliders, RapierContextEntityLink, RapierContextJoints,
    RapierContextSimulation, RapierRigidBodySet,
};
use bevy_rapier3d::plugin::{RapierConfiguration, TimestepMode};

/// Which Rapier context a rig lives in: the one its first link is linked to, else the default.
pub(crate) fn context_of(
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
#[expect(
    clippy::too_many_lines,
    reason = "binds every new rig in one pass: joints, generators, system, operator, readouts; each stage needs the previous one's handles"
)]
pub fn bind_rigs(
    mut commands: Commands,
    rigs: Query<
        (Entity, &TeleopRig, Option<&HandParameters>),
        (
            Without<TeleopRigState>,
            Without<TeleopBindError>,
            Without<super::multirate::RigWorld>,
        ),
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
        let sensor_of = |ch: &RigChannel| -> Option<Vec<_>> {
            ch.end_effector_colliders
                .iter()
                .map(|e| colliders.entity2collider().get(e).copied())
                .collect()
        };
        let sensor = sensor_of(&rig.channel);
        let other_sensors: Option<Vec<_>> = rig.others.iter().map(sensor_of).collect();
        let (Some(sensor), Some(other_sensors), true) = (
            sensor,
            other_sensors,
            generators.len() == rig.cylinders.len(),
        ) else {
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
                let others = rig
                    .others
                    .iter()
                    .map(|c| OperatorState::at(sys.positions()[c.master]))
                    .collect();
                let mut state = TeleopRigState::new(sys, ContactSensor::new(sensor), x_m, others);
                state.other_sensors = other_sensors.into_iter().map(ContactSensor::new).collect();
                commands.entity(entity).insert(state);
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
// Step 1 of the bracket for every rig: pre_step, then the operator's
// load at the kick time; one pass over the rig's components.
#[allow(clippy::type_complexity)]
pub fn pre_step(
    mut rigs: Query<
        (
            &TeleopRig,
            &mut TeleopRigState,
            &OperatorInput,
            &HandParameters,
            Option<&ScriptedOperator>,
            Option<&ChannelInputs>,
            Option<&ScriptedChannels>,
        ),
        Without<RigWorld>,
    >,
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
    for (desc, mut rig, input, hand, script, other_inputs, other_scripts) in &mut rigs {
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
        let model: &crate::pneumatics::HandParams = hand;
        let t = rig.time;
        // Every channel's operator: its script, else its live input (held over the step).
        let main = operator_config(script.map(|s| s.config()).as_ref(), input, t);
        let (f, jump) = rig
            .operator
            .load(sys, model, main.as_ref(), desc.channel.master, t);
        sys.add_rod_load(
            &mut bodies.bodies,
            &mut joints.impulse_joints,
            &mut joints.multibody_joints,
            desc.channel.master,
            f,
            jump,
            0.0,
            0.0,
        );
        for (k, ch) in desc.others.iter().enumerate() {
            let cfg = other_config(other_scripts, other_inputs, &ch.name, t);
            let (f, jump) = rig.others[k].load(sys, model, cfg.as_ref(), ch.master, t);
            sys.add_rod_load(
                &mut bodies.bodies,
                &mut joints.impulse_joints,
                &mut joints.multibody_joints,
                ch.master,
                f,
                jump,
                0.0,
                0.0,
            );
        }
    }
}

/// Step 3 of the bracket: [`PneumaticSystem::post_step`], the force-driven hand, the contact
/// force and the reflected mirrors.
// Step 3 of the bracket for every rig: read the joints, integrate the
// network, advance the hand, fill the readout components; one pass over the rig's components.
#[allow(clippy::type_complexity)]
pub fn post_step(
    mut rigs: Query<
        (
            &TeleopRig,
            &mut TeleopRigState,
            &OperatorInput,
            &HandParameters,
            &mut TeleopReadout,
            &mut Cylinders,
            &mut Valves,
            &mut Lines,
            &mut Controllers,
            (
                Option<&ChannelInputs>,
                Option<&mut ChannelReadouts>,
                Option<&mut TeleopForceVectors>,
                Option<&ScriptedOperator>,
                Option<&ScriptedChannels>,
            ),
        ),
        Without<RigWorld>,
    >,
    ctx_links: Query<&RapierContextEntityLink>,
    default_ctx: Query<Entity, With<DefaultRapierContext>>,
    contexts: Query<(
        &RapierRigidBodySet,
        &RapierContextJoints,
        &RapierContextSimulation,
        &RapierConfiguration,
    )>,
) {
    for (
        desc,
        mut rig,
        input,
        hand,
        mut readout,
        mut cyl,
        mut valves,
        mut lines,
        mut ctrls,
        (other_inputs, other_readouts, vectors, script, other_scripts),
    ) in &mut rigs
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
        );
        let model: &crate::pneumatics::HandParams = hand;
        let t = rig.time;
        let main = operator_config(script.map(|s| s.config()).as_ref(), input, t);
        rig.operator
            .end(sys, model, main.as_ref(), desc.channel.master, (t, dt));
        for (k, ch) in desc.others.iter().enumerate() {
            let cfg = other_config(other_scripts, other_inputs, &ch.name, t);
            rig.others[k].end(sys, model, cfg.as_ref(), ch.master, (t, dt));
        }
        rig.time += dt;
        rig.steps += 1;
        let vecs = TeleopVectors::read(desc, rig, &sim.narrow_phase, params, None);
        *readout = vecs.main;
        if let Some(mut o) = other_readouts {
            o.0 = vecs.others;
        }
        if let Some(mut v) = vectors {
            *v = vecs.vectors;
        }
        mirror(&rig.system, &mut cyl, &mut valves, &mut lines, &mut ctrls);
    }
}

/// Every channel's readout after a step and the world force vectors.
pub(crate) struct TeleopVectors {
    /// The driven channel.
    pub(crate) main: TeleopReadout,
    /// The other channels.
    pub(crate) others: Vec<ChannelReadout>,
    /// Felt and contact forces as world vectors.
    pub(crate) vectors: TeleopForceVectors,
}

impl TeleopVectors {
    /// Reads every channel of `desc` from `rig` and the contacts of `narrow_phase` (or the
    /// exact `meter` where one runs).
    pub(crate) fn read(
        desc: &TeleopRig,
        rig: &TeleopRigState,
        narrow_phase: &bevy_rapier3d::rapier::geometry::NarrowPhase,
        params: &bevy_rapier3d::rapier::dynamics::IntegrationParameters,
        meter: Option<&crate::coupling::multirate::ImpulseMeter>,
    ) -> Self {
        let sys = &rig.system;
        let main = channel_readout(
            sys,
            &desc.channel,
            &rig.sensor,
            rig.operator.last,
            rig.time,
            narrow_phase,
            params,
            meter,
        );
        let world_axis = |c: usize| {
            let a = sys.end[c].axis;
            Vec3::new(a.x, a.y, a.z)
        };
        let mut felt = world_axis(desc.channel.master) * main.felt_force as f32;
        let mut contact = world_axis(desc.channel.slave) * main.contact_force as f32;
        let mut others = Vec::with_capacity(desc.others.len());
        for (k, ch) in desc.others.iter().enumerate() {
            let r = channel_readout(
                sys,
                ch,
                rig.other_sensors.get(k).unwrap_or(&rig.sensor),
                rig.others[k].last,
                rig.time,
                narrow_phase,
                params,
                meter,
            );
            felt += world_axis(ch.master) * r.felt_force as f32;
            contact += world_axis(ch.slave) * r.contact_force as f32;
            others.push(ChannelReadout {
                channel: ch.name.clone(),
                readout: r,
            });
        }
        let m = contact.length();
        let vectors = TeleopForceVectors {
            felt,
            contact,
            transparency_error: if m > crate::scenario::vector::MIN_CONTACT_N as f32 {
                (felt - contact).length() / m
            } else {
                f32::NAN
            },
        };
        Self {
            main,
            others,
            vectors,
        }
    }
}

/// The operator configuration of a channel for the step from `t` \[s\]: its script, else its
/// live input held over the step ([`crate::scenario::operator::live`]); `None` when released.
pub(crate) fn operator_config(
    script: Option<&OperatorConfig>,
    input: &OperatorInput,
    t: f64,
) -> Option<OperatorConfig> {
    if let Some(s) = script {
        return Some(s.clone());
    }
    match *input {
        OperatorInput::HandPosition { x_h, v_h } => Some(live(Drive::HandPosition, x_h, v_h, t)),
        OperatorInput::HandForce { force } => Some(live(Drive::HandForce, force, 0.0, t)),
        OperatorInput::RodForce { force } => Some(live(Drive::RodForce, force, 0.0, t)),
        OperatorInput::Released => None,
    }
}

/// The operator configuration of channel `name` (not the driven one): its [`ScriptedChannels`]
/// entry, else its [`ChannelInputs`] entry, else released.
pub(crate) fn other_config(
    scripts: Option<&ScriptedChannels>,
    inputs: Option<&ChannelInputs>,
    name: &str,
    t: f64,
) -> Option<OperatorConfig> {
    let input = inputs
        .and_then(|i| i.0.iter().find(|c| c.channel == name))
        .map_or(OperatorInput::Released, |c| c.input);
    operator_config(scripts.and_then(|s| s.get(name)), &input, t)
}

/// The figures of channel `ch` after a step: `applied` = (felt force \[N\], hand position \[m\]).
#[allow(clippy::too_many_arguments)] // the channel's state and the three contact inputs
pub(crate) fn channel_readout(
    sys: &PneumaticSystem,
    ch: &RigChannel,
    sensor: &ContactSensor,
    applied: (f64, f64),
    time: f64,
    narrow_phase: &bevy_rapier3d::rapier::geometry::NarrowPhase,
    params: &bevy_rapier3d::rapier::dynamics::IntegrationParameters,
    meter: Option<&crate::coupling::multirate::ImpulseMeter>,
) -> TeleopReadout {
    let sl = ch.slave;
    let s = sys.channel_sample(ch.master, sl, ch.nodes);
    TeleopReadout {
        time,
        felt_force: applied.0,
        // The exact metered momentum where a meter runs (multirate), else the sensor's
        // steady-load-corrected impulses.
        contact_force: match meter {
            Some(m) => m
                .force_of(&sensor.colliders, params.dt as f64)
                .dot(sys.end[sl].axis) as f64,
            None => sensor.axial_force(narrow_phase, params, sys.end[sl].axis),
        },
        in_contact: sensor.in_contact(narrow_phase),
        x_hand: applied.1,
        x_master: s.x_master,
        x_slave: s.x_slave,
        v_master: s.v_master,
        v_slave: s.v_slave,
        p_master_1: s.p[0],
        p_master_2: s.p[1],
        p_slave_1: s.p[2],
        p_slave_2: s.p[3],
        slave_rod_force: sys.rod_force(sl),
        gas_mass: sys.network.total_mass(&sys.state),
    }
}

/// Copies the network state into the reflected mirror components.
pub(crate) fn mirror(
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
