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

use super::prismatic::{JointSample, PrismaticForceGenerator};
use crate::pneumatics::network::{CylinderMotion, Network, NetworkState, Workspace};
use crate::pneumatics::HandParams;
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

    /// Cylinder coordinates `x = q − q_min` \[m\] of the last end-of-step sample.
    pub fn positions(&self) -> &[f64] {
        &self.x_buf
    }

    /// Cylinder velocities [m/s]: the mean rate `(q_n+1 − q_n)/Δt` of the last step (the
    /// velocity at the step's midpoint, the rate the network was integrated with).
    pub fn velocity(&self, c: usize) -> f64 {
        self.end[c].q_dot
    }

    /// Cylinder `c`'s velocity [m/s] at the end of the last step, second order: the mean rate
    /// (the velocity at mid-step) plus half the step's velocity change as Rapier integrated it.
    /// Its resolution is that of Rapier's f32 positions, ≈ 1e-8 m / Δt (2e-5 m/s at 1 ms).
    /// (Rapier's own end velocity is not used: measured against the reference it is farther
    /// from the end-of-step velocity than this estimate.)
    pub fn velocity_at_end(&self, c: usize) -> f64 {
        self.end[c].q_dot + 0.5 * (self.rapier_v1[c] - self.rapier_v0[c])
    }

    /// Time offset \[s\] after the start of the step at which explicit, time-dependent forces
    /// (operator drives) should be evaluated: `θ·Δt`, `θ = (n − 1)/(2n)` for the
    /// [`CouplingScheme::Predicted`] scheme, 0 otherwise. Valid after [`Self::pre_step`].
    pub fn kick_time(&self) -> f64 {
        match self.scheme {
            CouplingScheme::Predicted => {
                let n = self.substeps.max(1) as f64;
                0.5 * (n - 1.0) / n * self.dt
            }
            _ => 0.0,
        }
    }

    /// Cylinder `c`'s coordinate \[m\] and velocity [m/s] predicted at [`Self::kick_time`] from
    /// the step's start (Rapier's start rate is `v(t_n − h/2)`; the previous step's
    /// acceleration `a` carries it forward): `x_n + v_n·τ + a·τ²/2`, `v_n + a·τ` with
    /// `v_n = v(t_n − h/2) + a·h/2`, `τ` the kick time. Evaluate an explicit load that depends
    /// on the rod's motion here (second order). Valid after [`Self::pre_step`].
    pub fn kick_state(&self, c: usize) -> (f64, f64) {
        let s = &self.start[c];
        let x = s.q - self.generators[c].q_min;
        if self.scheme != CouplingScheme::Predicted {
            return (x, s.q_dot);
        }
        let a = self.accel[c];
        let tau = self.kick_time();
        let v_n = s.q_dot + 0.5 * self.h * a;
        (x + v_n * tau + 0.5 * a * tau * tau, v_n + a * tau)
    }

    /// Force \[N\] of `hand` at `(x_h` \[m\], `v_h` \[m/s\]`)` on cylinder `c`'s rod in its
    /// predicted kick state ([`Self::kick_state`]): the explicit operator load of this step.
    pub fn hand_force_at_kick(&self, c: usize, hand: &HandParams, x_h: f64, v_h: f64) -> f64 {
        let (x, v) = self.kick_state(c);
        hand.force_on_master(x_h, v_h, x, v)
    }

    /// A force-driven hand's `(x_h, v_h)` \[m, m/s\] carried from the step's start to
    /// [`Self::kick_time`] by its own acceleration under muscle force `f_h` \[N\] (second order).
    pub fn hand_at_kick(
        &self,
        c: usize,
        hand: &HandParams,
        f_h: f64,
        (x_h, v_h): (f64, f64),
    ) -> (f64, f64) {
        let s = &self.start[c];
        let a = hand.acceleration(f_h, x_h, v_h, s.q - self.generators[c].q_min, s.q_dot);
        let tau = self.kick_time();
        (x_h + v_h * tau + 0.5 * a * tau * tau, v_h + a * tau)
    }

    /// Force \[N\] of `hand` at `(x_h, v_h)` on cylinder `c`'s rod at the end of the last step
    /// (end position, [`Self::velocity_at_end`]): what the operator feels at that instant.
    pub fn hand_force_at_end(&self, c: usize, hand: &HandParams, x_h: f64, v_h: f64) -> f64 {
        hand.force_on_master(x_h, v_h, self.positions()[c], self.velocity_at_end(c))
    }

    /// Rapier sub-steps per physics step as the last [`Self::pre_step`] read them.
    pub fn substeps(&self) -> usize {
        self.substeps
    }

    /// The state of one teleoperation channel: master cylinder `master`, slave `slave` and
    /// the chamber nodes `nodes = [m1, m2, s1, s2]` (the one read-out the headless trace and
    /// the Bevy readout share).
    pub fn channel_sample(&self, master: usize, slave: usize, nodes: [usize; 4]) -> ChannelSample {
        let x = self.positions();
        ChannelSample {
            x_master: x[master],
            x_slave: x[slave],
            v_master: self.velocity(master),
            v_slave: self.velocity(slave),
            p: nodes.map(|n| self.node_pressure(n)),
        }
    }

    /// Pressure of node `n` \[Pa\] at the last end-of-step positions.
    pub fn node_pressure(&self, n: usize) -> f64 {
        self.network.node_pressure(&self.state, n, &self.x_buf)
    }

    /// Step 1: sample joints, reset rig bodies' user forces, apply the pneumatic forces for a
    /// Rapier step with `params` (its `dt` and `num_solver_iterations`).
    pub fn pre_step(
        &mut self,
        params: &IntegrationParameters,
        bodies: &mut RigidBodySet,
        impulse_joints: &mut ImpulseJointSet,
        multibody_joints: &mut MultibodyJointSet,
    ) {
        self.dt = params.dt as f64;
        // Rapier runs `num_solver_iterations` sub-steps, plus a body's extra iterations.
        let extra = self
            .touched
            .iter()
            .filter_map(|b| bodies.get(*b))
            .map(|b| b.additional_solver_iterations())
            .max()
            .unwrap_or(0);
        self.substeps = (params.num_solver_iterations + extra).max(1);
        let h = self.dt / self.substeps as f64;
        for (i, g) in self.generators.iter().enumerate() {
            if let Some(mut s) = g.sample(bodies, impulse_joints, multibody_joints) {
                self.accel[i] = if self.stepped && self.dt > 0.0 {
                    (s.q_dot - self.rapier_v0[i]) / self.dt
                } else {
                    0.0
                };
                self.rapier_v0[i] = s.q_dot;
                if self.stepped && self.scheme != CouplingScheme::Predicted {
                    // The mean joint rate over the last step (see `post_step`).
                    s.q_dot = self.end[i].q_dot;
                }
                self.start[i] = s;
            }
            self.x_buf[i] = self.start[i].q - g.q_min;
        }
        for b in &self.touched {
            if let Some(rb) = bodies.get_mut(*b) {
                rb.reset_forces(true);
            }
        }
        if self.scheme == CouplingScheme::Predicted {
            self.network
                .node_mass_rates(&self.state, &self.x_buf, &mut self.ws);
        }
        let theta_dt = self.kick_time();
        self.h = h;
        for i in 0..self.generators.len() {
            let f_p = self
                .network
                .cylinder_pressure_force(&self.state, i, &self.x_buf);
            let beta = self.network.cylinder_friction(i);
            let v = self.start[i].q_dot;
            self.pressure_force[i] = f_p;
            let p = &mut self.parts[i];
            *p = Parts {
                k_gas: self.network.cylinder_stiffness(&self.state, i, &self.x_buf),
                beta,
                ..Parts::default()
            };
            p.pneumatic = match self.scheme {
                CouplingScheme::Predicted => {
                    let f_flow =
                        self.network
                            .flow_force_rate(&self.state, self.ws.rates(), i, &self.x_buf);
                    f_p + theta_dt * f_flow - beta * v
                }
                CouplingScheme::SemiImplicit => f_p,
                CouplingScheme::Explicit => f_p - beta * v,
            };
            self.applied_pair[i] = 0.0;
            self.applied_rod[i] = 0.0;
            self.commit(i, bodies, impulse_joints, multibody_joints);
            if let Some(f) = &self.generators[i].friction {
                f.pre_step(impulse_joints, v);
            }
        }
    }

    /// Seal friction \[N\] on cylinder `c`'s rod along +x in the last sub-step of the last
    /// step (0 without seal friction; [`super::seal_friction`]).
    pub fn seal_friction_force(&self, c: usize, impulse_joints: &ImpulseJointSet) -> f64 {
        self.generators[c]
            .friction
            .as_ref()
            .map_or(0.0, |f| f.force(impulse_joints, self.h))
    }

    /// Recomputes cylinder `c`'s explicit forces and implicit element from its [`Parts`] and
    /// applies the change of the explicit forces.
    fn commit(
        &mut self,
        c: usize,
        bodies: &mut RigidBodySet,
        impulse_joints: &mut ImpulseJointSet,
        multibody_joints: &mut MultibodyJointSet,
    ) {
        let s = self.start[c];
        let p = self.parts[c];
        let n = self.substeps.max(1) as f64;
        let h = self.h;
        let (pair, rod, k, d, v0) = match self.scheme {
            CouplingScheme::Predicted => {
                let a = self.accel[c];
                let k = p.k_gas + p.load_stiffness;
                let d = p.beta + p.load_damping;
                // Rapier's damper acts on q̇_k+1 = v(t_k + h/2), half a sub-step after the kick:
                // +D·a·h/2 (the previous step's acceleration) puts it back at the kick.
                let lag = 0.5 * h * a;
                (
                    p.pneumatic + p.beta * lag,
                    p.load + p.load_damping * lag - 0.5 * p.jump / n,
                    k,
                    // Trapezoidal spring: the backward-Euler spring's velocity term K·h·q̇_k+1
                    // halved by a damper −K·h/2 (the sum stays positive: K·h/2 + D > 0).
                    d - 0.5 * k * h,
                    s.q_dot,
                )
            }
            CouplingScheme::SemiImplicit => (p.pneumatic, p.load, p.k_gas, p.beta, 0.0),
            CouplingScheme::Explicit => (p.pneumatic, p.load, 0.0, 0.0, 0.0),
        };
        self.stiffness[c] = k;
        self.damping[c] = d;
        self.v0[c] = v0;
        self.explicit_force[c] = pair + rod;
        let g = &self.generators[c];
        let fe = g.set_implicit(impulse_joints, multibody_joints, s.q, v0, h, k, d);
        self.element_force[c] = fe;
        g.apply_explicit(bodies, &s, pair + fe - self.applied_pair[c]);
        self.applied_pair[c] = pair + fe;
        if let Some(rb) = bodies.get_mut(g.rod) {
            rb.add_force_at_point(s.axis * (rod - self.applied_rod[c]) as Real, s.anchor, true);
        }
        self.applied_rod[c] = rod;
    }

    /// Adds an external axial load on cylinder `c`'s rod (e.g. the operator's hand) along +x,
    /// with no reaction on the barrel: `f` \[N\] is its value at [`Self::kick_time`] with the rod
    /// at the step's start (`q_n`, rate `start[c].q_dot`); `stiffness` [N/m] and `damping`
    /// [N·s/m] are `−∂f/∂x` and `−∂f/∂ẋ` of the rod coordinate, which the scheme makes implicit
    /// in every Rapier sub-step (pass 0 for a force that does not depend on the rod's motion).
    /// `jump` \[N\] is the load's jump at the step's start, `f(t_n⁺) − f(t_n⁻)` (a drive that
    /// starts or steps there; 0 for a continuous drive): the first sub-step's kick then takes
    /// the mean of both sides, which keeps the scheme second order across the discontinuity
    /// (Rapier's velocity lags its position by half a sub-step).
    /// Call between [`Self::pre_step`] and the Rapier step; several loads add up.
    ///
    /// The implicit part acts across the joint, so its reaction (`−k·Δq − b·Δq̇` within the
    /// step) reaches the barrel, not the world: exact for a barrel fixed to the world. With
    /// [`CouplingScheme::SemiImplicit`] and [`CouplingScheme::Explicit`] the load is applied
    /// explicitly, as before issue 12.
    #[allow(clippy::too_many_arguments)]
    pub fn add_rod_load(
        &mut self,
        bodies: &mut RigidBodySet,
        impulse_joints: &mut ImpulseJointSet,
        multibody_joints: &mut MultibodyJointSet,
        c: usize,
        f: f64,
        jump: f64,
        stiffness: f64,
        damping: f64,
    ) {
        let p = &mut self.parts[c];
        p.load += f;
        if self.scheme == CouplingScheme::Predicted {
            p.jump += jump;
            p.load_stiffness += stiffness;
            p.load_damping += damping;
        }
        self.commit(c, bodies, impulse_joints, multibody_joints);
    }

    /// Adds an external axial force `f` \[N\] on cylinder `c`'s rod along +x, with no reaction on
    /// the barrel, fully explicit (see [`Self::add_rod_load`] for a load that depends on the
    /// rod's motion). Call between [`Self::pre_step`] and the Rapier step.
    pub fn add_rod_force(&self, bodies: &mut RigidBodySet, c: usize, f: f64) {
        let s = &self.start[c];
        if let Some(rb) = bodies.get_mut(self.generators[c].rod) {
            rb.add_force_at_point(s.axis * f as Real, s.anchor, true);
        }
    }

    /// The exact physics step \[s\] (e.g. `1e-3`, which Rapier's `f32` `dt` only rounds to) for
    /// [`Self::post_step`]'s integration of the network. It is checked against Rapier's `dt` at
    /// every [`Self::pre_step`]: a step that does not round to it is not used (Rapier's is).
    pub fn set_step(&mut self, dt: f64) {
        self.step = Some(dt);
    }

    /// The step \[s\] [`Self::post_step`] integrates the network over: [`Self::set_step`]'s when it
    /// agrees with the `dt` of the last [`Self::pre_step`], else that `dt`.
    pub fn network_step(&self) -> f64 {
        match self.step {
            Some(s) if s as Real == self.dt as Real => s,
            _ => self.dt,
        }
    }

    /// Step 3: sample joints again and integrate the network over the physics step
    /// [`Self::pre_step`] read from the integration parameters (held here, so the two cannot
    /// disagree).
    pub fn post_step(
        &mut self,
        bodies: &RigidBodySet,
        impulse_joints: &ImpulseJointSet,
        multibody_joints: &MultibodyJointSet,
    ) {
        let dt = self.network_step();
        for (i, g) in self.generators.iter().enumerate() {
            if let Some(s) = g.sample(bodies, impulse_joints, multibody_joints) {
                self.end[i] = s;
                self.rapier_v1[i] = s.q_dot;
            }
            let x0 = self.start[i].q - g.q_min;
            let x1 = self.end[i].q - g.q_min;
            let v = (x1 - x0) / dt;
            self.motion[i] = CylinderMotion { x0, v };
            // Report the mean joint rate over the step, the rate the network was integrated
            // with. (Rapier's post-solve body velocities can carry a constant offset from
            // constraint stabilisation at large steps: seen as ~1e-2 m/s at 1/60 s with the
            // rig at rest, while the joint coordinate did not move.)
            self.end[i].q_dot = v;
        }
        self.network
            .advance_with(&mut self.state, &self.motion, dt, &mut self.ws);
        self.stepped = true;
        for (i, g) in self.generators.iter().enumerate() {
            self.x_buf[i] = self.end[i].q - g.q_min;
        }
    }

    /// The mean force \[N\] the implicit element applied during the last step, reconstructed
    /// from the step's end points: `−K·(q̄ − q_n − h·v_0) − D·(v̄ − v_0)` with `v̄` the mean rate
    /// (exactly the mean of the sub-step velocities) and `q̄ = q_n + (q_n+1 − q_n)·(n+1)/(2n)`
    /// the mean sub-step end position on a straight path. Loads added with
    /// [`Self::add_rod_load`] are included.
    pub fn implicit_force(&self, c: usize) -> f64 {
        if self.scheme == CouplingScheme::Explicit {
            return 0.0;
        }
        let (q0, q1) = (self.start[c].q, self.end[c].q);
        let n = self.substeps.max(1) as f64;
        let q_mean = q0 + (q1 - q0) * (n + 1.0) / (2.0 * n);
        let v = self.end[c].q_dot;
        -self.stiffness[c] * (q_mean - q0 - self.h * self.v0[c])
            - self.damping[c] * (v - self.v0[c])
    }

    /// The rod-only load \[N\] applied on cylinder `c` this step (operator loads of
    /// [`Self::add_rod_load`] with their corrections), part of [`Self::explicit_force`].
    pub fn rod_load(&self, c: usize) -> f64 {
        self.applied_rod[c]
    }

    /// World axis (unit) of cylinder `c`'s joint at the start of the current step, renormalised
    /// in double precision (Rapier's frames are single precision).
    pub fn axis(&self, c: usize) -> [f64; 3] {
        let a = self.start[c].axis;
        let a = [a.x as f64, a.y as f64, a.z as f64];
        let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        [a[0] / n, a[1] / n, a[2] / n]
    }

    /// Work \[J\] done on the rods during the last step by the loads of [`Self::add_rod_load`]:
    /// each rod's load (constant over Rapier's sub-steps) times the displacement of its anchor
    /// along the joint axis, `Σ_c F_c·a_c·(p_c,n+1 − p_c,n)` (the world displacement: for a
    /// barrel carried by another axis it includes the carrier's motion).
    pub fn load_work(&self) -> f64 {
        let mut w = 0.0;
        for c in 0..self.generators.len() {
            let (s, e) = (&self.start[c], &self.end[c]);
            let d = (e.anchor - s.anchor).dot(s.axis) as f64;
            w += self.applied_rod[c] * d;
        }
        w
    }

    /// Starts (or stops) integrating the exergy the reservoirs deliver
    /// ([`crate::pneumatics::network::Network::boundary_exergy_rate`]); the total restarts at 0.
    pub fn track_exergy(&mut self, on: bool) {
        self.ws.track_exergy = on;
        self.ws.exergy_in = 0.0;
    }

    /// Exergy \[J\] delivered by the reservoirs since [`Self::track_exergy`] was switched on.
    pub fn exergy_delivered(&self) -> f64 {
        self.ws.exergy_in
    }

    /// Stored exergy \[J\] of the network's gas at the end of the last step
    /// ([`crate::pneumatics::network::Network::stored_exergy`]).
    pub fn stored_exergy(&self) -> f64 {
        self.network.stored_exergy(&self.state, &self.x_buf)
    }

    /// Total force \[N\] on cylinder `c`'s rod from the scheme during the last step (explicit +
    /// implicit; with loads added by [`Self::add_rod_load`], their implicit part included).
    pub fn rod_force(&self, c: usize) -> f64 {
        self.explicit_force[c] + self.implicit_force(c)
    }
}
