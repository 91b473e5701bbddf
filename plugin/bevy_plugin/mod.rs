//! Bevy plugin (cargo feature `bevy`): the pneumatic teleoperation rig as a drop-in beside
//! bevy_rapier3d's `RapierPhysicsPlugin`.
//!
//! ```no_run
//! use bevy::prelude::*;
//! use bevy_rapier3d::prelude::*;
//! use pneumatic_teleop::bevy_plugin::{spawn_teleop_rig, PneumaticTeleopPlugin, TeleopRigSpec};
//!
//! App::new()
//!     .add_plugins(MinimalPlugins)
//!     .add_plugins(TransformPlugin)
//!     .add_plugins(RapierPhysicsPlugin::<NoUserData>::default().in_fixed_schedule())
//!     .add_plugins(PneumaticTeleopPlugin::default()) // the game's fixed rate (64 Hz default)
//!     .add_systems(Startup, |mut commands: Commands| {
//!         let spec = TeleopRigSpec::default_rig().unwrap();
//!         spawn_teleop_rig(&mut commands, &spec).unwrap();
//!     })
//!     .run();
//! ```
//!
//! - [`spawn::spawn_teleop_rig`] spawns a URDF rig as one bevy_rapier entity per link with its
//!   child colliders; with the default [`RigStepping::Multirate`] the links are kinematic
//!   sensors following the rig's own Rapier world ([`multirate::RigWorld`]), with
//!   [`RigStepping::GameStep`] ordinary bodies and impulse joints in the game's world;
//! - [`multirate`] runs the rig's 1 kHz loop inside each game fixed step against proxies of the
//!   game's colliders near its end effectors (`docs/bevy.md`); [`systems`] runs the library's
//!   [`crate::coupling::PneumaticSystem`] around bevy_rapier's own step (game-step rigs); both
//!   in the sets [`PneumaticTeleopSystems`];
//! - [`haptic`]: a force-feedback device on its own thread ([`HapticDevice`],
//!   [`HapticDeviceLink`]), the rig stepping in real time; [`input`]: mouse, keys and gamepad
//!   ([`TeleopInputPlugin`], [`TeleopInputMap`]); [`assets`]: rigs and scenarios as assets with
//!   hot reload ([`TeleopAssetsPlugin`], [`TeleopRigSource`]);
//! - [`components`] holds the operator input ([`OperatorInput`] for the driven channel,
//!   [`ChannelInputs`] for every other channel of a multi-axis rig, [`ScriptedOperator`]), hand
//!   parameters and the readable figures ([`TeleopReadout`], [`ChannelReadouts`],
//!   [`TeleopForceVectors`] — felt and contact forces as world vectors —, [`Cylinders`],
//!   [`Valves`], [`Lines`], [`Controllers`]);
//! - `visuals` (feature `bevy_render`): meshes from the URDF visuals, force arrows and
//!   pressure-coloured lines.
//!
//! # Schedule
//! bevy_rapier's sets run chained in the physics schedule (`FixedUpdate` with
//! `in_fixed_schedule()`): `SyncBackend → StepSimulation → Writeback`. This plugin puts
//! [`PneumaticTeleopSystems::PreStep`] after `SyncBackend` (bodies and joints exist and game
//! changes are applied) and before `StepSimulation`, and [`PneumaticTeleopSystems::PostStep`]
//! after `StepSimulation` and before `Writeback`. By default it keeps the game's `Time<Fixed>`
//! and sets bevy_rapier's `TimestepMode::Fixed { dt: that period, substeps: 1 }`;
//! [`PneumaticTeleopPlugin::with_rate`] sets both to a rate of its own. A multirate rig takes
//! its own steps (≤ 1 ms) inside each game step whatever the rate; a game-step rig needs one
//! Rapier step per fixed step (the network is integrated over exactly the step Rapier took) and
//! is only accurate at ≈ 1 kHz (`docs/coupling.md`).
//!
//! # bevy_rapier's messages
//! bevy_rapier3d 0.36 inserts the `Messages<CollisionEvent>` and `Messages<ContactForceEvent>`
//! resources without registering them, so Bevy never clears them (they grow without bound)
//! unless `add_message` ran *before* `RapierPhysicsPlugin` was added. This plugin registers
//! both with Bevy's message registry in its `build`, whichever order the two plugins are added
//! in (`tests/bevy_plugin.rs` checks both orders). Do not also call `add_message` for them
//! yourself *after* adding `RapierPhysicsPlugin` (it would be a no-op anyway); calling it
//! *before* both plugins makes them cleared twice per frame (readers see them for one frame).
//!
//! # Limitations
//! Multirate: the game's bodies touch the rig only near its end effectors (the rest is a sensor
//! in the game's world); tool friction is not handed back; a live input is held linearly over
//! the game step (`docs/bevy.md`). Game step: impulse joints only, one Rapier step per fixed
//! step (substeps = 1). Both: the rig's links must not be moved by game code while it runs
//! (move the whole rig by respawning).

pub mod assets;
pub mod components;
pub mod haptic;
pub mod input;
pub mod multirate;
pub mod spawn;
pub mod systems;
#[cfg(feature = "bevy_render")]
pub mod visuals;

pub use assets::{RigAsset, RigSourceAsset, ScenarioAsset, TeleopAssetsPlugin, TeleopRigSource};
pub use components::*;
pub use haptic::{
    HandSample, HapticDevice, HapticDeviceLink, HapticDeviceLost, HapticError, HapticFeedback,
    LoopbackHand,
};
pub use input::{HandControl, HandInputMode, TeleopInputMap, TeleopInputPlugin};
pub use spawn::{spawn_teleop_rig, TeleopRigSpec, END_EFFECTOR_GROUP, RIG_GROUP};

use bevy::app::{App, FixedUpdate, Plugin};
use bevy::ecs::intern::Interned;
use bevy::ecs::message::{MessageRegistry, Messages};
use bevy::ecs::schedule::{IntoScheduleConfigs, ScheduleLabel, SystemSet};
use bevy::prelude::{Fixed, Time};
use bevy_rapier3d::pipeline::{CollisionEvent, ContactForceEvent};
use bevy_rapier3d::plugin::{PhysicsSet, TimestepMode};

/// The plugin's system sets, in the physics schedule.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PneumaticTeleopSystems {
    /// Binding, scripted operators and [`crate::coupling::PneumaticSystem::pre_step`] with the
    /// operator's force: after `PhysicsSet::SyncBackend`, before `PhysicsSet::StepSimulation`.
    PreStep,
    /// [`crate::coupling::PneumaticSystem::post_step`], contact force and readouts: after
    /// `PhysicsSet::StepSimulation`, before `PhysicsSet::Writeback`.
    PostStep,
}

/// Adds the pneumatic teleoperation systems beside bevy_rapier's `RapierPhysicsPlugin` (which
/// must run in the same schedule, normally `in_fixed_schedule()`).
pub struct PneumaticTeleopPlugin {
    /// Fixed-step rate \[Hz\]; `Some` sets `Time<Fixed>` and bevy_rapier's `TimestepMode::Fixed`.
    /// `None` (the default) keeps the game's own `Time<Fixed>` (Bevy's default is 64 Hz) and
    /// sets bevy_rapier's `TimestepMode::Fixed` to its period with one substep, since the
    /// coupling is second order and stable at a game's rate (`docs/coupling.md`: at 1/60 s
    /// slow motions are within 3 %, 1 ms gives 0.04 %; choose the rate for the accuracy).
    pub fixed_hz: Option<f64>,
    /// Schedule bevy_rapier runs in (default `FixedUpdate`).
    pub schedule: Interned<dyn ScheduleLabel>,
}

impl Default for PneumaticTeleopPlugin {
    fn default() -> Self {
        Self {
            fixed_hz: None,
            schedule: FixedUpdate.intern(),
        }
    }
}

impl PneumaticTeleopPlugin {
    /// The plugin at `hz` \[Hz\] fixed steps.
    pub fn with_rate(hz: f64) -> Self {
        Self {
            fixed_hz: Some(hz),
            ..Default::default()
        }
    }
}

/// Registers `Messages<M>` with Bevy's message registry (so that it is cleared every frame),
/// unless it is already there because `add_message` ran before bevy_rapier inserted it.
fn register_rapier_message<M: bevy::ecs::message::Message>(app: &mut App) {
    if app.world().contains_resource::<Messages<M>>() {
        // Inserted by RapierPhysicsPlugin::build with `insert_resource`: never registered.
        MessageRegistry::register_message::<M>(app.world_mut());
    } else {
        // RapierPhysicsPlugin comes later: its `insert_resource` replaces the value of this
        // registered resource, which stays registered.
        app.add_message::<M>();
    }
}

impl Plugin for PneumaticTeleopPlugin {
    fn finish(&self, app: &mut App) {
        if self.fixed_hz.is_none() {
            // The game's fixed period, read once all plugins are built.
            let dt = app
                .world()
                .get_resource::<Time<Fixed>>()
                .map_or(1.0 / 64.0, |t| t.timestep().as_secs_f32());
            app.insert_resource(TimestepMode::Fixed { dt, substeps: 1 });
        }
    }

    fn build(&self, app: &mut App) {
        register_rapier_message::<ContactForceEvent>(app);
        register_rapier_message::<CollisionEvent>(app);
        app.add_message::<haptic::HapticDeviceLost>();
        if let Some(hz) = self.fixed_hz {
            app.insert_resource(Time::<Fixed>::from_hz(hz));
            app.insert_resource(TimestepMode::Fixed {
                dt: (1.0 / hz) as f32,
                substeps: 1,
            });
        }
        app.register_type::<RigLink>()
            .register_type::<RigCollider>()
            .register_type::<OperatorInput>()
            .register_type::<ChannelInputs>()
            .register_type::<ChannelReadouts>()
            .register_type::<TeleopForceVectors>()
            .register_type::<HandParameters>()
            .register_type::<TeleopReadout>()
            .register_type::<Cylinders>()
            .register_type::<Valves>()
            .register_type::<Lines>()
            .register_type::<Controllers>()
            .register_type::<RigVisuals>();
        app.configure_sets(
            self.schedule,
            PneumaticTeleopSystems::PreStep
                .after(PhysicsSet::SyncBackend)
                .before(PhysicsSet::StepSimulation),
        );
        app.configure_sets(
            self.schedule,
            PneumaticTeleopSystems::PostStep
                .after(PhysicsSet::StepSimulation)
                .before(PhysicsSet::Writeback),
        );
        app.add_systems(
            self.schedule,
            (
                systems::bind_rigs,
                multirate::bind_rig_worlds,
                systems::drive_scripts,
                systems::pre_step,
                multirate::step_rig_worlds,
                haptic::start_haptic_links,
                haptic::sync_haptic_rigs,
            )
                .chain()
                .in_set(PneumaticTeleopSystems::PreStep),
        );
        app.add_systems(
            self.schedule,
            (systems::post_step, multirate::finish_rig_worlds)
                .chain()
                .in_set(PneumaticTeleopSystems::PostStep),
        );
    }
}
