//! The scenario's limits tied to the physics step and to Rapier's solver: the contact
//! softness (`contact_frequency`, `contact_damping_ratio`), `solver_iterations`, and every drive
//! frequency (sine and multisine profiles, the hand path's circle and its `turns`).
//!
//! # Why these bounds
//! - **Nyquist** (`1/(2·physics_step)`, 500 Hz at the shipped 1 ms): the drives are sampled
//!   once per physics step; a drive above the Nyquist frequency is aliased to a lower one (the
//!   run would simulate a different motion than the one asked for).
//! - **Contact frequency** in `(0, MAX_CONTACT_FREQUENCY]` = 1 MHz, Rapier's own frequency for
//!   rigid joints (`joint_defaults`). Rapier's error reduction `erp = h·ω/(h·ω + 2ζ)` tends to
//!   1 as `ω` grows: past the step's resolution a stiffer contact changes nothing, but near
//!   `f32::MAX` `h·ω` overflows to infinity and the contact force reads 0 N while the wall
//!   holds the slave. Not bounded by the step's Nyquist frequency: a coarse step with a stiff
//!   contact (300 Hz at a 60 Hz step, `tests/suite/energy_balance.rs`) is a saturated contact,
//!   not an aliased one. The shipped scenarios use 300 Hz.
//! - **Contact damping ratio** in `(0, MAX_CONTACT_DAMPING_RATIO]` = 100: Rapier's default is
//!   10 (heavily over-damped, so that contacts do not bounce); at ζ = 100 the error reduction
//!   `h·ω/(h·ω + 2ζ)` is already ten times smaller than at the default, so penetration is
//!   corrected ten times slower — beyond that the contact is a dashpot the slave sinks into.
//! - **Solver iterations** in `1..=MAX_SOLVER_ITERATIONS` = 64: Rapier runs this many
//!   sub-steps per physics step. `docs/coupling.md`'s accuracy table shows nothing changes
//!   beyond 8 (the errors of n = 4 and n = 8 agree to their digits); 64 is eight times that,
//!   and each sub-step costs the whole solver (10⁹ iterations ran for ever).
//! - **Turns** of a hand-path circle: at most the turns that fit in the run
//!   (`frequency·(duration − start)`, rounded up): more are never traced.

use super::{Scenario, ScenarioError};
use crate::scenario::config::{OperatorConfig, Profile};
use crate::scenario::path::HandPath;

/// Largest `solver_iterations` (Rapier sub-steps per physics step; module doc).
pub const MAX_SOLVER_ITERATIONS: usize = 64;

/// Largest `contact_frequency` \[Hz\] (module doc): Rapier's `joint_defaults` frequency.
pub const MAX_CONTACT_FREQUENCY: f64 = 1e6;

/// Largest `contact_damping_ratio` \[-\] (module doc).
pub const MAX_CONTACT_DAMPING_RATIO: f64 = 100.0;

/// The highest frequency \[Hz\] a profile asks for, with its key (`None`: no oscillation).
fn profile_frequency(p: &Profile) -> Option<(&'static str, f64)> {
    match p {
        Profile::Sine { frequency, .. } => Some(("frequency", *frequency)),
        Profile::Multisine { components, .. } => components
            .iter()
            .map(|c| c[0])
            .fold(None, |m: Option<f64>, f| Some(m.map_or(f, |m| m.max(f))))
            .map(|f| ("components", f)),
        _ => None,
    }
}

impl Scenario {
    /// The error for `key` with `message`.
    fn limit_error(&self, key: &str, message: String) -> ScenarioError {
        ScenarioError::invalid(&self.file, key, message)
    }

    /// `f` \[Hz\] (at `key`) at most the physics step's Nyquist frequency; `what` says what
    /// happens above it.
    fn below_nyquist(&self, key: &str, f: f64, what: &str) -> Result<(), ScenarioError> {
        let dt = self.config.physics_step;
        let nyquist = 0.5 / dt;
        if f.is_finite() && f <= nyquist {
            Ok(())
        } else {
            Err(self.limit_error(
                key,
                format!(
                    "{f} Hz is above the Nyquist frequency {nyquist} Hz of physics_step {dt} s: \
                     {what}"
                ),
            ))
        }
    }

    /// Checks the limits of the module doc (after the finiteness and sign checks of
    /// [`Self::check`]'s profiles and hand path).
    pub(super) fn check_limits(&self) -> Result<(), ScenarioError> {
        let c = &self.config;
        if let Some(v) = c.contact_frequency {
            if !(v.is_finite() && v > 0.0) {
                return Err(self.limit_error("contact_frequency", format!("{v} must be > 0")));
            }
            if v > MAX_CONTACT_FREQUENCY {
                return Err(self.limit_error(
                    "contact_frequency",
                    format!(
                        "{v} Hz is above {MAX_CONTACT_FREQUENCY:e} Hz, Rapier's own frequency \
                         for rigid joints: a stiffer contact changes nothing (h·ω/(h·ω + 2ζ) \
                         has saturated) until h·ω overflows f32"
                    ),
                ));
            }
        }
        if let Some(z) = c.contact_damping_ratio {
            if !(z.is_finite() && z > 0.0 && z <= MAX_CONTACT_DAMPING_RATIO) {
                return Err(self.limit_error(
                    "contact_damping_ratio",
                    format!(
                        "{z} must be in (0, {MAX_CONTACT_DAMPING_RATIO}] (Rapier's default is 10; \
                         above 100 the contact corrects penetration too slowly to hold)"
                    ),
                ));
            }
        }
        if let Some(n) = c.solver_iterations {
            if !(1..=MAX_SOLVER_ITERATIONS).contains(&n) {
                return Err(self.limit_error(
                    "solver_iterations",
                    format!(
                        "{n} must be in 1..={MAX_SOLVER_ITERATIONS} (Rapier sub-steps per physics \
                         step; docs/coupling.md: nothing changes beyond 8)"
                    ),
                ));
            }
        }
        let operators = std::iter::once(("operator".to_string(), &c.operator))
            .chain(c.drives.iter().map(|(n, o)| (format!("drives.{n}"), o)));
        for (section, o) in operators {
            self.check_operator_frequencies(&section, o)?;
        }
        if let Some(HandPath::Circle {
            frequency,
            start,
            turns,
            ..
        }) = &c.hand_path
        {
            self.below_nyquist(
                "hand_path.frequency",
                *frequency,
                "a hand path above it is aliased, not simulated",
            )?;
            if let Some(k) = turns {
                let fit = (frequency * (c.duration - start).max(0.0)).ceil().max(1.0);
                if *k > fit {
                    return Err(self.limit_error(
                        "hand_path.turns",
                        format!(
                            "{k} turns do not fit in the run: at {frequency} Hz from {start} s \
                             to {} s at most {fit}",
                            c.duration
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Every frequency of operator `o`'s profile and disturbance below the Nyquist frequency.
    fn check_operator_frequencies(
        &self,
        section: &str,
        o: &OperatorConfig,
    ) -> Result<(), ScenarioError> {
        for (name, p) in [
            ("profile", Some(&o.profile)),
            ("disturbance", o.disturbance.as_ref()),
        ] {
            if let Some((k, f)) = p.and_then(profile_frequency) {
                self.below_nyquist(
                    &format!("{section}.{name}.{k}"),
                    f,
                    "a drive above it is aliased, not simulated",
                )?;
            }
        }
        Ok(())
    }
}
