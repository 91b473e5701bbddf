//! Spawning a URDF rig as bevy_rapier entities.
//!
//! [`spawn_teleop_rig`] builds the rig once into scratch Rapier sets with the library's own
//! [`build_rig`] (so validation, the rapier3d-urdf options, mass properties and the initial
//! cylinder positions are exactly those of the headless runner) and then re-creates every body,
//! collider and joint as ordinary bevy_rapier components:
//!
//! - one top-level entity per URDF link: [`RigidBody`] (`Fixed` for the root, `Dynamic`
//!   otherwise), [`Transform`], [`AdditionalMassProperties`] from the URDF inertial, sleeping
//!   disabled, and the [`ImpulseJoint`] to its parent link (the URDF joint's axes, limits and
//!   frames, contacts between the two links disabled);
//! - one child entity per URDF collision element: [`Collider`] (the shape rapier3d-urdf built),
//!   its pose relative to the link, zero density, zero friction (combine rule `Min`, as in
//!   [`build_rig`]) and [`CollisionGroups`];
//! - the rig's root entity with [`TeleopRig`], [`OperatorInput`] (the driven channel),
//!   [`ChannelInputs`] (the rig's other channels), [`HandParameters`], [`TeleopReadout`],
//!   [`ChannelReadouts`], [`TeleopForceVectors`] and the state mirrors.
//!
//! bevy_rapier then owns the bodies and joints (it writes the link transforms back each step and
//! lets them collide with any game collider); the plugin binds the pneumatic system to the
//! joints bevy_rapier created (see [`super::systems`]). Only impulse joints are spawned.

use super::components::*;
use super::multirate::RigWorld;
use crate::coupling::multirate::ProxySet;
use crate::pneumatics::{CircuitSpec, Network};
use crate::rig::axis_lock::{world_axis, AxisLock};
use crate::rig::build::{build_rig, build_rig_at, JointMode};
use crate::rig::urdf::{load_rig_file, load_rig_str, RigDescription, DEFAULT_RIG_URDF};
use crate::rig::RigError;
use crate::scenario::Scenario;
use bevy::prelude::*;
use bevy_rapier3d::prelude::*;
use rapier3d::dynamics::RigidBodyAdditionalMassProps;
use rapier3d::prelude as rp;
use std::collections::HashMap;
use std::path::Path;

/// Collision group of every rig collider (memberships).
pub const RIG_GROUP: Group = Group::GROUP_1;
/// Extra collision group of the slave end effector's colliders (memberships).
pub const END_EFFECTOR_GROUP: Group = Group::GROUP_2;

/// Everything needed to spawn a rig.
#[derive(Clone, Debug)]
pub struct TeleopRigSpec {
    /// The validated rig description (URDF + `<pneumatic_circuit>`).
    pub rig: RigDescription,
    /// The circuit to simulate (normally `rig.circuit`, possibly with overrides).
    pub circuit: CircuitSpec,
    /// Channel to drive (default: the rig's first channel).
    pub channel: Option<String>,
    /// Initial cylinder coordinates \[m\] by cylinder name (default: mid-stroke).
    pub initial_x: HashMap<String, f64>,
    /// Pose of the rig's world frame (the URDF root link) in the Bevy world. The shipped rigs are
    /// z-up; a Y-up game rotates them with `Transform::from_rotation(Quat::from_rotation_x(-FRAC_PI_2))`.
    pub transform: Transform,
    /// Hand parameters.
    pub hand: HandParameters,
    /// Maximum RK4 sub-step of the network integrator \[s\] (default: the network's 0.25 ms).
    pub pneumatic_substep: Option<f64>,
    /// Collision groups of the rig's colliders (default: memberships [`RIG_GROUP`], filters all).
    pub rig_groups: CollisionGroups,
    /// Collision groups of the end effector (default: memberships
    /// [`RIG_GROUP`] | [`END_EFFECTOR_GROUP`], filters all).
    pub end_effector_groups: CollisionGroups,
    /// Whether the end effector's colliders emit bevy_rapier `ContactForceEvent`s (threshold 0;
    /// [`RigStepping::GameStep`] only: with multirate stepping the contacts are in the rig's own
    /// world, read them from [`TeleopReadout`]).
    pub contact_force_events: bool,
    /// How the rig steps inside the game's fixed step (default: multirate, its own world at
    /// ≤ 1 ms with multibody joints).
    pub stepping: RigStepping,
}

impl TeleopRigSpec {
    /// A spec for `rig` with its own circuit and default options.
    pub fn new(rig: RigDescription) -> Self {
        Self {
            circuit: rig.circuit.clone(),
            rig,
            channel: None,
            initial_x: HashMap::new(),
            transform: Transform::IDENTITY,
            hand: HandParameters::default(),
            pneumatic_substep: None,
            rig_groups: CollisionGroups::new(RIG_GROUP, Group::ALL),
            end_effector_groups: CollisionGroups::new(RIG_GROUP | END_EFFECTOR_GROUP, Group::ALL),
            contact_force_events: true,
            stepping: RigStepping::default(),
        }
    }

    /// The embedded default rig (`urdf/teleop_5m.urdf`, the paper's 5 m rig).
    pub fn default_rig() -> Result<Self, RigError> {
        Ok(Self::new(load_rig_str(
            DEFAULT_RIG_URDF,
            "builtin:teleop_5m.urdf",
        )?))
    }

    /// A rig from a URDF file.
    pub fn from_file(path: &Path) -> Result<Self, RigError> {
        Ok(Self::new(load_rig_file(path)?))
    }

    /// A rig from URDF text; `label` names it in errors.
    pub fn from_urdf_str(text: &str, label: &str) -> Result<Self, RigError> {
        Ok(Self::new(load_rig_str(text, label)?))
    }

    /// The rig of a scenario with its parameter and controller overrides, channel, initial
    /// positions, hand parameters, network sub-step, and multirate stepping at its
    /// `physics_step` with its joints (not its operator, obstacles or world timing: those are
    /// game code; see [`ScriptedOperator`] and the tests).
    pub fn from_scenario(s: &Scenario) -> Self {
        let mut spec = Self::new(s.rig.clone());
        spec.circuit = s.circuit.clone();
        spec.channel = s.config.channel.clone();
        let ch = spec
            .channel
            .as_ref()
            .and_then(|n| s.rig.channel(n))
            .or(s.rig.channels.first());
        if let Some(ch) = ch {
            if let Some(x) = s.config.initial_master {
                spec.initial_x.insert(ch.master.clone(), x);
            }
            if let Some(x) = s.config.initial_slave {
                spec.initial_x.insert(ch.slave.clone(), x);
            }
        }
        spec.hand = HandParameters(s.hand.clone());
        spec.pneumatic_substep = s.config.pneumatic_substep;
        spec.stepping = RigStepping::Multirate {
            max_step: s.config.physics_step,
            joints: s.config.joints,
        };
        spec
    }
}

fn invalid(spec: &TeleopRigSpec, element: &str, name: &str, msg: String) -> RigError {
    RigError::Invalid {
        file: spec.rig.file.clone(),
        element: element.into(),
        name: name.into(),
        attribute: String::new(),
        message: msg,
    }
}

/// bevy_rapier's combine rule for Rapier's (the two rules bevy_rapier lacks map to `Average`,
/// which is what they reduce to for equal coefficients; the shipped rigs use `Min`).
fn combine_rule(r: rp::CoefficientCombineRule) -> CoefficientCombineRule {
    match r {
        rp::CoefficientCombineRule::Min => CoefficientCombineRule::Min,
        rp::CoefficientCombineRule::Multiply => CoefficientCombineRule::Multiply,
        rp::CoefficientCombineRule::Max => CoefficientCombineRule::Max,
        _ => CoefficientCombineRule::Average,
    }
}

fn transform_of(p: &rp::Pose) -> Transform {
    Transform::from_translation(p.translation).with_rotation(p.rotation)
}

/// Spawns the rig described by `spec`; returns the rig's root entity (carrying [`TeleopRig`]).
/// The pneumatic system is bound at the next fixed step, once bevy_rapier has created the
/// bodies and joints.
#[expect(
    clippy::too_many_lines,
    reason = "spawns the rig's entities in one pass over the built Rapier sets (bodies, colliders, joints, visuals, the state component); each step needs the handle maps of the ones before"
)]
pub fn spawn_teleop_rig(commands: &mut Commands, spec: &TeleopRigSpec) -> Result<Entity, RigError> {
    // Seal friction is a second Rapier joint between barrel and rod (coupling::seal_friction),
    // which this plugin does not spawn into the game's world: refuse rather than simulate
    // without it (the multirate rig's own world has it).
    let multirate = matches!(spec.stepping, RigStepping::Multirate { .. });
    if let Some(c) = spec
        .circuit
        .cylinders
        .iter()
        .find(|c| !c.seal_friction.is_none() && !multirate)
    {
        return Err(RigError::Invalid {
            file: spec.rig.file.clone(),
            element: "cylinder".into(),
            name: c.name.clone(),
            attribute: "coulomb_friction".into(),
            message: "seal friction is not supported with RigStepping::GameStep; use the \
                      default multirate stepping, run the rig headless, or set it to 0"
                .into(),
        });
    }
    // Scratch build: validation, rapier3d-urdf import and initial positions, as the runner does.
    let mut bodies = rp::RigidBodySet::new();
    let mut colliders = rp::ColliderSet::new();
    let mut impulse_joints = rp::ImpulseJointSet::new();
    let mut multibody_joints = rp::MultibodyJointSet::new();
    let inst = build_rig(
        &spec.rig,
        &spec.circuit,
        JointMode::Impulse,
        &spec.initial_x,
        &mut bodies,
        &mut colliders,
        &mut impulse_joints,
        &mut multibody_joints,
    )?;
    let ch = match &spec.channel {
        Some(n) => inst
            .channels
            .iter()
            .find(|c| &c.name == n)
            .ok_or_else(|| invalid(spec, "channel", n, format!("rig has no channel `{n}`")))?,
        None => inst
            .channels
            .first()
            .ok_or_else(|| invalid(spec, "robot", "", "rig declares no channel".into()))?,
    };
    let ee_link_of = |name: &str| {
        spec.rig
            .channel(name)
            .map(|c| c.end_effector.clone())
            .unwrap_or_default()
    };
    let ee_links: Vec<String> = inst.channels.iter().map(|c| ee_link_of(&c.name)).collect();

    let root = commands
        .spawn((
            Name::new(format!("rig {}", spec.rig.robot_name)),
            spec.transform,
        ))
        .id();
    let root_pose = spec.transform;
    let mut link_entities: Vec<(String, Entity)> = Vec::new();
    let mut locked_joints: Vec<rp::ImpulseJointHandle> = Vec::new();
    let mut by_handle: HashMap<rp::RigidBodyHandle, Entity> = HashMap::new();
    let mut ee_colliders: HashMap<String, Vec<Entity>> = HashMap::new();
    for link in &spec.rig.links {
        let h = inst.links[&link.name];
        let rb = &bodies[h];
        let pose = root_pose * transform_of(rb.position());
        let body = if multirate {
            // The rig's own world moves it; the game's copy follows (module docs).
            RigidBody::KinematicPositionBased
        } else if rb.is_fixed() {
            RigidBody::Fixed
        } else {
            RigidBody::Dynamic
        };
        let lock = inst.axis_locks.iter().find(|l| l.body == h && !multirate);
        let posed_lock = lock.and_then(|l| {
            let mut e_k = rp::Vector::ZERO;
            e_k[l.axis] = 1.0;
            world_axis(root_pose.rotation * e_k).map(|k| (l.joint, AxisLock::locks_for_axis(k)))
        });
        let mut e = commands.spawn((
            Name::new(link.name.clone()),
            RigLink {
                rig: root,
                name: link.name.clone(),
            },
            body,
            pose,
            Sleeping::disabled(),
        ));
        match rb.mass_properties().additional_local_mprops.as_deref() {
            Some(RigidBodyAdditionalMassProps::MassProps(m)) => {
                e.insert(AdditionalMassProperties::MassProperties(
                    MassProperties::from_rapier(*m),
                ));
            }
            Some(RigidBodyAdditionalMassProps::Mass(m)) => {
                e.insert(AdditionalMassProperties::Mass(*m));
            }
            None => {}
        }
        if let Some((joint, locked)) = posed_lock {
            e.insert(LockedAxes::from_bits_truncate(locked.bits()));
            locked_joints.push(joint);
        }
        let link_entity = e.id();
        let is_ee = ee_links.contains(&link.name);
        for ch_handle in inst.colliders.get(&link.name).into_iter().flatten() {
            let co = &colliders[*ch_handle];
            let local = co
                .position_wrt_parent()
                .copied()
                .unwrap_or(rp::Pose::IDENTITY);
            let mut c = commands.spawn((
                Name::new(format!("{} collider", link.name)),
                RigCollider {
                    rig: root,
                    end_effector: is_ee,
                },
                Collider::from(co.shared_shape().clone()),
                transform_of(&local),
                ColliderMassProperties::Density(co.density()),
                Friction {
                    coefficient: co.friction(),
                    combine_rule: combine_rule(co.friction_combine_rule()),
                },
                Restitution {
                    coefficient: co.restitution(),
                    combine_rule: combine_rule(co.restitution_combine_rule()),
                },
                if is_ee {
                    spec.end_effector_groups
                } else {
                    spec.rig_groups
                },
                ChildOf(link_entity),
            ));
            if multirate {
                // Sensors: the game's bodies touch the rig through proxies in its own world.
                c.insert(Sensor);
            }
            if is_ee {
                if spec.contact_force_events && !multirate {
                    c.insert((
                        ActiveEvents::CONTACT_FORCE_EVENTS,
                        ContactForceEventThreshold(0.0),
                    ));
                }
                ee_colliders
                    .entry(link.name.clone())
                    .or_default()
                    .push(c.id());
            }
        }
        by_handle.insert(h, link_entity);
        link_entities.push((link.name.clone(), link_entity));
    }
    // Joints: each URDF joint as an ImpulseJoint on its child link, parent = the parent link
    // (multirate: the joints are in the rig's own world).
    // The build holds world-mounted prismatic joints by world-frame body locks (rig::axis_lock);
    // the game's copy is posed by `spec.transform`: where the posed axis is again a world axis
    // the body carries the locks (`locked_joints`), elsewhere the joint gets its rows back.
    for (jh, j) in impulse_joints.iter().filter(|_| !multirate) {
        let (Some(&parent), Some(&child)) = (by_handle.get(&j.body1()), by_handle.get(&j.body2()))
        else {
            return Err(invalid(
                spec,
                "joint",
                "",
                "joint between unknown bodies".into(),
            ));
        };
        let raw = if inst.axis_locks.iter().any(|l| l.joint == jh) && !locked_joints.contains(&jh) {
            AxisLock::restore_joint(&j.data)
        } else {
            j.data
        };
        let data = GenericJoint { raw };
        commands
            .entity(child)
            .insert(ImpulseJoint::new(parent, TypedJoint::GenericJoint(data)));
    }

    let mut cylinders = Vec::new();
    for (c, g) in spec.circuit.cylinders.iter().zip(&inst.system.generators) {
        let rod = by_handle
            .get(&g.rod)
            .copied()
            .ok_or_else(|| invalid(spec, "cylinder", &c.name, "rod body not spawned".into()))?;
        let barrel = by_handle
            .get(&g.barrel)
            .copied()
            .ok_or_else(|| invalid(spec, "cylinder", &c.name, "barrel body not spawned".into()))?;
        cylinders.push(RigCylinder {
            name: c.name.clone(),
            joint_entity: rod,
            barrel_entity: barrel,
            stroke: c.stroke.value,
            q_min: g.q_min,
        });
    }
    let rig_channel = |c: &crate::rig::build::ChannelInstance| -> Result<RigChannel, RigError> {
        let end_effector = by_handle
            .get(&c.end_effector)
            .copied()
            .ok_or_else(|| invalid(spec, "channel", &c.name, "end effector not spawned".into()))?;
        Ok(RigChannel {
            name: c.name.clone(),
            master: c.master,
            slave: c.slave,
            controller: c.controller,
            nodes: c.nodes,
            end_effector,
            end_effector_colliders: ee_colliders
                .get(&ee_link_of(&c.name))
                .cloned()
                .unwrap_or_default(),
        })
    };
    let channel = rig_channel(ch)?;
    let others = inst
        .channels
        .iter()
        .filter(|c| c.name != ch.name)
        .map(rig_channel)
        .collect::<Result<Vec<_>, _>>()?;
    let inputs = ChannelInputs(
        others
            .iter()
            .map(|c| ChannelInput {
                channel: c.name.clone(),
                input: OperatorInput::Released,
            })
            .collect(),
    );
    let visuals = RigVisuals(link_visuals(spec.rig.urdf.robot(), &link_entities));
    if let RigStepping::Multirate { max_step, joints } = spec.stepping {
        let rw = rig_world(spec, joints, max_step, &link_entities, &ee_links)?;
        commands.entity(root).insert(rw);
    }
    let network: Network = inst.system.network.clone();
    commands.entity(root).insert((
        TeleopRig {
            robot_name: spec.rig.robot_name.clone(),
            links: link_entities,
            cylinders,
            channel,
            others,
            network,
            pneumatic_substep: spec.pneumatic_substep,
        },
        OperatorInput::default(),
        inputs,
        ChannelReadouts::default(),
        TeleopForceVectors::default(),
        spec.hand.clone(),
        TeleopReadout::default(),
        Cylinders::default(),
        Valves::default(),
        Lines::default(),
        Controllers::default(),
        visuals,
    ));
    Ok(root)
}

/// The rig's own world for multirate stepping: the rig built at the spec's pose with `joints`,
/// the spec's collision groups, each link's body paired with its game entity.
fn rig_world(
    spec: &TeleopRigSpec,
    joints: JointMode,
    max_step: f64,
    link_entities: &[(String, Entity)],
    ee_links: &[String],
) -> Result<RigWorld, RigError> {
    if !(max_step.is_finite() && max_step > 0.0) {
        return Err(invalid(
            spec,
            "stepping",
            "max_step",
            format!("{max_step} s must be finite and > 0"),
        ));
    }
    let mut world = rp::PhysicsWorld::new();
    let origin = rp::Pose::from_parts(spec.transform.translation, spec.transform.rotation);
    let mut inst = build_rig_at(
        &spec.rig,
        &spec.circuit,
        joints,
        &spec.initial_x,
        origin,
        &mut world.bodies,
        &mut world.colliders,
        &mut world.impulse_joints,
        &mut world.multibody_joints,
    )?;
    if let Some(h) = spec.pneumatic_substep {
        inst.system.network.h_max = h;
    }
    for (link, cols) in &inst.colliders {
        let g: rp::InteractionGroups = if ee_links.contains(link) {
            spec.end_effector_groups.into()
        } else {
            spec.rig_groups.into()
        };
        for c in cols {
            if let Some(co) = world.colliders.get_mut(*c) {
                co.set_collision_groups(g);
            }
        }
    }
    let links = link_entities
        .iter()
        .filter_map(|(n, e)| inst.links.get(n).map(|h| (*h, *e)))
        .collect();
    let ch = match &spec.channel {
        Some(n) => inst.channels.iter().position(|c| &c.name == n),
        None => (!inst.channels.is_empty()).then_some(0),
    }
    .ok_or_else(|| invalid(spec, "channel", "", "rig has no such channel".into()))?;
    let sensor = inst.channels[ch].sensor.clone();
    let others = inst
        .channels
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != ch)
        .map(|(_, c)| c.sensor.clone())
        .collect();
    let tool = inst
        .channels
        .iter()
        .flat_map(|c| c.sensor.colliders.iter().copied())
        .collect();
    Ok(RigWorld {
        world,
        links,
        proxies: ProxySet::new(tool),
        max_step,
        clock: None,
        rig_steps: Vec::new(),
        pending: Some((inst.system, sensor, others)),
    })
}

/// The URDF's `<visual>` elements of every link (boxes, cylinders, spheres).
/// `robot` is the one urdf-rs parse the loader kept (`RigDescription::urdf`).
fn link_visuals(robot: &urdf_rs::Robot, links: &[(String, Entity)]) -> Vec<LinkVisual> {
    let colour = |m: &Option<urdf_rs::Material>| -> [f32; 4] {
        let m = match m {
            Some(m) => m,
            None => return [0.6, 0.6, 0.6, 1.0],
        };
        let c = m.color.clone().or_else(|| {
            robot
                .materials
                .iter()
                .find(|r| r.name == m.name)
                .and_then(|r| r.color.clone())
        });
        c.map_or([0.6, 0.6, 0.6, 1.0], |c| c.rgba.map(|v| v as f32))
    };
    let mut out = Vec::new();
    for l in &robot.links {
        let Some(&(_, entity)) = links.iter().find(|(n, _)| *n == l.name) else {
            continue;
        };
        for v in &l.visual {
            let shape = match &v.geometry {
                urdf_rs::Geometry::Box { size } => VisualShape::Box {
                    size: Vec3::new(size[0] as f32, size[1] as f32, size[2] as f32),
                },
                urdf_rs::Geometry::Cylinder { radius, length } => VisualShape::Cylinder {
                    radius: *radius as f32,
                    length: *length as f32,
                },
                urdf_rs::Geometry::Sphere { radius } => VisualShape::Sphere {
                    radius: *radius as f32,
                },
                _ => continue,
            };
            let [x, y, z] = *v.origin.xyz;
            let [r, p, yaw] = *v.origin.rpy;
            // URDF rpy: R = Rz(yaw)·Ry(pitch)·Rx(roll).
            let rot = Quat::from_euler(EulerRot::ZYX, yaw as f32, p as f32, r as f32);
            out.push(LinkVisual {
                link: entity,
                origin: Transform::from_xyz(x as f32, y as f32, z as f32).with_rotation(rot),
                shape,
                rgba: colour(&v.material),
            });
        }
    }
    out
}
