//! The step bracket of a [`PneumaticSystem`]: `pre_step` (forces into Rapier), operator loads,
//! `post_step` (the network integrated along Rapier's motion).

use super::{CouplingScheme, Parts, PneumaticSystem};
use crate::pneumatics::network::CylinderMotion;
use rapier3d::prelude::{
    AngVector, ImpulseJointSet, IntegrationParameters, MultibodyJointSet, Real, RigidBodySet,
    Vector,
};

impl PneumaticSystem {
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
            // Forces and torques both: `add_force_at_point` adds a torque about the body's centre
            // of mass, which `reset_forces` leaves (an off-axis centre of mass would otherwise
            // keep every earlier step's torque). A body with nothing to reset (a fixed barrel,
            // whose user forces Rapier ignores) is not touched: `get_mut` would make Rapier
            // re-process it as modified by the user in its next step.
            let loaded = bodies.get(*b).is_some_and(|rb| {
                rb.user_force() != Vector::ZERO || rb.user_torque() != AngVector::ZERO
            });
            if loaded {
                if let Some(rb) = bodies.get_mut(*b) {
                    rb.reset_forces(true);
                    rb.reset_torques(true);
                }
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
    /// step (0 without seal friction; [`crate::coupling::seal_friction`]).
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
}
