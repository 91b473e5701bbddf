//! Cylinder seal friction: Coulomb + Stribeck + viscous (the static part of a LuGre-type
//! model), off by default.
//!
//! # Equations (SI)
//! The friction on the rod opposes its sliding velocity `v` [m/s] relative to the barrel:
//! ```text
//! F_f(v) = −sign(v)·F_s(v) − β·v                               [N]
//! F_s(v) = F_c + (F_b − F_c)·exp(−(v/v_s)²)                       (Stribeck curve)
//! |F_f| ≤ F_b at v = 0                                            (stiction)
//! ```
//! `F_c` \[N\] Coulomb (sliding) friction, `F_b ≥ F_c` \[N\] break-away (static) friction, `v_s`
//! [m/s] Stribeck velocity, `β` [N·s/m] the cylinder's viscous friction (paper eq. 2–3, already
//! in [`super::circuit::CylinderSpec::friction`]). At rest the seal holds any net force up to
//! `F_b` and the rod stays put; above it the rod breaks away and the friction falls along the
//! Stribeck curve towards `F_c`.
//!
//! # How it is solved
//! Not as an explicit force (the sign switch at `v = 0` makes an explicit Coulomb force chatter
//! at any step): [`crate::coupling`] hands Rapier a velocity constraint `v = 0` on the joint
//! axis whose impulse is bounded by `F_s(v_n)·h` per sub-step — Rapier's joint motor with a
//! force limit, an implicit Coulomb element. Sliding, the bound is met and the friction is
//! exactly `F_s(v_n)`; at rest the constraint holds with whatever force below `F_b` the rest of
//! the rod's loads need. The bound is evaluated at the step's start velocity `v_n`.
//!
//! # Source
//! Stribeck curve and the static friction map: Armstrong-Hélouvry, Dupont & Canudas de Wit,
//! "A survey of models, analysis tools and compensation methods for the control of machines
//! with friction", Automatica 30(7), 1994; Olsson et al., "Friction models and friction
//! compensation", Eur. J. Control 4, 1998 (the steady-state curve of LuGre). Pneumatic seals:
//! the paper (§6) names the missing Coulomb friction as the cause of its experiment's 2 mm
//! tracking error in motion.
//!
//! # Limitations
//! Static map only: no pre-sliding (micro-) displacement, no frictional memory or hysteresis
//! (LuGre's bristle state is not modelled); friction independent of chamber pressure (real
//! seals press harder at higher pressure); the Stribeck bound lags the velocity by one step.

use super::params::MAX_PNEUMATIC_FORCE;
use super::params::{param_table, visit_table, Bound, Param, ParamVisitor, Source};

/// The bound of both seal friction forces \[N\]: `[0, MAX_PNEUMATIC_FORCE]` (1e8 N, the largest
/// force any cylinder can produce; the circuit check further caps the break-away at the
/// force of its circuit's highest pressure on its piston).
pub const SEAL_FORCE: Bound = Bound::Closed(0.0, MAX_PNEUMATIC_FORCE);

/// The source of no seal friction.
const NO_SEAL_FRICTION: Source =
    Source::Assumption("no seal friction (paper §3.2: viscous friction only)");

param_table! {
    /// Seal friction of one cylinder (the Coulomb/Stribeck part; the viscous part is the
    /// cylinder's `friction`). Attributes of `<cylinder>`.
    #[derive(Clone, Debug, PartialEq)]
    pub struct SealFriction {
        params {
            /// Coulomb (sliding) friction `F_c` \[N\], in `[0, 1e8]` ([`SEAL_FORCE`]).
            coulomb: "coulomb_friction", "N", SEAL_FORCE, Some("coulomb_friction"),
                Param::new(0.0, NO_SEAL_FRICTION);
            /// Break-away (static) friction `F_b` \[N\], ≥ `F_c` (a rig file that gives only
            /// `F_c` gets `F_b = F_c`, no Stribeck peak), in `[0, 1e8]` ([`SEAL_FORCE`]).
            breakaway: "breakaway_friction", "N", SEAL_FORCE, Some("breakaway_friction"),
                Param::new(0.0, NO_SEAL_FRICTION);
            /// Stribeck velocity `v_s` [m/s], in `(0, 1]`: measured on seals 1e-4–0.1 m/s
            /// (Armstrong-Hélouvry 1994); above 1 m/s the "peak" covers every speed of a rod.
            stribeck_velocity: "stribeck_velocity", "m/s", Bound::PositiveAtMost(1.0),
                Some("stribeck_velocity"),
                Param::new(
                    0.01,
                    Source::Assumption(
                        "10 mm/s, typical of pneumatic seals (Armstrong-Hélouvry 1994)",
                    ),
                );
        }
    }
}

impl SealFriction {
    /// No seal friction (the paper's simulation).
    pub fn none() -> Self {
        Self::with_defaults()
    }

    /// Whether there is any seal friction.
    pub fn is_none(&self) -> bool {
        self.coulomb.value == 0.0 && self.breakaway.value == 0.0
    }

    /// The friction magnitude `F_s(v)` \[N\] of the Stribeck curve at sliding velocity `v`
    /// [m/s] (even in `v`; `F_b` at rest).
    pub fn magnitude(&self, v: f64) -> f64 {
        let (fc, fb, vs) = (
            self.coulomb.value,
            self.breakaway.value.max(self.coulomb.value),
            self.stribeck_velocity.value,
        );
        let r = v / vs;
        fc + (fb - fc) * (-r * r).exp()
    }

    /// Visits `prefix.{coulomb_friction,breakaway_friction,stribeck_velocity}`.
    pub fn visit_params(&mut self, prefix: &str, v: &mut dyn ParamVisitor) {
        visit_table(prefix, Self::PARAMS, self, v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stribeck_curve_runs_from_breakaway_to_coulomb() {
        let mut f = SealFriction::none();
        f.coulomb.value = 1.7;
        f.breakaway.value = 2.5;
        f.stribeck_velocity.value = 0.01;
        assert_eq!(f.magnitude(0.0), 2.5);
        // exp(−1) of the excess at v = v_s, even in v.
        let at_vs = 1.7 + 0.8 * (-1.0f64).exp();
        assert!((f.magnitude(0.01) - at_vs).abs() < 1e-15);
        assert_eq!(f.magnitude(-0.01), f.magnitude(0.01));
        assert!((f.magnitude(1.0) - 1.7).abs() < 1e-12);
    }
}
