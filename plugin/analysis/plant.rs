//! The complete rig model (pistons, chambers, lines, valves, spools) linearised about an
//! equilibrium, with exact Jacobians from forward-mode dual numbers.
//!
//! # Equations
//! State `z = [x_c, v_c (per moving cylinder) | network state]`, inputs
//! `w = [u_v (per valve) \[V\] | F_c (per cylinder) \[N\]]`:
//!
//! ```text
//! ẋ_c = v_c                                                         [m/s]
//! m_c·v̇_c = A_p·(P_1 − P_2) − β·v_c + F_c + F_load,c(x_c, v_c)      (paper eq. 2, 3)
//! network: Network::rhs (chambers eq. 4–7, valves eq. 8, spools eq. 9, lines eq. 10–14)
//! F_load = −k·(x_c − x_c0) − b·v_c   (Load::Spring: the held hand k_h, B_h of eq. 1)
//! ```
//!
//! `A = ∂f/∂z`, `B = ∂f/∂w` at the operating point, one dual-number evaluation of the same
//! generic right-hand side the simulation integrates (`Network::rhs`) per column: exact to
//! round-off, no step size. Outputs: every sensor of the circuit (position \[m\], pressure \[Pa\])
//! then the coordinate of every cylinder \[m\].
//!
//! Operating point (docs/model.md): cylinders at the given coordinates (default mid-stroke), at rest,
//! every node at `P_eq`, no line flow, spools centred. The residual `f(z₀, 0)` is reported; it is
//! zero at this point because every term vanishes (no opening, no pressure difference).
//!
//! # Source
//! Paper §3 (model) and §4 (linearisation about mid-stroke, pressures at `P_eq`).
//!
//! # Limitations
//! Cylinder barrels must be fixed to the world (the moving mass is the rod link plus links fixed
//! to it). Contact and end stops are not part of the linear model. At the centred spool the
//! flow derivative along `x_v` is the mean of the filling and venting sides; these are equal only
//! at `P_eq` (eq. 17), which is the operating point used here.

use super::lti::{Domain, Lti};
use crate::pneumatics::dual::{Dual, Scalar};
use crate::pneumatics::{Network, NetworkState};
use nalgebra::DMatrix;

/// What holds a cylinder's rod besides the gas.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Load {
    /// Nothing (free slave).
    Free,
    /// A spring–damper to ground: `F = −k·(x − x₀) − b·v` (the held hand: `k_h`, `B_h`).
    Spring {
        /// Stiffness [N/m].
        stiffness: f64,
        /// Damping [N·s/m].
        damping: f64,
    },
    /// Kinematically prescribed (no rod states): the coordinate is `x₀ + δx` with the plant
    /// inputs `X(c)` \[m\] and `V(c)` [m/s] (zero for a held rod).
    Fixed,
}

/// A named quantity with its unit.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Named {
    /// Name.
    pub name: String,
    /// SI unit.
    pub unit: String,
}

fn named(name: impl Into<String>, unit: &str) -> Named {
    Named {
        name: name.into(),
        unit: unit.to_string(),
    }
}

/// The linearised open-loop rig plant.
#[derive(Clone, Debug)]
pub struct RigPlant {
    /// The network (for indices and parameters).
    pub network: Network,
    /// Continuous state-space model.
    pub lti: Lti,
    /// State names and units.
    pub states: Vec<Named>,
    /// Input names and units.
    pub inputs: Vec<Named>,
    /// Output names and units.
    pub outputs: Vec<Named>,
    /// Operating point: full state `z₀`.
    pub z0: Vec<f64>,
    /// Operating point: cylinder coordinates \[m\].
    pub x0: Vec<f64>,
    /// Operating point: node pressures \[Pa\].
    pub p0: Vec<f64>,
    /// Moving mass per cylinder \[kg\].
    pub masses: Vec<f64>,
    /// Load per cylinder.
    pub loads: Vec<Load>,
    /// `max |f(z₀, 0)|` over the state derivatives, each scaled by its state's operating value
    /// (or 1 when that is 0) [1/s]: how far the point is from an equilibrium.
    pub residual: f64,
    cyl_state: Vec<Option<usize>>,
    motion_input: Vec<Option<usize>>,
    net_offset: usize,
}

impl RigPlant {
    /// Linearises `network` with rod masses `masses` \[kg\], `loads`, at cylinder coordinates `x0`
    /// \[m\] with every node at pressure `p` \[Pa\] (lines at rest, spools centred).
    #[expect(
        clippy::too_many_lines,
        reason = "assembles the linear plant's matrices element by element in state order; splitting would scatter the state-index bookkeeping"
    )]
    pub fn new(network: &Network, masses: &[f64], loads: &[Load], x0: &[f64], p: f64) -> Self {
        let nc = network.num_cylinders();
        let net0: NetworkState = network.initial_state(Some(p), x0);
        let y0 = network.pack_state(&net0);
        let mut states = Vec::new();
        let mut cyl_state = vec![None; nc];
        let names = &network.spec().cylinders;
        for c in 0..nc {
            if loads[c] != Load::Fixed {
                cyl_state[c] = Some(states.len());
                states.push(named(format!("x({})", names[c].name), "m"));
                states.push(named(format!("v({})", names[c].name), "m/s"));
            }
        }
        let net_offset = states.len();
        for (n, u) in network.state_names() {
            states.push(named(n, u));
        }
        let mut z0 = Vec::with_capacity(states.len());
        for c in 0..nc {
            if cyl_state[c].is_some() {
                z0.push(x0[c]);
                z0.push(0.0);
            }
        }
        z0.extend_from_slice(&y0);
        let mut inputs = Vec::new();
        for v in &network.spec().valves {
            inputs.push(named(format!("u({})", v.name), "V"));
        }
        for c in names {
            inputs.push(named(format!("F({})", c.name), "N"));
        }
        let mut motion_input = vec![None; nc];
        for c in 0..nc {
            if loads[c] == Load::Fixed {
                motion_input[c] = Some(inputs.len());
                inputs.push(named(format!("X({})", names[c].name), "m"));
                inputs.push(named(format!("V({})", names[c].name), "m/s"));
            }
        }
        let mut outputs = Vec::new();
        for (i, s) in network.spec().sensors.iter().enumerate() {
            let unit = if network.sensor_node(i).is_some() {
                "Pa"
            } else {
                "m"
            };
            outputs.push(named(s.name.clone(), unit));
        }
        for c in names {
            outputs.push(named(format!("x({})", c.name), "m"));
        }
        let mut plant = Self {
            network: network.clone(),
            lti: Lti {
                a: DMatrix::zeros(0, 0),
                b: DMatrix::zeros(0, 0),
                c: DMatrix::zeros(0, 0),
                d: DMatrix::zeros(0, 0),
                domain: Domain::Continuous,
            },
            z0,
            x0: x0.to_vec(),
            p0: (0..network.num_nodes())
                .map(|n| network.node_pressure(&net0, n, x0))
                .collect(),
            masses: masses.to_vec(),
            loads: loads.to_vec(),
            residual: 0.0,
            cyl_state,
            motion_input,
            net_offset,
            states,
            inputs,
            outputs,
        };
        let nz = plant.z0.len();
        let nw = plant.inputs.len();
        let ny = plant.outputs.len();
        let (mut a, mut b) = (DMatrix::zeros(nz, nz), DMatrix::zeros(nz, nw));
        let (mut cm, mut dm) = (DMatrix::zeros(ny, nz), DMatrix::zeros(ny, nw));
        let mut dz = vec![Dual::default(); nz];
        let mut yv = vec![Dual::default(); ny];
        for j in 0..nz + nw {
            let z: Vec<Dual> = plant
                .z0
                .iter()
                .enumerate()
                .map(|(i, &v)| Dual::new(v, if i == j { 1.0 } else { 0.0 }))
                .collect();
            let w: Vec<Dual> = (0..nw)
                .map(|i| Dual::new(0.0, if nz + i == j { 1.0 } else { 0.0 }))
                .collect();
            plant.rhs(&z, &w, &mut dz);
            plant.outputs_s(&z, &w, &mut yv);
            for i in 0..nz {
                if j < nz {
                    a[(i, j)] = dz[i].d;
                } else {
                    b[(i, j - nz)] = dz[i].d;
                }
            }
            for i in 0..ny {
                if j < nz {
                    cm[(i, j)] = yv[i].d;
                } else {
                    dm[(i, j - nz)] = yv[i].d;
                }
            }
            if j == 0 {
                plant.residual = dz
                    .iter()
                    .zip(&plant.z0)
                    .map(|(d, z)| d.v.abs() / if *z != 0.0 { z.abs() } else { 1.0 })
                    .fold(0.0, f64::max);
            }
        }
        plant.lti = Lti {
            a,
            b,
            c: cm,
            d: dm,
            domain: Domain::Continuous,
        };
        plant
    }

    /// Cylinder coordinates and velocities from `z` and `w` (prescribed ones from the inputs).
    fn cylinders<S: Scalar>(&self, z: &[S], w: &[S]) -> (Vec<S>, Vec<S>) {
        let nc = self.x0.len();
        let mut x = Vec::with_capacity(nc);
        let mut v = Vec::with_capacity(nc);
        for c in 0..nc {
            match self.cyl_state[c] {
                Some(i) => {
                    x.push(z[i]);
                    v.push(z[i + 1]);
                }
                None => {
                    let k = self.motion_input[c].unwrap_or(0);
                    x.push(w[k] + self.x0[c]);
                    v.push(w[k + 1]);
                }
            }
        }
        (x, v)
    }

    /// The nonlinear right-hand side `ż = f(z, w)`, generic over the scalar.
    pub fn rhs<S: Scalar>(&self, z: &[S], w: &[S], dz: &mut [S]) {
        let net = &self.network;
        let nv = net.num_valves();
        let (x, v) = self.cylinders(z, w);
        let y = &z[self.net_offset..];
        net.rhs(y, &w[..nv], &x, &v, &mut dz[self.net_offset..]);
        for c in 0..x.len() {
            let Some(i) = self.cyl_state[c] else { continue };
            let [n1, n2] = net.cylinder_nodes(c);
            let p1 = net.packed_node_pressure(y, n1, &x);
            let p2 = net.packed_node_pressure(y, n2, &x);
            let mut f =
                (p1 - p2) * net.cylinder_area(c) - v[c] * net.cylinder_friction(c) + w[nv + c];
            if let Load::Spring { stiffness, damping } = self.loads[c] {
                f = f - (x[c] - self.x0[c]) * stiffness - v[c] * damping;
            }
            dz[i] = v[c];
            dz[i + 1] = f / self.masses[c];
        }
    }

    /// The outputs (sensors, then cylinder coordinates) at state `z`.
    pub fn outputs_s<S: Scalar>(&self, z: &[S], w: &[S], out: &mut [S]) {
        let net = &self.network;
        let (x, _) = self.cylinders(z, w);
        let y = &z[self.net_offset..];
        let ns = net.spec().sensors.len();
        for (s, o) in out.iter_mut().enumerate().take(ns) {
            *o = match (net.sensor_node(s), net.sensor_cylinder(s)) {
                (Some(n), _) => net.packed_node_pressure(y, n, &x),
                (None, Some(c)) => x[c],
                (None, None) => S::cst(f64::NAN),
            };
        }
        out[ns..ns + x.len()].copy_from_slice(&x);
    }

    /// Index of the input `u(valve)` of valve `i`.
    pub fn input_valve(&self, i: usize) -> usize {
        i
    }
    /// Index of the input `F(cylinder)` of cylinder `c`.
    pub fn input_force(&self, c: usize) -> usize {
        self.network.num_valves() + c
    }
    /// Index of the output of sensor `s`.
    pub fn output_sensor(&self, s: usize) -> usize {
        s
    }
    /// Index of the output `x(cylinder)` of cylinder `c`.
    pub fn output_position(&self, c: usize) -> usize {
        self.network.spec().sensors.len() + c
    }
    /// Index of the input `X(cylinder)` of a prescribed cylinder `c` (`V` follows it).
    pub fn input_motion(&self, c: usize) -> Option<usize> {
        self.motion_input[c]
    }
    /// Index of the state `x(cylinder)` of cylinder `c` (`None` when held).
    pub fn state_position(&self, c: usize) -> Option<usize> {
        self.cyl_state[c]
    }
    /// Indices of the free pistons' states `x`, `v` (each free cylinder's pair): the states
    /// that join the lines' ends, offered to the band solve as its border.
    pub fn piston_states(&self) -> Vec<usize> {
        self.cyl_state
            .iter()
            .flatten()
            .flat_map(|&x| [x, x + 1])
            .collect()
    }
    /// Offset of the network states in `z`.
    pub fn network_offset(&self) -> usize {
        self.net_offset
    }
}
