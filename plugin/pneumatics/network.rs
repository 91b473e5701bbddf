//! The compiled pneumatic network and its integrator (no Rapier).
//!
//! # Equations
//! States: gas mass `m_n` \[kg\] of every node, mass flow `ṁ_L` [kg/s] of every line, spool
//! position and velocity of every valve. Inputs: the coordinate `x_c(τ)` \[m\] and velocity
//! `ẋ_c` [m/s] of every cylinder over the interval.
//!
//! ```text
//! V_n(x)   = V_extra,n + Σ lumped line volumes + Σ chamber volumes V(x_c)      (chamber.rs)
//! P_n      = m_n·R·T/V_n(x)
//! ṁ_n      = Σ_valves ṁ_port(x_v, P_s, P_n, P_T) + Σ_lines (±ṁ_L)              (valve.rs, eq. 10)
//! d(ṁ_L)/dt = (A/L)·(P_from − P_to) − ṁ_L/τ_f                                   (line.rs, eq. 13–14)
//! ẍ_v      = K_v·ω²·u − 2ζω·ẋ_v − ω²·x_v                                          (spool.rs, eq. 9)
//! ```
//!
//! Mass states make the chamber equation (paper eq. 4–7) exact in the piston coordinate and make
//! total gas mass a sum of exactly cancelling line terms: with valves shut it is conserved to
//! round-off. A node that a line's inertia drains completely within a sub-step is refilled from
//! the line's far end and the line flow stopped (the gas column stalls against the vacuum), so
//! this holds after large pressure steps too.
//!
//! # Integration scheme
//! [`Network::advance`] integrates over one physics step `Δt` with classical RK4 sub-steps of at
//! most `h_max` (default 0.25 ms). The stiffest mode is a chamber at its dead volume with its
//! valve fully open inside the laminar region: `λ = R·T·C·ρ_0·a/((1 − b)·V_d) ≈ 6000 1/s` for
//! the shipped rig (`a` the laminar slope of [`crate::pneumatics::valve`]), so `λ·h ≈ 1.5`, inside
//! RK4's real-axis stability limit 2.79; the spool (`ω = 628 1/s`) has `ω·h ≈ 0.16`. The
//! accuracy-per-cost study (`docs/performance.md`) finds the scenario error unchanged from
//! 0.05 ms to 1 ms sub-steps (it is set by the physics step). Sub-steps are split at controller sample instants
//! (multiples of each controller's period, counted in integers so there is no drift), where the
//! controller reads its sensors and holds its voltages (zero-order hold). Spool end stops are
//! enforced after every sub-step (no windup). The cylinders move linearly across the step
//! (`x_c(τ) = x_c0 + ẋ_c·τ`), which is how the Rapier coupling hands over the piston path.
//!
//! # Limitations
//! Fixed-step explicit RK4: very small volumes (dead volume ≪ 1 cm³) or very high spool
//! bandwidths need a smaller `h_max`. Leakage exists only as a fault (`super::fault`: an orifice
//! to ambient); seal leakage across the piston is not modelled. See the component modules for
//! model limits.

use super::chamber::{self, ChamberSide};
use super::circuit::{CircuitError, CircuitSpec, LineLump, SensorKind};
use super::controller;
use super::dual::Scalar;
use super::fault::NetworkFaults;
use super::spool::{SpoolParams, SpoolState};
use super::valve::{self, FlowLaw};
use super::{line, Gas};

#[derive(Clone, Debug)]
struct CylRes {
    node: [usize; 2],
    area: f64,
    dead_volume: f64,
    stroke: f64,
    friction: f64,
}

#[derive(Clone, Debug)]
struct ValveRes {
    port: usize,
    p_supply: f64,
    p_supply_nominal: f64,
    p_exhaust: f64,
    law: FlowLaw,
    spool: SpoolParams,
}

#[derive(Clone, Debug)]
struct LineRes {
    from: usize,
    to: usize,
    d: f64,
    l: f64,
}

#[derive(Clone, Copy, Debug)]
enum SensorRes {
    Position(usize),
    Pressure(usize),
}

/// A resolved controller.
#[derive(Clone, Debug)]
pub struct ControllerRes {
    /// Sensor index of the master position.
    pub xm: usize,
    /// Sensor index of the slave position.
    pub xs: usize,
    /// Sensor indices of the two master pressures (`P_m1`, `P_m2`).
    pub p: [usize; 2],
    /// Valve indices driven by `u_1`, `u_2`.
    pub valves: [usize; 2],
    /// Inner gain [V/Pa].
    pub kp: f64,
    /// Outer gain [N/m].
    pub ks: f64,
    /// Area used for force → pressure \[m²\].
    pub area: f64,
    /// Bias pressure \[Pa\].
    pub p_eq: f64,
    /// Sample period \[s\].
    pub period: f64,
    /// Whether the controller drives its valves (false: spools centred).
    pub enabled: bool,
}

/// A compiled, validated network. Its state lives in [`NetworkState`]; during a simulation the
/// network itself changes only by controller switches ([`Network::set_controller_enabled`]),
/// supply changes ([`Network::set_valve_supply`]), the active faults ([`Network::faults`]) and
/// the sub-step bound ([`Network::h_max`]).
#[derive(Clone, Debug)]
pub struct Network {
    spec: CircuitSpec,
    gas: Gas,
    rt: f64,
    cyl: Vec<CylRes>,
    valves: Vec<ValveRes>,
    lines: Vec<LineRes>,
    sensors: Vec<SensorRes>,
    controllers: Vec<ControllerRes>,
    node_fixed_volume: Vec<f64>,
    node_chambers: Vec<Vec<(usize, ChamberSide)>>,
    /// Maximum RK4 sub-step \[s\].
    pub h_max: f64,
    /// Faults currently acting ([`super::fault`]); none after [`Network::new`].
    pub faults: NetworkFaults,
}

/// Time-varying state of a [`Network`].
#[derive(Clone, Debug, PartialEq)]
pub struct NetworkState {
    /// Gas mass per node \[kg\].
    pub node_mass: Vec<f64>,
    /// Mass flow per line, `from → to` [kg/s].
    pub line_flow: Vec<f64>,
    /// Spool state per valve.
    pub spools: Vec<SpoolState>,
    /// Held (clamped) input voltage per valve \[V\].
    pub voltage: Vec<f64>,
    /// Simulated time \[s\].
    pub time: f64,
    /// Index of the next sample per controller (sample `k` is at `k·period`).
    pub next_sample: Vec<u64>,
    /// Per sensor: the value the controllers last read (what a dropout holds) [m or Pa].
    pub sensor_held: Vec<f64>,
    /// State of the sensor-noise generator ([`super::fault::normal`]).
    pub rng: u64,
}

/// Motion of one cylinder across an interval: `x(τ) = x0 + v·τ`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CylinderMotion {
    /// Cylinder coordinate at the start of the interval \[m\].
    pub x0: f64,
    /// Velocity over the interval [m/s].
    pub v: f64,
}

impl Network {
    /// Validates and compiles a circuit. `P_eq` is solved (eq. 17) for controllers without one.
    pub fn new(spec: &CircuitSpec) -> Result<Self, CircuitError> {
        spec.validate()?;
        let gas = spec.gas.clone();
        let rt = gas.rt();
        let nn = spec.nodes.len();
        let idx = |n: &str| spec.node_index(n).unwrap_or(0);
        let mut node_fixed_volume: Vec<f64> = spec.nodes.iter().map(|n| n.extra_volume).collect();
        let mut node_chambers = vec![Vec::new(); nn];
        let cyl: Vec<CylRes> = spec
            .cylinders
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let node = [idx(&c.chamber1), idx(&c.chamber2)];
                node_chambers[node[0]].push((i, ChamberSide::One));
                node_chambers[node[1]].push((i, ChamberSide::Two));
                CylRes {
                    node,
                    area: c.area,
                    dead_volume: c.dead_volume,
                    stroke: c.stroke,
                    friction: c.friction,
                }
            })
            .collect();
        let lines: Vec<LineRes> = spec
            .lines
            .iter()
            .map(|l| {
                let (from, to) = (idx(&l.from), idx(&l.to));
                let vol = line::volume(l.diameter, l.length);
                match l.lump {
                    LineLump::From => node_fixed_volume[from] += vol,
                    LineLump::To => node_fixed_volume[to] += vol,
                    LineLump::Split => {
                        node_fixed_volume[from] += 0.5 * vol;
                        node_fixed_volume[to] += 0.5 * vol;
                    }
                }
                LineRes {
                    from,
                    to,
                    d: l.diameter,
                    l: l.length,
                }
            })
            .collect();
        let valves: Vec<ValveRes> = spec
            .valves
            .iter()
            .map(|v| ValveRes {
                port: idx(&v.port),
                p_supply: spec.reservoirs[spec.reservoir_index(&v.supply).unwrap_or(0)].pressure,
                p_supply_nominal: spec.reservoirs[spec.reservoir_index(&v.supply).unwrap_or(0)]
                    .pressure,
                p_exhaust: spec.reservoirs[spec.reservoir_index(&v.exhaust).unwrap_or(0)].pressure,
                law: v.flow.flow_law(),
                spool: v.spool.clone(),
            })
            .collect();
        let sensors: Vec<SensorRes> = spec
            .sensors
            .iter()
            .map(|s| match &s.kind {
                SensorKind::Position { cylinder } => {
                    SensorRes::Position(spec.cylinder_index(cylinder).unwrap_or(0))
                }
                SensorKind::Pressure { node } => SensorRes::Pressure(idx(node)),
            })
            .collect();
        let mut controllers = Vec::new();
        for c in &spec.controllers {
            let s = |n: &str| spec.sensor_index(n).unwrap_or(0);
            let xm = s(&c.master_position);
            let valves_i = [
                spec.valve_index(&c.valves[0]).unwrap_or(0),
                spec.valve_index(&c.valves[1]).unwrap_or(0),
            ];
            let area = match (c.area, sensors[xm]) {
                (Some(a), _) => a,
                (None, SensorRes::Position(ci)) => cyl[ci].area,
                (None, SensorRes::Pressure(_)) => unreachable!("validated: position sensor"),
            };
            let v1 = &valves[valves_i[0]];
            let p_eq = match c.p_eq {
                Some(p) => p,
                None => controller::bias_pressure(&v1.law, v1.p_supply, v1.p_exhaust).ok_or_else(
                    || CircuitError::Inconsistent {
                        kind: "controller",
                        element: c.name.clone(),
                        message: "cannot solve eq. 17 for P_eq".into(),
                    },
                )?,
            };
            controllers.push(ControllerRes {
                xm,
                xs: s(&c.slave_position),
                p: [s(&c.pressures[0]), s(&c.pressures[1])],
                valves: valves_i,
                kp: c.kp,
                ks: c.ks,
                area,
                p_eq,
                period: c.period,
                enabled: c.enabled,
            });
        }
        for (i, v) in node_fixed_volume.iter().enumerate() {
            if node_chambers[i].is_empty() && *v <= 0.0 {
                return Err(CircuitError::Inconsistent {
                    kind: "node",
                    element: spec.nodes[i].name.clone(),
                    message: "has no volume: no chamber, no lumped line volume, no extra_volume"
                        .into(),
                });
            }
        }
        let faults = NetworkFaults::none(valves.len(), sensors.len());
        Ok(Self {
            spec: spec.clone(),
            gas,
            rt,
            cyl,
            valves,
            lines,
            sensors,
            controllers,
            node_fixed_volume,
            node_chambers,
            h_max: 2.5e-4,
            faults,
        })
    }

    /// The circuit this network was compiled from.
    pub fn spec(&self) -> &CircuitSpec {
        &self.spec
    }
    /// The gas.
    pub fn gas(&self) -> &Gas {
        &self.gas
    }
    /// Resolved controllers (gains, `P_eq`, …).
    pub fn controllers(&self) -> &[ControllerRes] {
        &self.controllers
    }
    /// Switches controller `i` on or off (off: spools commanded to centre).
    pub fn set_controller_enabled(&mut self, i: usize, enabled: bool) {
        if let Some(c) = self.controllers.get_mut(i) {
            c.enabled = enabled;
        }
    }
    /// Number of cylinders.
    pub fn num_cylinders(&self) -> usize {
        self.cyl.len()
    }
    /// Viscous friction `β` of cylinder `c` [N·s/m].
    pub fn cylinder_friction(&self, c: usize) -> f64 {
        self.cyl[c].friction
    }
    /// Piston area of cylinder `c` \[m²\].
    pub fn cylinder_area(&self, c: usize) -> f64 {
        self.cyl[c].area
    }
    /// Stroke of cylinder `c` \[m\].
    pub fn cylinder_stroke(&self, c: usize) -> f64 {
        self.cyl[c].stroke
    }
    /// Node indices `[chamber 1, chamber 2]` of cylinder `c`.
    pub fn cylinder_nodes(&self, c: usize) -> [usize; 2] {
        self.cyl[c].node
    }

    /// Volume of node `n` \[m³\] at cylinder coordinates `x` \[m\].
    pub fn node_volume(&self, n: usize, x: &[f64]) -> f64 {
        let mut v = self.node_fixed_volume[n];
        for &(c, side) in &self.node_chambers[n] {
            let cy = &self.cyl[c];
            v += chamber::volume(side, cy.area, cy.dead_volume, cy.stroke, x[c]);
        }
        v
    }

    /// Pressure of node `n` \[Pa\] in `state` at cylinder coordinates `x` \[m\].
    pub fn node_pressure(&self, state: &NetworkState, n: usize, x: &[f64]) -> f64 {
        chamber::pressure(state.node_mass[n], self.node_volume(n, x), self.rt)
    }

    /// Pressure force `A_p·(P_1 − P_2)` \[N\] on cylinder `c`'s rod along +x (friction excluded).
    pub fn cylinder_pressure_force(&self, state: &NetworkState, c: usize, x: &[f64]) -> f64 {
        let cy = &self.cyl[c];
        cy.area
            * (self.node_pressure(state, cy.node[0], x) - self.node_pressure(state, cy.node[1], x))
    }

    /// Packed time derivative of `state` at cylinder coordinates `x` \[m\] with the held
    /// voltages, into `ws` (read it with [`Workspace::rates`]): node mass rates [kg/s] first.
    pub(crate) fn node_mass_rates(&self, state: &NetworkState, x: &[f64], ws: &mut Workspace) {
        self.pack(state, &mut ws.y);
        ws.k1.resize(ws.y.len(), 0.0);
        self.derivative(&ws.y, &state.voltage, x, &mut ws.k1);
    }

    /// [`Self::cylinder_pressure_force`] for a packed state `y` (see [`Self::rhs`]).
    pub(crate) fn packed_pressure_force(&self, y: &[f64], c: usize, x: &[f64]) -> f64 {
        let cy = &self.cyl[c];
        let p = |n: usize| chamber::pressure(y[n].max(0.0), self.node_volume(n, x), self.rt);
        cy.area * (p(cy.node[0]) - p(cy.node[1]))
    }

    /// Rate of cylinder `c`'s pressure force [N/s] caused by gas flow alone (node mass rates
    /// `dm` [kg/s] of a packed derivative, volumes frozen at `x`): `A_p·R·T·(ṁ_1/V_1 − ṁ_2/V_2)`.
    /// The part of `dF/dt` that the piston's own motion does not explain.
    pub(crate) fn flow_force_rate(&self, dm: &[f64], c: usize, x: &[f64]) -> f64 {
        let cy = &self.cyl[c];
        let r = |n: usize| self.rt * dm[n] / self.node_volume(n, x);
        cy.area * (r(cy.node[0]) - r(cy.node[1]))
    }

    /// Local gas-spring stiffness `−∂F/∂x_c` [N/m] of cylinder `c` at constant gas mass.
    pub fn cylinder_stiffness(&self, state: &NetworkState, c: usize, x: &[f64]) -> f64 {
        let cy = &self.cyl[c];
        let (n1, n2) = (cy.node[0], cy.node[1]);
        let (v1, v2) = (self.node_volume(n1, x), self.node_volume(n2, x));
        let (p1, p2) = (
            chamber::pressure(state.node_mass[n1], v1, self.rt),
            chamber::pressure(state.node_mass[n2], v2, self.rt),
        );
        // ∂P_n/∂x_c = ∓P_n·A_p/V_n with V_n the whole node volume. Beyond the end stops the
        // chamber volume no longer changes with x (chamber.rs clamps it).
        if x[c] < 0.0 || x[c] > cy.stroke {
            return 0.0;
        }
        chamber::gas_spring_stiffness(cy.area, p1, v1, p2, v2)
    }

    /// Initial state: every node at `p` \[Pa\] (or the spec's initial pressure / first controller's
    /// `P_eq` / first exhaust when `None`), lines at rest, spools centred, at cylinder
    /// coordinates `x` \[m\].
    pub fn initial_state(&self, p: Option<f64>, x: &[f64]) -> NetworkState {
        let p = p
            .or(self.spec.initial_pressure)
            .or(self.controllers.first().map(|c| c.p_eq))
            .or(self.spec.reservoirs.first().map(|r| r.pressure))
            .unwrap_or(101_325.0);
        let mut st = NetworkState {
            node_mass: (0..self.node_fixed_volume.len())
                .map(|n| chamber::mass(p, self.node_volume(n, x), self.rt))
                .collect(),
            line_flow: vec![0.0; self.lines.len()],
            spools: vec![SpoolState::default(); self.valves.len()],
            voltage: vec![0.0; self.valves.len()],
            time: 0.0,
            next_sample: vec![0; self.controllers.len()],
            sensor_held: Vec::new(),
            rng: 0x9E37_79B9_7F4A_7C15,
        };
        st.sensor_held = (0..self.sensors.len())
            .map(|s| self.sensor_value(s, &st.node_mass, x))
            .collect();
        st
    }

    /// Sets valve `i`'s supply pressure \[Pa\] (a supply-loss fault); `None` restores the
    /// circuit's value.
    pub fn set_valve_supply(&mut self, i: usize, p: Option<f64>) {
        let v = &mut self.valves[i];
        v.p_supply = p.unwrap_or(v.p_supply_nominal);
    }

    /// Valve `i`'s current supply pressure \[Pa\].
    pub fn valve_supply(&self, i: usize) -> f64 {
        self.valves[i].p_supply
    }

    /// Valve `i`'s exhaust pressure \[Pa\].
    pub fn valve_exhaust(&self, i: usize) -> f64 {
        self.valves[i].p_exhaust
    }

    /// Number of sensors.
    pub fn num_sensors(&self) -> usize {
        self.sensors.len()
    }

    /// Total gas mass in the network \[kg\].
    pub fn total_mass(&self, state: &NetworkState) -> f64 {
        state.node_mass.iter().sum()
    }

    /// Mass flow [kg/s] into the port of valve `i` in `state` at coordinates `x`.
    pub fn valve_flow(&self, state: &NetworkState, i: usize, x: &[f64]) -> f64 {
        let v = &self.valves[i];
        let p = self.node_pressure(state, v.port, x);
        valve::port_mass_flow(
            &v.law,
            state.spools[i].x,
            v.p_supply,
            p,
            v.p_exhaust,
            self.gas.rho0,
            self.gas.t0,
            self.gas.temperature,
        )
    }

    fn sensor_value(&self, s: usize, m: &[f64], x: &[f64]) -> f64 {
        match self.sensors[s] {
            SensorRes::Position(c) => x[c],
            SensorRes::Pressure(n) => chamber::pressure(m[n], self.node_volume(n, x), self.rt),
        }
    }

    /// What a controller reads from sensor `s` now: the true value with the active sensor faults
    /// (bias, noise, dropout hold; [`super::fault`]); remembered in `state.sensor_held`.
    fn read_sensor(&self, s: usize, state: &mut NetworkState, x: &[f64]) -> f64 {
        let f = &self.faults;
        if f.sensor_dropout.get(s).copied().unwrap_or(false) {
            return state.sensor_held[s];
        }
        let mut v = self.sensor_value(s, &state.node_mass, x);
        if let Some(&b) = f.sensor_bias.get(s) {
            v += b;
        }
        if let Some(&sd) = f.sensor_noise.get(s) {
            if sd != 0.0 {
                v += sd * super::fault::normal(&mut state.rng);
            }
        }
        state.sensor_held[s] = v;
        v
    }

    /// Runs every controller whose sample instant is due at `state.time` (within 1e-12 s).
    pub(crate) fn sample_controllers(&self, state: &mut NetworkState, x: &[f64]) {
        for (ci, c) in self.controllers.iter().enumerate() {
            let t_k = state.next_sample[ci] as f64 * c.period;
            if t_k > state.time + 1e-12 {
                continue;
            }
            let u = if c.enabled {
                let p = [
                    self.read_sensor(c.p[0], state, x),
                    self.read_sensor(c.p[1], state, x),
                ];
                let (xm, xs) = (
                    self.read_sensor(c.xm, state, x),
                    self.read_sensor(c.xs, state, x),
                );
                controller::stiffness_law(xm, xs, p, c.area, c.kp, c.ks, c.p_eq)
            } else {
                [0.0, 0.0]
            };
            for (&vi, &uk) in c.valves.iter().zip(&u) {
                state.voltage[vi] = self.valves[vi].spool.clamp_voltage(uk);
            }
            // Next sample strictly after now.
            let next = ((state.time + 1e-12) / c.period).floor() as u64 + 1;
            state.next_sample[ci] = next.max(state.next_sample[ci] + 1);
        }
    }

    /// Time derivative of the continuous state, packed as
    /// `[node masses | line flows | spool x | spool v]` (see [`Self::state_names`]), for held
    /// valve voltages `voltage` \[V\] and cylinder coordinates `x` \[m\]. Generic over the scalar,
    /// so [`crate::pneumatics::dual::Dual`] gives exact Jacobians (used by the linearisation).
    /// `dy` must have the length of `y`.
    pub fn rhs<S: Scalar>(&self, y: &[S], voltage: &[S], x: &[S], dy: &mut [S]) {
        let nn = self.node_fixed_volume.len();
        let nl = self.lines.len();
        let nv = self.valves.len();
        let (m, rest) = y.split_at(nn);
        let (q, rest) = rest.split_at(nl);
        let (xv, vv) = rest.split_at(nv);
        let (dm, drest) = dy.split_at_mut(nn);
        let (dq, drest) = drest.split_at_mut(nl);
        let (dxv, dvv) = drest.split_at_mut(nv);
        // Pressures.
        let mut p = [S::cst(0.0); 64];
        let mut p_heap = Vec::new();
        let p: &mut [S] = if nn <= 64 {
            &mut p[..nn]
        } else {
            p_heap.resize(nn, S::cst(0.0));
            &mut p_heap
        };
        for n in 0..nn {
            p[n] = chamber::pressure(m[n].max_c(0.0), self.node_volume_s(n, x), self.rt);
            dm[n] = S::cst(0.0);
        }
        for (i, v) in self.valves.iter().enumerate() {
            dm[v.port] = dm[v.port]
                + valve::port_mass_flow(
                    &v.law,
                    xv[i],
                    v.p_supply,
                    p[v.port],
                    v.p_exhaust,
                    self.gas.rho0,
                    self.gas.t0,
                    self.gas.temperature,
                );
            if self.faults.stuck.get(i).copied().unwrap_or(false) {
                dxv[i] = S::cst(0.0);
                dvv[i] = S::cst(0.0);
            } else {
                dxv[i] = vv[i];
                dvv[i] = v.spool.acceleration(xv[i], vv[i], voltage[i]);
            }
        }
        for leak in &self.faults.leaks {
            // An always-open orifice venting the node to ambient (x_v = −1: node → "exhaust").
            dm[leak.node] = dm[leak.node]
                + valve::port_mass_flow(
                    &leak.law,
                    S::cst(-1.0),
                    leak.p_ambient,
                    p[leak.node],
                    leak.p_ambient,
                    self.gas.rho0,
                    self.gas.t0,
                    self.gas.temperature,
                );
        }
        for (i, l) in self.lines.iter().enumerate() {
            dm[l.from] = dm[l.from] - q[i];
            dm[l.to] = dm[l.to] + q[i];
            dq[i] = line::mass_flow_rate_derivative(
                l.d,
                l.l,
                p[l.from],
                p[l.to],
                q[i],
                self.rt,
                self.gas.viscosity,
            );
        }
    }

    fn derivative(&self, y: &[f64], voltage: &[f64], x: &[f64], dy: &mut [f64]) {
        self.rhs(y, voltage, x, dy);
    }

    /// [`Self::node_volume`], generic over the scalar.
    pub fn node_volume_s<S: Scalar>(&self, n: usize, x: &[S]) -> S {
        let mut v = S::cst(self.node_fixed_volume[n]);
        for &(c, side) in &self.node_chambers[n] {
            let cy = &self.cyl[c];
            v = v + chamber::volume(side, cy.area, cy.dead_volume, cy.stroke, x[c]);
        }
        v
    }

    /// Names and units of the packed state of [`Self::rhs`]: node masses `m(node)` \[kg\], line
    /// flows `mdot(line)` [kg/s] (from → to), spool positions `xv(valve)` \[1\] and spool
    /// velocities `vv(valve)` [1/s].
    pub fn state_names(&self) -> Vec<(String, &'static str)> {
        let mut v = Vec::new();
        for n in &self.spec.nodes {
            v.push((format!("m({})", n.name), "kg"));
        }
        for l in &self.spec.lines {
            v.push((format!("mdot({})", l.name), "kg/s"));
        }
        for s in &self.spec.valves {
            v.push((format!("xv({})", s.name), "1"));
        }
        for s in &self.spec.valves {
            v.push((format!("vv({})", s.name), "1/s"));
        }
        v
    }

    /// Packs `state` as [`Self::rhs`] expects.
    pub fn pack_state(&self, state: &NetworkState) -> Vec<f64> {
        let mut y = Vec::new();
        self.pack(state, &mut y);
        y
    }

    /// Number of valves.
    pub fn num_valves(&self) -> usize {
        self.valves.len()
    }

    /// Number of nodes.
    pub fn num_nodes(&self) -> usize {
        self.node_fixed_volume.len()
    }

    /// Node index of the port of valve `i`.
    pub fn valve_port(&self, i: usize) -> usize {
        self.valves[i].port
    }

    /// Spool parameters of valve `i`.
    pub fn valve_spool(&self, i: usize) -> &SpoolParams {
        &self.valves[i].spool
    }

    /// Node measured by pressure sensor `s` (`None` for a position sensor).
    pub fn sensor_node(&self, s: usize) -> Option<usize> {
        match self.sensors[s] {
            SensorRes::Pressure(n) => Some(n),
            SensorRes::Position(_) => None,
        }
    }

    /// Cylinder measured by position sensor `s` (`None` for a pressure sensor).
    pub fn sensor_cylinder(&self, s: usize) -> Option<usize> {
        match self.sensors[s] {
            SensorRes::Position(c) => Some(c),
            SensorRes::Pressure(_) => None,
        }
    }

    /// Advances `state` by `dt` \[s\] while the cylinders move as `motion` (one entry per
    /// cylinder). See the module docs for the scheme.
    pub fn advance(&self, state: &mut NetworkState, motion: &[CylinderMotion], dt: f64) {
        let mut ws = Workspace::new(self);
        self.advance_with(state, motion, dt, &mut ws);
    }

    /// [`Self::advance`] with a caller-owned workspace (no allocation in the steady loop).
    pub fn advance_with(
        &self,
        state: &mut NetworkState,
        motion: &[CylinderMotion],
        dt: f64,
        ws: &mut Workspace,
    ) {
        if dt <= 0.0 {
            return;
        }
        let t_start = state.time;
        let t_end = t_start + dt;
        let nc = self.cyl.len();
        ws.x.resize(nc, 0.0);
        let pos = |ws_x: &mut Vec<f64>, t: f64| {
            for (c, mo) in motion.iter().enumerate().take(nc) {
                ws_x[c] = mo.x0 + mo.v * (t - t_start);
            }
        };
        self.pack(state, &mut ws.y);
        while state.time < t_end - 1e-12 {
            // Controller sample due now?
            pos(&mut ws.x, state.time);
            self.unpack(&ws.y, state);
            self.sample_controllers(state, &ws.x);
            // Integrate to the next event (sample instant or end of step).
            let mut t_event = t_end;
            for (ci, c) in self.controllers.iter().enumerate() {
                t_event = t_event.min(state.next_sample[ci] as f64 * c.period);
            }
            let span = t_event - state.time;
            let n = (span / self.h_max).ceil().max(1.0) as usize;
            let h = span / n as f64;
            for _ in 0..n {
                self.rk4(ws, state.time, h, t_start, motion, &state.voltage);
                state.time += h;
                self.clamp_packed(&mut ws.y);
            }
            state.time = t_event;
        }
        state.time = t_end;
        self.unpack(&ws.y, state);
    }

    fn rk4(
        &self,
        ws: &mut Workspace,
        t: f64,
        h: f64,
        t_start: f64,
        motion: &[CylinderMotion],
        voltage: &[f64],
    ) {
        let nc = self.cyl.len();
        let n = ws.y.len();
        let set_x = |x: &mut [f64], tt: f64| {
            for c in 0..nc {
                x[c] = motion[c].x0 + motion[c].v * (tt - t_start);
            }
        };
        let Workspace {
            y,
            k1,
            k2,
            k3,
            k4,
            tmp,
            x,
            ..
        } = ws;
        set_x(x, t);
        self.derivative(y, voltage, x, k1);
        for i in 0..n {
            tmp[i] = y[i] + 0.5 * h * k1[i];
        }
        set_x(x, t + 0.5 * h);
        self.derivative(tmp, voltage, x, k2);
        for i in 0..n {
            tmp[i] = y[i] + 0.5 * h * k2[i];
        }
        self.derivative(tmp, voltage, x, k3);
        for i in 0..n {
            tmp[i] = y[i] + h * k3[i];
        }
        set_x(x, t + h);
        self.derivative(tmp, voltage, x, k4);
        for i in 0..n {
            y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }

    pub(crate) fn clamp_packed(&self, y: &mut [f64]) {
        let nn = self.node_fixed_volume.len();
        let nl = self.lines.len();
        let nv = self.valves.len();
        // A line's gas column has inertia: after a large pressure step it can keep flowing out
        // of a node until that node is empty, and an RK4 sub-step then leaves a negative mass.
        // Zeroing it alone would create gas. Instead the column stalls against the vacuum: the
        // deficit is taken back from the far ends of the lines that were draining the node, in
        // proportion to their flows, and those flows are set to zero, so the total mass is
        // unchanged. A deficit with no draining line (a venting valve's RK4 overshoot) is
        // zeroed: that gas comes from the exhaust reservoir through the open valve.
        for n in 0..nn {
            if y[n] >= 0.0 {
                continue;
            }
            let deficit = -y[n];
            y[n] = 0.0;
            let outflow = |q: f64, l: &LineRes| -> f64 {
                if l.from == n && l.to != n {
                    q.max(0.0)
                } else if l.to == n && l.from != n {
                    (-q).max(0.0)
                } else {
                    0.0
                }
            };
            let total: f64 = self
                .lines
                .iter()
                .enumerate()
                .map(|(i, l)| outflow(y[nn + i], l))
                .sum();
            if total > 0.0 {
                for (i, l) in self.lines.iter().enumerate() {
                    let q = outflow(y[nn + i], l);
                    if q > 0.0 {
                        let far = if l.from == n { l.to } else { l.from };
                        y[far] -= deficit * q / total;
                        y[nn + i] = 0.0;
                    }
                }
            }
        }
        // Taking gas back cannot empty a far node (it has just received at least that much),
        // but guard against round-off.
        for m in &mut y[..nn] {
            if *m < 0.0 {
                *m = 0.0;
            }
        }
        for i in 0..nv {
            let mut s = SpoolState {
                x: y[nn + nl + i],
                v: y[nn + nl + nv + i],
            };
            s.clamp();
            y[nn + nl + i] = s.x;
            y[nn + nl + nv + i] = s.v;
        }
    }

    pub(crate) fn pack(&self, s: &NetworkState, y: &mut Vec<f64>) {
        y.clear();
        y.extend_from_slice(&s.node_mass);
        y.extend_from_slice(&s.line_flow);
        y.extend(s.spools.iter().map(|s| s.x));
        y.extend(s.spools.iter().map(|s| s.v));
    }

    pub(crate) fn unpack(&self, y: &[f64], s: &mut NetworkState) {
        let nn = s.node_mass.len();
        let nl = s.line_flow.len();
        let nv = s.spools.len();
        s.node_mass.copy_from_slice(&y[..nn]);
        s.line_flow.copy_from_slice(&y[nn..nn + nl]);
        for i in 0..nv {
            s.spools[i] = SpoolState {
                x: y[nn + nl + i],
                v: y[nn + nl + nv + i],
            };
        }
    }
}

/// Scratch buffers for [`Network::advance_with`].
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    y: Vec<f64>,
    k1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    tmp: Vec<f64>,
    x: Vec<f64>,
}

impl Workspace {
    /// The packed derivative of the last [`Network::node_mass_rates`] call (node masses first).
    pub(crate) fn rates(&self) -> &[f64] {
        &self.k1
    }

    /// Buffers sized for `net`.
    pub fn new(net: &Network) -> Self {
        let n = net.node_fixed_volume.len() + net.lines.len() + 2 * net.valves.len();
        Self {
            y: Vec::with_capacity(n),
            k1: vec![0.0; n],
            k2: vec![0.0; n],
            k3: vec![0.0; n],
            k4: vec![0.0; n],
            tmp: vec![0.0; n],
            x: vec![0.0; net.cyl.len()],
        }
    }
}
