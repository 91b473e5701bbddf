//! Scenario files (TOML): which rig, parameter overrides, controller, operator, slave and
//! obstacles, timing. Unknown keys are errors.
//!
//! ```toml
//! rig = "../../urdf/teleop_5m.urdf"   # relative to this file; "builtin:teleop_5m" = embedded
//! duration = 5.0                      # \[s\]
//! physics_step = 0.001                # \[s\]
//! output_period = 0.001               # \[s\]
//! world_step = 0.015625               # \[s\] obstacles in their own world at 64 Hz (multirate)
//! joints = "impulse"                  # or "multibody"
//! coupling = "predicted"             # or "semi_implicit" (pre-issue-12), "explicit"
//! contact_frequency = 300.0           # \[Hz\] Rapier contact softness (default 30/60 Hz)
//!
//! [parameters]                        # any model parameter by dotted name, SI
//! "line.*.length" = 10.0
//!
//! [controller]
//! enabled = true
//! kp_v_per_pa = 2.9e-5
//! ks_n_per_m = 2400.0
//! period_s = 0.001
//! switch_off_at_s = 3.0               # passive mode from then on
//!
//! [operator]                          # drive: hand_position | hand_force | rod_force
//! drive = "hand_position"
//! profile = { kind = "sine", amplitude = 0.0125, frequency = 0.4, offset = 0.1375 }
//! # kinds: hold, ramp, sine, step, table, multisine (components = [[f_Hz, amplitude], ..])
//!
//! [slave]                             # free | held | obstacles
//! mode = "obstacles"
//! obstacles = [ { kind = "wall", position = 0.2 } ]
//! ```

use crate::rig::gate;
use serde::Deserialize;
use std::collections::BTreeMap;

mod fault;
pub use super::runner::obstacles::{Cuboid, Mesh, Plane, SlidingBox, Sphere, SpringPlate, Wall};
pub use fault::{Fault, FaultKind};

/// A time profile `y(t)` (units of the quantity it drives: m for hand positions, N for forces).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Profile {
    /// Constant `value` (default: the initial master position for hand positions, 0 for forces).
    Hold {
        /// Held value.
        value: Option<f64>,
    },
    /// Linear from `from` to `to` over `[start, start + duration]`, constant outside.
    Ramp {
        /// Value before the ramp (default: as for `hold`).
        from: Option<f64>,
        /// Value after the ramp.
        to: f64,
        /// Ramp start \[s\].
        #[serde(default)]
        start: f64,
        /// Ramp duration \[s\] (> 0).
        duration: f64,
    },
    /// `offset + amplitude·sin(2π·frequency·(t − start))` for `t ≥ start`, `offset` before.
    Sine {
        /// Amplitude.
        amplitude: f64,
        /// Frequency \[Hz\].
        frequency: f64,
        /// Offset (default: as for `hold`).
        offset: Option<f64>,
        /// Start \[s\].
        #[serde(default)]
        start: f64,
    },
    /// `from` before `at`, `to` from `at` on.
    Step {
        /// Value before the step (default: as for `hold`).
        from: Option<f64>,
        /// Value after the step.
        to: f64,
        /// Step time \[s\].
        at: f64,
    },
    /// A sum of sines for impedance measurements:
    /// `offset + w(t)·Σ_k a_k·sin(2π·f_k·(t − start) + φ_k)` for `t ≥ start`, `offset` before,
    /// with Schroeder phases `φ_k = −π·k·(k − 1)/N` (k = 1..N; they minimise the crest factor for
    /// equally spaced lines and keep the components out of phase otherwise) and a raised-cosine
    /// fade-in
    /// `w = (1 − cos(π·(t − start)/fade))/2` over the first `fade` seconds (no velocity step).
    Multisine {
        /// Components `[frequency \[Hz\] (> 0), amplitude]`.
        components: Vec<[f64; 2]>,
        /// Offset (default: as for `hold`).
        offset: Option<f64>,
        /// Start \[s\].
        #[serde(default)]
        start: f64,
        /// Fade-in duration \[s\] (≥ 0).
        #[serde(default)]
        fade: f64,
    },
    /// Piecewise-linear table of `[t, y]` points (strictly increasing `t`), constant outside.
    Table {
        /// The points.
        points: Vec<[f64; 2]>,
    },
    /// A channel's share of the scenario's world-space hand path (set by the runner from
    /// `[hand_path]`, not written in a scenario): `default + a·d(t)`
    /// ([`super::path::HandPath::along`]).
    #[serde(skip)]
    Path {
        /// The path.
        path: Box<super::path::HandPath>,
        /// The channel's master axis, world frame, unit.
        axis: [f64; 3],
    },
    /// A live input (the Bevy plugin's mouse, keys or haptic device, set each game step, not
    /// written in a scenario): `value + rate·(t − since)` for every `t`
    /// ([`super::operator::live`]).
    #[serde(skip)]
    Live {
        /// Value at `since`.
        value: f64,
        /// Rate (per second).
        rate: f64,
        /// Time of the sample \[s\].
        since: f64,
    },
}

impl Profile {
    /// Value and time derivative at `t` \[s\], with `default` for unspecified base values.
    // One match arm per drive profile kind, each a closed-form value
    // and rate.
    pub fn eval(&self, t: f64, default: f64) -> (f64, f64) {
        match self {
            Profile::Hold { value } => (value.unwrap_or(default), 0.0),
            Profile::Ramp {
                from,
                to,
                start,
                duration,
            } => {
                let a = from.unwrap_or(default);
                if t <= *start {
                    (a, 0.0)
                } else if t >= start + duration {
                    (*to, 0.0)
                } else {
                    let r = (to - a) / duration;
                    (a + r * (t - start), r)
                }
            }
            Profile::Sine {
                amplitude,
                frequency,
                offset,
                start,
            } => {
                let o = offset.unwrap_or(default);
                if t < *start {
                    (o, 0.0)
                } else {
                    let w = 2.0 * std::f64::consts::PI * frequency;
                    let ph = w * (t - start);
                    (o + amplitude * ph.sin(), amplitude * w * ph.cos())
                }
            }
            Profile::Multisine {
                components,
                offset,
                start,
                fade,
            } => {
                let o = offset.unwrap_or(default);
                if t < *start {
                    return (o, 0.0);
                }
                let tau = t - start;
                let n = components.len() as f64;
                let (mut y, mut dy) = (0.0, 0.0);
                for (k, c) in components.iter().enumerate() {
                    let k = (k + 1) as f64;
                    let phi = -std::f64::consts::PI * k * (k - 1.0) / n;
                    let w = 2.0 * std::f64::consts::PI * c[0];
                    y += c[1] * (w * tau + phi).sin();
                    dy += c[1] * w * (w * tau + phi).cos();
                }
                let (env, denv) = if *fade > 0.0 && tau < *fade {
                    let a = std::f64::consts::PI / fade;
                    (0.5 * (1.0 - (a * tau).cos()), 0.5 * a * (a * tau).sin())
                } else {
                    (1.0, 0.0)
                };
                (o + env * y, env * dy + denv * y)
            }
            Profile::Step { from, to, at } => {
                if t < *at {
                    (from.unwrap_or(default), 0.0)
                } else {
                    (*to, 0.0)
                }
            }
            Profile::Table { points } => {
                let Some(first) = points.first() else {
                    return (default, 0.0);
                };
                if t <= first[0] {
                    return (first[1], 0.0);
                }
                for w in points.windows(2) {
                    let (p, q) = (w[0], w[1]);
                    if t <= q[0] {
                        let r = (q[1] - p[1]) / (q[0] - p[0]);
                        return (p[1] + r * (t - p[0]), r);
                    }
                }
                (points[points.len() - 1][1], 0.0)
            }
            Profile::Path { path, axis } => path.along(*axis, default, t),
            Profile::Live { value, rate, since } => (value + rate * (t - since), *rate),
        }
    }

    /// Checks durations, frequencies and table ordering, and every value representable in
    /// Rapier's `f32` ([`gate::scalar`]); returns the offending field.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        self.check_as(gate::scalar)
    }

    /// [`Self::check`] with the profile's values (not its times) through the numeric gate
    /// `value` ([`crate::rig::gate`]): [`gate::position`] for a hand position drive,
    /// [`gate::force`] for a force.
    // The config's value checks one after another, each naming its key.
    pub fn check_as(
        &self,
        value: fn(f64) -> Result<(), String>,
    ) -> Result<(), (&'static str, String)> {
        let finite = |name: &'static str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err((name, format!("{v} is not finite")))
            }
        };
        let val = |name: &'static str, v: f64| value(v).map_err(|m| (name, m));
        match self {
            Profile::Hold { value: v } => v.map_or(Ok(()), |v| val("value", v)),
            Profile::Ramp {
                from,
                to,
                start,
                duration,
            } => {
                from.map_or(Ok(()), |v| val("from", v))?;
                val("to", *to)?;
                finite("start", *start)?;
                if !(duration.is_finite() && *duration > 0.0) {
                    return Err(("duration", format!("{duration} must be finite and > 0")));
                }
                Ok(())
            }
            Profile::Sine {
                amplitude,
                frequency,
                offset,
                start,
            } => {
                val("amplitude", *amplitude)?;
                offset.map_or(Ok(()), |v| val("offset", v))?;
                finite("start", *start)?;
                if !(frequency.is_finite() && *frequency >= 0.0) {
                    return Err(("frequency", format!("{frequency} must be finite and >= 0")));
                }
                Ok(())
            }
            Profile::Multisine {
                components,
                offset,
                start,
                fade,
            } => {
                offset.map_or(Ok(()), |v| val("offset", v))?;
                finite("start", *start)?;
                if !(fade.is_finite() && *fade >= 0.0) {
                    return Err(("fade", format!("{fade} must be finite and >= 0")));
                }
                if components.is_empty() {
                    return Err(("components", "no components".into()));
                }
                for c in components {
                    if !(c[0].is_finite() && c[0] > 0.0) {
                        return Err(("components", format!("frequency {} must be > 0", c[0])));
                    }
                    val("components", c[1])?;
                }
                Ok(())
            }
            Profile::Step { from, to, at } => {
                from.map_or(Ok(()), |v| val("from", v))?;
                val("to", *to)?;
                finite("at", *at)
            }
            Profile::Table { points } => {
                if points.is_empty() {
                    return Err(("points", "table has no points".into()));
                }
                for p in points {
                    finite("points", p[0])?;
                    val("points", p[1])?;
                }
                for w in points.windows(2) {
                    if w[1][0] <= w[0][0] {
                        return Err(("points", format!("times not increasing at t = {}", w[1][0])));
                    }
                }
                Ok(())
            }
            Profile::Path { path, .. } => path.check(),
            Profile::Live {
                value: v,
                rate,
                since,
            } => {
                val("value", *v)?;
                finite("rate", *rate)?;
                finite("since", *since)
            }
        }
    }
}

/// How the operator drives the master.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Drive {
    /// Prescribed hand position `x_h(t)` \[m\] through the hand spring–damper.
    HandPosition,
    /// Prescribed muscle force `F_h(t)` \[N\] on the hand mass.
    HandForce,
    /// Prescribed force \[N\] directly on the master rod (paper Fig. 11).
    RodForce,
}

impl Drive {
    /// The numeric gate of the driven quantity ([`crate::rig::gate`]): a position within the
    /// world's reach, or a force.
    pub fn gate(self) -> fn(f64) -> Result<(), String> {
        match self {
            Drive::HandPosition => gate::position,
            Drive::HandForce | Drive::RodForce => gate::force,
        }
    }
}

/// Scenario choice of [`crate::coupling::CouplingScheme`].
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum CouplingChoice {
    /// [`crate::coupling::CouplingScheme::Predicted`].
    #[default]
    Predicted,
    /// [`crate::coupling::CouplingScheme::SemiImplicit`].
    SemiImplicit,
    /// [`crate::coupling::CouplingScheme::Explicit`].
    Explicit,
}

impl CouplingChoice {
    /// The scheme.
    pub fn scheme(self) -> crate::coupling::CouplingScheme {
        use crate::coupling::CouplingScheme as S;
        match self {
            Self::Predicted => S::Predicted,
            Self::SemiImplicit => S::SemiImplicit,
            Self::Explicit => S::Explicit,
        }
    }
}

/// The operator section.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OperatorConfig {
    /// Drive type.
    pub drive: Drive,
    /// Time profile of the driven quantity.
    pub profile: Profile,
    /// An additional force \[N\] on the master rod along +x (a disturbance, e.g. a small step to
    /// compare with the linear model), on top of the drive. Not part of `f_hand` in the trace.
    pub disturbance: Option<Profile>,
}

impl Default for OperatorConfig {
    /// The hand held where the master starts (what a `[hand_path]` scenario parses before the
    /// runner sets each channel's share of the path).
    fn default() -> Self {
        Self {
            drive: Drive::HandPosition,
            profile: Profile::Hold { value: None },
            disturbance: None,
        }
    }
}

/// An obstacle, by its TOML `kind`; each kind's fields, checks and Rapier bodies are one file
/// of `scenario/runner/obstacles/`. The axis kinds (`wall`, `box`, `spring_plate`) have a
/// `position`: the slave cylinder coordinate \[m\] at which the end effector's front face (+x
/// side) just touches the obstacle; the world-space kinds (`plane`, `cuboid`, `mesh`,
/// `sphere`) are placed in world coordinates.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Obstacle {
    /// A fixed rigid wall ([`Wall`]).
    Wall(Wall),
    /// A fixed half-space in world coordinates, a wall at any angle ([`Plane`]).
    Plane(Plane),
    /// A box in world coordinates, fixed or free on a floor ([`Cuboid`]).
    Cuboid(Cuboid),
    /// A fixed triangle mesh in world coordinates from an OBJ file ([`Mesh`]).
    Mesh(Mesh),
    /// A fixed sphere in world coordinates ([`Sphere`]).
    Sphere(Sphere),
    /// A box resting on a floor with Coulomb friction ([`SlidingBox`]).
    Box(SlidingBox),
    /// A plate on a spring–damper along the slave axis ([`SpringPlate`]).
    SpringPlate(SpringPlate),
}

/// What the slave does.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum SlaveMode {
    /// No contact.
    #[default]
    Free,
    /// Held at `hold_position` between two fixed walls.
    Held,
    /// Obstacles on the slave axis.
    Obstacles,
}

/// The slave section.
#[derive(Clone, Debug, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct SlaveConfig {
    /// Mode.
    #[serde(default)]
    pub mode: SlaveMode,
    /// Hold position \[m\] (held mode; default: initial slave position).
    pub hold_position: Option<f64>,
    /// Obstacles (obstacles mode).
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
}

/// The controller section (all optional: rig values otherwise).
#[derive(Clone, Debug, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    /// On/off.
    pub enabled: Option<bool>,
    /// Inner gain [V/Pa].
    pub kp_v_per_pa: Option<f64>,
    /// Outer gain [N/m].
    pub ks_n_per_m: Option<f64>,
    /// Control period \[s\].
    pub period_s: Option<f64>,
    /// Switch the controller off (passive mode) at this time \[s\].
    pub switch_off_at_s: Option<f64>,
}

/// A scenario file.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ScenarioConfig {
    /// Rig: a URDF path relative to the scenario file, or `builtin:teleop_5m`.
    #[serde(default = "default_rig")]
    pub rig: String,
    /// Channel name (default: the rig's first).
    pub channel: Option<String>,
    /// Simulated duration \[s\].
    pub duration: f64,
    /// Physics step \[s\] (default 1 ms).
    #[serde(default = "default_step")]
    pub physics_step: f64,
    /// Run a `physics_step` above the rig's stable step anyway (default false; for experiments
    /// on the scheme's limits, `scenario::divergence`).
    #[serde(default)]
    pub allow_unstable_step: bool,
    /// World step \[s\] (default: none, one world). With it the obstacles live in a world of
    /// their own stepped at this period, and the rig steps at `physics_step` inside each world
    /// step in its own world, touching proxies of the obstacles near its end effector
    /// (multirate, as the Bevy plugin runs a rig inside a game's fixed step;
    /// [`crate::coupling::multirate`], `docs/bevy.md`). A whole multiple of `physics_step`.
    pub world_step: Option<f64>,
    /// Trace output period \[s\] (default: every physics step).
    pub output_period: Option<f64>,
    /// Pneumatic RK4 sub-step bound \[s\] (default 0.25 ms; at least 1 µs,
    /// [`super::runner::MIN_PNEUMATIC_SUBSTEP`]; see `docs/performance.md`).
    pub pneumatic_substep: Option<f64>,
    /// Rapier joint representation.
    #[serde(default)]
    pub joints: super::super::rig::build::JointMode,
    /// Rapier solver iterations (default: Rapier's). Rapier runs this many sub-steps per
    /// physics step; the coupling scheme follows (`plugin/coupling/system.rs`).
    pub solver_iterations: Option<usize>,
    /// Coupling scheme between the pneumatics and Rapier (default `predicted`, second order;
    /// `semi_implicit` is the first-order scheme before issue 12, `explicit` the fully explicit
    /// reference). See `docs/coupling.md`.
    #[serde(default)]
    pub coupling: CouplingChoice,
    /// Natural frequency of Rapier's soft contact constraints \[Hz\] (default: Rapier's, 30 Hz
    /// between two moving bodies and 60 Hz against a fixed one). The contact behaves as a spring
    /// of about `m_eff·(2π·f)²` in series with what the slave touches; raise it (e.g. 300 Hz) where
    /// that compliance would distort a stiffness or impedance measurement. Applied to both.
    pub contact_frequency: Option<f64>,
    /// Damping ratio of the soft contact constraints [-] (default: Rapier's, 10).
    pub contact_damping_ratio: Option<f64>,
    /// Initial master cylinder coordinate \[m\] (default mid-stroke).
    pub initial_master: Option<f64>,
    /// Initial slave cylinder coordinate \[m\] (default mid-stroke).
    pub initial_slave: Option<f64>,
    /// Parameter overrides by dotted name (SI). `*` matches one name segment.
    #[serde(default)]
    pub parameters: BTreeMap<String, f64>,
    /// Controller settings.
    #[serde(default)]
    pub controller: ControllerConfig,
    /// Operator of the scenario's channel (required unless `[hand_path]` is given).
    #[serde(default)]
    pub operator: OperatorConfig,
    /// One world-space hand trajectory driving every channel's master hand
    /// ([`super::path`]); instead of `[operator]` and `[drives.*]`.
    pub hand_path: Option<super::path::HandPath>,
    /// Operators of the rig's other channels, by channel name (`[drives.y]` tables with the
    /// keys of `[operator]`). A channel with none has a free master (no hand on it). Each
    /// channel's trace and summary are written beside the main ones (`trace_<channel>.csv`).
    #[serde(default)]
    pub drives: BTreeMap<String, OperatorConfig>,
    /// Slave.
    #[serde(default)]
    pub slave: SlaveConfig,
    /// Faults switched on and off in time (`[[faults]]` tables).
    #[serde(default)]
    pub faults: Vec<Fault>,
    /// Free-text description.
    pub description: Option<String>,
}

fn default_rig() -> String {
    "builtin:teleop_5m".into()
}
fn default_step() -> f64 {
    1e-3
}
