//! The right-hand side of the network ODE, generic over the scalar (f64 or dual numbers).

#[allow(unused_imports)]
use super::*;

impl Network {
    /// Time derivative of the continuous state, packed as
    /// `[node masses | line flows | spool x | spool v]` (see [`Self::state_names`]), for held
    /// valve voltages `voltage` \[V\] and cylinder coordinates `x` \[m\]. Generic over the scalar,
    /// so [`crate::pneumatics::dual::Dual`] gives exact Jacobians (used by the linearisation).
    /// `dy` must have the length of `y`.
    pub fn rhs<S: Scalar>(&self, y: &[S], voltage: &[S], x: &[S], dy: &mut [S]) {
        let mut p_heap = Vec::new();
        self.rhs_with(y, voltage, x, dy, &mut p_heap);
    }

    /// [`Self::rhs`] with a caller-owned pressure buffer for networks of more than 64 nodes
    /// (distributed lines), so the integrator does not allocate per evaluation.
    pub(super) fn rhs_with<S: Scalar>(
        &self,
        y: &[S],
        voltage: &[S],
        x: &[S],
        dy: &mut [S],
        p_heap: &mut Vec<S>,
    ) {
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
        let p: &mut [S] = if nn <= 64 {
            &mut p[..nn]
        } else {
            p_heap.resize(nn, S::cst(0.0));
            &mut p_heap[..]
        };
        for n in 0..nn {
            p[n] = chamber::pressure(m[n].max_c(0.0), self.node_volume_s(n, x), self.rt);
            dm[n] = S::cst(0.0);
        }
        let gas_ref = (
            self.gas.rho0.value,
            self.gas.t0.value,
            self.gas.temperature.value,
        );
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
                gas_ref,
            );
            dm[v.port] = dm[v.port] + flow;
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
                    self.gas.rho0.value,
                    self.gas.t0.value,
                    self.gas.temperature.value,
                );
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
        let mu = self.gas.viscosity.value;
        for (i, l) in self.lines.iter().enumerate() {
            dm[l.from] = dm[l.from] - q[i];
            dm[l.to] = dm[l.to] + q[i];
            // Paper eq. 13 (line.rs) with the element's inertance weight and time-constant
            // factor (both 1 for a lumped element: bit-for-bit eq. 13).
            let tau = line::friction_time_constant(l.d, (p[l.from] + p[l.to]) * 0.5, self.rt, mu)
                * l.tau_scale;
            dq[i] = (p[l.from] - p[l.to]) * (line::area(l.d) * l.gain / l.l) - q[i] / tau;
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
    }

    pub(super) fn derivative(
        &self,
        y: &[f64],
        voltage: &[f64],
        x: &[f64],
        dy: &mut [f64],
        p: &mut Vec<f64>,
    ) {
        self.rhs_with(y, voltage, x, dy, p);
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
}
