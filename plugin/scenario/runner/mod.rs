//! The headless scenario runner: builds the Rapier world, the rig, the obstacles and the
//! operator from a [`Scenario`], steps them, and records a [`TraceRow`] per output period.
//!
//! Per physics step `Δt`:
//! 1. [`PneumaticSystem::pre_step`] (pressure force at the kick time, implicit gas spring;
//!    `docs/coupling.md`);
//! 2. the operator's force on the master rod (hand spring–damper or direct rod force), explicit
//!    at the kick time and the rod's predicted kick state ([`PneumaticSystem::add_rod_load`]);
//! 3. Rapier's step;
//! 4. [`PneumaticSystem::post_step`] (network integrated along the piston path), the
//!    force-driven hand mass advanced along the master's path, and the end effector's contact
//!    force read from the contact impulses ([`crate::coupling::contact`]).

use super::config::{Drive, Fault, FaultKind, Obstacle, OperatorConfig, ScenarioConfig, SlaveMode};
use super::error::ScenarioError;
use super::operator::OperatorState;
use super::trace::TraceRow;
use crate::coupling::multirate::{ProxySet, WorldClock};
use crate::coupling::PneumaticSystem;
use crate::pneumatics::params::{ParamLister, ParamRow, ParamSetter, ParamVisitor, Source};
use crate::pneumatics::{CircuitSpec, HandParams};
use crate::rig::build::{build_rig, ChannelInstance, RigInstance};
use crate::rig::urdf::{load_rig_file, load_rig_str, RigDescription, DEFAULT_RIG_URDF};
use rapier3d::prelude::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Largest scenario file read \[bytes\] (16 MiB; a scenario is a few kilobytes).
pub const MAX_SCENARIO_FILE_BYTES: u64 = 16 << 20;

/// The default scenario (5 m rig, slave pushed against a wall), embedded.
pub const DEFAULT_SCENARIO_TOML: &str = include_str!("../../../assets/scenarios/wall_5m.toml");

/// Smallest accepted `pneumatic_substep` \[s\]: 1 µs, 250 times below the default 0.25 ms and
/// far below the 0.05 ms at which the accuracy study finds no further change
/// (`docs/performance.md`). A smaller bound only multiplies the RK4 sub-steps per physics step
/// (1e-300 s would make the first step never return).
pub const MIN_PNEUMATIC_SUBSTEP: f64 = 1e-6;

mod faults;
mod limits;
pub mod mesh;
pub(crate) mod obstacles;
mod reference;
mod simulation;
mod spec;

pub use limits::{MAX_CONTACT_DAMPING_RATIO, MAX_CONTACT_FREQUENCY, MAX_SOLVER_ITERATIONS};
pub use simulation::{GameWorld, Simulation};
pub use spec::Scenario;
