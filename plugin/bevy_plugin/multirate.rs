//! Multirate stepping in Bevy ([`RigStepping::Multirate`], the default): the rig's 1 kHz loop
//! inside the game's fixed step.
//!
//! Each rig owns a [`RigWorld`]: a Rapier world holding its bodies, joints (multibody by default)
//! and, for the length of one game step, proxies of the game colliders near its end effectors
//! ([`crate::coupling::multirate`]). In every fixed step, between bevy_rapier's `SyncBackend`
//! and `StepSimulation`, [`step_rig_worlds`]:
//!
//! 1. mirrors the game colliders near the tool into the rig's world (fixed, kinematic or
//!    dynamic proxies at their game state);
//! 2. takes `N` rig steps of `T/N` (the largest ≤ `max_step` that nests in the game step `T`):
//!    the same bracket as the headless runner — [`PneumaticSystem::pre_step`], every channel's
//!    operator load ([`crate::scenario::operator`]: a script evaluated at each rig step, or the
//!    live input held over the game step), Rapier's step, [`PneumaticSystem::post_step`], the
//!    operator's end of step — metering the momentum the tool gives each proxy;
//! 3. hands that momentum to the game's dynamic bodies as a force over the game's step, and
//!    sets the game-side link bodies (kinematic sensors) to follow the rig.
//!
//! After bevy_rapier's step, [`finish_rig_worlds`] takes the forces back. The readouts are the
//! rig's state at the end of the game step; [`RigWorld::rig_steps`] has every rig step's.

use super::components::*;
use super::systems::{
    channel_readout, context_of, mirror, operator_config, other_config, TeleopVectors,
};
use crate::coupling::multirate::{ProxySet, WorldClock};
use crate::coupling::{ContactSensor, PneumaticSystem};
use bevy::prelude::*;
use bevy_rapier3d::plugin::context::{
    DefaultRapierContext, RapierContextColliders, RapierContextEntityLink, RapierRigidBodySet,
};
use bevy_rapier3d::plugin::{RapierConfiguration, TimestepMode};
use rapier3d::prelude as rp;

/// The rig's own Rapier world ([`RigStepping::Multirate`]; module docs).
#[derive(Component)]
pub struct RigWorld {
    /// The rig's bodies, joints and colliders, and the proxies of the current game step.
    pub world: rp::PhysicsWorld,
    /// Each link's body in [`Self::world`] with its entity in the game world.
    pub links: Vec<(rp::RigidBodyHandle, Entity)>,
    /// Proxies of the game's colliders near the end effectors.
    pub proxies: ProxySet,
    /// Largest rig step \[s\].
    pub max_step: f64,
    /// How the rig's steps nest in the game's (set at binding).
    pub clock: Option<WorldClock>,
    /// The driven channel's readout after each rig step of the last game step.
    pub rig_steps: Vec<TeleopReadout>,
    /// The system and sensors until binding.
    pub(crate) pending: Option<(PneumaticSystem, ContactSensor, Vec<ContactSensor>)>,
}

/// The game's fixed step \[s\] as bevy_rapier will take it.
fn game_dt(mode: Option<&TimestepMode>, time: &Time<Fixed>) -> f64 {
    match mode {
        Some(TimestepMode::Fixed { dt, substeps }) => *dt as f64 / (*substeps).max(1) as f64,
        _ => time.timestep().as_secs_f64(),
    }
}

/// The master cylinder of each channel: the driven one and the others, in
/// [`TeleopRig::others`] order.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Masters {
    pub(crate) main: usize,
    pub(crate) others: Vec<usize>,
}

impl Masters {
    pub(crate) fn of(desc: &TeleopRig) -> Self {
        Self {
            main: desc.channel.master,
            others: desc.others.iter().map(|c| c.master).collect(),
        }
    }
}

/// One rig step of `dt` \[s\] from `t` in `w`: [`PneumaticSystem::pre_step`], every channel's
/// operator load (`ops`: the driven channel's configuration and the others'), Rapier's step,
/// [`PneumaticSystem::post_step`], the operators' end of step. The headless runner's bracket.
pub(crate) fn rig_step(
    w: &mut rp::PhysicsWorld,
    st: &mut TeleopRigState,
    masters: &Masters,
    (main, others): (
        Option<&crate::scenario::config::OperatorConfig>,
        &[Option<crate::scenario::config::OperatorConfig>],
    ),
    hand: &crate::pneumatics::HandParams,
    (t, dt): (f64, f64),
) {
    let sys = &mut st.system;
    sys.set_step(dt);
    sys.pre_step(
        &w.integration_parameters,
        &mut w.bodies,
        &mut w.impulse_joints,
        &mut w.multibody_joints,
    );
    let (f, jump) = st.operator.load(sys, hand, main, masters.main, t);
    sys.add_rod_load(
        &mut w.bodies,
        &mut w.impulse_joints,
        &mut w.multibody_joints,
        masters.main,
        f,
        jump,
        0.0,
        0.0,
    );
    for (k, &m) in masters.others.iter().enumerate() {
        let cfg = others.get(k).and_then(Option::as_ref);
        let (f, jump) = st.others[k].load(sys, hand, cfg, m, t);
        sys.add_rod_load(
            &mut w.bodies,
            &mut w.impulse_joints,
            &mut w.multibody_joints,
            m,
            f,
            jump,
            0.0,
            0.0,
        );
    }
    w.step();
    sys.post_step(&w.bodies, &w.impulse_joints, &w.multibody_joints);
    st.operator.end(sys, hand, main, masters.main, (t, dt));
    for (k, &m) in masters.others.iter().enumerate() {
        let cfg = others.get(k).and_then(Option::as_ref);
        st.others[k].end(sys, hand, cfg, m, (t, dt));
    }
}

/// Sets the game-side link bodies `links` (kinematic sensors) to follow the rig's bodies in
/// `world` over the game's step (bevy_rapier writes the transforms back).
pub(crate) fn follow_rig(
    links: &[(rp::RigidBodyHandle, Entity)],
    world: &rp::PhysicsWorld,
    game: &mut RapierRigidBodySet,
) {
    for (h, e) in links {
        let (Some(rb), Some(&gh)) = (world.bodies.get(*h), game.entity2body().get(e)) else {
            continue;
        };
        let pose = *rb.position();
        let gh: rp::RigidBodyHandle = gh;
        if let Some(g) = game.bodies.get_mut(gh) {
            g.set_next_kinematic_position(pose);
        }
    }
}

/// Binds every multirate rig not yet bound: the clock from the game's fixed step, gravity from
/// its Rapier configuration, the hand's stable step checked against the rig's step.
#[allow(clippy::type_complexity)]
pub fn bind_rig_worlds(
    mut commands: Commands,
    mut rigs: Query<
        (Entity, &TeleopRig, &mut RigWorld, Option<&HandParameters>),
        (Without<TeleopRigState>, Without<TeleopBindError>),
    >,
    timestep: Option<Res<TimestepMode>>,
    fixed: Res<Time<Fixed>>,
    ctx_links: Query<&RapierContextEntityLink>,
    default_ctx: Query<Entity, With<DefaultRapierContext>>,
    configs: Query<&RapierConfiguration>,
) {
    for (entity, rig, mut rw, hand) in &mut rigs {
        let ctx = context_of(rig, &ctx_links, &default_ctx);
        let Some(config) = ctx.and_then(|c| configs.get(c).ok()) else {
            continue;
        };
        let Some((sys, sensor, others)) = rw.pending.take() else {
            continue;
        };
        let t = game_dt(timestep.as_deref(), &fixed);
        let Some(clock) = WorldClock::new(t, rw.max_step) else {
            let e = TeleopBindError::UnstableStep {
                robot: rig.robot_name.clone(),
                dt: t,
                limit: rw.max_step,
            };
            commands.entity(entity).insert(e);
            continue;
        };
        let dt = clock.rig_dt();
        let m_rod = sys
            .generators
            .get(rig.channel.master)
            .map_or(f64::NAN, |g| {
                g.rod_mass(&rw.world.bodies, &rw.world.colliders)
            });
        let hand = hand.map_or_else(crate::pneumatics::HandParams::fpmc2013, |h| h.0.clone());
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
        rw.world.gravity = config.gravity;
        rw.world.integration_parameters.dt = dt as rp::Real;
        rw.clock = Some(clock);
        let x_m = sys.positions()[rig.channel.master];
        let others_ops = rig
            .others
            .iter()
            .map(|c| OperatorState::at(sys.positions()[c.master]))
            .collect();
        let mut state = TeleopRigState::new(sys, sensor, x_m, others_ops);
        state.other_sensors = others;
        commands.entity(entity).insert(state);
    }
}

/// Steps every bound multirate rig through one game step (module docs).
// The game step's three stages (mirror, the rig's steps with every
// channel's operator, hand back and follow) over one rig's components, in the order they must
// happen.
#[allow(clippy::type_complexity)]
pub fn step_rig_worlds(
    mut rigs: Query<(
        &TeleopRig,
        &mut TeleopRigState,
        &mut RigWorld,
        (&OperatorInput, &HandParameters),
        (
            Option<&ScriptedOperator>,
            Option<&ScriptedChannels>,
            Option<&ChannelInputs>,
            Option<&super::haptic::HapticDeviceLink>,
        ),
        (
            &mut TeleopReadout,
            Option<&mut ChannelReadouts>,
            Option<&mut TeleopForceVectors>,
        ),
        (&mut Cylinders, &mut Valves, &mut Lines, &mut Controllers),
    )>,
    ctx_links: Query<&RapierContextEntityLink>,
    default_ctx: Query<Entity, With<DefaultRapierContext>>,
    mut contexts: Query<(
        &mut RapierRigidBodySet,
        &RapierContextColliders,
        &RapierConfiguration,
    )>,
) {
    for (desc, mut st, mut rw, (input, hand), scripts, outs, mirrors) in &mut rigs {
        let ctx = context_of(desc, &ctx_links, &default_ctx);
        let Some(Ok((mut game_bodies, game_colliders, config))) = ctx.map(|c| contexts.get_mut(c))
        else {
            continue;
        };
        let Some(clock) = rw.clock else { continue };
        if !config.physics_pipeline_active {
            continue;
        }
        let (script, other_scripts, other_inputs, haptic) = scripts;
        if haptic.is_some_and(|h| h.core.is_some()) {
            continue; // a device's real-time thread steps this rig (super::haptic)
        }
        let st = &mut *st;
        let rw = &mut *rw;
        let big_t = clock.world_dt;
        let dt = clock.rig_dt();
        rw.proxies.sync(
            &mut rw.world,
            &game_bodies.bodies,
            &game_colliders.colliders,
            big_t as rp::Real,
            |_| false,
        );
        // Every channel's operator for this game step: a script is evaluated at each rig step,
        // a live input is held from the game step's start.
        let t0 = st.time;
        let main = operator_config(script.map(|s| s.config()).as_ref(), input, t0);
        let others: Vec<_> = desc
            .others
            .iter()
            .map(|c| other_config(other_scripts, other_inputs, &c.name, t0))
            .collect();
        let model: &crate::pneumatics::HandParams = hand;
        rw.rig_steps.clear();
        let masters = Masters::of(desc);
        for j in 0..clock.substeps {
            let t = t0 + j as f64 * dt;
            rig_step(
                &mut rw.world,
                st,
                &masters,
                (main.as_ref(), &others),
                model,
                (t, dt),
            );
            rw.proxies.after_rig_step(&rw.world);
            let w = &rw.world;
            let r = channel_readout(
                &st.system,
                &desc.channel,
                &st.sensor,
                st.operator.last,
                t + dt,
                &w.narrow_phase,
                &w.integration_parameters,
                Some(&rw.proxies.meter),
            );
            rw.rig_steps.push(r);
        }
        st.time = t0 + big_t;
        st.steps += 1;
        // The tool's momentum to the game's bodies over the game's step; the game's copy of the
        // rig follows (kinematic, so bevy_rapier writes the transforms back).
        rw.proxies
            .apply_forces(&mut game_bodies.bodies, big_t as rp::Real);
        follow_rig(&rw.links, &rw.world, &mut game_bodies);
        let (mut readout, other_readouts, vectors) = outs;
        let w = &rw.world;
        let vecs = TeleopVectors::read(
            desc,
            st,
            &w.narrow_phase,
            &w.integration_parameters,
            Some(&rw.proxies.meter),
        );
        *readout = vecs.main;
        if let Some(mut o) = other_readouts {
            o.0 = vecs.others;
        }
        if let Some(mut v) = vectors {
            *v = vecs.vectors;
        }
        let (mut cyl, mut valves, mut lines, mut ctrls) = mirrors;
        mirror(&st.system, &mut cyl, &mut valves, &mut lines, &mut ctrls);
    }
}

/// After bevy_rapier's step: takes back the forces [`step_rig_worlds`] put on the game's bodies.
pub fn finish_rig_worlds(
    mut rigs: Query<(
        &TeleopRig,
        &mut RigWorld,
        Option<&super::haptic::HapticDeviceLink>,
    )>,
    ctx_links: Query<&RapierContextEntityLink>,
    default_ctx: Query<Entity, With<DefaultRapierContext>>,
    mut contexts: Query<&mut RapierRigidBodySet>,
) {
    for (desc, mut rw, haptic) in &mut rigs {
        let ctx = context_of(desc, &ctx_links, &default_ctx);
        if let Some(Ok(mut bodies)) = ctx.map(|c| contexts.get_mut(c)) {
            match haptic.and_then(|h| h.core.as_ref()) {
                Some(core) => {
                    if let Ok(mut core) = core.lock() {
                        core.proxies.remove_forces(&mut bodies.bodies);
                    }
                }
                None => rw.proxies.remove_forces(&mut bodies.bodies),
            }
        }
    }
}
