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
use super::params::{Bound, Param, ParamVisitor};

/// Spool parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct SpoolParams {
    /// Natural frequency `ω` [rad/s], > 0.
    pub natural_frequency: Param,
    /// Damping ratio `ζ` [-], > 0.
    pub damping_ratio: Param,
    /// Gain `K_v` [1/V], > 0.
    pub gain: Param,
    /// Input voltage limit `u_max` \[V\], > 0.
    pub max_voltage: Param,
}

impl SpoolParams {
    /// Visits `prefix.{natural_frequency,damping_ratio,gain,max_voltage}`.
    pub fn visit_params(&mut self, prefix: &str, v: &mut dyn ParamVisitor) {
        v.visit(
            &format!("{prefix}.natural_frequency"),
            "rad/s",
            Bound::Positive,
            &mut self.natural_frequency,
        );
        v.visit(
            &format!("{prefix}.damping_ratio"),
            "1",
            Bound::Positive,
            &mut self.damping_ratio,
        );
        v.visit(
            &format!("{prefix}.gain"),
            "1/V",
            Bound::Positive,
            &mut self.gain,
        );
        v.visit(
            &format!("{prefix}.max_voltage"),
            "V",
            Bound::Positive,
            &mut self.max_voltage,
        );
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
