//! The names most programs need, in one import: `use pneumatic_teleop::prelude::*;`.
//!
//! - models and parameters: [`CircuitSpec`], [`Network`], [`NetworkState`], [`HandParams`],
//!   [`fpmc2013`], [`Source`];
//! - the Rapier coupling: [`PneumaticSystem`], [`PrismaticForceGenerator`],
//!   [`PrismaticJointHandle`], [`CouplingScheme`], [`ContactSensor`];
//! - rigs and scenarios: [`load_rig_file`], [`load_rig_str`], [`build_rig`], [`JointMode`],
//!   [`RigError`], [`Scenario`], [`Simulation`], [`ScenarioError`], [`TraceRow`], [`Summary`];
//! - the Rapier-free reference: [`RigReference`], [`ReferenceDrive`], [`ReferenceLoad`],
//!   [`compare_with_reference`];
//! - with the feature `bevy`: the plugin, its sets and components
//!   ([`crate::bevy_plugin`]).

pub use crate::coupling::{
    ContactSensor, CouplingScheme, PneumaticSystem, PrismaticForceGenerator, PrismaticJointHandle,
};
pub use crate::pneumatics::{fpmc2013, CircuitSpec, HandParams, Network, NetworkState, Source};
pub use crate::reference::{ReferenceDrive, ReferenceLoad, RigReference};
pub use crate::rig::build::{build_rig, JointMode};
pub use crate::rig::{load_rig_file, load_rig_str, RigError};
pub use crate::scenario::{
    compare_with_reference, Scenario, ScenarioError, Simulation, Summary, TraceRow,
};

#[cfg(feature = "bevy")]
pub use crate::bevy_plugin::{
    spawn_teleop_rig, OperatorInput, PneumaticTeleopPlugin, PneumaticTeleopSystems,
    ScriptedOperator, TeleopReadout, TeleopRig, TeleopRigSpec,
};
