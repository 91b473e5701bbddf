//! Valve spool: second-order dynamics from input voltage to relative opening, saturated at ±1.
//!
//! # Equation (paper eq. 9)
//! `ẍ_v + 2·ζ·ω·ẋ_v + ω²·x_v = K_v·ω²·u`, with `x_v` [-] the relative spool position,
//! `ω` [rad/s] the natural frequency, `ζ` [-] the damping ratio, `K_v` [1/V] the gain and
//! `u` \[V\] the input voltage, clamped to `[−u_max, u_max]` before it reaches the spool.
//!
//! Saturation without windup: the spool has hard end stops at ±1. [`SpoolState::clamp`] (called
//! after every integration sub-step) puts the position back on the stop and removes any velocity
//! pointing further out, so no hidden state accumulates beyond the stop and the spool leaves it
//! as soon as the net drive reverses.
//!
//! # Source
//! Paper eq. 9. Default `ω`, `ζ`, `K_v` are assumptions (see [`super::params`]).
//!
//! # Limitations
//! Linear between the stops; no hysteresis, dead band, or flow forces on the spool.

use super::dual::Scalar;
use super::params::{param_table, visit_table, Bound, Param, ParamVisitor, Source};

param_table! {
    /// Spool parameters.
    #[derive(Clone, Debug, PartialEq)]
    pub struct SpoolParams {
        params {
            /// Natural frequency `ω` [rad/s], in `(0, 2π·1e4]`: 10 kHz, ten times the fastest
            /// piezo servo valves (≈ 1 kHz); the default is 2π·100.
            natural_frequency: "natural_frequency", "rad/s",
                Bound::PositiveAtMost(2.0 * std::f64::consts::PI * 1e4),
                Some("natural_frequency"),
                Param::new(
                    2.0 * std::f64::consts::PI * 100.0,
                    Source::Assumption(
                        "100 Hz spool bandwidth, the order of the cut-off frequency of M5-size \
                         proportional spool valves (Festo MPYE datasheet); the paper gives none",
                    ),
                );
            /// Damping ratio `ζ` [-], in `(0, 100]`: at ζ = 100 the spool is already a
            /// first-order lag of time constant 2ζ/ω (a 0.3 s lag at 100 Hz); more is a typo.
            damping_ratio: "damping_ratio", "1", Bound::PositiveAtMost(100.0), Some("damping_ratio"),
                Param::new(
                    0.7,
                    Source::Assumption("0.7, a well-damped second-order spool; the paper gives none"),
                );
            /// Gain `K_v` [1/V], in `(0, 100]`: 100 1/V opens the spool fully at 10 mV, the
            /// order of an analogue input's noise; more is a unit error (1/mV).
            gain: "gain", "1/V", Bound::PositiveAtMost(100.0), Some("gain"),
                Param::new(
                    0.2,
                    Source::Assumption(
                        "0.2 1/V: ±5 V about the 5 V mid-point of a 0–10 V proportional valve gives \
                         full spool travel ±1",
                    ),
                );
            /// Input voltage limit `u_max` \[V\], in `(0, 100]`: valve command inputs are
            /// ±10 V (or 24 V supplies); 100 V is no signal input.
            max_voltage: "max_voltage", "V", Bound::PositiveAtMost(100.0), Some("max_voltage"),
                Param::new(5.0, Source::Assumption("±5 V about mid-point: the 0–10 V input range"));
        }
    }
}

impl SpoolParams {
    /// Visits `prefix.{natural_frequency,damping_ratio,gain,max_voltage}`.
    pub fn visit_params(&mut self, prefix: &str, v: &mut dyn ParamVisitor) {
        visit_table(prefix, Self::PARAMS, self, v);
    }

    /// Clamps a voltage command to `[−u_max, u_max]` \[V\]; NaN becomes 0 V (spool centres).
    pub fn clamp_voltage(&self, u: f64) -> f64 {
        if u.is_nan() {
            0.0
        } else {
            u.clamp(-self.max_voltage.value, self.max_voltage.value)
        }
    }

    /// Spool acceleration [1/s²] at position `x`, velocity `v` [1/s] and (clamped) input `u` \[V\].
    pub fn acceleration<S: Scalar>(&self, x: S, v: S, u: S) -> S {
        let w = self.natural_frequency.value;
        u * (self.gain.value * w * w) - v * (2.0 * self.damping_ratio.value * w) - x * (w * w)
    }
}

/// Spool state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SpoolState {
    /// Relative position `x_v` [-] in [−1, 1].
    pub x: f64,
    /// Velocity `ẋ_v` [1/s].
    pub v: f64,
}

impl SpoolState {
    /// Enforces the end stops at ±1 without windup.
    pub fn clamp(&mut self) {
        if self.x >= 1.0 {
            self.x = 1.0;
            self.v = self.v.min(0.0);
        } else if self.x <= -1.0 {
            self.x = -1.0;
            self.v = self.v.max(0.0);
        }
    }
}
