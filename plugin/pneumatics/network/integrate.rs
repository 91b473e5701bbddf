//! Integration over a physics step: controller sampling (zero-order hold), RK4 sub-steps split at sample instants, clamps, state packing.

use super::{controller, CylinderMotion, LineRes, Network, NetworkState, SpoolState};
use crate::numeric::Rk4;
use crate::pneumatics::circuit::SensorTarget;

impl Network {
    pub(super) fn sensor_value(&self, s: usize, state: &NetworkState, x: &[f64]) -> f64 {
        match self.sensors[s] {
            SensorTarget::Cylinder(c) => x[c],
            SensorTarget::Node(n) => self.node_pressure(state, n, x),
        }
    }

    /// What a controller reads from sensor `s` now: the true value with the active sensor faults
    /// (bias, noise, dropout hold; [`super::fault`]); remembered in `state.sensor_held`.
    pub(super) fn read_sensor(&self, s: usize, state: &mut NetworkState, x: &[f64]) -> f64 {
        let f = &self.faults;
        if f.sensor_dropout.get(s).copied().unwrap_or(false) {
            return state.sensor_held[s];
        }
        let mut v = self.sensor_value(s, state, x);
        if let Some(&b) = f.sensor_bias.get(s) {
            v += b;
        }
        if let Some(&sd) = f.sensor_noise.get(s) {
            if sd != 0.0 {
                v += sd * crate::pneumatics::fault::normal(&mut state.rng);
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
        ws.v.resize(nc, 0.0);
        for (c, mo) in motion.iter().enumerate().take(nc) {
            ws.v[c] = mo.v;
        }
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

    pub(super) fn rk4(
        &self,
        ws: &mut Workspace,
        t: f64,
        h: f64,
        t_start: f64,
        motion: &[CylinderMotion],
        voltage: &[f64],
    ) {
        let nc = self.cyl.len();
        let set_x = |x: &mut [f64], tt: f64| {
            for c in 0..nc {
                x[c] = motion[c].x0 + motion[c].v * (tt - t_start);
            }
        };
        let Workspace {
            y,
            rk,
            x,
            v,
            p,
            track_exergy,
            exergy_in,
        } = ws;
        // The reservoirs' exergy delivery, when tracked, from the same flows and by the same
        // RK4 weights as the masses it goes with.
        let mut b = [0.0; 4];
        let track = *track_exergy;
        rk.step(y, t, h, |stage, ts, ys, dy| {
            set_x(x, ts);
            self.derivative(ys, voltage, x, v, dy, p, track.then_some(&mut b[stage]));
        });
        if track {
            *exergy_in += h / 6.0 * (b[0] + 2.0 * b[1] + 2.0 * b[2] + b[3]);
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
        // A chamber temperature cannot leave (0, ∞); guard an RK4 overshoot of a node that a
        // sub-step nearly emptied (its temperature then carries no energy).
        let off = nn + nl + 2 * nv;
        for t in &mut y[off..] {
            if t.is_nan() || *t < 1.0 {
                *t = 1.0;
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
        y.extend_from_slice(&s.chamber_temperature);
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
        let (off, nt) = (nn + nl + 2 * nv, s.chamber_temperature.len());
        s.chamber_temperature.copy_from_slice(&y[off..off + nt]);
    }
}

/// Scratch buffers for [`Network::advance_with`].
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    pub(super) y: Vec<f64>,
    /// RK4 stage buffers (`k[0]` doubles as the derivative of [`Network::node_mass_rates`]).
    pub(super) rk: Rk4,
    pub(super) x: Vec<f64>,
    /// Cylinder velocities over the step [m/s].
    pub(super) v: Vec<f64>,
    /// Node pressures of the right-hand side \[Pa\] (one per node).
    pub(super) p: Vec<f64>,
    /// Whether [`Network::advance_with`] integrates the reservoirs' exergy delivery.
    pub track_exergy: bool,
    /// Exergy delivered by the reservoirs since tracking began \[J\]
    /// ([`Network::boundary_exergy_rate`], integrated with the RK4 weights).
    pub exergy_in: f64,
}

impl Workspace {
    /// The packed derivative of the last [`Network::node_mass_rates`] call (node masses first).
    pub(crate) fn rates(&self) -> &[f64] {
        &self.rk.k[0]
    }

    /// Buffers sized for `net`.
    pub fn new(net: &Network) -> Self {
        let n = net.node_fixed_volume.len()
            + net.lines.len()
            + 2 * net.valves.len()
            + net.thermal.len();
        let nn = net.node_fixed_volume.len();
        Self {
            y: Vec::with_capacity(n),
            rk: Rk4::new(n),
            x: vec![0.0; net.cyl.len()],
            v: vec![0.0; net.cyl.len()],
            p: vec![0.0; nn],
            track_exergy: false,
            exergy_in: 0.0,
        }
    }
}
