//! A pneumatic network coupled to the prismatic joints of a Rapier scene.
//!
//! One [`PneumaticSystem`] owns a [`Network`], its [`NetworkState`] and one
//! [`PrismaticForceGenerator`] per network cylinder. Each physics step is bracketed:
//!
//! 1. [`PneumaticSystem::pre_step`]: read every joint (`q_n`, Rapier's `q̇`), reset the user
//!    forces of all rig bodies, apply the predicted pressure force and hand the force's position
//!    and velocity dependence to Rapier's implicit joint spring (the scheme below);
//! 2. the caller adds operator loads ([`PneumaticSystem::add_rod_load`], evaluated at
//!    [`PneumaticSystem::kick_time`]) and steps Rapier;
//! 3. [`PneumaticSystem::post_step`]: read the joints again and integrate the network across the
//!    step along the linear piston path `q_n → q_n+1`, with its own RK4 sub-steps and the
//!    sampled controllers.
//!
//! The same calls drive the headless runner and the Bevy plugin.
//!
//! # The default scheme ([`CouplingScheme::Predicted`]), second order in the physics step
//! Rapier splits a step `Δt` into `n` sub-steps `h = Δt/n` (`num_solver_iterations`); each
//! sub-step adds the (constant) user force, solves the constraints (joint springs backward
//! Euler at `q_k+1 = q_k + h·v_k+1`) and moves the bodies with the new velocities. That is
//! symplectic Euler at `h` (velocities lag positions by `h/2`), second order when sub-step
//! `k`'s kick uses the force at `(t_k, q_k)`, `t_k = t_n + k·h`. The force on a rod is split:
//!
//! ```text
//! F_k ≈ F̄  −  K·(q_k − q_n)  −  (K·h/2)·(q̇_k+1 − v_n)  −  D·(q̇_k+1 − a·h/2)
//!            └ joint spring, trapezoidal in each sub-step ┘   └ joint damper ┘
//! F̄ = A_p·(P_1 − P_2)|_n + θΔt·A_p·R·T·(ṁ_1/V_1 − ṁ_2/V_2)|_n + F_load(t_n + θΔt, x̂, v̂)
//! θ = (n − 1)/(2n)      K = A_p²·(P_1/V_1 + P_2/V_2)      D = β
//! ```
//!
//! - time dependence (gas flow through valves and lines, the operator's drive) is taken at the
//!   mean kick time `t_n + θΔt` of the `n` sub-steps, the flow from the network's rates;
//! - the gas spring (position dependence) is Rapier's joint spring, re-evaluated every
//!   sub-step; its velocity term is halved (damping `−K·h/2`, trapezoidal rule, A-stable) and
//!   referred to the start rate `v_n`, so it averages to `O(K·h·Δt·a)`: no numerical damping
//!   in steady motion (the backward-Euler spring before issue 12 damped with `K·h`);
//! - friction is the joint damper, backward Euler on `q̇_k+1 = v(t_k + h/2)`; `+D·a·h/2` (the
//!   previous step's acceleration `a`) moves it back to the kick;
//! - operator loads ([`PneumaticSystem::add_rod_load`]) are explicit, evaluated at the kick
//!   time with the rod's predicted kick state `(x̂, v̂)` ([`PneumaticSystem::kick_state`]); a
//!   drive that jumps at `t_n` enters the first sub-step at half its jump.
//!
//! Stability: the gas spring is implicit in every sub-step (unconditionally stable); the
//! explicit hand spring needs `Δt < 2·sqrt(m_p/k_h)` (40 ms for the default hand). Bounded at
//! Bevy's 1/60 s (tested). Gas mass is conserved exactly (the network integrates along the
//! actual path); the pneumatic force pair acts on rod and barrel (action = reaction). Error
//! analysis and the measured table: `docs/coupling.md`.

mod readout;
mod step;

use super::prismatic::{JointSample, PrismaticForceGenerator};
use crate::pneumatics::network::{CylinderMotion, Network, NetworkState, Workspace};
use rapier3d::prelude::*;

/// How the pneumatic force is handed to Rapier over a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum CouplingScheme {
    /// Force at the sub-steps' mean kick time + trapezoidal joint spring referred to the start
    /// rate + implicit damper (default; second order in `Δt`, stable at 1/60 s; module docs).
    #[default]
    Predicted,
    /// The scheme before issue 12: force at the start of the step + backward-Euler gas spring
    /// anchored at `q_n` + implicit friction. Stable at 1/60 s, first order (numerical damping
    /// `K·h`, flow lag). Kept for comparison (`docs/coupling.md`).
    SemiImplicit,
    /// Fully explicit force `A_p·(P_1 − P_2) − β·q̇` at the start of the step (reference only:
    /// conditionally stable, needs `Δt ≲ 2·sqrt(m_p/K)`).
    Explicit,
}

/// A network coupled to Rapier joints.
#[derive(Clone, Debug)]
pub struct PneumaticSystem {
    /// The compiled network.
    pub network: Network,
    /// Its state.
    pub state: NetworkState,
    /// One generator per network cylinder (same index).
    pub generators: Vec<PrismaticForceGenerator>,
    /// Coupling scheme.
    pub scheme: CouplingScheme,
    /// Joint samples at the start of the current step.
    pub start: Vec<JointSample>,
    /// Joint samples at the end of the last step.
    pub end: Vec<JointSample>,
    /// Pneumatic force \[N\] on each rod at the start of the current step, `A_p·(P_1 − P_2)`.
    pub pressure_force: Vec<f64>,
    /// Implicit stiffness handed to Rapier this step [N/m] (gas spring plus loads).
    pub stiffness: Vec<f64>,
    /// Implicit damping handed to Rapier this step [N·s/m] (friction plus loads).
    pub damping: Vec<f64>,
    /// Explicit force on each rod this step \[N\] (pressure force, loads, friction at `v_n`).
    pub explicit_force: Vec<f64>,
    /// Reference rate `v_0` [m/s] of this step's implicit element (see
    /// [`PrismaticForceGenerator::set_implicit`]).
    pub v0: Vec<f64>,
    /// Force \[N\] applied on the pair for the implicit element itself (multibody: `c·v_0`).
    element_force: Vec<f64>,
    /// Rapier sub-step of the current step \[s\].
    h: f64,
    /// Rapier's joint rate at the start of the current step [m/s] (`v(t_n − h/2)` of its
    /// sub-stepped symplectic Euler).
    rapier_v0: Vec<f64>,
    /// Rapier's joint rate at the end of the last step [m/s].
    rapier_v1: Vec<f64>,
    /// Joint acceleration over the previous step [m/s²] (for the damper's half-sub-step lag).
    accel: Vec<f64>,
    /// This step's force components per cylinder.
    parts: Vec<Parts>,
    /// Explicit force pair applied this step (rod +, barrel −) \[N\].
    applied_pair: Vec<f64>,
    /// Explicit rod-only force applied this step \[N\].
    applied_rod: Vec<f64>,
    /// Physics step of the current step as Rapier takes it (its `f32` `dt`) \[s\]: the
    /// solver's sub-steps and the joint accelerations.
    dt: f64,
    /// The physics step \[s\] the network integrates over: the caller's exact step
    /// ([`Self::set_step`]) when it rounds to Rapier's `dt`, else Rapier's `dt`. The controller's
    /// sample instants are multiples of its period in this clock, so an exact `1e-3` keeps them on
    /// step boundaries where `f32(1e-3)` would let them drift by 5e-8 per step.
    step: Option<f64>,
    /// Rapier sub-steps of the current step.
    substeps: usize,
    stepped: bool,
    ws: Workspace,
    x_buf: Vec<f64>,
    motion: Vec<CylinderMotion>,
    touched: Vec<RigidBodyHandle>,
}

/// The force components of one cylinder in the current step (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Parts {
    /// Pneumatic explicit force at the kick time, friction at the start rate \[N\].
    pneumatic: f64,
    /// Operator loads at the kick time \[N\] (rod only).
    load: f64,
    /// Jump of the loads at the step's start \[N\].
    jump: f64,
    /// Gas-spring stiffness [N/m].
    k_gas: f64,
    /// Loads' stiffness [N/m].
    load_stiffness: f64,
    /// Viscous friction [N·s/m].
    beta: f64,
    /// Loads' damping [N·s/m].
    load_damping: f64,
}

/// One channel's coordinates, rates and chamber pressures ([`PneumaticSystem::channel_sample`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ChannelSample {
    /// Master cylinder coordinate \[m\].
    pub x_master: f64,
    /// Slave cylinder coordinate \[m\].
    pub x_slave: f64,
    /// Master rate over the step [m/s].
    pub v_master: f64,
    /// Slave rate over the step [m/s].
    pub v_slave: f64,
    /// Chamber pressures `[m1, m2, s1, s2]` [Pa abs].
    pub p: [f64; 4],
}

impl PneumaticSystem {
    /// Couples `network` to `generators` (one per cylinder, in cylinder order). The initial
    /// state puts every node at the network's default initial pressure at the current joint
    /// positions. Returns `None` if the counts differ or a joint cannot be read.
    pub fn new(
        network: Network,
        generators: Vec<PrismaticForceGenerator>,
        bodies: &RigidBodySet,
        impulse_joints: &ImpulseJointSet,
        multibody_joints: &MultibodyJointSet,
    ) -> Option<Self> {
        if generators.len() != network.num_cylinders() {
            return None;
        }
        let samples: Option<Vec<JointSample>> = generators
            .iter()
            .map(|g| g.sample(bodies, impulse_joints, multibody_joints))
            .collect();
        let samples = samples?;
        let x: Vec<f64> = samples
            .iter()
            .zip(&generators)
            .map(|(s, g)| s.q - g.q_min)
            .collect();
        let state = network.initial_state(None, &x);
        let mut touched: Vec<RigidBodyHandle> = Vec::new();
        for g in &generators {
            for b in [g.rod, g.barrel] {
                if !touched.contains(&b) {
                    touched.push(b);
                }
            }
        }
        let n = generators.len();
        Some(Self {
            stepped: false,
            ws: Workspace::new(&network),
            network,
            state,
            generators,
            scheme: CouplingScheme::default(),
            start: samples.clone(),
            end: samples,
            pressure_force: vec![0.0; n],
            stiffness: vec![0.0; n],
            damping: vec![0.0; n],
            explicit_force: vec![0.0; n],
            v0: vec![0.0; n],
            element_force: vec![0.0; n],
            h: 0.0,
            rapier_v0: vec![0.0; n],
            rapier_v1: vec![0.0; n],
            accel: vec![0.0; n],
            parts: vec![Parts::default(); n],
            applied_pair: vec![0.0; n],
            applied_rod: vec![0.0; n],
            dt: 0.0,
            step: None,
            substeps: 1,
            x_buf: x,
            motion: vec![CylinderMotion::default(); n],
            touched,
        })
    }
}
