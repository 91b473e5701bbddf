//! The network's stored exergy and the exergy its reservoirs deliver ([`crate::pneumatics::exergy`]).

use super::{chamber, line, Network, NetworkState, Scalar};
use crate::pneumatics::exergy;

impl Network {
    /// Dead state of the exergy account: `(P_0, T_0)` = (the lowest reservoir pressure \[Pa\],
    /// the gas temperature \[K\]).
    pub fn dead_state(&self) -> (f64, f64) {
        (self.p_ambient, self.gas.temperature.value)
    }

    /// Stored exergy \[J\] of the gas in `state` at cylinder coordinates `x` \[m\]: every node's gas
    /// (a thermal node as its chamber parcel at `T_c` and its fixed parcel at `T_w`) plus every
    /// line element's column kinetic energy ([`crate::pneumatics::exergy`]).
    pub fn stored_exergy(&self, state: &NetworkState, x: &[f64]) -> f64 {
        let (p0, t0) = self.dead_state();
        let (r, kappa) = (self.gas.r.value, self.gas.kappa.value);
        let mut total = 0.0;
        let nn = self.node_fixed_volume.len();
        let mut p_small = [0.0; 64];
        let mut p_heap = Vec::new();
        let p: &mut [f64] = if nn <= 64 {
            &mut p_small[..nn]
        } else {
            p_heap.resize(nn, 0.0);
            &mut p_heap[..]
        };
        for (n, pn) in p.iter_mut().enumerate() {
            *pn = self.node_pressure(state, n, x);
            match self.node_thermal[n] {
                Some(k) => {
                    let th = &self.thermal[k];
                    let cy = &self.cyl[th.cyl];
                    let t_c = state.chamber_temperature[k];
                    let v_c =
                        chamber::volume(th.side, cy.area, cy.dead_volume, cy.stroke, x[th.cyl]);
                    let v_f = self.node_fixed_volume[n];
                    let (m_c, m_f) = (*pn * v_c / (r * t_c), *pn * v_f / (r * t0));
                    total += exergy::parcel(m_c, v_c, t_c, p0, t0, r, kappa)
                        + exergy::parcel(m_f, v_f, t0, p0, t0, r, kappa);
                }
                None => {
                    let v = self.node_volume(n, x);
                    total += exergy::parcel(state.node_mass[n], v, t0, p0, t0, r, kappa);
                }
            }
        }
        for (i, l) in self.lines.iter().enumerate() {
            let rho = 0.5 * (p[l.from] + p[l.to]) / self.rt;
            total += exergy::column_kinetic(l.l, line::area(l.d), l.gain, state.line_flow[i], rho);
        }
        total
    }

    /// Flow exergy `R·T_0·ln(P_r/P_0)` [J/kg] of gas leaving a reservoir at `p_r` \[Pa\] (zero at
    /// `P_0`, without evaluating the logarithm).
    pub(super) fn reservoir_exergy(&self, p_r: f64) -> f64 {
        let (p0, t0) = self.dead_state();
        if p_r == p0 {
            0.0
        } else {
            exergy::reservoir_flow(p_r, p0, self.gas.r.value * t0)
        }
    }

    /// Exergy rate \[W\] that valve `i` (spool at `x_v`, port at `p_port` \[Pa\], net flow into the
    /// port `flow` [kg/s]) brings from its reservoirs: each edge's mass flow from its reservoir
    /// times that reservoir's flow exergy. A zero-lap valve has one edge open, so the net flow
    /// is that edge's; an underlapped or offset valve splits it ([`crate::pneumatics::leakage`]).
    pub(super) fn valve_exergy_flow<S: Scalar>(&self, i: usize, x_v: S, p_port: S, flow: S) -> S {
        let v = &self.valves[i];
        let (psi_s, psi_e) = (
            self.reservoir_exergy(v.p_supply),
            self.reservoir_exergy(v.p_exhaust),
        );
        let opening = x_v + v.null_offset;
        if v.underlap == 0.0 {
            return if opening.re() > 0.0 {
                flow * psi_s
            } else {
                flow * psi_e
            };
        }
        let gas = (
            self.gas.rho0.value,
            self.gas.t0.value,
            self.gas.temperature.value,
        );
        let a_s = (opening + v.underlap).clamp_c(0.0, 1.0);
        let a_e = (-opening + v.underlap).clamp_c(0.0, 1.0);
        let fill = a_s
            * v.law
                .mass_flow(S::cst(v.p_supply), p_port, gas.0, gas.1, gas.2);
        let vent = a_e
            * v.law
                .mass_flow(p_port, S::cst(v.p_exhaust), gas.0, gas.1, gas.2);
        fill * psi_s - vent * psi_e
    }

    /// Rate \[W\] at which the reservoirs deliver exergy into the network in the packed state `y`
    /// (see [`Self::rhs`]) at cylinder coordinates `x` \[m\]: every valve's supply and exhaust
    /// edge and every leak fault, each mass flow from its reservoir times that reservoir's flow
    /// exergy `R·T_0·ln(P_r/P_0)` (seal leaks vent to `P_0` and carry none). The integrator
    /// accumulates it when [`super::Workspace::track_exergy`] is set.
    pub fn boundary_exergy_rate(&self, y: &[f64], x: &[f64]) -> f64 {
        let mut dy = vec![0.0; y.len()];
        let mut buf = Vec::new();
        let mut e = 0.0;
        self.rhs_with(
            y,
            &vec![0.0; self.valves.len()],
            x,
            &[],
            &mut dy,
            &mut buf,
            Some(&mut e),
        );
        e
    }
}
