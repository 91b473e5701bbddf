//! A pneumatic network coupled to the prismatic joints of a Rapier scene.
//!
//! One [`PneumaticSystem`] owns a [`Network`], its [`NetworkState`] and one
//! [`PrismaticForceGenerator`] per network cylinder. Each physics step is bracketed:
//!
//! 1. [`PneumaticSystem::pre_step`]: read every joint (`q_0`, `q̇_0`), reset the user forces of
//!    all rig bodies, apply the explicit pressure forces and hand the gas-spring stiffness and
//!    friction to Rapier's implicit joint spring (see [`super::prismatic`]);
//! 2. the caller adds operator forces ([`PneumaticSystem::add_rod_force`]) and steps Rapier;
//! 3. [`PneumaticSystem::post_step`]: read the joints again and integrate the network across the
//!    step along the linear piston path `q_0 → q_1`, with its own RK4 sub-steps and the sampled
//!    controllers.
//!
//! The same two calls drive the headless runner and the Bevy plugin.

use super::prismatic::{JointSample, PrismaticForceGenerator};
use crate::pneumatics::network::{CylinderMotion, Network, NetworkState, Workspace};
use rapier3d::prelude::*;

/// Whether the gas-spring stiffness is handed to Rapier's implicit joint spring.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum CouplingScheme {
    /// Explicit pressure force + implicit local stiffness and friction (default; stable at 1/60 s).
    #[default]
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
    /// Pneumatic force [N] on each rod at the start of the current step, `A_p·(P_1 − P_2)`.
    pub pressure_force: Vec<f64>,
    /// Implicit stiffness handed to Rapier this step [N/m].
    pub stiffness: Vec<f64>,
    stepped: bool,
    ws: Workspace,
    x_buf: Vec<f64>,
    motion: Vec<CylinderMotion>,
    touched: Vec<RigidBodyHandle>,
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
            x_buf: x,
            motion: vec![CylinderMotion::default(); n],
            touched,
        })
    }

    /// Cylinder coordinates `x = q − q_min` [m] of the last end-of-step sample.
    pub fn positions(&self) -> &[f64] {
        &self.x_buf
    }

    /// Cylinder velocities [m/s] of the last end-of-step sample.
    pub fn velocity(&self, c: usize) -> f64 {
        self.end[c].q_dot
    }

    /// Pressure of node `n` [Pa] at the last end-of-step positions.
    pub fn node_pressure(&self, n: usize) -> f64 {
        self.network.node_pressure(&self.state, n, &self.x_buf)
    }

    /// Step 1: sample joints, reset rig bodies' user forces, apply pneumatic forces.
    pub fn pre_step(
        &mut self,
        bodies: &mut RigidBodySet,
        impulse_joints: &mut ImpulseJointSet,
        multibody_joints: &mut MultibodyJointSet,
    ) {
        for (i, g) in self.generators.iter().enumerate() {
            if let Some(mut s) = g.sample(bodies, impulse_joints, multibody_joints) {
                if self.stepped {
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
        for (i, g) in self.generators.iter().enumerate() {
            let f_p = self
                .network
                .cylinder_pressure_force(&self.state, i, &self.x_buf);
            let beta = self.network.cylinder_friction(i);
            let s = self.start[i];
            self.pressure_force[i] = f_p;
            match self.scheme {
                CouplingScheme::SemiImplicit => {
                    let k = self.network.cylinder_stiffness(&self.state, i, &self.x_buf);
                    self.stiffness[i] = k;
                    g.apply_explicit(bodies, &s, f_p);
                    g.set_implicit(impulse_joints, multibody_joints, s.q, k, beta);
                }
                CouplingScheme::Explicit => {
                    self.stiffness[i] = 0.0;
                    g.apply_explicit(bodies, &s, f_p - beta * s.q_dot);
                    g.set_implicit(impulse_joints, multibody_joints, s.q, 0.0, 0.0);
                }
            }
        }
    }

    /// Adds an external axial force `f` [N] on cylinder `c`'s rod (e.g. the operator's hand),
    /// along +x, with no reaction on the barrel. Call between [`Self::pre_step`] and the Rapier
    /// step.
    pub fn add_rod_force(&self, bodies: &mut RigidBodySet, c: usize, f: f64) {
        let s = &self.start[c];
        if let Some(rb) = bodies.get_mut(self.generators[c].rod) {
            rb.add_force_at_point(s.axis * f as Real, s.anchor, true);
        }
    }

    /// Step 3: sample joints again and integrate the network over `dt` [s].
    pub fn post_step(
        &mut self,
        bodies: &RigidBodySet,
        impulse_joints: &ImpulseJointSet,
        multibody_joints: &MultibodyJointSet,
        dt: f64,
    ) {
        for (i, g) in self.generators.iter().enumerate() {
            if let Some(s) = g.sample(bodies, impulse_joints, multibody_joints) {
                self.end[i] = s;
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

    /// The force [N] the implicit joint spring applied during the last step, as Rapier will have
    /// solved it (backward Euler): `−K·(q_1 − q_0) − β·q̇_1`.
    pub fn implicit_force(&self, c: usize) -> f64 {
        match self.scheme {
            CouplingScheme::SemiImplicit => {
                -self.stiffness[c] * (self.end[c].q - self.start[c].q)
                    - self.network.cylinder_friction(c) * self.end[c].q_dot
            }
            CouplingScheme::Explicit => 0.0,
        }
    }

    /// Total pneumatic force [N] on cylinder `c`'s rod during the last step (explicit + implicit).
    pub fn rod_force(&self, c: usize) -> f64 {
        self.pressure_force[c] + self.implicit_force(c)
    }
}
