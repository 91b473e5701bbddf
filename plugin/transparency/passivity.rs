//! Passivity observer (Hannaford & Ryu 2002) on the master port and on the teleoperator
//! two-port.
//!
//! # Equations
//! Master port: `E_m(t_k) = Σ_{i≤k} ½·(F_hand,i−1 + F_hand,i)·v_m,i·Δt` \[J\], the energy the
//! operator has put into the master. Two-port: `E_2(t_k) = Σ (½·(F_hand,i−1 + F_hand,i)·v_m,i −
//! F_contact,i·v_s,i)·Δt` \[J\], the energy the teleoperator has absorbed (operator in,
//! environment out).
//!
//! A system that starts at rest with no stored energy is passive at a port iff the energy into
//! it never drops below zero. The trace reports the hand force at each row's instant and the
//! mean rate `v_i = (x_i − x_i−1)/Δt` over the step before it, so the hand term is the
//! trapezoidal rule of `∫F·dx` (error `O(Δt²)` per unit time); the contact force is the step's
//! mean (its impulse over `Δt`), so its term is the step's work to the same order. With a coarser
//! output period the error grows as `O(Δt_out²)`.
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
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PassivityObserver {
    /// Energy into the port so far \[J\].
    pub energy_j: f64,
    /// Lowest value of `energy_j` so far \[J\] (≤ 0; 0 at the start).
    pub min_energy_j: f64,
    /// `Σ |F·v|·Δt` so far \[J\]: the energy throughput, the scale for a relative threshold.
    pub throughput_j: f64,
}

impl PassivityObserver {
    /// Adds a step: power `f·v` \[W\] held over `dt` \[s\].
    pub fn observe(&mut self, power_w: f64, dt: f64) {
        self.energy_j += power_w * dt;
        self.throughput_j += power_w.abs() * dt;
        self.min_energy_j = self.min_energy_j.min(self.energy_j);
    }

    /// The master-port observer over `rows` (output period `dt` \[s\]; the first row, the initial
    /// state, carries no step).
    pub fn master_port(rows: &[TraceRow], dt: f64) -> Self {
        let mut o = Self::default();
        for w in rows.windows(2) {
            o.observe(
                0.5 * (w[0].f_hand_n + w[1].f_hand_n) * w[1].v_master_m_s,
                dt,
            );
        }
        o
    }

    /// The two-port observer over `rows`: operator power in minus environment power out.
    pub fn two_port(rows: &[TraceRow], dt: f64) -> Self {
        let mut o = Self::default();
        for w in rows.windows(2) {
            let f_hand = 0.5 * (w[0].f_hand_n + w[1].f_hand_n);
            o.observe(
                f_hand * w[1].v_master_m_s - w[1].f_contact_n * w[1].v_slave_m_s,
                dt,
            );
        }
        o
    }

    /// Whether the energy stayed at or above `−eps` \[J\].
    pub fn passive(&self, eps: f64) -> bool {
        self.min_energy_j >= -eps
    }
}
