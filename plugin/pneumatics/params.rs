//! Named, bounded SI parameters with provenance, and the `fpmc2013` parameter set.
//!
//! Every numeric model parameter is reachable by a dotted name (`valve.v1.sonic_conductance`,
//! `line.l2.length`, …) through a [`ParamVisitor`]. The same walk lists parameters with their
//! sources (`pneumatic-teleop params`), checks bounds, and applies scenario overrides, so the
//! three can never disagree. Overrides accept `*` as a whole-segment wildcard
//! (`line.*.length = 15`).
//!
//! # The `fpmc2013` set
//! Values the paper (Elmasry & Liermann, FPMC2013) states are taken from it; everything it leaves
//! open is an assumption, stated with its reason in [`fpmc2013`]'s table. Units are SI.
//!
//! | quantity | value | source |
//! |---|---|---|
//! | piston area `A_p` | 420 mm² = 4.2e-4 m² | paper §6 |
//! | stroke `l_cyl` | 275 mm | paper §6 |
//! | line length `L`, diameter `D` | 5 m, 4 mm | paper §3.4, §6 |
//! | sonic conductance `C` | 0.45 l/(bar·s) = 4.5e-9 m³/(Pa·s) | paper §6 |
//! | viscous friction `β` | 0.33e-3 N·s/mm = 0.33 N·s/m | paper §6 |
//! | control period | 1 ms | paper §6 (1 kHz) |
//! | `K_p`, `K_s` | 2.9 V/bar, 2.4 N/mm | paper §5 |
//! | critical pressure ratio `b` | 0.30 | assumption (value lost in the extracted text) |
//! | supply pressure | 7.013 bar abs (6 bar gauge) | assumption |
//! | exhaust / ambient | 101 325 Pa | ISO 2533 standard atmosphere |
//! | dead volume `V_d` | 5 cm³ | assumption |
//! | piston assembly mass `m_p` | 0.2 kg (URDF rod link inertial) | assumption |
//! | spool `ω`, `ζ`, `K_v`, `u_max` | 2π·100 rad/s, 0.7, 0.2 1/V, 5 V | assumption |
//! | hand `m_h`, `B_h`, `k_h` | 0.5 kg, 5 N·s/m, 500 N/m | assumption |
//! | gas `R`, `T`, `μ` | 287.05 J/(kg·K), 293.15 K, 1.81e-5 Pa·s | dry air at 20 °C |
//! | `ρ_0`, `T_0` | 1.185 kg/m³, 293.15 K | ISO 8778 reference atmosphere |

use std::fmt;

/// Where a parameter value came from.
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Source {
    /// A number the FPMC2013 paper states; the string cites where.
    Paper(&'static str),
    /// An assumption of the `fpmc2013` set; the string gives the reason and reference.
    Assumption(&'static str),
    /// A standard or physical constant; the string names it.
    Standard(&'static str),
    /// Set in the rig file (URDF extension element or link inertial); the string says where.
    Rig(String),
    /// Set by a scenario override; the string names the scenario file.
    Scenario(String),
    /// Derived from other parameters; the string says how.
    Derived(&'static str),
    /// Set in code by the user (the specs' builder setters).
    Code,
}

impl fmt::Display for Source {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Source::Paper(s) => write!(f, "paper: {s}"),
            Source::Assumption(s) => write!(f, "assumption: {s}"),
            Source::Standard(s) => write!(f, "standard: {s}"),
            Source::Rig(s) => write!(f, "rig: {s}"),
            Source::Scenario(s) => write!(f, "scenario: {s}"),
            Source::Derived(s) => write!(f, "derived: {s}"),
            Source::Code => write!(f, "code: set by the program"),
        }
    }
}

/// Physical bounds of a parameter (Modelica-style `min`/`max`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bound {
    /// Finite and `> 0`.
    Positive,
    /// Finite and `≥ 0`.
    NonNegative,
    /// Finite and in the open interval `(lo, hi)`.
    Open(f64, f64),
    /// Finite, `> 0` and `≤ hi`: a positive quantity with a physical ceiling (see
    /// [`MAX_PRESSURE`], [`MAX_LINE_LENGTH`], …), so that absurd magnitudes are refused rather
    /// than simulated.
    PositiveAtMost(f64),
    /// Finite and in the closed interval `[lo, hi]`.
    Closed(f64, f64),
}

/// Largest absolute pressure accepted for reservoirs, initial pressures and `P_eq` \[Pa\]:
/// 1e8 Pa = 1000 bar, an order of magnitude above the highest industrial pneumatic (≈ 40 bar)
/// and gas-bottle (300 bar) pressures. The isothermal ideal-gas model is meaningless long
/// before that; the bound exists to refuse typos such as `1e12`.
pub const MAX_PRESSURE: f64 = 1e8;

/// Shortest cylinder stroke accepted \[m\]: 1 mm. A shorter stroke makes the chamber volumes
/// indistinguishable from the dead volume and the gas-spring stiffness `A_p²·P/V_d` the only
/// effect; a micrometre stroke is a unit error (µm for mm).
pub const MIN_STROKE: f64 = 1e-3;

/// Longest cylinder stroke accepted \[m\]: 10 m, beyond the longest catalogue pneumatic
/// cylinders (≈ 6 m for rodless ones).
pub const MAX_STROKE: f64 = 10.0;

/// Longest pneumatic line accepted \[m\]: 1000 m. The paper's range is 5–15 m; the lumped
/// one-element line model (paper eq. 10–14) is far outside its validity before this.
pub const MAX_LINE_LENGTH: f64 = 1000.0;

/// Largest line inner diameter accepted \[m\]: 0.1 m (a 100 mm pipe; the paper's line is 4 mm).
pub const MAX_LINE_DIAMETER: f64 = 0.1;

impl Bound {
    /// Whether `v` satisfies the bound.
    pub fn admits(self, v: f64) -> bool {
        v.is_finite()
            && match self {
                Bound::Positive => v > 0.0,
                Bound::NonNegative => v >= 0.0,
                Bound::Open(lo, hi) => v > lo && v < hi,
                Bound::PositiveAtMost(hi) => v > 0.0 && v <= hi,
                Bound::Closed(lo, hi) => v >= lo && v <= hi,
            }
    }
    /// The bound in words.
    pub fn describe(self) -> String {
        match self {
            Bound::Positive => "finite and > 0".into(),
            Bound::NonNegative => "finite and >= 0".into(),
            Bound::Open(lo, hi) => format!("finite and in ({lo}, {hi})"),
            Bound::PositiveAtMost(hi) => format!("finite and in (0, {hi:e}]"),
            Bound::Closed(lo, hi) => format!("finite and in [{lo:e}, {hi:e}]"),
        }
    }
}

/// A parameter's value together with where it came from: the one type every spec field uses.
///
/// The value is SI; its unit is documented on the field that holds the `Param` (and given to
/// [`ParamVisitor::visit`] with the dotted name).
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// The value, SI.
    pub value: f64,
    /// Where [`Self::value`] came from.
    pub source: Source,
}

impl Param {
    /// A value with its source.
    pub fn new(value: f64, source: Source) -> Self {
        Self { value, source }
    }

    /// Replaces the value and records its new source.
    pub fn set(&mut self, value: f64, source: Source) {
        self.value = value;
        self.source = source;
    }
}

/// A walk over named parameters.
pub trait ParamVisitor {
    /// Called once per parameter.
    fn visit(&mut self, name: &str, unit: &'static str, bound: Bound, param: &mut Param);
}

/// A parameter outside its physical bounds (non-finite, non-positive, …).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("parameter `{name}` = {value} [{unit}] is out of bounds: {bound}")]
pub struct BoundViolation {
    /// Dotted parameter name.
    pub name: String,
    /// Offending value.
    pub value: f64,
    /// Unit of the value.
    pub unit: &'static str,
    /// The violated bound, in words.
    pub bound: String,
}

/// Records the first parameter that violates its bound.
#[derive(Default)]
pub struct BoundChecker {
    /// The first violation found.
    pub first_error: Option<BoundViolation>,
}

impl ParamVisitor for BoundChecker {
    fn visit(&mut self, name: &str, unit: &'static str, bound: Bound, param: &mut Param) {
        if self.first_error.is_none() && !bound.admits(param.value) {
            self.first_error = Some(BoundViolation {
                name: name.to_string(),
                value: param.value,
                unit,
                bound: bound.describe(),
            });
        }
    }
}

/// One row of a parameter listing.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ParamRow {
    /// Dotted name.
    pub name: String,
    /// Value in SI.
    pub value: f64,
    /// SI unit.
    pub unit: &'static str,
    /// Provenance, as text.
    pub source: String,
}

/// Collects every parameter as a [`ParamRow`].
#[derive(Default)]
pub struct ParamLister {
    /// Rows in visiting order.
    pub rows: Vec<ParamRow>,
}

impl ParamVisitor for ParamLister {
    fn visit(&mut self, name: &str, unit: &'static str, _: Bound, param: &mut Param) {
        self.rows.push(ParamRow {
            name: name.to_string(),
            value: param.value,
            unit,
            source: param.source.to_string(),
        });
    }
}

/// Whether dotted `name` matches `pattern`, where a pattern segment `*` matches any one segment.
pub fn name_matches(pattern: &str, name: &str) -> bool {
    let p: Vec<&str> = pattern.split('.').collect();
    let n: Vec<&str> = name.split('.').collect();
    p.len() == n.len() && p.iter().zip(&n).all(|(a, b)| *a == "*" || a == b)
}

/// Applies one override `pattern = value` and counts the parameters it hit.
pub struct ParamSetter<'a> {
    /// Dotted pattern (may contain `*` segments).
    pub pattern: &'a str,
    /// New value in SI.
    pub value: f64,
    /// Provenance recorded on every parameter set.
    pub source: Source,
    /// Number of parameters matched.
    pub hits: usize,
}

impl ParamVisitor for ParamSetter<'_> {
    fn visit(&mut self, name: &str, _: &'static str, _: Bound, param: &mut Param) {
        if name_matches(self.pattern, name) {
            param.set(self.value, self.source.clone());
            self.hits += 1;
        }
    }
}

/// The `fpmc2013` parameter set: defaults for every element kind, each with its source.
///
/// Element defaults are used by the rig loader wherever the URDF extension element does not give
/// a value. See the module table for the summary and [`Fpmc2013`]'s fields for the reasons.
pub fn fpmc2013() -> Fpmc2013 {
    Fpmc2013::default()
}

/// The `fpmc2013` defaults. All SI.
#[derive(Clone, Debug)]
pub struct Fpmc2013 {
    /// Piston area \[m²\].
    pub area: Param,
    /// Stroke \[m\].
    pub stroke: Param,
    /// Dead volume per chamber \[m³\].
    pub dead_volume: Param,
    /// Viscous friction [N·s/m].
    pub friction: Param,
    /// Piston assembly mass \[kg\] (goes into the URDF rod link's inertial).
    pub piston_mass: Param,
    /// Line length \[m\].
    pub line_length: Param,
    /// Line inner diameter \[m\].
    pub line_diameter: Param,
    /// Supply pressure, absolute \[Pa\].
    pub supply_pressure: Param,
    /// Exhaust / ambient pressure, absolute \[Pa\].
    pub ambient_pressure: Param,
    /// Sonic conductance [m³/(Pa·s)].
    pub sonic_conductance: Param,
    /// Critical pressure ratio [-].
    pub critical_ratio: Param,
    /// Laminar-region pressure-ratio width of the regularised valve flow [-].
    pub laminar_ratio: Param,
    /// Spool natural frequency [rad/s].
    pub spool_natural_frequency: Param,
    /// Spool damping ratio [-].
    pub spool_damping_ratio: Param,
    /// Valve gain [1/V].
    pub spool_gain: Param,
    /// Valve input voltage limit \[V\].
    pub max_voltage: Param,
    /// Inner gain `K_p` [V/Pa].
    pub kp: Param,
    /// Outer gain `K_s` [N/m].
    pub ks: Param,
    /// Control period \[s\].
    pub control_period: Param,
    /// Hand mass \[kg\].
    pub hand_mass: Param,
    /// Hand damping [N·s/m].
    pub hand_damping: Param,
    /// Hand stiffness [N/m].
    pub hand_stiffness: Param,
}

impl Default for Fpmc2013 {
    // The table of fpmc2013 values, each with its source.
    fn default() -> Self {
        use Source::*;
        Self {
            area: Param::new(420e-6, Paper("§6: piston surface 420 mm²")),
            stroke: Param::new(0.275, Paper("§6: stroke 275 mm")),
            dead_volume: Param::new(
                5e-6,
                Assumption(
                    "5 cm³ per chamber: end cap, port and the short valve fitting of a 23 mm-bore \
                     low-friction cylinder (≈ 12 mm of equivalent stroke); the paper gives none",
                ),
            ),
            friction: Param::new(0.33, Paper("§6: viscous friction 0.33e-3 N·s/mm, identified by experiment")),
            piston_mass: Param::new(
                0.2,
                Assumption(
                    "0.2 kg piston, rod and end effector of a 23 mm-bore low-friction glass cylinder \
                     (Airpot class, paper ref. [12]); the paper gives none",
                ),
            ),
            line_length: Param::new(5.0, Paper("§6: 5 m tubing (range 5–15 m, §3.4)")),
            line_diameter: Param::new(0.004, Paper("§3.4: 4 mm line")),
            supply_pressure: Param::new(
                701_325.0,
                Assumption(
                    "6 bar gauge = 7.013 bar absolute, the nominal working pressure of industrial \
                     compressed air and of proportional valves of this size (e.g. Festo MPYE); the \
                     paper gives none",
                ),
            ),
            ambient_pressure: Param::new(101_325.0, Standard("ISO 2533 standard atmosphere, 101 325 Pa")),
            sonic_conductance: Param::new(4.5e-9, Paper("§6: 0.45 l/(bar·s) at full opening")),
            critical_ratio: Param::new(
                0.3,
                Assumption(
                    "the value is lost in the extracted text; 0.3 is mid-range of the 0.2–0.4 that \
                     ISO 6358 catalogue data give for spool valves (Beater 2007, paper ref. [15])",
                ),
            ),
            laminar_ratio: Param::new(
                0.999,
                Assumption(
                    "numerical: laminar region for P_d/P_u > 0.999 keeps the flow slope finite \
                     (ISO 6358-3 treats low Δp as laminar); error bound in valve.rs",
                ),
            ),
            spool_natural_frequency: Param::new(
                2.0 * std::f64::consts::PI * 100.0,
                Assumption(
                    "100 Hz spool bandwidth, the order of the cut-off frequency of M5-size \
                     proportional spool valves (Festo MPYE datasheet); the paper gives none",
                ),
            ),
            spool_damping_ratio: Param::new(0.7, Assumption("0.7, a well-damped second-order spool; the paper gives none")),
            spool_gain: Param::new(
                0.2,
                Assumption(
                    "0.2 1/V: ±5 V about the 5 V mid-point of a 0–10 V proportional valve gives \
                     full spool travel ±1",
                ),
            ),
            max_voltage: Param::new(5.0, Assumption("±5 V about mid-point: the 0–10 V input range")),
            kp: Param::new(2.9e-5, Paper("§5/§6: K_p = 2.9 V/bar")),
            ks: Param::new(2400.0, Paper("§5: K_s = 2.4 N/mm (phase margin ≈ 80°)")),
            control_period: Param::new(1e-3, Paper("§6: control cycle 1 kHz")),
            hand_mass: Param::new(
                0.5,
                Assumption(
                    "0.5 kg, within the range of second-order hand/arm models reviewed by Speich, \
                     Shao & Goldfarb 2005 (paper ref. [13]); the paper gives none",
                ),
            ),
            hand_damping: Param::new(
                5.0,
                Assumption("5 N·s/m, same range (Speich et al. 2005, paper ref. [13])"),
            ),
            hand_stiffness: Param::new(
                500.0,
                Assumption("500 N/m, a relaxed grip in the same range (Speich et al. 2005, ref. [13])"),
            ),
        }
    }
}
