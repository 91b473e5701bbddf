//! Declarative description of a pneumatic network: reservoirs, nodes, cylinders, valves, lines,
//! sensors and controllers joined by name.
//!
//! This is the *specification* layer (plain data, SI units, no state). A [`CircuitSpec`] is what
//! the rig loader produces from the URDF extension element `<pneumatic_circuit>`, what scenario
//! overrides edit by parameter name (see [`CircuitSpec::visit_params`]), and what
//! [`crate::pneumatics::network::Network::new`] compiles into an integrable model.
//!
//! Topology rules (checked by [`CircuitSpec::validate`], which [`CircuitSpec::resolve`] runs
//! while resolving every name to an index, [`ResolvedCircuit`]):
//! - every name is unique within its kind;
//! - a cylinder's two chambers sit on two different [`NodeSpec`]s;
//! - a valve's port is a node, its supply and exhaust are [`ReservoirSpec`]s, supply above exhaust;
//! - a line joins two different nodes; its volume `A·L` is lumped at the node named by
//!   [`LineSpec::lump`] (docs/model.md lumps it at the slave end, i.e. the line's `to` node);
//! - sensors name an existing cylinder (position) or node (pressure); controllers name sensors and
//!   valves.
//!
//! The paper's one-channel rig is two cylinders, four nodes, two valves, two cross-coupled lines
//! and one cascaded stiffness controller; a multi-axis rig is the same vocabulary, repeated.

use super::controller::{MAX_KP, MAX_KS};
use super::leakage::{CylinderLeakage, ValveImperfections};
use super::params::{param_table, visit_table, Bound, Param, ParamDef, ParamVisitor, Source};
use super::params::{MAX_AREA, MAX_LINE_DIAMETER, MAX_LINE_LENGTH, MAX_STROKE, MAX_VOLUME};
use super::params::{MIN_STROKE, PRESSURE};
use super::seal_friction::SealFriction;
use super::thermal::ChamberThermal;
use super::{Gas, SpoolParams, ValveParams};

mod resolved;
mod validate;

pub use resolved::{ControllerRefs, ResolvedCircuit, SensorTarget, ValveEnds};

param_table! {
    /// A fixed-pressure boundary: supply manifold or exhaust to atmosphere.
    #[derive(Clone, Debug, PartialEq)]
    pub struct ReservoirSpec {
        /// Unique name, referenced by valves.
        pub name: String,
        params {
            /// Absolute pressure \[Pa\], in `[1e3, 1e8]` ([`super::params::PRESSURE`]: 10 mbar to
            /// 1000 bar). Required in the rig file; the default (ambient) is the exhaust of the
            /// circuits built in code.
            pressure: "pressure", "Pa", PRESSURE, Some("pressure"),
                Param::new(101_325.0, Source::Standard("ISO 2533 standard atmosphere, 101 325 Pa"));
        }
    }
}

param_table! {
    /// A lumped gas volume with one pressure. Chambers and lumped line volumes attach to nodes.
    #[derive(Clone, Debug, PartialEq)]
    pub struct NodeSpec {
        /// Unique name, referenced by cylinders, valves, lines and pressure sensors.
        pub name: String,
        params {
            /// Fixed extra volume at the node (fittings, manifold) \[m³\], in `[0, 1e3]`: a
            /// thousand [`super::params::MAX_VOLUME`]s, so that a node may stand in for a
            /// near-constant-pressure vessel (the closed-form line tests use 100 m³ nodes);
            /// plant-air receivers hold tens of m³ at most.
            extra_volume: "extra_volume", "m^3", Bound::Closed(0.0, 1e3 * MAX_VOLUME), Some("extra_volume"),
                Param::new(
                    0.0,
                    Source::Derived(
                        "no extra volume given: 0 m³ (valve-to-chamber tubes neglected, \
                         docs/model.md)",
                    ),
                );
        }
    }
}

param_table! {
    /// A double-acting cylinder bound to a prismatic joint of the rig.
    ///
    /// The cylinder coordinate is `x = q − q_min` where `q` is the joint coordinate and `q_min`
    /// the joint's lower limit; the stroke is `q_max − q_min`. Chamber 1 is at the `x = 0` end,
    /// so chamber-1 pressure pushes towards +x.
    #[derive(Clone, Debug, PartialEq)]
    pub struct CylinderSpec {
        /// Unique name.
        pub name: String,
        /// Name of the prismatic joint the cylinder drives (rod = joint child, barrel = joint
        /// parent).
        pub joint: String,
        /// Node of chamber 1 (the `x = 0` end).
        pub chamber1: String,
        /// Node of chamber 2 (the `x = stroke` end).
        pub chamber2: String,
        params {
            /// Piston area `A_p` \[m²\], in `[1e-6, 1]`: from 1 mm² (a 1.1 mm bore, below the
            /// smallest catalogue cylinder's 2.5 mm) to [`super::params::MAX_AREA`].
            area: "area", "m^2", Bound::Closed(1e-6, MAX_AREA), Some("area"),
                Param::new(420e-6, Source::Paper("§6: piston surface 420 mm²"));
            /// Dead volume per chamber `V_d` \[m³\], in `[1e-9, 1]`: from 1 mm³ (less than
            /// the port bore of the smallest cylinder holds) to [`super::params::MAX_VOLUME`].
            dead_volume: "dead_volume", "m^3", Bound::Closed(1e-9, MAX_VOLUME), Some("dead_volume"),
                Param::new(
                    5e-6,
                    Source::Assumption(
                        "5 cm³ per chamber: end cap, port and the short valve fitting of a 23 mm-bore \
                         low-friction cylinder (≈ 12 mm of equivalent stroke); the paper gives none",
                    ),
                );
            /// Viscous friction coefficient `β` [N·s/m], in `[0, 1e6]`: a hundred times a car's
            /// shock absorber (1e3–1e4 N·s/m); pneumatic cylinders have 0.1–100 (the paper 0.33).
            friction: "friction", "N*s/m", Bound::Closed(0.0, 1e6), Some("friction"),
                Param::new(
                    0.33,
                    Source::Paper("§6: viscous friction 0.33e-3 N·s/mm, identified by experiment"),
                );
            /// Stroke `l_cyl` \[m\], in `[1e-3, 10]` ([`super::params::MIN_STROKE`],
            /// [`super::params::MAX_STROKE`]). Taken from the joint limits by the rig loader (a
            /// given `stroke` attribute must agree with them).
            stroke: "stroke", "m", Bound::Closed(MIN_STROKE, MAX_STROKE), Some("stroke"),
                Param::new(0.275, Source::Paper("§6: stroke 275 mm"));
        }
        /// Seal leakage across the piston and to ambient ([`super::leakage`]; none by default).
        pub leakage: CylinderLeakage,
        /// Coulomb/Stribeck seal friction ([`super::seal_friction`]; none by default). Solved by
        /// the Rapier coupling, not by the network.
        pub seal_friction: SealFriction,
        /// Thermal model of both chambers ([`super::thermal`]; isothermal by default).
        pub thermal: ChamberThermal,
    }
}

/// A 3/2-way proportional valve: spool `x_v > 0` connects supply to the port node,
/// `x_v < 0` the port node to exhaust.
#[derive(Clone, Debug, PartialEq)]
pub struct ValveSpec {
    /// Unique name, driven by controllers.
    pub name: String,
    /// Node the valve's working port feeds.
    pub port: String,
    /// Reservoir on the supply side.
    pub supply: String,
    /// Reservoir on the exhaust side.
    pub exhaust: String,
    /// ISO 6358 flow parameters.
    pub flow: ValveParams,
    /// Spool dynamics.
    pub spool: SpoolParams,
    /// Null offset and underlap ([`super::leakage`]; none by default).
    pub imperfections: ValveImperfections,
}

/// Where a line's capacitance `A·L` is lumped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LineLump {
    /// At the `from` node.
    From,
    /// At the `to` node (docs/model.md: the slave end).
    To,
    /// Half at each end.
    Split,
}

/// Most segments a lumped-segment line may be split into.
pub const MAX_LINE_SEGMENTS: usize = 256;

/// Most segments a distributed line may have (explicit or from its `max_frequency`).
pub const MAX_DISTRIBUTED_SEGMENTS: usize = 1024;

/// Why a distributed line whose rig leaves `max_frequency` out is built for 0–30 Hz (the source
/// of that default; [`band_left_out`] recognises it): simulations use this band, linear analyses
/// choose their own from the loop (`analysis::line_band`).
pub const DISTRIBUTED_DEFAULT_BAND: &str =
    "distributed line built for 0–30 Hz (the band docs/lines.md validates); left out in the rig";

/// Whether a distributed line's band `max_frequency` is the default of a rig that left it out
/// (not set in the rig, a scenario or code).
pub fn band_left_out(max_frequency: &Param) -> bool {
    matches!(max_frequency.source, super::params::Source::Assumption(s) if s == DISTRIBUTED_DEFAULT_BAND)
}

/// Which model a line uses.
#[derive(Clone, Debug, PartialEq)]
pub enum LineModel {
    /// The paper's lumped element (eq. 10–14), or `segments` of them: steady laminar friction,
    /// isothermal capacitance ([`super::line`]).
    Lumped,
    /// Frequency-dependent friction and heat transfer ([`super::line_distributed`]), accurate up
    /// to `max_frequency`.
    Distributed {
        /// Upper end of the band the line is built for, `f_max` \[Hz\], in `(0, 1000]`; it
        /// sets the segment count (unless `segments` is given) and the kept terms.
        max_frequency: Param,
    },
}

impl LineModel {
    /// The parameter table of the line model: `max_frequency` \[Hz\], in `(0, 1000]`, present
    /// for a distributed line only; default 0–30 Hz ([`DISTRIBUTED_DEFAULT_BAND`]).
    pub const PARAMS: &'static [ParamDef<Self>] = &[ParamDef {
        name: "max_frequency",
        unit: "Hz",
        bound: Bound::PositiveAtMost(1000.0),
        attr: Some("max_frequency"),
        default: Some(Param::new(
            30.0,
            Source::Assumption(DISTRIBUTED_DEFAULT_BAND),
        )),
        field: |m| match m {
            Self::Lumped => None,
            Self::Distributed { max_frequency } => Some(max_frequency),
        },
    }];
}

param_table! {
    /// A pneumatic line: one resistance–capacitance–inertance element (paper eq. 10–14), or a
    /// ladder of `segments` of them.
    #[derive(Clone, Debug, PartialEq)]
    pub struct LineSpec {
        /// Unique name.
        pub name: String,
        /// Inlet node (positive mass flow runs from `from` to `to`).
        pub from: String,
        /// Outlet node.
        pub to: String,
        params {
            /// Length `L` \[m\], in `(0, 1000]` ([`super::params::MAX_LINE_LENGTH`]).
            length: "length", "m", Bound::PositiveAtMost(MAX_LINE_LENGTH), Some("length"),
                Param::new(5.0, Source::Paper("§6: 5 m tubing (range 5–15 m, §3.4)"));
            /// Inner diameter `D` \[m\], in `(0, 0.1]` ([`super::params::MAX_LINE_DIAMETER`]).
            diameter: "diameter", "m", Bound::PositiveAtMost(MAX_LINE_DIAMETER), Some("diameter"),
                Param::new(0.004, Source::Paper("§3.4: 4 mm line"));
        }
        /// Where the line volume is lumped (single element only).
        pub lump: LineLump,
        /// Number of lumped segments `N` (1 = the paper's single element, the default; at most
        /// [`MAX_LINE_SEGMENTS`]). With `N > 1` the line is a ladder of `N` elements of length
        /// `L/N`, each followed by its capacitance `A·(L/N)/(R·T)` at an internal node (the last
        /// at the `to` node); accuracy against the exact line: `docs/lines.md`. For a
        /// [`LineModel::Distributed`] line, `0` means "from `max_frequency`"
        /// ([`super::line_distributed::Design::new`]), else at most [`MAX_DISTRIBUTED_SEGMENTS`].
        pub segments: usize,
        /// The line model (default [`LineModel::Lumped`]).
        pub model: LineModel,
    }
}

/// What a sensor measures.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SensorKind {
    /// Cylinder coordinate `x` \[m\] of the named cylinder.
    Position {
        /// Cylinder name.
        cylinder: String,
    },
    /// Absolute pressure \[Pa\] of the named node.
    Pressure {
        /// Node name.
        node: String,
    },
}

/// A named, ideal (noise-free, instantaneous) sensor read by controllers at their sample instants.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SensorSpec {
    /// Unique name.
    pub name: String,
    /// What is measured.
    pub kind: SensorKind,
}

param_table! {
    /// The cascaded position→pressure stiffness controller of the paper (section 4–5, Fig. 5/6).
    #[derive(Clone, Debug, PartialEq)]
    pub struct StiffnessControllerSpec {
        /// Unique name.
        pub name: String,
        /// Position sensor on the master cylinder.
        pub master_position: String,
        /// Position sensor on the slave cylinder.
        pub slave_position: String,
        /// Pressure sensors of line 1 and line 2 at the master (`P_m1`, `P_m2`).
        pub pressures: [String; 2],
        /// Valves of line 1 and line 2.
        pub valves: [String; 2],
        params {
            /// Inner pressure-loop gain `K_p` [V/Pa], in `(0, 1]`
            /// ([`super::controller::MAX_KP`]: 5 Pa of error already saturates the valve).
            kp: "kp", "V/Pa", Bound::PositiveAtMost(MAX_KP), Some("kp"),
                Param::new(2.9e-5, Source::Paper("§5/§6: K_p = 2.9 V/bar"));
            /// Outer stiffness gain `K_s` [N/m], in `[0, 1e8]`
            /// ([`super::controller::MAX_KS`]: stiffer than any element of the rig).
            ks: "ks", "N/m", Bound::Closed(0.0, MAX_KS), Some("ks"),
                Param::new(2400.0, Source::Paper("§5: K_s = 2.4 N/mm (phase margin ≈ 80°)"));
            /// Sampling period of the zero-order-hold controller \[s\], in `[1e-6, 1]`: from
            /// 1 MHz (beyond any data-acquisition loop) to 1 Hz (slower is no teleoperation
            /// loop: the hand moves within a second); the paper's is 1 ms.
            period: "period", "s", Bound::Closed(1e-6, 1.0), Some("period"),
                Param::new(1e-3, Source::Paper("§6: control cycle 1 kHz"));
        }
        /// Bias pressure `P_eq` \[Pa\], in `[1e3, 1e8]` ([`super::params::PRESSURE`]); `None` = solve paper eq. 17 from valve
        /// 1's parameters (its row is the table's last, without a default).
        pub p_eq: Option<Param>,
        /// Area used to turn force into pressure difference \[m²\]; `None` = the master
        /// cylinder's.
        pub area: Option<f64>,
        /// `false` = spools commanded to centre (the passive, safety-fallback mode).
        pub enabled: bool,
    }
    extra [ParamDef {
        name: "p_eq",
        unit: "Pa",
        bound: PRESSURE,
        attr: Some("p_eq"),
        default: None,
        field: |c| c.p_eq.as_mut(),
    }]
}

/// A complete pneumatic circuit.
#[derive(Clone, Debug, PartialEq)]
pub struct CircuitSpec {
    /// Working gas.
    pub gas: Gas,
    /// Fixed-pressure boundaries.
    pub reservoirs: Vec<ReservoirSpec>,
    /// Lumped volumes.
    pub nodes: Vec<NodeSpec>,
    /// Cylinders bound to joints.
    pub cylinders: Vec<CylinderSpec>,
    /// Proportional valves.
    pub valves: Vec<ValveSpec>,
    /// Transmission lines.
    pub lines: Vec<LineSpec>,
    /// Sensors.
    pub sensors: Vec<SensorSpec>,
    /// Controllers.
    pub controllers: Vec<StiffnessControllerSpec>,
    /// Initial pressure of every node \[Pa\], in `(0, 1e8]`; `None` = the first controller's `P_eq`
    /// (the linearisation equilibrium of docs/model.md), or the first exhaust pressure without one.
    pub initial_pressure: Option<f64>,
}

/// A topology or value problem found by [`CircuitSpec::validate`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CircuitError {
    /// Two elements of the same kind share a name.
    #[error("duplicate {kind} name `{name}`")]
    Duplicate {
        /// Element kind (`node`, `valve`, …).
        kind: &'static str,
        /// The repeated name.
        name: String,
    },
    /// A reference to a name that does not exist.
    #[error("{kind} `{element}`: attribute `{field}` names unknown {target} `{name}`")]
    UnknownReference {
        /// Kind of the referring element.
        kind: &'static str,
        /// Name of the referring element.
        element: String,
        /// Attribute holding the reference.
        field: &'static str,
        /// Kind of the referenced element.
        target: &'static str,
        /// The unknown name.
        name: String,
    },
    /// A parameter outside its physical bounds (non-finite, non-positive, …).
    #[error(transparent)]
    OutOfBounds(#[from] super::params::BoundViolation),
    /// A structural inconsistency that is not a single bad value.
    #[error("{kind} `{element}`: {message}")]
    Inconsistent {
        /// Element kind.
        kind: &'static str,
        /// Element name.
        element: String,
        /// What is wrong.
        message: String,
    },
}

impl CircuitSpec {
    /// The pressure a distributed line's term set is chosen at \[Pa\]: the highest of the
    /// reservoir pressures and the initial pressure (the smallest kinematic viscosity, so the
    /// most terms; [`super::line_distributed`]).
    pub fn line_reference_pressure(&self) -> f64 {
        self.reservoirs
            .iter()
            .map(|r| r.pressure.value)
            .chain(self.initial_pressure)
            .fold(101_325.0, f64::max)
    }

    /// The layout the network builds for distributed line `l` with band `f_max` \[Hz\].
    pub fn distributed_design(&self, l: &LineSpec, f_max: f64) -> super::line_distributed::Design {
        let g = &self.gas;
        super::line_distributed::Design::new(
            l.diameter.value,
            l.length.value,
            &super::line_distributed::LineGas {
                rt: g.rt(),
                mu: g.viscosity.value,
                kappa: g.kappa.value,
                prandtl: g.prandtl.value,
            },
            self.line_reference_pressure(),
            f_max,
            (l.segments > 0).then_some(l.segments),
        )
    }

    /// Index of the node called `name`.
    pub fn node_index(&self, name: &str) -> Option<usize> {
        self.nodes.iter().position(|n| n.name == name)
    }
    /// Index of the reservoir called `name`.
    pub fn reservoir_index(&self, name: &str) -> Option<usize> {
        self.reservoirs.iter().position(|n| n.name == name)
    }
    /// Index of the cylinder called `name`.
    pub fn cylinder_index(&self, name: &str) -> Option<usize> {
        self.cylinders.iter().position(|n| n.name == name)
    }
    /// Index of the valve called `name`.
    pub fn valve_index(&self, name: &str) -> Option<usize> {
        self.valves.iter().position(|n| n.name == name)
    }
    /// Index of the sensor called `name`.
    pub fn sensor_index(&self, name: &str) -> Option<usize> {
        self.sensors.iter().position(|n| n.name == name)
    }
    /// Index of the cylinder bound to joint `joint`.
    pub fn cylinder_on_joint(&self, joint: &str) -> Option<usize> {
        self.cylinders.iter().position(|c| c.joint == joint)
    }

    /// Visits every numeric parameter with its dotted name, unit, bounds and source: each
    /// element's parameter tables (`PARAMS` of its spec and of its parts) in element order.
    ///
    /// Names: `gas.temperature.value`, `reservoir.<name>.pressure`, `node.<name>.extra_volume.value`,
    /// `cylinder.<name>.{area,dead_volume,friction,stroke}`,
    /// `valve.<name>.{sonic_conductance,critical_ratio,laminar_ratio,natural_frequency,damping_ratio,gain,max_voltage}`,
    /// `line.<name>.{length,diameter}`, `controller.<name>.{kp,ks,period,p_eq}`, and the
    /// `gas.*` constants.
    pub fn visit_params(&mut self, v: &mut dyn ParamVisitor) {
        self.gas.visit_params(v);
        for r in &mut self.reservoirs {
            visit_table(
                &format!("reservoir.{}", r.name),
                ReservoirSpec::PARAMS,
                r,
                v,
            );
        }
        for n in &mut self.nodes {
            visit_table(&format!("node.{}", n.name), NodeSpec::PARAMS, n, v);
        }
        for c in &mut self.cylinders {
            let prefix = format!("cylinder.{}", c.name);
            visit_table(&prefix, CylinderSpec::PARAMS, c, v);
            c.leakage.visit_params(&prefix, v);
            c.seal_friction.visit_params(&prefix, v);
            c.thermal.visit_params(&prefix, v);
        }
        for va in &mut self.valves {
            let prefix = format!("valve.{}", va.name);
            va.flow.visit_params(&prefix, v);
            va.spool.visit_params(&prefix, v);
            va.imperfections.visit_params(&prefix, v);
        }
        for l in &mut self.lines {
            let prefix = format!("line.{}", l.name);
            visit_table(&prefix, LineSpec::PARAMS, l, v);
            visit_table(&prefix, LineModel::PARAMS, &mut l.model, v);
        }
        for c in &mut self.controllers {
            visit_table(
                &format!("controller.{}", c.name),
                StiffnessControllerSpec::PARAMS,
                c,
                v,
            );
        }
    }
}
