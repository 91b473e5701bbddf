//! Rapier-free nonlinear reference of a whole rig: pistons, operator hand, end stops, slave load
//! and the pneumatic network integrated as one ODE with a fine fixed step.
//!
//! # Equations
//! With `F_c = A_p·(P_1 − P_2)` the pressure force on cylinder `c` (docs/model.md, eq. 2–3):
//!
//! ```text
//! m_c·ẍ_c = F_c(x, m_gas) − β_c·ẋ_c + F_ext,c            every cylinder c          \[N\]
//! F_ext,master = F_hand + F_rod(t)                           (operator, eq. 1)
//! F_hand = k_h·(x_h − x_m) + B_h·(ẋ_h − ẋ_m)
//! m_h·ẍ_h = F_h(t) − F_hand                                  (force-driven hand only)
//! F_ext,slave = −max(0, k_w·δ + c_w·δ̇),  δ = x_s − x_wall  (wall load only)
//! network: ẏ = f(y, u, x, ẋ)                                 (Network::rhs)
//! ```
//!
//! The network is the same compiled [`Network`] the Rapier coupling integrates, with its
//! controllers sampled at their own instants (zero-order hold), so the reference and a Rapier
//! run differ only in how the mechanics and their coupling to the pneumatics are integrated.
//! The whole state `[network | x_c | ẋ_c | x_h | ẋ_h]` advances with classical RK4 at a fixed
//! step `h` (default 10 µs), split at controller sample instants; at 10 µs the RK4 error of the
//! shipped rig's fastest modes (`λ·h` ≈ 0.06 for the dead-volume chamber, 0.006 for the spool)
//! is far below the errors being measured (checked by halving `h` in `tests/suite/coupling_accuracy.rs`).
//!
//! # Source
//! The model of docs/model.md (Elmasry & Liermann, FPMC2013, eq. 1–17); written for issue 12 as
//! the oracle of the coupling-accuracy tests. It is neither the linear model nor a finer Rapier
//! run: no constraint solver, contact softness or f32 positions are involved.
//!
//! # Limitations
//! One degree of freedom per cylinder along its own axis, barrels fixed (a rig whose barrels
//! move needs Rapier). End stops are inelastic hard stops applied after each RK4 step (first
//! order at the instant of impact). The wall is a unilateral Kelvin–Voigt penalty, a stand-in
//! for Rapier's soft contact: steady forces do not depend on its stiffness, transients do.

use crate::numeric::Rk4;
use crate::pneumatics::hand::HandParams;
use crate::pneumatics::network::{Network, NetworkState};

/// A time function `t \[s\] → (value, d value/dt)`.
pub type Signal = Box<dyn Fn(f64) -> (f64, f64) + Send + Sync>;

/// How the operator drives the master rod.
pub enum ReferenceDrive {
    /// No operator force.
    None,
    /// Prescribed hand position `x_h(t)` \[m\] and its rate [m/s]; the hand spring–damper
    /// pulls the master rod.
    HandPosition(Signal),
    /// Prescribed muscle force `F_h(t)` \[N\] on the hand mass (value only; the rate is unused).
    HandForce(Signal),
    /// A force `F(t)` \[N\] straight on the master rod (no hand).
    RodForce(Signal),
}

/// What the slave touches.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ReferenceLoad {
    /// Nothing: the slave moves freely.
    Free,
    /// The slave is held where it starts (`ẋ_s = 0`).
    Held,
    /// A wall at cylinder coordinate `position` \[m\] that the slave meets moving towards +x,
    /// as a unilateral spring `stiffness` [N/m] and damper `damping` [N·s/m].
    Wall {
        /// Cylinder coordinate of contact \[m\].
        position: f64,
        /// Contact stiffness [N/m], > 0.
        stiffness: f64,
        /// Contact damping [N·s/m], ≥ 0.
        damping: f64,
    },
}

/// One sample of the reference.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ReferenceSample {
    /// Time \[s\].
    pub t: f64,
    /// Hand position \[m\] (master coordinate frame; the master position for a rod force).
    pub x_hand: f64,
    /// Master cylinder coordinate \[m\].
    pub x_master: f64,
    /// Slave cylinder coordinate \[m\].
    pub x_slave: f64,
    /// Master velocity [m/s].
    pub v_master: f64,
    /// Slave velocity [m/s].
    pub v_slave: f64,
    /// Force the operator puts on the master rod \[N\] (hand force, or the rod force).
    pub f_hand: f64,
    /// Force the slave exerts on its load \[N\] (the wall's reaction, negated).
    pub f_contact: f64,
    /// Pressure force on the master rod `A_p·(P_1 − P_2)` \[N\].
    pub f_pressure_master: f64,
    /// Pressure force on the slave rod \[N\].
    pub f_pressure_slave: f64,
}

/// The reference rig.
pub struct RigReference {
    /// The compiled network (faults as set on it act as in a Rapier run).
    pub network: Network,
    /// Its state (pressures, flows, spools, controller sampling).
    pub state: NetworkState,
    /// Moving mass per cylinder \[kg\] (piston, rod and what is rigidly attached).
    pub mass: Vec<f64>,
    /// Cylinder coordinates \[m\].
    pub x: Vec<f64>,
    /// Cylinder velocities [m/s].
    pub v: Vec<f64>,
    /// Index of the master cylinder.
    pub master: usize,
    /// Index of the slave cylinder.
    pub slave: usize,
    /// The operator's hand.
    pub hand: HandParams,
    /// Hand position \[m\] and velocity [m/s] (force-driven hand).
    pub hand_state: (f64, f64),
    /// The operator drive.
    pub drive: ReferenceDrive,
    /// An extra force on the master rod `F(t)` \[N\] (a disturbance), if any.
    pub disturbance: Option<Signal>,
    /// The slave's load.
    pub load: ReferenceLoad,
    /// RK4 step \[s\].
    pub h: f64,
    /// Simulated time \[s\].
    pub time: f64,
    y: Vec<f64>,
    /// RK4 stage buffers.
    rk: Rk4,
    xbuf: Vec<f64>,
}

/// Errors of [`RigReference::new`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ReferenceError {
    /// A cylinder index is out of range.
    #[error("cylinder index {index} out of range (the network has {count})")]
    Cylinder {
        /// The index given.
        index: usize,
        /// Number of cylinders.
        count: usize,
    },
    /// A vector has the wrong length.
    #[error("`{what}` has {got} entries, the network has {want} cylinders")]
    Length {
        /// Which vector.
        what: &'static str,
        /// Its length.
        got: usize,
        /// Cylinder count.
        want: usize,
    },
    /// The rig has a feature the reference does not model.
    #[error("the reference does not model {0}")]
    Unsupported(&'static str),
    /// A mass or step is not finite and positive.
    #[error("`{what}` must be finite and > 0, got {value}")]
    NotPositive {
        /// Which quantity.
        what: &'static str,
        /// Its value.
        value: f64,
    },
}

impl RigReference {
    /// A reference at rest at cylinder coordinates `x` \[m\] with network state `state`, moving
    /// masses `mass` \[kg\], master/slave cylinder indices, the hand and drive, and the load.
    /// The hand starts at the master, at rest.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        network: Network,
        state: NetworkState,
        mass: Vec<f64>,
        x: Vec<f64>,
        master: usize,
        slave: usize,
        hand: HandParams,
        drive: ReferenceDrive,
        load: ReferenceLoad,
    ) -> Result<Self, ReferenceError> {
        let nc = network.num_cylinders();
        for (what, got) in [("mass", mass.len()), ("x", x.len())] {
            if got != nc {
                return Err(ReferenceError::Length {
                    what,
                    got,
                    want: nc,
                });
            }
        }
        for index in [master, slave] {
            if index >= nc {
                return Err(ReferenceError::Cylinder { index, count: nc });
            }
        }
        for &m in &mass {
            if !(m.is_finite() && m > 0.0) {
                return Err(ReferenceError::NotPositive {
                    what: "mass",
                    value: m,
                });
            }
        }
        let mut y = Vec::new();
        network.pack(&state, &mut y);
        let n = y.len() + 2 * nc + 2;
        let x_h = x[master];
        Ok(Self {
            time: state.time,
            network,
            state,
            mass,
            v: vec![0.0; nc],
            x,
            master,
            slave,
            hand,
            hand_state: (x_h, 0.0),
            drive,
            disturbance: None,
            load,
            h: 1e-5,
            y: Vec::with_capacity(n),
            rk: Rk4::new(n),
            xbuf: vec![0.0; nc],
        })
    }

    fn ny(&self) -> usize {
        self.y.len() - 2 * self.x.len() - 2
    }

    /// Operator force on the master rod \[N\] and hand position \[m\] at time `t` for the packed
    /// mechanical state.
    fn operator(&self, t: f64, x_m: f64, v_m: f64, x_h: f64, v_h: f64) -> (f64, f64) {
        match &self.drive {
            ReferenceDrive::None => (0.0, x_m),
            ReferenceDrive::HandPosition(p) => {
                let (xh, vh) = p(t);
                (self.hand.force_on_master(xh, vh, x_m, v_m), xh)
            }
            ReferenceDrive::HandForce(_) => (self.hand.force_on_master(x_h, v_h, x_m, v_m), x_h),
            ReferenceDrive::RodForce(p) => (p(t).0, x_m),
        }
    }

    fn load_force(&self, x_s: f64, v_s: f64) -> f64 {
        match self.load {
            ReferenceLoad::Wall {
                position,
                stiffness,
                damping,
            } => {
                let d = x_s - position;
                if d > 0.0 {
                    -(stiffness * d + damping * v_s).max(0.0)
                } else {
                    0.0
                }
            }
            _ => 0.0,
        }
    }

    /// Derivative of the packed state `z` at time `t` into `dz`.
    fn deriv(&self, t: f64, z: &[f64], dz: &mut [f64], xbuf: &mut [f64]) {
        let nc = self.x.len();
        // The packed state is [network | x_c | ẋ_c | x_h | ẋ_h] (`z` may be an RK4 stage).
        let ny = z.len() - 2 * nc - 2;
        let (yn, mech) = z.split_at(ny);
        let (xs, rest) = mech.split_at(nc);
        let (vs, hand) = rest.split_at(nc);
        xbuf.copy_from_slice(xs);
        let (dyn_, dmech) = dz.split_at_mut(ny);
        self.network.rhs(yn, &self.state.voltage, xbuf, vs, dyn_);
        let (dx, drest) = dmech.split_at_mut(nc);
        let (dv, dhand) = drest.split_at_mut(nc);
        let (x_h, v_h) = (hand[0], hand[1]);
        let (f_op, _) = self.operator(t, xs[self.master], vs[self.master], x_h, v_h);
        for c in 0..nc {
            dx[c] = vs[c];
            let mut f = self.network.packed_pressure_force(yn, c, xbuf)
                - self.network.cylinder_friction(c) * vs[c];
            if c == self.master {
                f += f_op + self.disturbance.as_ref().map_or(0.0, |d| d(t).0);
            }
            if c == self.slave {
                f += self.load_force(xs[c], vs[c]);
            }
            dv[c] = f / self.mass[c];
        }
        if c_held(self.load) {
            dx[self.slave] = 0.0;
            dv[self.slave] = 0.0;
        }
        match &self.drive {
            ReferenceDrive::HandForce(p) => {
                dhand[0] = v_h;
                dhand[1] =
                    self.hand
                        .acceleration(p(t).0, x_h, v_h, xs[self.master], vs[self.master]);
            }
            _ => {
                dhand[0] = 0.0;
                dhand[1] = 0.0;
            }
        }
    }

    fn pack(&mut self) {
        let mut y = std::mem::take(&mut self.y);
        self.network.pack(&self.state, &mut y);
        y.extend_from_slice(&self.x);
        y.extend_from_slice(&self.v);
        y.push(self.hand_state.0);
        y.push(self.hand_state.1);
        self.y = y;
    }

    fn unpack(&mut self) {
        let nc = self.x.len();
        let ny = self.ny();
        let y = std::mem::take(&mut self.y);
        self.network.unpack(&y[..ny], &mut self.state);
        self.x.copy_from_slice(&y[ny..ny + nc]);
        self.v.copy_from_slice(&y[ny + nc..ny + 2 * nc]);
        self.hand_state = (y[ny + 2 * nc], y[ny + 2 * nc + 1]);
        self.y = y;
    }

    fn rk4(&mut self, t: f64, h: f64) {
        let mut rk = std::mem::take(&mut self.rk);
        let mut y = std::mem::take(&mut self.y);
        let mut xb = std::mem::take(&mut self.xbuf);
        rk.step(&mut y, t, h, |_, ts, ys, dy| {
            self.deriv(ts, ys, dy, &mut xb)
        });
        self.rk = rk;
        self.y = y;
        self.xbuf = xb;
        // Network clamps (spool stops, empty nodes) and the cylinders' end stops.
        let ny = self.ny();
        let nc = self.x.len();
        self.network.clamp_packed(&mut self.y[..ny]);
        for c in 0..nc {
            let stroke = self.network.cylinder_stroke(c);
            let (xi, vi) = (ny + c, ny + nc + c);
            if self.y[xi] < 0.0 {
                self.y[xi] = 0.0;
                self.y[vi] = self.y[vi].max(0.0);
            } else if self.y[xi] > stroke {
                self.y[xi] = stroke;
                self.y[vi] = self.y[vi].min(0.0);
            }
        }
    }

    /// Advances to time `t_end` \[s\] (no-op if already there).
    pub fn advance_to(&mut self, t_end: f64) {
        self.pack();
        while self.time < t_end - 1e-12 {
            self.unpack();
            self.network.sample_controllers(&mut self.state, &self.x);
            self.pack();
            let mut t_event = t_end;
            for (ci, c) in self.network.controllers().iter().enumerate() {
                t_event = t_event.min(self.state.next_sample[ci] as f64 * c.period);
            }
            let span = t_event - self.time;
            let n = (span / self.h).ceil().max(1.0) as usize;
            let h = span / n as f64;
            for i in 0..n {
                let t = self.time + i as f64 * h;
                self.rk4(t, h);
            }
            self.time = t_event;
            self.state.time = t_event;
        }
        self.time = self.time.max(t_end);
        self.unpack();
        self.state.time = self.time;
    }

    /// The state now.
    pub fn sample(&self) -> ReferenceSample {
        let (m, s) = (self.master, self.slave);
        let (f_hand, x_hand) = self.operator(
            self.time,
            self.x[m],
            self.v[m],
            self.hand_state.0,
            self.hand_state.1,
        );
        ReferenceSample {
            t: self.time,
            x_hand,
            x_master: self.x[m],
            x_slave: self.x[s],
            v_master: self.v[m],
            v_slave: self.v[s],
            f_hand,
            f_contact: -self.load_force(self.x[s], self.v[s]),
            f_pressure_master: self
                .network
                .cylinder_pressure_force(&self.state, m, &self.x),
            f_pressure_slave: self
                .network
                .cylinder_pressure_force(&self.state, s, &self.x),
        }
    }

    /// Runs to `t_end` \[s\], sampling every `period` \[s\] (the first sample at `period`).
    pub fn run(&mut self, t_end: f64, period: f64) -> Vec<ReferenceSample> {
        let n = (t_end / period).round() as usize;
        let t0 = self.time;
        (1..=n)
            .map(|i| {
                self.advance_to(t0 + i as f64 * period);
                self.sample()
            })
            .collect()
    }
}

fn c_held(load: ReferenceLoad) -> bool {
    matches!(load, ReferenceLoad::Held)
}
