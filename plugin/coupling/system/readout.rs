//! Read-outs of a [`PneumaticSystem`]: end-of-step positions and pressures, the kick-time state
//! and hand force, per-step forces and the energy bookkeeping.

use super::{ChannelSample, CouplingScheme, PneumaticSystem};
use crate::pneumatics::HandParams;

impl PneumaticSystem {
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
