//! Components and their reflected state: the rig, the operator's input, the hand parameters and
//! the read-only mirrors of the pneumatic state (cylinders, valves, lines, controllers) and of
//! the transparency figures ([`TeleopReadout`]).
//!
//! All quantities are SI; pressures are absolute \[Pa\]. Cylinder coordinates follow docs/model.md:
//! `x ∈ [0, l_cyl]` \[m\] from the chamber-1 end; forces are positive along the cylinder's +x axis.

use crate::coupling::PneumaticSystem;
use crate::pneumatics::Network;
use crate::scenario::config::{Drive, OperatorConfig, Profile};
use bevy::prelude::*;

/// One cylinder of a spawned rig: the network cylinder index, the entity carrying its prismatic
/// joint (the rod link) and the joint coordinate at `x = 0`.
#[derive(Clone, Debug, PartialEq, Reflect)]
pub struct RigCylinder {
    /// Cylinder name in the circuit.
    pub name: String,
    /// Rod link entity; it carries the bevy_rapier [`bevy_rapier3d::prelude::ImpulseJoint`].
    pub joint_entity: Entity,
    /// Barrel link entity (the joint's parent).
    pub barrel_entity: Entity,
    /// Stroke `l_cyl` \[m\].
    pub stroke: f64,
    /// Joint coordinate at cylinder coordinate `x = 0` (the lower limit) \[m\].
    pub q_min: f64,
}

/// Indices of the driven teleoperation channel in the network.
#[derive(Clone, Debug, PartialEq, Reflect)]
pub struct RigChannel {
    /// Channel name.
    pub name: String,
    /// Master cylinder index.
    pub master: usize,
    /// Slave cylinder index.
    pub slave: usize,
    /// Controller index, if any.
    pub controller: Option<usize>,
    /// Node indices `[master 1, master 2, slave 1, slave 2]`.
    pub nodes: [usize; 4],
    /// End-effector link entity.
    pub end_effector: Entity,
    /// Collider entities of the end effector (children of [`Self::end_effector`]).
    pub end_effector_colliders: Vec<Entity>,
}

/// A pneumatic teleoperation rig spawned by [`super::spawn_teleop_rig`]: lives on the rig's root
/// entity. The link entities are separate top-level entities owned by bevy_rapier (one per URDF
/// link, see [`RigLink`]).
///
/// This is the rig's description. The plugin binds the pneumatic system to bevy_rapier's bodies
/// and joints at the first fixed step after bevy_rapier has created them, and then inserts
/// [`TeleopRigState`] on the same entity — or [`TeleopBindError`] if the joints cannot carry the
/// cylinders. A rig is either unbound (neither), bound (the state) or failed (the error): there is
/// no half-bound rig to check for.
#[derive(Component)]
pub struct TeleopRig {
    /// Robot name from the URDF.
    pub robot_name: String,
    /// Link entities in URDF order, with their names.
    pub links: Vec<(String, Entity)>,
    /// Cylinders in network order.
    pub cylinders: Vec<RigCylinder>,
    /// The driven channel.
    pub channel: RigChannel,
    /// The rig's other channels (multi-axis rigs; empty for one channel), in rig order, each
    /// driven by its entry of [`ChannelInputs`] and read out in [`ChannelReadouts`].
    pub others: Vec<RigChannel>,
    /// The compiled network the binding couples to the joints.
    pub network: Network,
    /// Maximum RK4 sub-step of the network integrator \[s\] (applied at binding), if overridden.
    pub pneumatic_substep: Option<f64>,
}

impl TeleopRig {
    /// Entity of the link named `name`.
    pub fn link(&self, name: &str) -> Option<Entity> {
        self.links.iter().find(|(n, _)| n == name).map(|(_, e)| *e)
    }
}

/// The bound rig's running state, inserted beside [`TeleopRig`] when the plugin binds it.
#[derive(Component, Clone, Debug)]
pub struct TeleopRigState {
    /// The coupled system (the same [`PneumaticSystem`] as the headless runner).
    pub system: PneumaticSystem,
    /// Contact sensor on the end effector's colliders.
    pub sensor: crate::coupling::ContactSensor,
    /// Simulated time since binding \[s\] (sum of the Rapier step lengths).
    pub time: f64,
    /// Fixed steps taken since binding.
    pub steps: u64,
    /// Master cylinder coordinate at binding \[m\]: the default base of hand-position scripts.
    pub x_master_initial: f64,
    /// The driven channel's operator.
    pub(crate) operator: OperatorState,
    /// The other channels' operators, as [`TeleopRig::others`].
    pub(crate) others: Vec<OperatorState>,
    /// The other channels' contact sensors (their end effectors' colliders), as
    /// [`TeleopRig::others`].
    pub(crate) other_sensors: Vec<crate::coupling::ContactSensor>,
}

pub use crate::scenario::operator::OperatorState;

impl TeleopRigState {
    /// A state for `system` just bound, the master at `x_m` \[m\], hand at rest there.
    pub(crate) fn new(
        system: PneumaticSystem,
        sensor: crate::coupling::ContactSensor,
        x_m: f64,
        others: Vec<OperatorState>,
    ) -> Self {
        Self {
            others,
            other_sensors: Vec::new(),
            system,
            sensor,
            time: 0.0,
            steps: 0,
            x_master_initial: x_m,
            operator: OperatorState::at(x_m),
        }
    }
}

/// Why a rig could not be bound, inserted beside [`TeleopRig`] instead of [`TeleopRigState`].
#[derive(Component, Clone, Debug, PartialEq, thiserror::Error)]
pub enum TeleopBindError {
    /// A joint bevy_rapier created cannot carry the named cylinder.
    #[error("rig `{robot}`, cylinder `{cylinder}`: {source}")]
    Joint {
        /// Robot name.
        robot: String,
        /// Cylinder name.
        cylinder: String,
        /// What the coupling found.
        #[source]
        source: crate::coupling::CouplingError,
    },
    /// The fixed physics step is above the rig's stable step (`scenario::divergence`: the
    /// explicit hand spring and damper on the master rod).
    #[error(
        "rig `{robot}`: the physics step {dt} s is above the stable step {limit:.4} s of its hand \
         coupling; run physics at a higher rate"
    )]
    UnstableStep {
        /// Robot name.
        robot: String,
        /// The physics step \[s\].
        dt: f64,
        /// The largest stable step \[s\].
        limit: f64,
    },
    /// The joints were found but the system could not sample them.
    #[error("rig `{robot}`: the pneumatic system could not read its {count} joints")]
    System {
        /// Robot name.
        robot: String,
        /// Number of cylinders.
        count: usize,
    },
}

/// Marks an entity as one link of a rig.
#[derive(Component, Clone, Debug, PartialEq, Reflect)]
#[reflect(Component)]
pub struct RigLink {
    /// The rig's root entity (carrying [`TeleopRig`]).
    pub rig: Entity,
    /// URDF link name.
    pub name: String,
}

/// Marks a collider entity of a rig link (a child of the link entity).
#[derive(Component, Clone, Debug, PartialEq, Reflect)]
#[reflect(Component)]
pub struct RigCollider {
    /// The rig's root entity.
    pub rig: Entity,
    /// Whether this collider belongs to the end effector (its contacts are measured).
    pub end_effector: bool,
}

/// What the operator does to the master, set by game code, input handling or
/// [`ScriptedOperator`]. Read once per fixed step, before Rapier's step.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Reflect)]
#[reflect(Component)]
pub enum OperatorInput {
    /// The hand is at `x_h` \[m\] (cylinder coordinate of the master) moving at `v_h` [m/s]; the
    /// master feels `F = k_h·(x_h − x_m) + B_h·(v_h − v_m)` (docs/model.md eq. 1).
    HandPosition {
        /// Hand position \[m\], master cylinder coordinate.
        x_h: f64,
        /// Hand velocity [m/s].
        v_h: f64,
    },
    /// A muscle force \[N\] on the hand mass `m_h`, which grips the master through the hand
    /// spring–damper.
    HandForce {
        /// Muscle force \[N\] along +x.
        force: f64,
    },
    /// A force \[N\] directly on the master rod (no hand dynamics; paper Fig. 11).
    RodForce {
        /// Force \[N\] along +x.
        force: f64,
    },
    /// Hands off: no force on the master (the default).
    #[default]
    Released,
}

/// The operator's hand on this rig: the core [`HandParams`](crate::pneumatics::HandParams)
/// (`m_h` \[kg\], `B_h` [N·s/m], `k_h` [N/m], each with its source; docs/model.md eq. 1),
/// wrapped as a component. Defaults are the `fpmc2013` values; edit it like the model
/// (`hand.0.stiffness.value = 800.0`, or build it with the setters:
/// `HandParameters(HandParams::fpmc2013().stiffness(800.0))`).
#[derive(Component, Clone, Debug, PartialEq, Reflect)]
#[reflect(Component)]
pub struct HandParameters(pub crate::pneumatics::HandParams);

impl Default for HandParameters {
    fn default() -> Self {
        Self(crate::pneumatics::HandParams::fpmc2013())
    }
}

impl std::ops::Deref for HandParameters {
    type Target = crate::pneumatics::HandParams;
    fn deref(&self) -> &Self::Target {
        &self.0
    }
}

/// A scripted operator for headless use: drives [`OperatorInput`] from a scenario
/// [`Profile`] (same semantics as the headless runner: `drive` picks what the profile is, hand
/// position profiles default to the master position at binding, force profiles to 0).
#[derive(Component, Clone, Debug, PartialEq)]
pub struct ScriptedOperator {
    /// What the profile drives.
    pub drive: Drive,
    /// The time profile (m or N).
    pub profile: Profile,
    /// Optional extra force profile \[N\] on the master rod (added to whatever `drive` gives).
    pub disturbance: Option<Profile>,
}

impl ScriptedOperator {
    /// The script as an operator configuration (the runner's `[operator]` table).
    pub fn config(&self) -> OperatorConfig {
        OperatorConfig {
            drive: self.drive,
            profile: self.profile.clone(),
            disturbance: self.disturbance.clone(),
        }
    }
}

/// Scripted operators of a multi-axis rig's other channels ([`TeleopRig::others`]), by channel
/// name (the runner's `[drives.<channel>]`); a scripted channel ignores its [`ChannelInputs`]
/// entry.
#[derive(Component, Clone, Debug, Default, PartialEq)]
pub struct ScriptedChannels(pub Vec<(String, OperatorConfig)>);

impl ScriptedChannels {
    /// The script of channel `name`, if any.
    pub fn get(&self, name: &str) -> Option<&OperatorConfig> {
        self.0.iter().find(|(n, _)| n == name).map(|(_, c)| c)
    }
}

/// How a rig steps inside the game's fixed step (chosen per rig: [`super::TeleopRigSpec`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RigStepping {
    /// The rig in a Rapier world of its own ([`super::multirate::RigWorld`]), stepped at the
    /// largest step ≤ `max_step` \[s\] that nests in the game's fixed step (64 Hz, 1 ms: 16 steps
    /// of 0.977 ms), with `joints`; the game's colliders near the end effectors are mirrored into
    /// it and the tool's momentum goes back to the game's bodies (`docs/bevy.md`). The rig's
    /// entities in the game world are kinematic sensors that follow it. The default.
    Multirate {
        /// Largest rig step \[s\] (default 1 ms).
        max_step: f64,
        /// Joint representation in the rig's world (default multibody: `docs/bevy.md`).
        joints: crate::rig::build::JointMode,
    },
    /// The rig's bodies and impulse joints in the game's own Rapier world, one Rapier step per
    /// fixed step: right only when the game's fixed step is the rig's (≈ 1 kHz;
    /// `docs/coupling.md` gives the errors at 60 Hz).
    GameStep,
}

impl Default for RigStepping {
    fn default() -> Self {
        Self::Multirate {
            max_step: 1e-3,
            joints: crate::rig::build::JointMode::Multibody,
        }
    }
}

/// What the operator feels and what the slave touches, updated after every fixed step.
/// Forces \[N\] along each cylinder's +x; positions are cylinder coordinates \[m\].
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Reflect)]
#[reflect(Component)]
pub struct TeleopReadout {
    /// Simulated time since binding \[s\].
    pub time: f64,
    /// Force the operator's hand (or the rod-force drive) put on the master rod during the last
    /// step: what the operator feels \[N\].
    pub felt_force: f64,
    /// Force the slave end effector exerts on the environment \[N\], from the contact impulses
    /// (bias-corrected, see [`crate::coupling::contact`]).
    pub contact_force: f64,
    /// Whether the end effector touches anything.
    pub in_contact: bool,
    /// Hand position used for the last step \[m\].
    pub x_hand: f64,
    /// Master position \[m\].
    pub x_master: f64,
    /// Slave position \[m\].
    pub x_slave: f64,
    /// Master velocity [m/s].
    pub v_master: f64,
    /// Slave velocity [m/s].
    pub v_slave: f64,
    /// Master chamber 1 pressure [Pa abs].
    pub p_master_1: f64,
    /// Master chamber 2 pressure [Pa abs].
    pub p_master_2: f64,
    /// Slave chamber 1 pressure [Pa abs].
    pub p_slave_1: f64,
    /// Slave chamber 2 pressure [Pa abs].
    pub p_slave_2: f64,
    /// Pneumatic force on the slave rod during the last step \[N\].
    pub slave_rod_force: f64,
    /// Total gas mass in the network \[kg\].
    pub gas_mass: f64,
}

/// Contact force \[N\] above which a HUD should call it contact (0.1 N: Rapier keeps
/// speculative contacts carrying no force within its prediction distance, so the contact flag
/// alone says "near", not "pushing").
pub const CONTACT_DISPLAY_THRESHOLD_N: f64 = 0.1;

impl TeleopReadout {
    /// Whether the end effector touches something with more than `threshold` \[N\] of contact
    /// force (see [`CONTACT_DISPLAY_THRESHOLD_N`]).
    pub fn in_contact_above(&self, threshold: f64) -> bool {
        self.in_contact && self.contact_force.abs() > threshold
    }
}

/// The operator of one of the rig's other channels ([`TeleopRig::others`]).
#[derive(Clone, Debug, Default, PartialEq, Reflect)]
pub struct ChannelInput {
    /// Channel name.
    pub channel: String,
    /// What the operator does to that channel's master (its cylinder coordinate, +x along its
    /// joint axis).
    pub input: OperatorInput,
}

/// The operators of the rig's other channels, one per [`TeleopRig::others`] entry in that order
/// (spawned [`OperatorInput::Released`]); set them like [`OperatorInput`]. An entry whose
/// `channel` does not match leaves that channel released.
#[derive(Component, Clone, Debug, Default, PartialEq, Reflect)]
#[reflect(Component)]
pub struct ChannelInputs(pub Vec<ChannelInput>);

impl ChannelInputs {
    /// The input of channel `name`, if the rig has it.
    pub fn get_mut(&mut self, name: &str) -> Option<&mut OperatorInput> {
        self.0
            .iter_mut()
            .find(|c| c.channel == name)
            .map(|c| &mut c.input)
    }
}

/// One other channel's figures.
#[derive(Clone, Debug, Default, PartialEq, Reflect)]
pub struct ChannelReadout {
    /// Channel name.
    pub channel: String,
    /// Its figures, as [`TeleopReadout`] for the driven channel.
    pub readout: TeleopReadout,
}

/// The other channels' figures, as [`TeleopRig::others`], updated after every fixed step.
#[derive(Component, Clone, Debug, Default, PartialEq, Reflect)]
#[reflect(Component)]
pub struct ChannelReadouts(pub Vec<ChannelReadout>);

/// The felt and contact forces of all channels as world vectors, updated after every fixed
/// step: `F_felt = Σ_c f_felt,c·a_m,c`, `F_contact = Σ_c f_contact,c·a_s,c` with `a` each joint's
/// world axis (`scenario::vector`).
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Reflect)]
#[reflect(Component)]
pub struct TeleopForceVectors {
    /// What the operator feels, world frame \[N\].
    pub felt: Vec3,
    /// What the tool exerts on the environment, world frame \[N\].
    pub contact: Vec3,
    /// `|F_felt − F_contact| / |F_contact|` (NaN below 0.01 N of contact).
    pub transparency_error: f32,
}

/// State of one cylinder.
#[derive(Clone, Debug, Default, PartialEq, Reflect)]
pub struct CylinderState {
    /// Name.
    pub name: String,
    /// Coordinate `x` \[m\].
    pub x: f64,
    /// Velocity [m/s].
    pub v: f64,
    /// Chamber 1 pressure [Pa abs].
    pub p1: f64,
    /// Chamber 2 pressure [Pa abs].
    pub p2: f64,
    /// Pneumatic force on the rod during the last step (explicit + implicit) \[N\].
    pub force: f64,
    /// Gas-spring stiffness handed to Rapier this step [N/m].
    pub stiffness: f64,
}

/// State of one valve.
#[derive(Clone, Debug, Default, PartialEq, Reflect)]
pub struct ValveState {
    /// Name.
    pub name: String,
    /// Relative spool position `x_v ∈ [−1, 1]` (> 0: supply → chamber).
    pub spool: f64,
    /// Held input voltage \[V\].
    pub voltage: f64,
    /// Mass flow into the port [kg/s].
    pub mass_flow: f64,
}

/// State of one line.
#[derive(Clone, Debug, Default, PartialEq, Reflect)]
pub struct LineState {
    /// Name.
    pub name: String,
    /// Mass flow `from → to` [kg/s].
    pub mass_flow: f64,
    /// Pressure at the `from` end [Pa abs].
    pub p_from: f64,
    /// Pressure at the `to` end [Pa abs].
    pub p_to: f64,
}

/// State of one stiffness controller.
#[derive(Clone, Debug, Default, PartialEq, Reflect)]
pub struct ControllerState {
    /// Name.
    pub name: String,
    /// Whether it drives its valves.
    pub enabled: bool,
    /// Inner gain `K_p` [V/Pa].
    pub kp: f64,
    /// Outer gain `K_s` [N/m].
    pub ks: f64,
    /// Bias pressure `P_eq` [Pa abs].
    pub p_eq: f64,
    /// Sample period \[s\].
    pub period: f64,
}

/// Read-only mirror of every cylinder's state, on the rig entity, updated after every step.
#[derive(Component, Clone, Debug, Default, PartialEq, Reflect)]
#[reflect(Component)]
pub struct Cylinders(pub Vec<CylinderState>);

/// Read-only mirror of every valve's state.
#[derive(Component, Clone, Debug, Default, PartialEq, Reflect)]
#[reflect(Component)]
pub struct Valves(pub Vec<ValveState>);

/// Read-only mirror of every line's state.
#[derive(Component, Clone, Debug, Default, PartialEq, Reflect)]
#[reflect(Component)]
pub struct Lines(pub Vec<LineState>);

/// Read-only mirror of every controller's state. To switch a controller, use
/// [`TeleopRigState::system`]'s `network.set_controller_enabled`.
#[derive(Component, Clone, Debug, Default, PartialEq, Reflect)]
#[reflect(Component)]
pub struct Controllers(pub Vec<ControllerState>);

/// Shape of one URDF `<visual>` element (URDF conventions: a cylinder's axis is its local z).
#[derive(Clone, Copy, Debug, PartialEq, Reflect)]
pub enum VisualShape {
    /// Box with full side lengths \[m\].
    Box {
        /// Side lengths along local x, y, z \[m\].
        size: Vec3,
    },
    /// Cylinder along local z.
    Cylinder {
        /// Radius \[m\].
        radius: f32,
        /// Length \[m\].
        length: f32,
    },
    /// Sphere.
    Sphere {
        /// Radius \[m\].
        radius: f32,
    },
}

/// One visual element of a link.
#[derive(Clone, Debug, PartialEq, Reflect)]
pub struct LinkVisual {
    /// The link entity it belongs to.
    pub link: Entity,
    /// Pose relative to the link frame.
    pub origin: Transform,
    /// The shape.
    pub shape: VisualShape,
    /// Linear RGBA colour from the URDF material (grey if none).
    pub rgba: [f32; 4],
}

/// The rig's URDF visuals (boxes, cylinders, spheres; meshes are skipped), resolved to link
/// entities. Render-agnostic: the `bevy_render` feature's visuals plugin turns them into meshes.
#[derive(Component, Clone, Debug, Default, PartialEq, Reflect)]
#[reflect(Component)]
pub struct RigVisuals(pub Vec<LinkVisual>);
