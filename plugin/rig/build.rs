//! Inserting a validated rig into a Rapier world and coupling its pneumatic circuit.
//!
//! The URDF bodies, colliders and joints are created by rapier3d-urdf's `UrdfRobot::from_robot`
//! from the robot urdf-rs read while loading ([`super::urdf::UrdfDocument`]; with
//! `squeeze_empty_fixed_links = false`, so link and joint indices keep matching their names),
//! after [`super::urdf`] has validated everything rapier3d-urdf would silently get wrong or
//! panic on. Each circuit cylinder becomes a [`PrismaticForceGenerator`] on its joint, and the
//! whole circuit a [`PneumaticSystem`].

use super::axis_lock::{lock_world_mounted, AxisLock};
use super::error::RigError;
use super::urdf::{ChannelSpec, JointKind, RigDescription};
use crate::coupling::{
    ContactSensor, PneumaticSystem, PrismaticForceGenerator, PrismaticJointHandle,
    SealFrictionJoint,
};
use crate::pneumatics::{CircuitSpec, CylinderSpec, Network};
use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};
use std::collections::HashMap;

/// Which Rapier joint representation to build the rig with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum JointMode {
    /// Maximal coordinates, constraint impulses (`ImpulseJointSet`).
    #[default]
    Impulse,
    /// Reduced coordinates (`MultibodyJointSet`): with the second-order coupling as accurate
    /// against the Rapier-free reference as impulse joints (`docs/coupling.md`), and, since
    /// world-mounted barrels are fixed bodies, about as cheap (`docs/performance.md`).
    Multibody,
}

/// One teleoperation channel of a built rig, resolved to indices and handles.
#[derive(Clone, Debug)]
pub struct ChannelInstance {
    /// Channel name.
    pub name: String,
    /// Master cylinder index in the network.
    pub master: usize,
    /// Slave cylinder index in the network.
    pub slave: usize,
    /// Controller index in the network, if any.
    pub controller: Option<usize>,
    /// Contact sensor on the end effector's colliders.
    pub sensor: ContactSensor,
    /// End-effector body.
    pub end_effector: RigidBodyHandle,
    /// Node indices `[master 1, master 2, slave 1, slave 2]`.
    pub nodes: [usize; 4],
    /// Line indices leaving master chamber 1 and master chamber 2, if any.
    pub lines: [Option<usize>; 2],
    /// Valve indices on master chamber 1 and master chamber 2, if any.
    pub valves: [Option<usize>; 2],
}

/// A rig inside a Rapier world.
#[derive(Clone, Debug)]
pub struct RigInstance {
    /// Body handle per link name.
    pub links: HashMap<String, RigidBodyHandle>,
    /// Collider handles per link name.
    pub colliders: HashMap<String, Vec<ColliderHandle>>,
    /// The coupled pneumatic system.
    pub system: PneumaticSystem,
    /// Channels.
    pub channels: Vec<ChannelInstance>,
    /// Joint representation used.
    pub mode: JointMode,
    /// The world-mounted prismatic joints held by locked body axes instead of locked joint rows
    /// (impulse joints; [`super::axis_lock`]).
    pub axis_locks: Vec<AxisLock>,
}

fn invalid(
    desc: &RigDescription,
    element: &str,
    name: &str,
    attribute: &str,
    msg: String,
) -> RigError {
    RigError::Invalid {
        file: desc.file.clone(),
        element: element.into(),
        name: name.into(),
        attribute: attribute.into(),
        message: msg,
    }
}

/// Records the body and collider handles of every link by name.
fn map_links(
    desc: &RigDescription,
    handles: &[rapier3d_urdf::UrdfLinkHandle],
    links: &mut HashMap<String, RigidBodyHandle>,
    colliders: &mut HashMap<String, Vec<ColliderHandle>>,
) {
    for (l, lh) in desc.links.iter().zip(handles) {
        links.insert(l.name.clone(), lh.body);
        colliders.insert(
            l.name.clone(),
            lh.colliders.iter().map(|c| c.handle).collect(),
        );
    }
}

/// Inserts `desc` into the given Rapier sets, with the pneumatic circuit `circuit` (normally
/// `desc.circuit`, possibly with scenario overrides applied), and sets every cylinder to the
/// coordinate `initial_x[name]` \[m\] (default: mid-stroke).
#[allow(clippy::too_many_arguments)]
pub fn build_rig(
    desc: &RigDescription,
    circuit: &CircuitSpec,
    mode: JointMode,
    initial_x: &HashMap<String, f64>,
    bodies: &mut RigidBodySet,
    colliders: &mut ColliderSet,
    impulse_joints: &mut ImpulseJointSet,
    multibody_joints: &mut MultibodyJointSet,
) -> Result<RigInstance, RigError> {
    build_rig_at(
        desc,
        circuit,
        mode,
        initial_x,
        Pose::IDENTITY,
        bodies,
        colliders,
        impulse_joints,
        multibody_joints,
    )
}

/// [`build_rig`] with the whole rig placed at `origin` (world pose of the URDF's world frame):
/// several rigs in one world (a fleet in a game, `benches/rig_step.rs`'s fleet group).
#[allow(clippy::too_many_arguments)]
pub fn build_rig_at(
    desc: &RigDescription,
    circuit: &CircuitSpec,
    mode: JointMode,
    initial_x: &HashMap<String, f64>,
    origin: Pose,
    bodies: &mut RigidBodySet,
    colliders: &mut ColliderSet,
    impulse_joints: &mut ImpulseJointSet,
    multibody_joints: &mut MultibodyJointSet,
) -> Result<RigInstance, RigError> {
    let network = Network::new(circuit).map_err(|source| RigError::Circuit {
        file: desc.file.clone(),
        source: Box::new(source),
    })?;
    let (links, link_colliders, joint_handles, axis_locks) = insert_robot(
        desc,
        origin,
        mode,
        bodies,
        colliders,
        impulse_joints,
        multibody_joints,
    )?;
    let mut generators = Vec::new();
    for c in &circuit.cylinders {
        generators.push(cylinder_generator(
            desc,
            c,
            initial_x,
            &links,
            &joint_handles,
            bodies,
            impulse_joints,
            multibody_joints,
        )?);
    }
    let system = PneumaticSystem::new(
        network,
        generators,
        bodies,
        impulse_joints,
        multibody_joints,
    )
    .ok_or_else(|| {
        invalid(
            desc,
            "pneumatic_circuit",
            "",
            "",
            "cannot read rig joints".into(),
        )
    })?;

    let channels = desc
        .channels
        .iter()
        .map(|ch| channel_instance(desc, circuit, ch, &system, &links, &link_colliders))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(RigInstance {
        links,
        colliders: link_colliders,
        system,
        channels,
        mode,
        axis_locks,
    })
}

/// Links held rigidly to the world (a root, or the child of a `fixed` joint whose parent is
/// one) become fixed bodies: the same physics — they cannot move either way — without a fixed
/// joint for the solver to hold them with (issue 17: the shipped rig's barrels cost 3/4 of the
/// step as dynamic bodies on fixed joints). A barrel carried by a moving link stays dynamic.
/// Impulse joints only (a multibody link cannot change its body type).
fn fix_world_mounted_links(
    desc: &RigDescription,
    links: &HashMap<String, RigidBodyHandle>,
    bodies: &mut RigidBodySet,
) {
    let is_child = |name: &str| desc.joints.iter().any(|j| j.child == name);
    let mut fixed: Vec<String> = desc
        .links
        .iter()
        .filter(|l| !is_child(&l.name))
        .map(|l| l.name.clone())
        .collect();
    let mut k = 0;
    while k < fixed.len() {
        let parent = fixed[k].clone();
        for j in &desc.joints {
            if j.parent == parent && j.kind == JointKind::Fixed && !fixed.contains(&j.child) {
                fixed.push(j.child.clone());
            }
        }
        k += 1;
    }
    for name in &fixed {
        if let Some(rb) = links.get(name).and_then(|h| bodies.get_mut(*h)) {
            if rb.is_dynamic() {
                rb.set_body_type(RigidBodyType::Fixed, true);
            }
        }
    }
}

/// Link name → body, link name → colliders, joint name → prismatic joint handle, the axis
/// locks made.
type Inserted = (
    HashMap<String, RigidBodyHandle>,
    HashMap<String, Vec<ColliderHandle>>,
    HashMap<String, PrismaticJointHandle>,
    Vec<AxisLock>,
);

/// Inserts the robot's links and joints (impulse or multibody) and maps them by name.
fn insert_robot(
    desc: &RigDescription,
    origin: Pose,
    mode: JointMode,
    bodies: &mut RigidBodySet,
    colliders: &mut ColliderSet,
    impulse_joints: &mut ImpulseJointSet,
    multibody_joints: &mut MultibodyJointSet,
) -> Result<Inserted, RigError> {
    let options = UrdfLoaderOptions {
        create_colliders_from_collision_shapes: true,
        create_colliders_from_visual_shapes: false,
        apply_imported_mass_props: true,
        enable_joint_collisions: false,
        make_roots_fixed: true,
        squeeze_empty_fixed_links: false,
        rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
        collider_blueprint: ColliderBuilder::default()
            .density(0.0)
            .friction(0.0)
            .friction_combine_rule(CoefficientCombineRule::Min),
        ..Default::default()
    };
    // The robot urdf-rs read while loading (`urdf::UrdfDocument`), not a second parse.
    let mut robot = UrdfRobot::from_robot(desc.urdf.robot(), options, std::path::Path::new("."));
    robot.append_transform(&origin);
    if robot.links.len() != desc.links.len() || robot.joints.len() != desc.joints.len() {
        return Err(invalid(
            desc,
            "robot",
            &desc.robot_name,
            "",
            "link/joint count changed while loading".into(),
        ));
    }
    let mut links = HashMap::new();
    let mut link_colliders = HashMap::new();
    let mut joint_handles: HashMap<String, PrismaticJointHandle> = HashMap::new();
    let mut axis_locks = Vec::new();
    match mode {
        JointMode::Impulse => {
            let h = robot.insert_using_impulse_joints(bodies, colliders, impulse_joints);
            map_links(desc, &h.links, &mut links, &mut link_colliders);
            for (j, jh) in desc.joints.iter().zip(&h.joints) {
                joint_handles.insert(j.name.clone(), PrismaticJointHandle::Impulse(jh.joint));
            }
            fix_world_mounted_links(desc, &links, bodies);
            let prismatic: Vec<ImpulseJointHandle> = desc
                .joints
                .iter()
                .zip(&h.joints)
                .filter(|(j, _)| j.kind == JointKind::Prismatic)
                .map(|(_, jh)| jh.joint)
                .collect();
            axis_locks = lock_world_mounted(&prismatic, bodies, impulse_joints);
        }
        JointMode::Multibody => {
            let h = robot.insert_using_multibody_joints(
                bodies,
                colliders,
                multibody_joints,
                UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
            );
            map_links(desc, &h.links, &mut links, &mut link_colliders);
            for (j, jh) in desc.joints.iter().zip(&h.joints) {
                if let Some(handle) = jh.joint {
                    joint_handles.insert(j.name.clone(), PrismaticJointHandle::Multibody(handle));
                }
            }
        }
    }

    Ok((links, link_colliders, joint_handles, axis_locks))
}

/// The force generator of cylinder `c`, its rod moved to `initial_x[c.name]` \[m\] (default
/// mid-stroke) together with every body below it in the tree.
#[allow(clippy::too_many_arguments)]
fn cylinder_generator(
    desc: &RigDescription,
    c: &CylinderSpec,
    initial_x: &HashMap<String, f64>,
    links: &HashMap<String, RigidBodyHandle>,
    joint_handles: &HashMap<String, PrismaticJointHandle>,
    bodies: &mut RigidBodySet,
    impulse_joints: &mut ImpulseJointSet,
    multibody_joints: &mut MultibodyJointSet,
) -> Result<PrismaticForceGenerator, RigError> {
    let info = desc.joint(&c.joint).ok_or_else(|| {
        invalid(
            desc,
            "cylinder",
            &c.name,
            "joint",
            format!("unknown joint `{}`", c.joint),
        )
    })?;
    let (q_min, _) = info.limit.ok_or_else(|| {
        invalid(
            desc,
            "joint",
            &info.name,
            "limit",
            "prismatic joint without <limit>".into(),
        )
    })?;
    let jh = *joint_handles.get(&c.joint).ok_or_else(|| {
        invalid(
            desc,
            "cylinder",
            &c.name,
            "joint",
            format!("joint `{}` was not created", c.joint),
        )
    })?;
    let mut g = PrismaticForceGenerator::new(jh, q_min, bodies, impulse_joints, multibody_joints)
        .map_err(|e| invalid(desc, "cylinder", &c.name, "joint", e.to_string()))?;
    let x0 = initial_x
        .get(&c.name)
        .copied()
        .unwrap_or(0.5 * c.stroke.value);
    if !(x0.is_finite() && (0.0..=c.stroke.value).contains(&x0)) {
        return Err(invalid(
            desc,
            "cylinder",
            &c.name,
            "initial position",
            format!("{x0} m is outside the stroke [0, {}] m", c.stroke.value),
        ));
    }
    let s = g
        .sample(bodies, impulse_joints, multibody_joints)
        .ok_or_else(|| {
            invalid(
                desc,
                "cylinder",
                &c.name,
                "joint",
                "cannot read joint".into(),
            )
        })?;
    let dq = (x0 + q_min - s.q) as Real;
    match jh {
        PrismaticJointHandle::Impulse(_) => {
            // Move the rod and everything below it in the tree.
            let mut stack = vec![info.child.clone()];
            while let Some(link) = stack.pop() {
                if let Some(rb) = links.get(&link).and_then(|h| bodies.get_mut(*h)) {
                    let t = rb.translation() + s.axis * dq;
                    rb.set_translation(t, true);
                }
                stack.extend(
                    desc.joints
                        .iter()
                        .filter(|j| j.parent == link)
                        .map(|j| j.child.clone()),
                );
            }
        }
        PrismaticJointHandle::Multibody(h) => {
            if let Some((mb, id)) = multibody_joints.get_mut(h) {
                if let Some(link) = mb.link_mut(id) {
                    link.joint
                        .apply_displacement(&[dq, 0.0, 0.0, 0.0, 0.0, 0.0]);
                }
                // The root's pose from its body (the rig's origin): Rapier's multibody starts
                // with an identity root and would put the whole rig back at the world origin.
                mb.forward_kinematics(bodies, true);
                mb.update_rigid_bodies(bodies, true);
            }
        }
    }
    if !c.seal_friction.is_none() {
        g.friction = Some(
            SealFrictionJoint::insert(
                jh,
                c.seal_friction.clone(),
                impulse_joints,
                multibody_joints,
            )
            .map_err(|e| invalid(desc, "cylinder", &c.name, "joint", e.to_string()))?,
        );
    }
    Ok(g)
}

/// Resolves channel `ch` to cylinder, controller, node, line and valve indices, its
/// end-effector body and contact sensor.
fn channel_instance(
    desc: &RigDescription,
    circuit: &CircuitSpec,
    ch: &ChannelSpec,
    system: &PneumaticSystem,
    links: &HashMap<String, RigidBodyHandle>,
    link_colliders: &HashMap<String, Vec<ColliderHandle>>,
) -> Result<ChannelInstance, RigError> {
    let cyl = |n: &str, attr: &str| {
        circuit.cylinder_index(n).ok_or_else(|| {
            invalid(
                desc,
                "channel",
                &ch.name,
                attr,
                format!("unknown cylinder `{n}`"),
            )
        })
    };
    let master = cyl(&ch.master, "master")?;
    let slave = cyl(&ch.slave, "slave")?;
    let controller = match &ch.controller {
        Some(n) => Some(
            circuit
                .controllers
                .iter()
                .position(|c| &c.name == n)
                .ok_or_else(|| {
                    invalid(
                        desc,
                        "channel",
                        &ch.name,
                        "controller",
                        format!("unknown controller `{n}`"),
                    )
                })?,
        ),
        None => None,
    };
    let ee = *links.get(&ch.end_effector).ok_or_else(|| {
        invalid(
            desc,
            "channel",
            &ch.name,
            "end_effector",
            format!("unknown link `{}`", ch.end_effector),
        )
    })?;
    let sensor = ContactSensor::new(
        link_colliders
            .get(&ch.end_effector)
            .cloned()
            .unwrap_or_default(),
    );
    let nm = system.network.cylinder_nodes(master);
    let ns = system.network.cylinder_nodes(slave);
    let node_name = |i: usize| circuit.nodes[i].name.as_str();
    let line_from = |n: usize| {
        circuit
            .lines
            .iter()
            .position(|l| l.from == node_name(n) || l.to == node_name(n))
    };
    let valve_on = |n: usize| circuit.valves.iter().position(|v| v.port == node_name(n));
    Ok(ChannelInstance {
        name: ch.name.clone(),
        master,
        slave,
        controller,
        sensor,
        end_effector: ee,
        nodes: [nm[0], nm[1], ns[0], ns[1]],
        lines: [line_from(nm[0]), line_from(nm[1])],
        valves: [valve_on(nm[0]), valve_on(nm[1])],
    })
}
