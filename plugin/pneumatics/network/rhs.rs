//! The right-hand side of the network ODE, generic over the scalar (f64 or dual numbers).

use super::{chamber, leakage, valve, ChamberSide, Network, NetworkState, Scalar, ThermalRes};

/// Energy flows of a thermal chamber ([`Network::chamber_energy_flows`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChamberEnergy {
    /// Enthalpy carried into the chamber gas `c_p·T_up·ṁ_c` \[W\].
    pub enthalpy_in: f64,
    /// Heat from the wall into the chamber gas `h·A_w·(T_w − T_c)` \[W\].
    pub heat_in: f64,
    /// Work done by the chamber gas on the piston `P·V̇_c` \[W\].
    pub work_out: f64,
    /// Internal energy of the chamber gas `U_c = P·V_c/(κ − 1)` \[J\].
    pub internal_energy: f64,
    /// Mass flow into the chamber gas `ṁ_c` [kg/s].
    pub chamber_mass_rate: f64,
}

impl Network {
    /// Time derivative of the continuous state, packed as
    /// `[node masses | line flows | spool x | spool v | thermal chamber temperatures]` (see
    /// [`Self::state_names`]), for held valve voltages `voltage` \[V\], cylinder coordinates `x`
    /// \[m\] and cylinder velocities `v` [m/s]. The velocities enter only the energy equation of
    /// thermal chambers ([`crate::pneumatics::thermal`]); an isothermal network ignores them
    /// (its mass states take the volume change through `x` alone), so `v` may then be empty.
    /// Generic over the scalar, so [`crate::pneumatics::dual::Dual`] gives exact Jacobians (used
    /// by the linearisation). `dy` must have the length of `y`.
    pub fn rhs<S: Scalar>(&self, y: &[S], voltage: &[S], x: &[S], v: &[S], dy: &mut [S]) {
        let mut p_heap = Vec::new();
        self.rhs_with(y, voltage, x, v, dy, &mut p_heap, None);
    }

    /// [`Self::rhs`] with a caller-owned pressure buffer (grown to the node count on the first
    /// call, then reused: the integrator does not allocate per evaluation); with `exergy`,
    /// also the rate \[W\] at which the reservoirs deliver exergy ([`Self::boundary_exergy_rate`],
    /// from the same flows).
    #[allow(clippy::too_many_arguments)]
    #[expect(
        clippy::too_many_lines,
        reason = "the network ODE's right-hand side in one pass over the element kinds (the hot path: no calls between the stages, no temporaries)"
    )]
    pub(super) fn rhs_with<S: Scalar>(
        &self,
        y: &[S],
        voltage: &[S],
        x: &[S],
        vel: &[S],
        dy: &mut [S],
        p_heap: &mut Vec<S>,
        mut exergy: Option<&mut S>,
    ) {
        let nn = self.node_fixed_volume.len();
        let nl = self.lines.len();
        let nv = self.valves.len();
        let (m, rest) = y.split_at(nn);
        let (q, rest) = rest.split_at(nl);
        let (xv, rest) = rest.split_at(nv);
        let (vv, temps) = rest.split_at(nv);
        let (dm, drest) = dy.split_at_mut(nn);
        let (dq, drest) = drest.split_at_mut(nl);
        let (dxv, drest) = drest.split_at_mut(nv);
        let (dvv, dtemps) = drest.split_at_mut(nv);
        // Pressures (a caller-owned buffer: no allocation once it has grown to `nn`).
        p_heap.resize(nn, S::cst(0.0));
        let p: &mut [S] = &mut p_heap[..nn];
        // Node volumes first (in `p`), chamber by chamber in the order node_volume_s sums them,
        // then the pressures: one pass over a flat array instead of a call per node.
        for n in 0..nn {
            p[n] = S::cst(self.node_fixed_volume[n]);
            dm[n] = S::cst(0.0);
        }
        for ch in &self.node_chambers {
            p[ch.node] = p[ch.node]
                + chamber::volume(ch.side, ch.area, ch.dead_volume, ch.stroke, x[ch.cyl]);
        }
        for n in 0..nn {
            p[n] = chamber::pressure(m[n].max_c(0.0), p[n], self.rt);
        }
        for (k, th) in self.thermal.iter().enumerate() {
            p[th.node] = self.pressure_of(th.node, m[th.node].max_c(0.0), Some(temps[k]), x);
        }
        for (i, v) in self.valves.iter().enumerate() {
            // The ideal valve (no offset, zero-lap) is paper eq. 8 itself there.
            let flow = leakage::port_mass_flow(
                &v.law,
                xv[i],
                v.null_offset,
                v.underlap,
                v.p_supply,
                p[v.port],
                v.p_exhaust,
                v.flow_gain,
            );
            dm[v.port] = dm[v.port] + flow;
            if let Some(e) = exergy.as_deref_mut() {
                *e = *e + self.valve_exergy_flow(i, xv[i], p[v.port], flow);
            }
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
            let flow = valve::port_mass_flow(
                &leak.law,
                S::cst(-1.0),
                leak.p_ambient,
                p[leak.node],
                leak.p_ambient,
                self.gas.rho0.value,
                self.gas.t0.value,
                self.gas.temperature.value,
            );
            dm[leak.node] = dm[leak.node] + flow;
            if let Some(e) = exergy.as_deref_mut() {
                *e = *e + flow * self.reservoir_exergy(leak.p_ambient);
            }
        }
        if self.any_leakage {
            let mu = self.gas.viscosity.value;
            let p_amb = S::cst(self.p_ambient);
            for c in &self.cyl {
                let [a, b] = c.node;
                let across = leakage::gap_mass_flow(c.leak_piston, p[a], p[b], mu, self.rt);
                dm[a] = dm[a] - across;
                dm[b] = dm[b] + across;
                for n in [a, b] {
                    dm[n] =
                        dm[n] - leakage::gap_mass_flow(c.leak_ambient, p[n], p_amb, mu, self.rt);
                }
            }
        }
        for (i, l) in self.lines.iter().enumerate() {
            dm[l.from] = dm[l.from] - q[i];
            dm[l.to] = dm[l.to] + q[i];
            // Paper eq. 13 (line.rs) with the element's inertance weight and time-constant
            // factor (both 1 for a lumped element: bit-for-bit eq. 13); `τ_f` and `A·w/L` from
            // the factors compiled once (the same numbers as line::friction_time_constant and
            // line::area give).
            let tau = (p[l.from] + p[l.to]) * 0.5 * l.tau_per_pa * l.tau_scale;
            dq[i] = (p[l.from] - p[l.to]) * l.flow_gain - q[i] / tau;
        }
        for k in &self.links {
            let g = crate::pneumatics::line_distributed::heat_conductance(
                k.v_side,
                k.tau_factor,
                k.d,
                (p[k.a] + p[k.b]) * 0.5,
                &self.line_gas,
            );
            let flow = g * (p[k.a] - p[k.b]);
            dm[k.a] = dm[k.a] - flow;
            dm[k.b] = dm[k.b] + flow;
        }
        for (k, th) in self.thermal.iter().enumerate() {
            let r = self.thermal_rates(th, temps[k], p[th.node], dm[th.node], x, vel);
            dtemps[k] = r.dt_c;
        }
    }

    /// The energy balance of thermal chamber `th` ([`crate::pneumatics::thermal::rates`]) at
    /// temperature `t_c` \[K\], node pressure `p` \[Pa\] and net node inflow `dm` [kg/s].
    fn thermal_rates<S: Scalar>(
        &self,
        th: &ThermalRes,
        t_c: S,
        p: S,
        dm: S,
        x: &[S],
        vel: &[S],
    ) -> crate::pneumatics::thermal::ThermalRates<S> {
        let cy = &self.cyl[th.cyl];
        let (v_c, dv_c) = self.chamber_volume_and_rate(th, x, vel);
        let ha = crate::pneumatics::thermal::wall_area(cy.area, v_c) * th.h;
        crate::pneumatics::thermal::rates(
            &crate::pneumatics::thermal::ThermalNode {
                p,
                t_c,
                v_c,
                dv_c,
                v_f: self.node_fixed_volume[th.node],
                dm,
                ha,
            },
            &self.tgas,
        )
    }

    /// Volume \[m³\] and volume rate [m³/s] of thermal chamber `th`; the rate is zero at the end
    /// stop the piston presses into (as [`chamber::volume_rate`]).
    fn chamber_volume_and_rate<S: Scalar>(&self, th: &ThermalRes, x: &[S], vel: &[S]) -> (S, S) {
        let cy = &self.cyl[th.cyl];
        let xc = x[th.cyl];
        let v_c = chamber::volume(th.side, cy.area, cy.dead_volume, cy.stroke, xc);
        let v = vel.get(th.cyl).copied().unwrap_or(S::cst(0.0));
        let clamped = (xc.re() <= 0.0 && v.re() < 0.0) || (xc.re() >= cy.stroke && v.re() > 0.0);
        let dv_c = match (clamped, th.side) {
            (true, _) => S::cst(0.0),
            (false, ChamberSide::One) => v * cy.area,
            (false, ChamberSide::Two) => -v * cy.area,
        };
        (v_c, dv_c)
    }

    /// Energy flows of the thermal chamber on node `n` in `state` at cylinder coordinates `x`
    /// \[m\] and velocities `v` [m/s] (`None` for an isothermal node): the enthalpy carried in,
    /// the wall heat in, and the work done on the piston `P·V̇_c`, all \[W\]; `U_c = P·V_c/(κ − 1)`
    /// \[J\] is the chamber gas's internal energy. The first law `dU_c/dt = H + Q̇ − P·V̇_c` is what
    /// the integrator conserves (tests/suite/thermal_chambers.rs closes it to 1e-6).
    pub fn chamber_energy_flows(
        &self,
        state: &NetworkState,
        n: usize,
        x: &[f64],
        v: &[f64],
    ) -> Option<ChamberEnergy> {
        let k = self.node_thermal[n]?;
        let th = &self.thermal[k];
        let y = self.pack_state(state);
        let mut dy = vec![0.0; y.len()];
        let mut buf = Vec::new();
        self.rhs_with(&y, &state.voltage, x, v, &mut dy, &mut buf, None);
        let p = self.node_pressure(state, n, x);
        let r = self.thermal_rates(th, state.chamber_temperature[k], p, dy[n], x, v);
        let (v_c, dv_c) = self.chamber_volume_and_rate(th, x, v);
        Some(ChamberEnergy {
            enthalpy_in: r.enthalpy,
            heat_in: r.heat,
            work_out: p * dv_c,
            internal_energy: p * v_c / (self.tgas.kappa - 1.0),
            chamber_mass_rate: r.dm_c,
        })
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn derivative(
        &self,
        y: &[f64],
        voltage: &[f64],
        x: &[f64],
        v: &[f64],
        dy: &mut [f64],
        p: &mut Vec<f64>,
        exergy: Option<&mut f64>,
    ) {
        self.rhs_with(y, voltage, x, v, dy, p, exergy);
    }

    /// [`Self::node_volume`], generic over the scalar.
    #[inline]
    pub fn node_volume_s<S: Scalar>(&self, n: usize, x: &[S]) -> S {
        let mut v = S::cst(self.node_fixed_volume[n]);
        let chambers =
            &self.node_chambers[self.node_chamber_start[n]..self.node_chamber_start[n + 1]];
        for ch in chambers {
            v = v + chamber::volume(ch.side, ch.area, ch.dead_volume, ch.stroke, x[ch.cyl]);
        }
        v
    }
}
