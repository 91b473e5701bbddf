//! Multirate stepping (issue 24): the rig's own Rapier world at its haptic step inside a coarser
//! world step, coupled to the world through proxies.
//!
//! A game steps its world at 30–64 Hz; the rig's gas spring and hand need about 1 kHz
//! (`docs/coupling.md`: at 1/60 s tracking is 3–14 % off and the felt force 26–36 %). Haptics
//! joins the two rates with a local model of the environment near the tool (the intermediate
//! representation). Here:
//!
//! 1. the rig — bodies, joints, pneumatics, hand — lives in a world of its own, stepped `N` times
//!    per world step `T` (step `T/N`, [`WorldClock`]);
//! 2. at the start of each world step the game colliders near the tool are mirrored into it as
//!    proxies ([`proxy::ProxySet::sync`]): fixed, kinematic (moving at the game body's
//!    velocity) or dynamic (the game body's mass and state);
//! 3. the momentum the tool gives each dynamic proxy over the `N` steps, metered exactly from
//!    the solver's impulses ([`impulse::ImpulseMeter`]), goes back to the game body as a
//!    constant force over the game's step: momentum is conserved across the two worlds.
//!
//! The error analysis and the measured table are in `docs/bevy.md`.

pub mod impulse;
pub mod proxy;

pub use impulse::{ImpulseMeter, PairImpulse};
pub use proxy::{Proxy, ProxyKind, ProxySet};

/// How the rig's steps nest in a world step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldClock {
    /// World step `T` \[s\].
    pub world_dt: f64,
    /// Rig steps per world step `N` (≥ 1).
    pub substeps: usize,
}

impl WorldClock {
    /// The clock for a world step `world_dt` \[s\] and a rig step of at most `max_rig_dt` \[s\]:
    /// `N = ⌈world_dt / max_rig_dt⌉` (a ratio within 1e-9 of an integer counts as that integer),
    /// so the rig's step `T/N` is the largest that nests and does not exceed `max_rig_dt`
    /// (64 Hz with 1 ms: `N` = 16, 0.977 ms). `None` for non-positive or non-finite steps.
    pub fn new(world_dt: f64, max_rig_dt: f64) -> Option<Self> {
        if !(world_dt.is_finite() && max_rig_dt.is_finite() && world_dt > 0.0 && max_rig_dt > 0.0) {
            return None;
        }
        let r = world_dt / max_rig_dt;
        if r > 1e6 {
            return None;
        }
        let n = if (r - r.round()).abs() <= 1e-9 * r.max(1.0) {
            r.round()
        } else {
            r.ceil()
        };
        Some(Self {
            world_dt,
            substeps: (n as usize).max(1),
        })
    }

    /// The rig's step `T/N` \[s\].
    pub fn rig_dt(&self) -> f64 {
        self.world_dt / self.substeps as f64
    }
}
