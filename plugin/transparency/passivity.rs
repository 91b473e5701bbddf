//! Passivity observer (Hannaford & Ryu 2002) on the master port and on the teleoperator
//! two-port.
//!
//! # Equations
//! Master port: `E_m(t_k) = Σ_{i≤k} F_hand,i·v_m,i·Δt` [J], the energy the operator has put into
//! the master. Two-port: `E_2(t_k) = Σ (F_hand,i·v_m,i − F_contact,i·v_s,i)·Δt` [J], the energy
//! the teleoperator has absorbed (operator in, environment out).
//!
//! A system that starts at rest with no stored energy is passive at a port iff the energy into
//! it never drops below zero. With the simulation's forces held over each step (explicit) and
//! Rapier's symplectic Euler (`x_k = x_{k−1} + v_k·Δt`), `F_i·v_i·Δt` is exactly the work done by
//! the applied force over step `i`, so the sum is the discrete work, not a quadrature of it,
//! when the trace has one row per physics step. With a coarser output period it is a rectangle
//! rule and its error is `O(Δt_out)`.
//!
//! # Source
//! B. Hannaford, J.-H. Ryu, "Time-domain passivity control of haptic interfaces", IEEE Trans.
//! Robot. Autom. 18(1), 2002.
//!
//! # Limitations
//! The pneumatic rig is not passive at the master port by construction once the controller
//! runs (the supply is an energy source); the observer measures, it does not control. The
//! threshold `ε` for "never below zero" must come from the accuracy of the forces (contact
//! forces are read from impulses) and is the caller's.

use crate::scenario::TraceRow;

/// A running energy sum.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct PassivityObserver {
    /// Energy into the port so far [J].
    pub energy_j: f64,
    /// Lowest value of `energy_j` so far [J] (≤ 0; 0 at the start).
    pub min_energy_j: f64,
    /// `Σ |F·v|·Δt` so far [J]: the energy throughput, the scale for a relative threshold.
    pub throughput_j: f64,
}

impl PassivityObserver {
    /// Adds a step: power `f·v` [W] held over `dt` [s].
    pub fn observe(&mut self, power_w: f64, dt: f64) {
        self.energy_j += power_w * dt;
        self.throughput_j += power_w.abs() * dt;
        self.min_energy_j = self.min_energy_j.min(self.energy_j);
    }

    /// The master-port observer over `rows` (output period `dt` [s]; the first row, the initial
    /// state, carries no step).
    pub fn master_port(rows: &[TraceRow], dt: f64) -> Self {
        let mut o = Self::default();
        for r in rows.iter().skip(1) {
            o.observe(r.f_hand_n * r.v_master_m_s, dt);
        }
        o
    }

    /// The two-port observer over `rows`: operator power in minus environment power out.
    pub fn two_port(rows: &[TraceRow], dt: f64) -> Self {
        let mut o = Self::default();
        for r in rows.iter().skip(1) {
            o.observe(
                r.f_hand_n * r.v_master_m_s - r.f_contact_n * r.v_slave_m_s,
                dt,
            );
        }
        o
    }

    /// Whether the energy stayed at or above `−eps` [J].
    pub fn passive(&self, eps: f64) -> bool {
        self.min_energy_j >= -eps
    }
}
