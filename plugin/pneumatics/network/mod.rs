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
//! A node holding a thermal chamber ([`super::thermal`]) has one more state, the chamber gas
//! temperature `T_c` \[K\] (packed after the spools); its pressure is
//! `P = m·R/(V_f/T_w + V_c/T_c)` and `Ṫ_c` follows from the energy equation, which needs the
//! piston velocities (the `v` argument of [`Network::rhs`]).
//!
//! A distributed line ([`super::line_distributed`]) is the same kinds of element: its series
//! terms are line elements with an inertance weight `w` and time-constant factor, `d(ṁ)/dt =
//! w·(A/L)·ΔP − ṁ/(c·τ_f)`, its segments are nodes, and its heat exchange adds stateless links
//! `ṁ = G(P̄)·(P_a − P_b)` to side nodes.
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
//! Distributed lines lower `h_max` where their fastest mode needs it (the ladder's acoustic
//! mode ≈ 2.2·c/Δx and the fastest friction or heat term at the circuit's lowest pressure, kept
//! below 2.0/h).
//!
//! # Limitations
//! Fixed-step explicit RK4: very small volumes (dead volume ≪ 1 cm³) or very high spool
//! bandwidths need a smaller `h_max`. Leakage exists only as a fault (`super::fault`: an orifice
//! to ambient); seal leakage across the piston is not modelled. See the component modules for
//! model limits.

use super::chamber::{self, ChamberSide};
use super::circuit::{CircuitError, CircuitSpec, LineLump, LineModel, SensorTarget};
use super::controller;
use super::dual::Scalar;
use super::fault::NetworkFaults;
use super::leakage;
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
    /// Seal gap coefficients [m³] ([`super::leakage`]): across the piston, to ambient.
    leak_piston: f64,
    leak_ambient: f64,
}

#[derive(Clone, Debug)]
struct ValveRes {
    port: usize,
    p_supply: f64,
    p_supply_nominal: f64,
    p_exhaust: f64,
    law: FlowLaw,
    spool: SpoolParams,
    /// Null offset and underlap [-] ([`super::leakage`]).
    null_offset: f64,
    underlap: f64,
    /// `C·ρ_0·√(T_0/T)` \[kg/(s·Pa)\] of the flow law in this network's gas
    /// ([`FlowLaw::gain`]), computed once.
    flow_gain: f64,
}

/// A chamber's share of its node's volume, flattened (with its cylinder's geometry) so that
/// the right-hand side reads node volumes from one contiguous array.
#[derive(Clone, Copy, Debug)]
struct NodeChamber {
    node: usize,
    cyl: usize,
    side: ChamberSide,
    /// Piston area \[m²\].
    area: f64,
    /// Dead volume \[m³\].
    dead_volume: f64,
    /// Stroke \[m\].
    stroke: f64,
}

#[derive(Clone, Debug)]
struct LineRes {
    from: usize,
    to: usize,
    d: f64,
    l: f64,
    /// Inertance weight `w` \[-\] (1 for a lumped element; a friction term's weight in a
    /// distributed line, [`super::line_distributed`]).
    gain: f64,
    /// Time constant over the steady `τ_f` \[-\] (1 lumped; `8·c_k` for a friction term).
    tau_scale: f64,
    /// Index of the spec line this element belongs to.
    group: usize,
    /// Whether the element leaves the spec line's `from` node (its flow is the line's inlet flow).
    inlet: bool,
    /// `A·w/L` \[m\] of the momentum equation, set once the element is complete
    /// ([`Network::new`]), so the right-hand side does not recompute it per evaluation.
    flow_gain: f64,
    /// `D²/(32·μ·R·T)` \[s/Pa\]: `τ_f` per pascal of mean pressure ([`line::friction_time_constant`]).
    tau_per_pa: f64,
}

/// A heat-exchange link of a distributed line: mass flow `G(P̄)·(P_a − P_b)` from the main node
/// `a` to its side node `b` (no state; [`super::line_distributed::heat_conductance`]).
#[derive(Clone, Debug)]
struct LinkRes {
    a: usize,
    b: usize,
    /// Effective volume of the side node \[m³\].
    v_side: f64,
    /// Thermal time-constant factor `c_k` \[-\].
    tau_factor: f64,
    /// Line diameter \[m\].
    d: f64,
}

/// A thermal chamber ([`super::thermal`]): the node it sits on and its cylinder.
#[derive(Clone, Debug)]
struct ThermalRes {
    node: usize,
    cyl: usize,
    side: ChamberSide,
    /// Heat-transfer coefficient `h` [W/(m²·K)].
    h: f64,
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
    links: Vec<LinkRes>,
    line_gas: super::line_distributed::LineGas,
    thermal: Vec<ThermalRes>,
    /// Per node: its index in `thermal` (a thermal chamber's node), else `None`.
    node_thermal: Vec<Option<usize>>,
    tgas: super::thermal::ThermalGas,
    /// The circuit's resolved sensor targets, as `CircuitSpec::resolve` gave them.
    sensors: Vec<SensorTarget>,
    controllers: Vec<ControllerRes>,
    node_fixed_volume: Vec<f64>,
    /// The chambers of node `n` are `node_chambers[node_chamber_start[n]..node_chamber_start[n + 1]]`.
    node_chamber_start: Vec<usize>,
    node_chambers: Vec<NodeChamber>,
    /// Node names: the spec's, then the internal nodes of segmented lines (`line#k`).
    node_names: Vec<String>,
    /// Line-element names: the spec's, then the further segments (`line#k`).
    line_names: Vec<String>,
    /// Ambient pressure for seal leakage to ambient \[Pa\]: the lowest reservoir pressure.
    p_ambient: f64,
    /// Whether any valve is imperfect or any seal leaks (else the RHS skips those terms).
    any_leakage: bool,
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
    /// Gas temperature of every thermal chamber \[K\], in the circuit's cylinder order (chamber
    /// 1, chamber 2 of each thermal cylinder); empty when all chambers are isothermal.
    pub chamber_temperature: Vec<f64>,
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

mod compile;
mod exergy;
mod integrate;
mod rhs;

pub use integrate::Workspace;
pub use rhs::ChamberEnergy;

impl Network {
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
        self.node_volume_s(n, x)
    }

    /// Pressure of node `n` \[Pa\] in `state` at cylinder coordinates `x` \[m\].
    pub fn node_pressure(&self, state: &NetworkState, n: usize, x: &[f64]) -> f64 {
        let t = self.node_thermal[n].map(|k| state.chamber_temperature[k]);
        self.pressure_of(n, state.node_mass[n], t, x)
    }

    /// Pressure \[Pa\] of node `n` holding gas mass `m` \[kg\], its thermal chamber (if any) at
    /// `t_c` \[K\]: `m·R·T/V` (isothermal) or [`super::thermal::pressure`].
    fn pressure_of<S: Scalar>(&self, n: usize, m: S, t_c: Option<S>, x: &[S]) -> S {
        match (self.node_thermal[n], t_c) {
            (Some(k), Some(t_c)) => {
                let th = &self.thermal[k];
                let cy = &self.cyl[th.cyl];
                let v_c = chamber::volume(th.side, cy.area, cy.dead_volume, cy.stroke, x[th.cyl]);
                super::thermal::pressure(m, t_c, v_c, self.node_fixed_volume[n], &self.tgas)
            }
            _ => chamber::pressure(m, self.node_volume_s(n, x), self.rt),
        }
    }

    /// Offset of the chamber temperatures in the packed state (after the spool velocities).
    fn thermal_offset(&self) -> usize {
        self.node_fixed_volume.len() + self.lines.len() + 2 * self.valves.len()
    }

    /// Pressure of node `n` \[Pa\] in a packed state `y` (see [`Self::rhs`]) at cylinder
    /// coordinates `x` \[m\], generic over the scalar.
    pub fn packed_node_pressure<S: Scalar>(&self, y: &[S], n: usize, x: &[S]) -> S {
        let t = self.node_thermal[n].map(|k| y[self.thermal_offset() + k]);
        self.pressure_of(n, y[n].max_c(0.0), t, x)
    }

    /// Gas temperature \[K\] of the chamber on node `n` in `state`: its state for a thermal
    /// chamber, the gas temperature `T` for every other node.
    pub fn node_temperature(&self, state: &NetworkState, n: usize) -> f64 {
        self.node_thermal[n].map_or(self.gas.temperature.value, |k| state.chamber_temperature[k])
    }

    /// Whether node `n` holds a thermal chamber ([`super::thermal`]).
    pub fn is_thermal_node(&self, n: usize) -> bool {
        self.node_thermal[n].is_some()
    }

    /// The thermal gas (`R`, `κ`, wall temperature).
    pub fn thermal_gas(&self) -> &super::thermal::ThermalGas {
        &self.tgas
    }

    /// Heat-transfer coefficient \[W/(m²·K)\] of the thermal chamber on node `n`, else `None`.
    pub fn node_heat_transfer(&self, n: usize) -> Option<f64> {
        self.node_thermal[n].map(|k| self.thermal[k].h)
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
        ws.rk.k[0].resize(ws.y.len(), 0.0);
        // Volumes frozen: no piston velocity (the rates of gas flow and wall heat alone).
        ws.v.clear();
        self.derivative(
            &ws.y,
            &state.voltage,
            x,
            &ws.v,
            &mut ws.rk.k[0],
            &mut ws.p,
            None,
        );
    }

    /// [`Self::cylinder_pressure_force`] for a packed state `y` (see [`Self::rhs`]).
    pub(crate) fn packed_pressure_force(&self, y: &[f64], c: usize, x: &[f64]) -> f64 {
        let cy = &self.cyl[c];
        let p = |n: usize| self.packed_node_pressure(y, n, x);
        cy.area * (p(cy.node[0]) - p(cy.node[1]))
    }

    /// Rate of cylinder `c`'s pressure force [N/s] caused by gas flow alone (node mass rates
    /// `dm` [kg/s] of a packed derivative, volumes frozen at `x`): `A_p·R·T·(ṁ_1/V_1 − ṁ_2/V_2)`.
    /// The part of `dF/dt` that the piston's own motion does not explain.
    /// `state` is the state the rates were taken at (thermal nodes need its temperatures).
    pub(crate) fn flow_force_rate(
        &self,
        state: &NetworkState,
        dm: &[f64],
        c: usize,
        x: &[f64],
    ) -> f64 {
        let cy = &self.cyl[c];
        let r = |n: usize| match self.node_thermal[n] {
            // P = m·R/D with D = V_f/T_w + V_c/T_c: Ṗ/P = ṁ/m + (V_c·Ṫ_c/T_c²)/D at frozen volumes.
            Some(k) => {
                let th = &self.thermal[k];
                let t_c = state.chamber_temperature[k];
                let dt_c = dm[self.thermal_offset() + k];
                let v_c = chamber::volume(th.side, cy.area, cy.dead_volume, cy.stroke, x[c]);
                let d = self.node_fixed_volume[n] / self.tgas.t_wall + v_c / t_c;
                let m = state.node_mass[n];
                let p = self.node_pressure(state, n, x);
                if m <= 0.0 {
                    0.0
                } else {
                    p * (dm[n] / m + v_c * dt_c / (t_c * t_c * d))
                }
            }
            None => self.rt * dm[n] / self.node_volume(n, x),
        };
        cy.area * (r(cy.node[0]) - r(cy.node[1]))
    }

    /// Local gas-spring stiffness `−∂F/∂x_c` [N/m] of cylinder `c` at constant gas mass.
    pub fn cylinder_stiffness(&self, state: &NetworkState, c: usize, x: &[f64]) -> f64 {
        let cy = &self.cyl[c];
        let (n1, n2) = (cy.node[0], cy.node[1]);
        let (v1, v2) = (self.node_volume(n1, x), self.node_volume(n2, x));
        let (p1, p2) = (
            self.node_pressure(state, n1, x),
            self.node_pressure(state, n2, x),
        );
        // ∂P_n/∂x_c = ∓P_n·A_p/V_n with V_n the whole node volume. Beyond the end stops the
        // chamber volume no longer changes with x (chamber.rs clamps it).
        if x[c] < 0.0 || x[c] > cy.stroke {
            return 0.0;
        }
        if self.node_thermal[n1].is_none() && self.node_thermal[n2].is_none() {
            return chamber::gas_spring_stiffness(cy.area, p1, v1, p2, v2);
        }
        // Thermal chambers: the adiabatic bulk modulus over the step (thermal.rs), i.e. an
        // effective volume P/bulk per node.
        let bulk = |n: usize, p: f64, v: f64| match self.node_thermal[n] {
            Some(k) => {
                let th = &self.thermal[k];
                let v_c = chamber::volume(th.side, cy.area, cy.dead_volume, cy.stroke, x[c]);
                super::thermal::adiabatic_bulk(
                    p,
                    state.chamber_temperature[k],
                    v_c,
                    self.node_fixed_volume[n],
                    &self.tgas,
                )
            }
            None => p / v,
        };
        cy.area * cy.area * (bulk(n1, p1, v1) + bulk(n2, p2, v2))
    }

    /// Initial state: every node at `p` \[Pa\] (or the spec's initial pressure / first controller's
    /// `P_eq` / first exhaust when `None`), lines at rest, spools centred, at cylinder
    /// coordinates `x` \[m\].
    pub fn initial_state(&self, p: Option<f64>, x: &[f64]) -> NetworkState {
        let p = p
            .or(self.spec.initial_pressure)
            .or(self.controllers.first().map(|c| c.p_eq))
            .or(self.spec.reservoirs.first().map(|r| r.pressure.value))
            .unwrap_or(101_325.0);
        let mut st = NetworkState {
            node_mass: (0..self.node_fixed_volume.len())
                .map(|n| chamber::mass(p, self.node_volume(n, x), self.rt))
                .collect(),
            line_flow: vec![0.0; self.lines.len()],
            chamber_temperature: vec![self.tgas.t_wall; self.thermal.len()],
            spools: vec![SpoolState::default(); self.valves.len()],
            voltage: vec![0.0; self.valves.len()],
            time: 0.0,
            next_sample: vec![0; self.controllers.len()],
            sensor_held: Vec::new(),
            rng: 0x9E37_79B9_7F4A_7C15,
        };
        st.sensor_held = (0..self.sensors.len())
            .map(|s| self.sensor_value(s, &st, x))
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

    /// Mass flow [kg/s] entering spec line `i` at its `from` node (positive towards `to`): the
    /// line's own state for a lumped line, the sum of the first series element's friction
    /// terms for a distributed one.
    pub fn line_inlet_flow(&self, state: &NetworkState, i: usize) -> f64 {
        self.lines
            .iter()
            .zip(&state.line_flow)
            .filter(|(l, _)| l.group == i && l.inlet)
            .map(|(_, q)| q)
            .sum()
    }

    /// Total gas mass in the network \[kg\].
    pub fn total_mass(&self, state: &NetworkState) -> f64 {
        state.node_mass.iter().sum()
    }

    /// Mass flow [kg/s] into the port of valve `i` in `state` at coordinates `x`.
    pub fn valve_flow(&self, state: &NetworkState, i: usize, x: &[f64]) -> f64 {
        let v = &self.valves[i];
        let p = self.node_pressure(state, v.port, x);
        leakage::port_mass_flow(
            &v.law,
            state.spools[i].x,
            v.null_offset,
            v.underlap,
            v.p_supply,
            p,
            v.p_exhaust,
            v.flow_gain,
        )
    }

    /// Names and units of the packed state of [`Self::rhs`]: node masses `m(node)` \[kg\], line
    /// flows `mdot(line)` [kg/s] (from → to), spool positions `xv(valve)` \[1\], spool
    /// velocities `vv(valve)` [1/s], and the temperatures `T(node)` \[K\] of thermal chambers.
    pub fn state_names(&self) -> Vec<(String, &'static str)> {
        let mut v = Vec::new();
        for n in &self.node_names {
            v.push((format!("m({n})"), "kg"));
        }
        for l in &self.line_names {
            v.push((format!("mdot({l})"), "kg/s"));
        }
        for s in &self.spec.valves {
            v.push((format!("xv({})", s.name), "1"));
        }
        for s in &self.spec.valves {
            v.push((format!("vv({})", s.name), "1/s"));
        }
        for th in &self.thermal {
            v.push((format!("T({})", self.node_names[th.node]), "K"));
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
            SensorTarget::Node(n) => Some(n),
            SensorTarget::Cylinder(_) => None,
        }
    }

    /// Cylinder measured by position sensor `s` (`None` for a pressure sensor).
    pub fn sensor_cylinder(&self, s: usize) -> Option<usize> {
        match self.sensors[s] {
            SensorTarget::Cylinder(c) => Some(c),
            SensorTarget::Node(_) => None,
        }
    }
}
