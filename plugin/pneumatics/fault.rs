//! Fault models of the pneumatic network: leaks, supply loss, stuck spools, and position- or
//! pressure-sensor bias, noise and dropout. The scenario runner switches them on and off in time
//! ([`crate::scenario::config::Fault`]); here is what each does to the equations.
//!
//! # Equations (SI, pressures absolute)
//! - **Leak** at node `n` to ambient `P_a` through an orifice of sonic conductance `C_l`
//!   [m³/(Pa·s)] and critical ratio `b_l` (ISO 6358, paper eq. 8 with the opening fixed at 1):
//!   `ṁ_n −= C_l·ρ_0·P_n·sqrt(T_0/T)·ψ(P_a/P_n)` for `P_n > P_a` (reversed below), with the same
//!   laminar regularisation as the valves ([`super::valve`]).
//! - **Supply loss**: a valve's supply pressure drops to a given value (default: the exhaust
//!   pressure, a vented supply line) and is restored on recovery. Its port then fills from, or
//!   vents into, that pressure by the same ISO 6358 flow.
//! - **Stuck spool**: the spool keeps its position `x_v` (and zero velocity) whatever the
//!   voltage; eq. 9 is suspended for that valve.
//! - **Sensor bias** `b`: the controller reads `y + b` [sensor unit: m or Pa].
//! - **Sensor noise**: the controller reads `y + σ·ξ_k` with `ξ_k` standard normal, one draw per
//!   controller sample, from a seeded generator held in the network state (a run is repeatable
//!   bit for bit).
//! - **Sensor dropout**: the controller reads the last value it read before the dropout (hold).
//!
//! # Overlapping faults
//! Instances of one kind on one target that overlap in time stack by their meaning, and each
//! instance's end removes only its own share (the runner recomposes the state from the active
//! instances, `scenario::runner::faults`):
//! - a controller failure, a stuck spool and a sensor dropout act while any instance is
//!   active (a spool already stuck is not moved by a second instance's `position`);
//! - leaks on one node with one critical ratio are one orifice of the summed conductance
//!   `C_l = Σ C_l,i` (parallel orifices of one law add their conductances); with different
//!   critical ratios they act side by side, their flows adding;
//! - supply losses: the lowest remaining supply pressure of the active instances (the valve
//!   sees the most depleted line);
//! - sensor biases add; sensor noises, independent, add in quadrature
//!   (`σ = sqrt(Σ σ_i²)`).
//!
//! The trace's `faults_active` counts active instances, not kinds.
//!
//! # Source
//! Leak and supply flows: ISO 6358-1:2013, paper eq. 8. Fault list: the paper's safety argument
//! (§1, §6: the passive pneumatic connection remains when the controller or valves fail).
//!
//! # Limitations
//! Leaks are to a constant ambient; faults act on the network only (a mechanical fault such as
//! a seized rod is a Rapier joint limit, not modelled here). Noise is white at the controller's
//! sample rate (no sensor bandwidth).

use super::valve::FlowLaw;

/// A leak orifice from a node to ambient.
#[derive(Clone, Debug, PartialEq)]
pub struct Leak {
    /// Node index.
    pub node: usize,
    /// Orifice flow law (sonic conductance [m³/(Pa·s)], critical ratio).
    pub law: FlowLaw,
    /// Ambient pressure \[Pa\].
    pub p_ambient: f64,
}

/// Faults currently acting on a network (all inactive by default).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NetworkFaults {
    /// Active leaks.
    pub leaks: Vec<Leak>,
    /// Per valve: the spool is stuck (eq. 9 suspended).
    pub stuck: Vec<bool>,
    /// Per sensor: additive bias [m or Pa].
    pub sensor_bias: Vec<f64>,
    /// Per sensor: standard deviation of the additive white noise [m or Pa].
    pub sensor_noise: Vec<f64>,
    /// Per sensor: the controller holds the last value read.
    pub sensor_dropout: Vec<bool>,
}

impl NetworkFaults {
    /// No faults, sized for `valves` valves and `sensors` sensors.
    pub fn none(valves: usize, sensors: usize) -> Self {
        Self {
            leaks: Vec::new(),
            stuck: vec![false; valves],
            sensor_bias: vec![0.0; sensors],
            sensor_noise: vec![0.0; sensors],
            sensor_dropout: vec![false; sensors],
        }
    }

    /// Whether any fault is active.
    pub fn any(&self) -> bool {
        !self.leaks.is_empty()
            || self.stuck.iter().any(|&s| s)
            || self.sensor_bias.iter().any(|&b| b != 0.0)
            || self.sensor_noise.iter().any(|&s| s != 0.0)
            || self.sensor_dropout.iter().any(|&d| d)
    }
}

/// A standard-normal draw from a xorshift64* state (Box–Muller on two uniforms); advances
/// `state`. Deterministic: the same seed gives the same sequence on every platform.
pub fn normal(state: &mut u64) -> f64 {
    let mut uniform = || {
        let mut x = *state;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        *state = x;
        let r = x.wrapping_mul(0x2545_F491_4F6C_DD1D);
        // 53 random bits in (0, 1].
        ((r >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    };
    let (u1, u2) = (uniform(), uniform());
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}
