//! Named, bounded SI parameters with provenance, the components' parameter tables, and the
//! summary of the `fpmc2013` parameter set.
//!
//! Every numeric model parameter is reachable by a dotted name (`valve.v1.sonic_conductance`,
//! `line.l2.length`, …) through a [`ParamVisitor`]. The same walk lists parameters with their
//! sources (`pneumatic-teleop params`), checks bounds, and applies scenario overrides, so the
//! three can never disagree. Overrides accept `*` as a whole-segment wildcard
//! (`line.*.length = 15`).
//!
//! Each component declares its parameters once, in a table beside its model ([`ParamDef`],
//! `param_table!`): dotted name, unit, bound, XML attribute, default with its source. The walk
//! ([`visit_table`]), the rig loader, the builder setters and the presets read that table.
//!
//! # The `fpmc2013` set
//! Values the paper (Elmasry & Liermann, FPMC2013) states are taken from it; everything it leaves
//! open is an assumption, stated with its reason in the components' tables (gathered by
//! [`super::presets::fpmc2013`]). Units are SI.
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

/// Smallest absolute pressure accepted for reservoirs, initial pressures and `P_eq` \[Pa\]:
/// 1 kPa (10 mbar). Absolute, so it must be above vacuum; below 1 kPa the mean free path of
/// air (68 nm at 1 atm, inversely proportional to pressure: 7 µm at 1 kPa) approaches a valve
/// orifice's size (0.1–1 mm) and the continuum flow law (ISO 6358) no longer holds.
pub const MIN_PRESSURE: f64 = 1e3;

/// The bound of every absolute pressure parameter: `[MIN_PRESSURE, MAX_PRESSURE]`.
pub const PRESSURE: Bound = Bound::Closed(MIN_PRESSURE, MAX_PRESSURE);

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

/// Largest piston area accepted \[m²\]: 1 m² (a 1.13 m bore), beyond the largest catalogue
/// pneumatic cylinders (320 mm bore, 0.08 m²). With [`MAX_PRESSURE`] it bounds every pneumatic
/// force: [`MAX_PNEUMATIC_FORCE`].
pub const MAX_AREA: f64 = 1.0;

/// Largest force a cylinder can produce \[N\]: [`MAX_PRESSURE`] on [`MAX_AREA`], 1e8 N (the
/// numeric gate's `rig::gate::MAX_FORCE`, the largest force handed to Rapier). Seal friction
/// forces are bounded by it (a seal that holds more than any pressure can push is a seized
/// cylinder, and the friction reaches Rapier as a force limit).
pub const MAX_PNEUMATIC_FORCE: f64 = MAX_PRESSURE * MAX_AREA;

/// Largest gas volume accepted \[m³\] (a node's extra volume, a chamber's dead volume): 1 m³,
/// a 1000-litre air receiver, the size of a factory compressor's tank; a teleoperator's
/// fittings and manifolds hold cubic centimetres. Above it the "volume" is a unit error
/// (cm³ for m³) or a way to switch a node off, and it swamps every chamber it joins.
pub const MAX_VOLUME: f64 = 1.0;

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
    pub const fn new(value: f64, source: Source) -> Self {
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

/// One row of a component's parameter table: everything about one parameter except its value.
///
/// Each pneumatic component declares its table with `param_table!` beside its model (its
/// struct's fields and the table come from one declaration); the rig loader reads the XML
/// attributes from it, [`visit_table`] walks it for listings, bound checks and overrides, the
/// presets take its defaults, and the builder setters are generated from it.
pub struct ParamDef<T> {
    /// Last segment of the dotted name (`dead_volume` in `cylinder.<name>.dead_volume`).
    pub name: &'static str,
    /// SI unit as listed (`m^3`, `N*s/m`, `1` for a ratio).
    pub unit: &'static str,
    /// Physical bounds.
    pub bound: Bound,
    /// The attribute of the component's element in `<pneumatic_circuit>`; `None` = not read
    /// from the rig file.
    pub attr: Option<&'static str>,
    /// The default with its source; `None` = none (the parameter is given or derived).
    pub default: Option<Param>,
    /// The parameter in a component; `None` when the component's configuration has no such
    /// parameter (a lumped line's band, an isothermal chamber's heat transfer, a `P_eq` left
    /// to be solved).
    pub field: fn(&mut T) -> Option<&mut Param>,
}

/// Visits every present parameter of `table` in `spec` as `prefix.<name>`, in table order.
pub fn visit_table<T>(prefix: &str, table: &[ParamDef<T>], spec: &mut T, v: &mut dyn ParamVisitor) {
    for d in table {
        if let Some(p) = (d.field)(spec) {
            v.visit(&format!("{prefix}.{}", d.name), d.unit, d.bound, p);
        }
    }
}

/// The XML attributes of `table`, in table order.
pub fn xml_attributes<T>(table: &'static [ParamDef<T>]) -> impl Iterator<Item = &'static str> {
    table.iter().filter_map(|d| d.attr)
}

/// The default of row `name` of `table`.
///
/// # Panics
/// When `table` has no row `name` or the row has no default: a bug of the caller (every use
/// is reached by the unit tests).
pub fn table_default<T>(table: &[ParamDef<T>], name: &str) -> Param {
    table
        .iter()
        .find(|d| d.name == name)
        .and_then(|d| d.default.clone())
        .unwrap_or_else(|| panic!("parameter table has no default for `{name}`"))
}

/// Declares a component's struct and its parameter table ([`ParamDef`]) from one list.
///
/// ```text
/// param_table! {
///     /// Struct docs.
///     #[derive(Clone, Debug, PartialEq)]
///     pub struct CylinderSpec {
///         /// Other fields first …
///         pub name: String,
///         params {
///             /// Piston area `A_p` [m²], > 0.  (the field's doc: symbol, unit, bound)
///             area: "area", "m^2", Bound::Positive, Some("area"), Param::new(420e-6, …);
///         }
///         /// … and after.
///         pub leakage: CylinderLeakage,
///     }
///     // optional: rows of parameters that are not plain fields (an `Option`, an enum variant)
///     extra [ ParamDef { … } ]
/// }
/// ```
///
/// Each `params` row is `field: "dotted segment", "unit", bound, XML attribute, default;`; the
/// field becomes `pub field: Param`. Generated: the struct (other fields, then the parameters,
/// then the rest, in the order written), `PARAMS` (the rows, then the extra rows), a builder
/// setter per parameter row (`CylinderSpec::fpmc2013(..).area(3e-4)`, recording
/// [`Source::Code`]) and `with_defaults(other fields…)`, the component with every parameter
/// row at its default.
macro_rules! param_table {
    (
        $(#[$meta:meta])*
        pub struct $ty:ident {
            $( $(#[$bm:meta])* pub $bf:ident : $bty:ty, )*
            params {
                $(
                    $(#[$pm:meta])*
                    $pf:ident : $seg:literal, $unit:literal, $bound:expr, $attr:expr, $default:expr;
                )*
            }
            $( $(#[$am:meta])* pub $af:ident : $aty:ty, )*
        }
        $( extra [ $($extra:expr),* $(,)? ] )?
    ) => {
        $(#[$meta])*
        pub struct $ty {
            $( $(#[$bm])* pub $bf: $bty, )*
            $( $(#[$pm])* pub $pf: $crate::pneumatics::params::Param, )*
            $( $(#[$am])* pub $af: $aty, )*
        }

        impl $ty {
            #[doc = concat!(
                "The parameter table of [`", stringify!($ty), "`]: dotted name segment, unit, \
                 bound, XML attribute, default with its source, and the field (the fields' docs \
                 give symbol, unit and bound)."
            )]
            pub const PARAMS: &'static [$crate::pneumatics::params::ParamDef<$ty>] = &[
                $(
                    $crate::pneumatics::params::ParamDef {
                        name: $seg,
                        unit: $unit,
                        bound: $bound,
                        attr: $attr,
                        default: Some($default),
                        field: |s| Some(&mut s.$pf),
                    },
                )*
                $( $($extra,)* )?
            ];

            /// The component with every parameter of its table at the table's default and the
            /// other fields as given (in declaration order).
            #[allow(clippy::too_many_arguments)]
            pub(crate) fn with_defaults($($bf: $bty,)* $($af: $aty,)*) -> Self {
                Self {
                    $($bf,)*
                    $( $pf: $default, )*
                    $($af,)*
                }
            }

            $(
                #[doc = concat!(
                    "Sets `", stringify!($pf), "` (SI, the unit documented on the field) and \
                     records it as set in code ([`Source::Code`](crate::pneumatics::Source::Code))."
                )]
                #[must_use]
                pub fn $pf(mut self, value: f64) -> Self {
                    self.$pf = $crate::pneumatics::params::Param::new(
                        value,
                        $crate::pneumatics::params::Source::Code,
                    );
                    self
                }
            )*
        }
    };
}
pub(crate) use param_table;
