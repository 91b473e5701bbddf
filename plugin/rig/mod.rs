//! Rig loading: a URDF file describing the master and slave cylinders as prismatic joints, plus
//! the `<pneumatic_circuit>` extension element describing the pneumatic network and the
//! teleoperation channels.
//!
//! This module parses and validates only ([`urdf::load_rig_str`], [`urdf::load_rig_file`]); it
//! does not touch Rapier. A [`RigDescription`] that loads here carries the one urdf-rs parse
//! of its text ([`urdf::UrdfDocument`]), safe to hand to `rapier3d_urdf::UrdfRobot::from_robot`
//! (every joint references existing links, every value is checked), and its [`RigDescription::circuit`] passes
//! [`crate::pneumatics::CircuitSpec::validate`].
//!
//! Shipped rigs: `urdf/teleop_5m.urdf` (the paper's rig, embedded as
//! [`urdf::DEFAULT_RIG_URDF`]) and `urdf/teleop_15m.urdf` (the same with 15 m lines).

pub mod axis_lock;
pub mod build;
pub mod error;
pub mod gate;
pub mod urdf;

pub use error::RigError;
pub use urdf::{
    load_rig_file, load_rig_str, ChannelSpec, JointInfo, JointKind, LinkInfo, RigDescription,
    UrdfDocument, DEFAULT_RIG_LABEL, DEFAULT_RIG_URDF, MAX_DEPTH,
};
