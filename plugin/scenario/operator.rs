//! The operator of one channel: its load on the master rod over a physics step and what it
//! feels at the step's end. One core for the headless runner and the Bevy plugin (scripted or
//! live input, every channel).
//!
//! # Equations
//! For a step from `t` of length `Δt` with the coupling's kick time `τ`
//! ([`PneumaticSystem::kick_time`]) and the rod's predicted kick state `(x̂, v̂)`
//! ([`PneumaticSystem::kick_state`]):
//!
//! - hand position `x_h(t)` \[m\]: load `F = k_h·(x_h − x̂) + B_h·(ẋ_h − v̂)` at `t + τ` (the hand
//!   spring–damper, `docs/model.md`), felt force at `t + Δt` from the end state;
//! - hand force `F_h(t)` \[N\]: the hand mass `m_h` carried to the kick by its own acceleration,
//!   then the same spring–damper; after the step the hand is advanced along the master's path
//!   ([`HandParams::step_force_driven`]);
//! - rod force `F(t)` \[N\]: on the rod directly.
//!
//! A drive that starts or steps at `t` reports its jump `F(t⁺) − F(t⁻)`, which the coupling
//! splits over the first sub-step (`docs/coupling.md`, "Jumps"). A disturbance force adds to
//! the load (not to the felt force).
//!
//! A live input (Bevy: mouse, keys, a haptic device) is the profile
//! [`Profile::Live`]: its value and rate at the start of the game step, extended linearly over
//! the rig's steps inside it.
//!
//! # Limitations
//! The load is explicit: stable for `Δt < 2·sqrt(m_p/k_h)` (40 ms for the default hand,
//! [`super::divergence::stable_step`]).

use super::config::{Drive, OperatorConfig, Profile};
use crate::coupling::PneumaticSystem;
use crate::pneumatics::HandParams;

/// One channel's operator state (SI).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OperatorState {
    /// Force-driven hand position \[m\] and velocity [m/s] (kept at the master otherwise, ready
    /// for a switch of drive).
    pub hand: (f64, f64),
    /// Master coordinate where the operator started \[m\]: the default base of hand-position
    /// profiles.
    pub x_initial: f64,
    /// Master coordinate at the start of the current step \[m\].
    pub x_start: f64,
    /// Force on the master rod at the end of the last step \[N\] (what the operator feels) and
    /// the hand position \[m\].
    pub last: (f64, f64),
}

impl OperatorState {
    /// An operator at rest with the hand at master coordinate `x` \[m\].
    pub fn at(x: f64) -> Self {
        Self {
            hand: (x, 0.0),
            x_initial: x,
            x_start: x,
            last: (0.0, x),
        }
    }

    /// The load \[N\] of `op` (`None`: no hand on the master) on master `m` for the step from
    /// `t` \[s\], at the scheme's kick time, and its jump at `t` \[N\] (module docs). Call after
    /// [`PneumaticSystem::pre_step`].
    pub fn load(
        &mut self,
        sys: &PneumaticSystem,
        hand: &HandParams,
        op: Option<&OperatorConfig>,
        m: usize,
        t: f64,
    ) -> (f64, f64) {
        self.x_start = sys.start[m].q - sys.generators[m].q_min;
        let Some(op) = op else {
            return (0.0, 0.0);
        };
        let x0 = self.x_initial;
        let tk = t + sys.kick_time();
        // The drive's value at time `ta`, a force-driven hand at `hand_xv`.
        let load_at = |ta: f64, (hx, hv): (f64, f64)| -> f64 {
            match op.drive {
                Drive::HandPosition => {
                    let (xh, vh) = op.profile.eval(ta, x0);
                    sys.hand_force_at_kick(m, hand, xh, vh)
                }
                Drive::HandForce => sys.hand_force_at_kick(m, hand, hx, hv),
                Drive::RodForce => op.profile.eval(ta, 0.0).0,
            }
        };
        let hand_now = self.hand;
        let hand_kick = match op.drive {
            Drive::HandForce => {
                let f_h = op.profile.eval(t, 0.0).0;
                sys.hand_at_kick(m, hand, f_h, hand_now)
            }
            _ => hand_now,
        };
        let mut f_load = load_at(tk, hand_kick);
        // A drive that starts or steps at t (the hand's state is continuous).
        let eps = 1e-9 * t.abs().max(1.0);
        let mut jump = load_at(t + eps, hand_now) - load_at(t - eps, hand_now);
        if let Some(p) = op.disturbance.as_ref() {
            f_load += p.eval(tk, 0.0).0;
            jump += p.eval(t + eps, 0.0).0 - p.eval(t - eps, 0.0).0;
        }
        (f_load, jump)
    }

    /// After the step from `t` of `dt` \[s\]: advances a force-driven hand along the master's
    /// path and sets [`Self::last`] to the hand's force on the rod at `t + dt` (end positions and
    /// the second-order end velocity) and the hand position. Call after
    /// [`PneumaticSystem::post_step`].
    pub fn end(
        &mut self,
        sys: &PneumaticSystem,
        hand: &HandParams,
        op: Option<&OperatorConfig>,
        m: usize,
        (t, dt): (f64, f64),
    ) {
        let x_m1 = sys.positions()[m];
        let Some(op) = op else {
            self.hand = (x_m1, 0.0);
            self.last = (0.0, x_m1);
            return;
        };
        if op.drive == Drive::HandForce {
            let v_path = (x_m1 - self.x_start) / dt;
            let f_h = op.profile.eval(t + 0.5 * dt, 0.0).0;
            let (xh, vh) = self.hand;
            self.hand = hand.step_force_driven(f_h, xh, vh, self.x_start, v_path, dt);
        }
        let t1 = t + dt;
        self.last = match op.drive {
            Drive::HandPosition => {
                let (xh, vh) = op.profile.eval(t1, self.x_initial);
                (sys.hand_force_at_end(m, hand, xh, vh), xh)
            }
            Drive::HandForce => (
                sys.hand_force_at_end(m, hand, self.hand.0, self.hand.1),
                self.hand.0,
            ),
            Drive::RodForce => (op.profile.eval(t1, 0.0).0, x_m1),
        };
        if op.drive != Drive::HandForce {
            self.hand = (self.last.1, 0.0);
        }
    }
}

/// A live drive held from `since` \[s\]: `value + rate·(t − since)` (a hand position \[m\] and
/// its rate [m/s], or a force \[N\] with rate 0), as an operator configuration.
pub fn live(drive: Drive, value: f64, rate: f64, since: f64) -> OperatorConfig {
    OperatorConfig {
        drive,
        profile: Profile::Live { value, rate, since },
        disturbance: None,
    }
}
