//! A force-feedback device closing the loop at its own rate ([`HapticDevice`],
//! [`HapticDeviceLink`]): the rig steps in real time on a thread of its own, independent of the
//! game's frames, reading the device's latest hand sample at every rig step and publishing what
//! the operator feels; the game's frames only exchange the proxies with it.
//!
//! Three parties (issue 24; docs/bevy.md, "A haptic device"):
//!
//! - **the device thread** calls [`HapticDevice::cycle`] at the device's own rate with the
//!   latest [`HapticFeedback`] (the felt force per channel along each master axis \[N\] and as a
//!   world vector) and stores the [`HandSample`] it returns (each channel's
//!   [`OperatorInput`]);
//! - **the rig thread** takes rig steps of `dt` (the multirate rig's step, ≤ 1 ms) paced by the
//!   wall clock: at each, the latest hand sample is each channel's live input
//!   ([`crate::scenario::operator::live`]); a late thread catches up at most
//!   [`MAX_CATCH_UP`] steps, so device or scheduler jitter changes when steps are taken, never
//!   their length;
//! - **the game's fixed step** ([`sync_haptic_rigs`]) hands the momentum the tool gave the
//!   proxies since the last frame to the game's bodies, mirrors the game's colliders for the
//!   next interval, and copies the rig's state into the rig's components.
//!
//! A device that returns an error, or gives no sample for [`HapticDeviceLink::timeout`] (the
//! device thread stalled or the device was lost), sends the rig to its passive fallback: every
//! controller off (the paper's passive mode) and every hand released; the game gets a
//! [`HapticDeviceLost`] message once. [`LoopbackHand`] is a simulated hand (mass, spring to an
//! intended position, damper) for tests and for running without hardware.
//!
//! # Limitations
//! Momentum is conserved between the two worlds as in [`super::multirate`]; the kinematic and
//! dynamic proxies move over the real-time interval between two game frames as over one game
//! step. The rig thread holds the rig's lock for one rig step at a time (≈ 10–30 µs).

use super::components::*;
use super::multirate::{follow_rig, rig_step, Masters, RigWorld};
use super::systems::{context_of, mirror, TeleopVectors};
use crate::coupling::multirate::ProxySet;
use crate::scenario::config::{Drive, OperatorConfig};
use crate::scenario::operator::live;
use bevy::ecs::message::{Message, MessageWriter};
use bevy::prelude::*;
use bevy_rapier3d::plugin::context::{
    DefaultRapierContext, RapierContextColliders, RapierContextEntityLink, RapierRigidBodySet,
};
use rapier3d::prelude as rp;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Most rig steps a late rig thread takes at once to catch up with the wall clock; beyond that
/// it drops the lag (the rig runs slower than real time rather than in bursts).
pub const MAX_CATCH_UP: usize = 5;

/// What the device is told every cycle.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HapticFeedback {
    /// Rig time of the latest rig step \[s\].
    pub time: f64,
    /// Force on each channel's master rod from the hand \[N\] along the master's +x (the driven
    /// channel first, then [`TeleopRig::others`]): what the operator feels.
    pub felt: Vec<f64>,
    /// The felt force of all channels as a world vector \[N\].
    pub felt_vector: Vec3,
    /// Each channel's master coordinate \[m\].
    pub x_master: Vec<f64>,
    /// Whether the rig is in its passive fallback.
    pub fallback: bool,
}

/// The operator's hand as the device reads it: one input per channel (the driven channel
/// first, then [`TeleopRig::others`]; missing entries are released).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HandSample(pub Vec<OperatorInput>);

/// Why a device stopped.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum HapticError {
    /// The device is gone (unplugged, driver error).
    #[error("haptic device lost: {0}")]
    Lost(String),
}

/// A force-feedback device driver, called on its own thread.
pub trait HapticDevice: Send + 'static {
    /// One device cycle: show the operator `feedback`, return the hand's state (`None`: no new
    /// sample this cycle) or an error if the device is gone.
    fn cycle(&mut self, feedback: &HapticFeedback) -> Result<Option<HandSample>, HapticError>;
    /// The device's cycle period (default 1 ms).
    fn period(&self) -> Duration {
        Duration::from_millis(1)
    }
}

/// The game is told once when a rig's device stalls or is lost and the rig falls back to its
/// passive mode.
#[derive(Message, Clone, Debug, PartialEq)]
pub struct HapticDeviceLost {
    /// The rig's root entity.
    pub rig: Entity,
    /// Rig time of the fallback \[s\].
    pub time: f64,
    /// Why.
    pub reason: String,
}

/// What the rig thread and the game share.
pub(crate) struct HapticCore {
    world: rp::PhysicsWorld,
    state: TeleopRigState,
    pub(crate) proxies: ProxySet,
    masters: Masters,
    hand: crate::pneumatics::HandParams,
    controllers: Vec<usize>,
    dt: f64,
    inputs: Vec<OperatorInput>,
    /// Rig steps since the last game frame.
    steps_since_sync: usize,
    feedback: HapticFeedback,
    fallback: Option<String>,
    reported: bool,
}

impl HapticCore {
    /// One rig step with the channels' live inputs.
    fn step(&mut self) {
        let t = self.state.time;
        let cfg = |i: &OperatorInput| -> Option<OperatorConfig> {
            match *i {
                OperatorInput::HandPosition { x_h, v_h } => {
                    Some(live(Drive::HandPosition, x_h, v_h, t))
                }
                OperatorInput::HandForce { force } => Some(live(Drive::HandForce, force, 0.0, t)),
                OperatorInput::RodForce { force } => Some(live(Drive::RodForce, force, 0.0, t)),
                OperatorInput::Released => None,
            }
        };
        let input = |k: usize| self.inputs.get(k).copied().unwrap_or_default();
        let main = cfg(&input(0));
        let others: Vec<_> = (0..self.masters.others.len())
            .map(|k| cfg(&input(k + 1)))
            .collect();
        rig_step(
            &mut self.world,
            &mut self.state,
            &self.masters,
            (main.as_ref(), &others),
            &self.hand,
            (t, self.dt),
        );
        self.proxies.after_rig_step(&self.world);
        self.state.time = t + self.dt;
        self.steps_since_sync += 1;
        let sys = &self.state.system;
        let mut felt = vec![self.state.operator.last.0];
        felt.extend(self.state.others.iter().map(|o| o.last.0));
        let masters: Vec<usize> = std::iter::once(self.masters.main)
            .chain(self.masters.others.iter().copied())
            .collect();
        let felt_vector = masters.iter().zip(&felt).fold(Vec3::ZERO, |v, (m, f)| {
            let a = sys.end[*m].axis;
            v + a * *f as f32
        });
        self.feedback = HapticFeedback {
            time: self.state.time,
            x_master: masters.iter().map(|m| sys.positions()[*m]).collect(),
            felt,
            felt_vector,
            fallback: self.fallback.is_some(),
        };
    }

    /// The passive fallback: every controller off, every hand released.
    fn fall_back(&mut self, reason: String) {
        if self.fallback.is_some() {
            return;
        }
        for &c in &self.controllers {
            self.state.system.network.set_controller_enabled(c, false);
        }
        self.inputs
            .iter_mut()
            .for_each(|i| *i = OperatorInput::Released);
        self.fallback = Some(reason);
    }
}

/// The device's latest sample and when it came.
#[derive(Default)]
struct Sample {
    hand: Option<HandSample>,
    at: Option<Instant>,
    lost: Option<String>,
}

/// A haptic device attached to a multirate rig (insert it on the rig's root entity). The plugin
/// starts the device and rig threads once the rig is bound; dropping the component stops them.
#[derive(Component)]
pub struct HapticDeviceLink {
    /// No sample for this long (or a device error) sends the rig to its passive fallback
    /// (default 50 ms).
    pub timeout: Duration,
    device: Mutex<Option<Box<dyn HapticDevice>>>,
    pub(crate) core: Option<Arc<Mutex<HapticCore>>>,
    stop: Arc<AtomicBool>,
    threads: Vec<std::thread::JoinHandle<()>>,
}

impl HapticDeviceLink {
    /// A link to `device`.
    pub fn new(device: impl HapticDevice) -> Self {
        Self {
            timeout: Duration::from_millis(50),
            device: Mutex::new(Some(Box::new(device))),
            core: None,
            stop: Arc::new(AtomicBool::new(false)),
            threads: Vec::new(),
        }
    }

    /// Whether the rig is in its passive fallback.
    pub fn in_fallback(&self) -> bool {
        self.core
            .as_ref()
            .and_then(|c| c.lock().ok().map(|c| c.fallback.is_some()))
            .unwrap_or(false)
    }
}

impl Drop for HapticDeviceLink {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

/// Starts the threads of every bound rig with a [`HapticDeviceLink`] not yet started: the rig's
/// world, state and proxies move into the shared core.
pub fn start_haptic_links(
    mut rigs: Query<(
        &TeleopRig,
        &TeleopRigState,
        &mut RigWorld,
        &mut HapticDeviceLink,
        &HandParameters,
    )>,
) {
    for (desc, state, mut rw, mut link, hand) in &mut rigs {
        if link.core.is_some() {
            continue;
        }
        let Some(clock) = rw.clock else { continue };
        let Some(mut device) = link.device.lock().ok().and_then(|mut d| d.take()) else {
            continue;
        };
        let controllers = std::iter::once(desc.channel.controller)
            .chain(desc.others.iter().map(|c| c.controller))
            .flatten()
            .collect();
        let world = std::mem::replace(&mut rw.world, rp::PhysicsWorld::new());
        let proxies = std::mem::replace(&mut rw.proxies, ProxySet::new(Vec::new()));
        let core = Arc::new(Mutex::new(HapticCore {
            world,
            state: state.clone(),
            proxies,
            masters: Masters::of(desc),
            hand: hand.0.clone(),
            controllers,
            dt: clock.rig_dt(),
            inputs: Vec::new(),
            steps_since_sync: 0,
            feedback: HapticFeedback::default(),
            fallback: None,
            reported: false,
        }));
        let sample = Arc::new(Mutex::new(Sample::default()));
        // The device thread: cycles at the device's rate with the latest feedback.
        let (c, s, stop) = (core.clone(), sample.clone(), link.stop.clone());
        let period = device.period();
        link.threads.push(std::thread::spawn(move || {
            while !stop.load(Ordering::Relaxed) {
                let next = Instant::now() + period;
                let fb = c.lock().map(|c| c.feedback.clone()).unwrap_or_default();
                let r = device.cycle(&fb);
                if let Ok(mut s) = s.lock() {
                    match r {
                        Ok(Some(h)) => {
                            s.hand = Some(h);
                            s.at = Some(Instant::now());
                        }
                        Ok(None) => {}
                        Err(e) => {
                            s.lost = Some(e.to_string());
                            return;
                        }
                    }
                }
                std::thread::sleep(next.saturating_duration_since(Instant::now()));
            }
        }));
        // The rig thread: rig steps paced by the wall clock.
        let (c, s, stop) = (core.clone(), sample, link.stop.clone());
        let timeout = link.timeout;
        let dt = Duration::from_secs_f64(clock.rig_dt());
        link.threads.push(std::thread::spawn(move || {
            let start = Instant::now();
            let mut taken: u64 = 0;
            while !stop.load(Ordering::Relaxed) {
                let due = (start.elapsed().as_secs_f64() / dt.as_secs_f64()) as u64;
                let mut n = due.saturating_sub(taken) as usize;
                if n > MAX_CATCH_UP {
                    taken = due - MAX_CATCH_UP as u64;
                    n = MAX_CATCH_UP;
                }
                for _ in 0..n {
                    let (hand, stale) = match s.lock() {
                        Ok(s) => {
                            let stale = match (&s.lost, s.at) {
                                (Some(e), _) => Some(e.clone()),
                                (None, Some(at)) if at.elapsed() > timeout => {
                                    Some(format!("no hand sample for {:?}", at.elapsed()))
                                }
                                (None, None) if start.elapsed() > timeout => {
                                    Some("the device never answered".into())
                                }
                                _ => None,
                            };
                            (s.hand.clone(), stale)
                        }
                        Err(_) => (None, Some("device state poisoned".into())),
                    };
                    let Ok(mut core) = c.lock() else { return };
                    match stale {
                        Some(reason) => core.fall_back(reason),
                        None if core.fallback.is_none() => {
                            if let Some(h) = hand {
                                core.inputs = h.0;
                            }
                        }
                        None => {}
                    }
                    core.step();
                    taken += 1;
                }
                std::thread::sleep(dt / 4);
            }
        }));
        link.core = Some(core);
    }
}

/// Every game step, for each started [`HapticDeviceLink`]: the tool's momentum since the last
/// frame to the game's bodies (as a force over the game's step), the game's colliders mirrored
/// for the next interval, the rig's state copied into its components, and [`HapticDeviceLost`]
/// once on a fallback.
#[allow(clippy::type_complexity)]
pub fn sync_haptic_rigs(
    mut rigs: Query<(
        Entity,
        &TeleopRig,
        &mut TeleopRigState,
        &RigWorld,
        &HapticDeviceLink,
        (
            &mut TeleopReadout,
            Option<&mut ChannelReadouts>,
            Option<&mut TeleopForceVectors>,
        ),
        (&mut Cylinders, &mut Valves, &mut Lines, &mut Controllers),
    )>,
    ctx_links: Query<&RapierContextEntityLink>,
    default_ctx: Query<Entity, With<DefaultRapierContext>>,
    mut contexts: Query<(&mut RapierRigidBodySet, &RapierContextColliders)>,
    mut lost: MessageWriter<HapticDeviceLost>,
) {
    for (entity, desc, mut st, rw, link, outs, mirrors) in &mut rigs {
        let (Some(core), Some(clock)) = (&link.core, rw.clock) else {
            continue;
        };
        let ctx = context_of(desc, &ctx_links, &default_ctx);
        let Some(Ok((mut bodies, colliders))) = ctx.map(|c| contexts.get_mut(c)) else {
            continue;
        };
        let Ok(mut core) = core.lock() else { continue };
        let core = &mut *core;
        let big_t = clock.world_dt as rp::Real;
        core.proxies.apply_forces(&mut bodies.bodies, big_t);
        core.proxies.sync(
            &mut core.world,
            &bodies.bodies,
            &colliders.colliders,
            big_t,
            |_| false,
        );
        follow_rig(&rw.links, &core.world, &mut bodies);
        let steps = st.steps;
        *st = core.state.clone();
        st.steps = steps + 1;
        core.steps_since_sync = 0;
        let w = &core.world;
        let vecs = TeleopVectors::read(
            desc,
            &st,
            &w.narrow_phase,
            &w.integration_parameters,
            Some(&core.proxies.meter),
        );
        let (mut readout, other_readouts, vectors) = outs;
        *readout = vecs.main;
        if let Some(mut o) = other_readouts {
            o.0 = vecs.others;
        }
        if let Some(mut v) = vectors {
            *v = vecs.vectors;
        }
        let (mut cyl, mut valves, mut lines, mut ctrls) = mirrors;
        mirror(&st.system, &mut cyl, &mut valves, &mut lines, &mut ctrls);
        if let (Some(reason), false) = (&core.fallback, core.reported) {
            core.reported = true;
            log::warn!("pneumatic_teleop: {reason}: rig in passive fallback");
            lost.write(HapticDeviceLost {
                rig: entity,
                time: core.state.time,
                reason: reason.clone(),
            });
        }
    }
}

/// A simulated operator's hand for tests and for running without hardware: a mass `m` \[kg\]
/// held by a spring `k` [N/m] and damper `b` [N·s/m] to an intended position `x_ref` \[m\] (one
/// per channel, master cylinder coordinates) and pushed back by what it feels:
/// `m·ẍ = k·(x_ref − x) − b·ẋ − F_felt`, integrated semi-implicitly over the wall-clock time
/// between cycles (jitter changes the step, not the model). Reports `HandPosition { x, ẋ }`.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopbackHand {
    /// Mass \[kg\].
    pub mass: f64,
    /// Spring to the intended position [N/m].
    pub stiffness: f64,
    /// Damper [N·s/m].
    pub damping: f64,
    /// Intended position per channel \[m\] (`None` until the first feedback: the master's).
    pub x_ref: Vec<Option<f64>>,
    /// Hand position and velocity per channel.
    pub state: Vec<(f64, f64)>,
    /// Stop answering after this many cycles (a stalled device; `None`: never).
    pub stall_after: Option<u64>,
    cycles: u64,
    last: Option<Instant>,
}

impl LoopbackHand {
    /// A hand of mass `mass` on a spring–damper `(stiffness, damping)` to `x_ref` per channel.
    pub fn new(mass: f64, stiffness: f64, damping: f64, x_ref: Vec<Option<f64>>) -> Self {
        Self {
            mass,
            stiffness,
            damping,
            x_ref,
            state: Vec::new(),
            stall_after: None,
            cycles: 0,
            last: None,
        }
    }
}

impl HapticDevice for LoopbackHand {
    fn cycle(&mut self, fb: &HapticFeedback) -> Result<Option<HandSample>, HapticError> {
        self.cycles += 1;
        if self.stall_after.is_some_and(|n| self.cycles > n) {
            // A stalled driver: blocks as a hung device would, until the link stops.
            std::thread::sleep(Duration::from_millis(20));
            return Ok(None);
        }
        if fb.x_master.is_empty() {
            return Ok(None); // the rig has not stepped yet
        }
        let now = Instant::now();
        let h = self.last.map_or(0.0, |l| (now - l).as_secs_f64().min(0.01));
        self.last = Some(now);
        if self.state.len() != fb.x_master.len() {
            self.state = fb.x_master.iter().map(|x| (*x, 0.0)).collect();
            self.x_ref.resize(fb.x_master.len(), None);
        }
        let mut out = Vec::with_capacity(self.state.len());
        for (k, (x, v)) in self.state.iter_mut().enumerate() {
            let x_ref = *self.x_ref[k].get_or_insert(fb.x_master[k]);
            let f = fb.felt.get(k).copied().unwrap_or(0.0);
            let a = (self.stiffness * (x_ref - *x) - self.damping * *v - f) / self.mass;
            *v += a * h;
            *x += *v * h;
            out.push(OperatorInput::HandPosition { x_h: *x, v_h: *v });
        }
        Ok(Some(HandSample(out)))
    }
}
