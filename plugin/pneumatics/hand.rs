//! Operator hand: a mass–spring–damper rigidly gripping the master rod.
//!
//! # Equations (paper eq. 1, docs/model.md)
//! `m_h·ẍ_h = F_h − B_h·(ẋ_h − ẋ_m) − k_h·(x_h − x_m)`; the force the hand puts on the master
//! rod (what the operator feels) is `F_hand = k_h·(x_h − x_m) + B_h·(ẋ_h − ẋ_m)` \[N\].
//! Two drives: a prescribed hand position `x_h(t)` (then `m_h` drops out), or a prescribed
//! muscle force `F_h(t)` \[N\] acting on the hand mass.
//!
//! # Source
//! Paper eq. 1–2 (after Speich, Shao & Goldfarb 2005). Default `m_h`, `B_h`, `k_h` are
//! assumptions (see [`super::params`]).
//!
//! # Limitations
//! Linear, time-invariant hand; real grip stiffness and damping rise with grip force.
//! In the Rapier coupling the hand force is applied explicitly once per physics step; with the
//! default values this is stable for steps up to ≈ 2·sqrt(m_p/k_h) (≈ 40 ms).

use super::params::{param_table, visit_table, Bound, Param, ParamVisitor, Source};

/// Largest hand stiffness `k_h` accepted \[N/m\]: 5e4 N/m, ten times the stiffest human arm
/// endpoint stiffness measured (a few kN/m, Mussa-Ivaldi, Hogan & Bizzi 1985). It also keeps
/// the force Rapier is handed, `k_h` times a hand displacement within the world's reach
/// (`rig::gate::REACH`, 1 km, both ways), at most `rig::gate::MAX_FORCE` = 1e8 N.
pub const MAX_HAND_STIFFNESS: f64 = 5e4;

/// Hand mass bounds \[kg\]: from 1 g (a fingertip on a haptic handle) to 100 kg (a whole arm and
/// more); outside it is a unit error, not a hand.
pub const HAND_MASS: Bound = Bound::Closed(1e-3, 100.0);

param_table! {
    /// Hand parameters. All SI.
    #[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
    #[derive(Clone, Debug, PartialEq)]
    pub struct HandParams {
        params {
            /// Hand mass `m_h` \[kg\], in \[1e-3, 100\] ([`HAND_MASS`]).
            mass: "mass", "kg", HAND_MASS, None,
                Param::new(
                    0.5,
                    Source::Assumption(
                        "0.5 kg, within the range of second-order hand/arm models reviewed by Speich, \
                         Shao & Goldfarb 2005 (paper ref. [13]); the paper gives none",
                    ),
                );
            /// Hand damping `B_h` [N·s/m], in `[0, 1e4]`: a hundred times the damping of a
            /// stiffened human arm (tens of N·s/m, Speich et al. 2005).
            damping: "damping", "N*s/m", Bound::Closed(0.0, 1e4), None,
                Param::new(
                    5.0,
                    Source::Assumption("5 N·s/m, same range (Speich et al. 2005, paper ref. [13])"),
                );
            /// Hand stiffness `k_h` [N/m], in (0, 5e4] ([`MAX_HAND_STIFFNESS`]).
            stiffness: "stiffness", "N/m", Bound::PositiveAtMost(MAX_HAND_STIFFNESS), None,
                Param::new(
                    500.0,
                    Source::Assumption(
                        "500 N/m, a relaxed grip in the same range (Speich et al. 2005, ref. [13])",
                    ),
                );
        }
    }
}

impl HandParams {
    /// Visits `hand.{mass,damping,stiffness}` (the hand is not part of the rig file: it is the
    /// scenario's operator).
    pub fn visit_params(&mut self, v: &mut dyn ParamVisitor) {
        visit_table("hand", Self::PARAMS, self, v);
    }

    /// Force \[N\] the hand at `(x_h, v_h)` exerts on the master rod at `(x_m, v_m)`.
    pub fn force_on_master(&self, x_h: f64, v_h: f64, x_m: f64, v_m: f64) -> f64 {
        self.stiffness.value * (x_h - x_m) + self.damping.value * (v_h - v_m)
    }

    /// Hand acceleration [m/s²] under muscle force `f_h` \[N\].
    pub fn acceleration(&self, f_h: f64, x_h: f64, v_h: f64, x_m: f64, v_m: f64) -> f64 {
        (f_h - self.force_on_master(x_h, v_h, x_m, v_m)) / self.mass.value
    }

    /// Advances a force-driven hand by `h` \[s\] with classical RK4, the master moving linearly
    /// from `(x_m0)` at velocity `v_m` over the interval. Returns the new `(x_h, v_h)`.
    pub fn step_force_driven(
        &self,
        f_h: f64,
        x_h: f64,
        v_h: f64,
        x_m0: f64,
        v_m: f64,
        h: f64,
    ) -> (f64, f64) {
        let f = |t: f64, x: f64, v: f64| (v, self.acceleration(f_h, x, v, x_m0 + v_m * t, v_m));
        let (k1x, k1v) = f(0.0, x_h, v_h);
        let (k2x, k2v) = f(0.5 * h, x_h + 0.5 * h * k1x, v_h + 0.5 * h * k1v);
        let (k3x, k3v) = f(0.5 * h, x_h + 0.5 * h * k2x, v_h + 0.5 * h * k2v);
        let (k4x, k4v) = f(h, x_h + h * k3x, v_h + h * k3v);
        (
            x_h + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x),
            v_h + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v),
        )
    }
}
