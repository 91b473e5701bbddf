//! URDF + `<pneumatic_circuit>` rig description loader: parse and validate, no Rapier.
//!
//! [`load_rig_str`] turns a rig file into a [`RigDescription`]: the URDF's links and joints as
//! plain data, the [`CircuitSpec`] of the `<pneumatic_circuit>` extension element and the
//! teleoperation [`ChannelSpec`]s. The text is parsed twice, by two readers with different
//! jobs, and never again after loading:
//! - `roxmltree` reads the whole document: every value of the URDF part is checked here with
//!   a typed error naming element and attribute (urdf-rs silently drops unknown elements and
//!   bad vector tokens), and our `<pneumatic_circuit>` extension is read from it — urdf-rs
//!   drops elements it does not know, so it cannot be the only parser;
//! - `urdf_rs::read_from_string` then reads the same text once into the [`urdf_rs::Robot`]
//!   kept in [`RigDescription::urdf`] ([`UrdfDocument`]), checked to hold the same links and
//!   joints in the same order; `rig::build` hands that robot to
//!   `rapier3d_urdf::UrdfRobot::from_robot` and the Bevy plugin reads its visuals from it.
//!
//! No input makes the loader panic.
//!
//! # Error convention
//! Every [`RigError::Invalid`] names the file, the element kind (`robot`, `link`, `joint`, or a
//! circuit element: `pneumatic_circuit`, `gas`, `reservoir`, `node`, `cylinder`, `valve`,
//! `line`, `sensor`, `controller`, `channel`, `initial_pressure`), that element's `name`, and
//! the attribute at fault. For an attribute of a sub-element the attribute is the
//! sub-element's attribute (`<axis xyz>` → `xyz`, `<limit upper>` → `upper`,
//! `<mass value>` → `value`); `<parent link>` and `<child link>` are reported as `parent` and
//! `child`; a missing or repeated sub-element is reported by its tag (`limit`, `inertial`).
//! The message says which sub-element and gives the line.
//!
//! # Checks on the URDF part
//! - `<robot name>`; `<link name>`, `<joint name>` present and unique;
//! - joint `type` one of `fixed`, `prismatic`, `revolute`, `continuous`, `floating`,
//!   `planar`; `<parent link>` / `<child link>` present and naming existing links; no link is
//!   the child of two joints; no cycles;
//! - every number finite and representable in Rapier's `f32` with margin
//!   ([`MAX_NUMBER_MAGNITUDE`], the numeric gate's, [`crate::rig::gate`]);
//! - `<origin xyz rpy>`, `<axis xyz>`: exactly three finite numbers; the axis is not zero;
//!   origins and `<limit lower upper>` within the world's reach ([`crate::rig::gate::position`]);
//!   `quat_xyzw` is refused (use `rpy`);
//! - prismatic and revolute joints have `<limit lower upper velocity>` with `lower < upper`
//!   (rapier3d-urdf would silently lock a prismatic joint without limits);
//! - `<inertial>`: `<mass value>` within [`crate::rig::gate::mass`], `<inertia>` six finite
//!   numbers with a non-negative diagonal;
//! - geometry: one shape, sizes within [`crate::rig::gate::size`], mesh scales positive.
//!
//! # The `<pneumatic_circuit>` element
//! At most one, as a child of `<robot>`. Children: `gas`, `reservoir`, `node`, `cylinder`,
//! `valve`, `line`, `sensor`, `controller`, `channel`, `initial_pressure`; unknown children and
//! unknown attributes are errors (typo protection). Attributes not given take the `fpmc2013`
//! value ([`crate::pneumatics::presets::fpmc2013`]) with its [`Source`]; attributes given get
//! `Source::Rig("<file>: <element name=\"name\"> attribute")`. A cylinder's stroke is taken from
//! its prismatic joint's limits (`upper − lower`); a `stroke` attribute, if given, must agree
//! within 1e-9 m. After building, [`CircuitSpec::validate`] runs and its [`CircuitError`] is
//! mapped to the element, name and attribute it concerns.
//!
//! Without a `<pneumatic_circuit>`, [`RigDescription::circuit`] is empty (default gas, no
//! elements) and there are no channels. With one, at least one `<channel>` is required, except
//! that a circuit of exactly two cylinders and one controller gets one channel inferred from the
//! controller's position sensors (end effector: the slave joint's child link).

use std::collections::{HashMap, HashSet};
use std::path::Path;

use roxmltree::{Document, Node, ParsingOptions};

use super::error::RigError;
use crate::pneumatics::circuit::{LineModel, MAX_DISTRIBUTED_SEGMENTS, MAX_LINE_SEGMENTS};
use crate::pneumatics::leakage::{CylinderLeakage, ValveImperfections};
use crate::pneumatics::params::Param;
use crate::pneumatics::seal_friction::SealFriction;
use crate::pneumatics::thermal::ChamberThermal;
use crate::pneumatics::{
    CircuitError, CircuitSpec, CylinderSpec, Gas, LineLump, LineSpec, NodeSpec, ReservoirSpec,
    SensorKind, SensorSpec, Source, SpoolParams, StiffnessControllerSpec, ValveParams, ValveSpec,
};

/// Deepest element nesting accepted (the `<robot>` element is level 1).
pub const MAX_DEPTH: usize = 64;

/// The embedded default rig: the paper's one-channel rig with 5 m lines
/// (`urdf/teleop_5m.urdf`).
pub const DEFAULT_RIG_URDF: &str = include_str!("../../../urdf/teleop_5m.urdf");

/// File label used in errors and sources for [`DEFAULT_RIG_URDF`].
pub const DEFAULT_RIG_LABEL: &str = "urdf/teleop_5m.urdf";

/// Largest tolerated difference between a cylinder's `stroke` attribute and its joint's
/// `upper − lower` \[m\].
pub const STROKE_TOLERANCE: f64 = 1e-9;

/// URDF joint type.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum JointKind {
    /// `fixed`: no motion.
    Fixed,
    /// `prismatic`: translation along the axis, limited.
    Prismatic,
    /// `revolute`: rotation about the axis, limited.
    Revolute,
    /// `continuous`: rotation about the axis, unlimited.
    Continuous,
    /// `floating`: all six degrees of freedom.
    Floating,
    /// `planar`: motion in the plane normal to the axis.
    Planar,
}

impl JointKind {
    /// All kinds, in URDF documentation order.
    pub const ALL: [JointKind; 6] = [
        JointKind::Fixed,
        JointKind::Prismatic,
        JointKind::Revolute,
        JointKind::Continuous,
        JointKind::Floating,
        JointKind::Planar,
    ];

    /// The URDF `type` string.
    pub fn as_str(self) -> &'static str {
        match self {
            JointKind::Fixed => "fixed",
            JointKind::Prismatic => "prismatic",
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Floating => "floating",
            JointKind::Planar => "planar",
        }
    }

    /// Parses a URDF `type` string.
    pub fn from_urdf(s: &str) -> Option<JointKind> {
        JointKind::ALL.into_iter().find(|k| k.as_str() == s)
    }

    /// Whether the URDF requires `<limit lower upper>` (prismatic, revolute).
    pub fn needs_limits(self) -> bool {
        matches!(self, JointKind::Prismatic | JointKind::Revolute)
    }
}

/// One URDF `<joint>`.
#[derive(Clone, Debug, PartialEq)]
pub struct JointInfo {
    /// Joint name.
    pub name: String,
    /// Joint type.
    pub kind: JointKind,
    /// Parent link name.
    pub parent: String,
    /// Child link name.
    pub child: String,
    /// `<origin xyz>`: child frame position in the parent frame at `q = 0` \[m\].
    pub origin_xyz: [f64; 3],
    /// `<origin rpy>`: fixed-axis roll, pitch, yaw \[rad\].
    pub origin_rpy: [f64; 3],
    /// `<axis xyz>`, normalised (URDF default `1 0 0`).
    pub axis: [f64; 3],
    /// `(lower, upper)` of `<limit>` for prismatic \[m\] and revolute \[rad\] joints; `None` for
    /// the other kinds.
    pub limit: Option<(f64, f64)>,
}

/// One URDF `<link>`.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkInfo {
    /// Link name.
    pub name: String,
    /// `<inertial><mass value>` \[kg\]; `None` without `<inertial>`.
    pub mass: Option<f64>,
    /// Whether the link has a `<collision>` with a primitive shape (box, cylinder, sphere,
    /// capsule), i.e. one that rapier3d-urdf turns into a collider (meshes are not loaded).
    pub has_collision: bool,
}

/// One teleoperation channel: a master cylinder, the slave cylinder it drives, and the link
/// whose colliders sense the slave's contact force.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChannelSpec {
    /// Channel name.
    pub name: String,
    /// Master cylinder name.
    pub master: String,
    /// Slave cylinder name.
    pub slave: String,
    /// Link whose colliders sense contact (has a primitive collision shape).
    pub end_effector: String,
    /// Controller of the channel, if any.
    pub controller: Option<String>,
}

/// A validated rig: URDF structure, pneumatic circuit and channels.
#[derive(Clone, Debug, PartialEq)]
pub struct RigDescription {
    /// Path or label used in errors and sources.
    pub file: String,
    /// `<robot name>`.
    pub robot_name: String,
    /// The text and its one urdf-rs parse (handed to `rapier3d_urdf::UrdfRobot::from_robot`).
    pub urdf: UrdfDocument,
    /// Links in document order (the order of `urdf_rs::Robot::links`).
    pub links: Vec<LinkInfo>,
    /// Joints in document order (the order of `urdf_rs::Robot::joints`).
    pub joints: Vec<JointInfo>,
    /// The pneumatic circuit (empty without `<pneumatic_circuit>`); it passes
    /// [`CircuitSpec::validate`].
    pub circuit: CircuitSpec,
    /// Teleoperation channels.
    pub channels: Vec<ChannelSpec>,
}

/// A rig file's text and the [`urdf_rs::Robot`] urdf-rs read from it, once, while loading.
///
/// Building the rig (`rig::build`, through `rapier3d_urdf::UrdfRobot::from_robot`) and the
/// Bevy plugin's link visuals read this robot instead of parsing the text again. Two documents
/// are equal when their texts are: the robot is a function of the text (urdf-rs is
/// deterministic), and `urdf_rs::Robot` has no `PartialEq` of its own.
#[derive(Clone)]
pub struct UrdfDocument {
    text: String,
    robot: urdf_rs::Robot,
}

impl UrdfDocument {
    /// The full original text.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The robot urdf-rs read from [`Self::text`]: its links and joints are the description's,
    /// in the same order (the loader checks it).
    pub fn robot(&self) -> &urdf_rs::Robot {
        &self.robot
    }
}

impl PartialEq for UrdfDocument {
    fn eq(&self, other: &Self) -> bool {
        self.text == other.text
    }
}

impl std::fmt::Debug for UrdfDocument {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("UrdfDocument")
            .field("text_bytes", &self.text.len())
            .field("robot", &self.robot.name)
            .field("links", &self.robot.links.len())
            .field("joints", &self.robot.joints.len())
            .finish()
    }
}

impl RigDescription {
    /// The joint called `name`.
    pub fn joint(&self, name: &str) -> Option<&JointInfo> {
        self.joints.iter().find(|j| j.name == name)
    }

    /// The link called `name`.
    pub fn link(&self, name: &str) -> Option<&LinkInfo> {
        self.links.iter().find(|l| l.name == name)
    }

    /// The channel called `name`.
    pub fn channel(&self, name: &str) -> Option<&ChannelSpec> {
        self.channels.iter().find(|c| c.name == name)
    }
}

/// Largest rig file read \[bytes\]: 16 MiB, some 1000 times the shipped rigs. Checked before and
/// while reading, so that a path naming a device or a pipe (`/dev/zero`, `/dev/stdin`) cannot
/// make the loader read forever.
pub const MAX_RIG_FILE_BYTES: u64 = 16 * 1024 * 1024;

/// Reads and loads a rig file; errors name the path as given. Only regular files of at most
/// [`MAX_RIG_FILE_BYTES`] are read.
pub fn load_rig_file(path: &Path) -> Result<RigDescription, RigError> {
    use std::io::Read;
    let file = path.display().to_string();
    let io = |message: String| RigError::Io {
        file: file.clone(),
        message,
    };
    let meta = std::fs::metadata(path).map_err(|e| io(e.to_string()))?;
    if !meta.is_file() {
        return Err(io("not a regular file".into()));
    }
    if meta.len() > MAX_RIG_FILE_BYTES {
        return Err(io(format!(
            "{} bytes is larger than the {MAX_RIG_FILE_BYTES}-byte limit",
            meta.len()
        )));
    }
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(MAX_RIG_FILE_BYTES + 1).read_to_end(&mut bytes))
        .map_err(|e| io(e.to_string()))?;
    if bytes.len() as u64 > MAX_RIG_FILE_BYTES {
        return Err(io(format!(
            "larger than the {MAX_RIG_FILE_BYTES}-byte limit"
        )));
    }
    let text = String::from_utf8(bytes).map_err(|e| io(format!("not UTF-8: {e}")))?;
    load_rig_str(&text, &file)
}

/// Loads a rig from its text; `file_label` names it in errors and parameter sources.
// The loader's stages in order (depth guard, XML, mechanism, circuit,
// topology), each one call; the function is the pipeline.
pub fn load_rig_str(text: &str, file_label: &str) -> Result<RigDescription, RigError> {
    let file = file_label;
    check_depth(text, file)?;
    let opts = ParsingOptions {
        allow_dtd: false,
        ..ParsingOptions::default()
    };
    let doc = Document::parse_with_options(text, opts).map_err(|e| {
        let pos = e.pos();
        RigError::Xml {
            file: file.to_string(),
            line: pos.row,
            column: pos.col,
            message: e.to_string(),
        }
    })?;
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(bad(
            file,
            root,
            "robot",
            "",
            "root",
            format!(
                "the root element is <{}>, expected <robot>",
                root.tag_name().name()
            ),
        ));
    }
    let robot_name = match root.attribute("name") {
        Some(n) if !n.trim().is_empty() => n.to_string(),
        _ => {
            return Err(bad(
                file,
                root,
                "robot",
                "",
                "name",
                "missing or empty `name` attribute".into(),
            ))
        }
    };

    // Links and joints (direct children of <robot>, as urdf-rs reads them).
    let mut links = Vec::new();
    let mut link_nodes = Vec::new();
    let mut joints = Vec::new();
    let mut joint_nodes = Vec::new();
    let mut circuit_nodes = Vec::new();
    for c in elements(root) {
        match c.tag_name().name() {
            "link" => {
                links.push(parse_link(file, c)?);
                link_nodes.push(c);
            }
            "joint" => {
                joints.push(parse_joint(file, c)?);
                joint_nodes.push(c);
            }
            "material" => parse_material(file, c, "robot", &robot_name)?,
            "pneumatic_circuit" => circuit_nodes.push(c),
            _ => {} // URDF extensions (gazebo, transmission, …) are not ours to judge.
        }
    }
    if let Some(n) = doc
        .descendants()
        .find(|n| n.has_tag_name("pneumatic_circuit") && n.parent_element() != Some(root))
    {
        return Err(bad(
            file,
            n,
            "pneumatic_circuit",
            "",
            "parent",
            "<pneumatic_circuit> must be a direct child of <robot>".into(),
        ));
    }
    if circuit_nodes.len() > 1 {
        return Err(bad(
            file,
            circuit_nodes[1],
            "robot",
            &robot_name,
            "pneumatic_circuit",
            "more than one <pneumatic_circuit>".into(),
        ));
    }
    check_topology(file, &links, &link_nodes, &joints, &joint_nodes)?;

    let (circuit, channels) = match circuit_nodes.first() {
        Some(&node) => parse_circuit(file, node, &links, &joints)?,
        None => (empty_circuit(), Vec::new()),
    };

    let urdf = read_with_urdf_rs(file, text, &robot_name, &links, &joints)?;

    Ok(RigDescription {
        file: file.to_string(),
        robot_name,
        urdf,
        links,
        joints,
        circuit,
        channels,
    })
}

mod channel;
mod circuit;
mod mechanism;
mod xml;

use circuit::{empty_circuit, parse_circuit};
use mechanism::{check_topology, parse_joint, parse_link, parse_material, read_with_urdf_rs};
pub use xml::MAX_NUMBER_MAGNITUDE;
use xml::{bad, check_depth, elements, parse_vec};

#[cfg(test)]
mod tests {
    use super::circuit::split_param_name;
    use super::xml::parse_number;
    use super::*;

    #[test]
    fn depth_scan_counts_only_open_elements() {
        let ok = format!("{}{}", "<a>".repeat(MAX_DEPTH), "</a>".repeat(MAX_DEPTH));
        assert!(check_depth(&ok, "f").is_ok());
        let flat = "<a/>".repeat(10 * MAX_DEPTH);
        assert!(check_depth(&flat, "f").is_ok());
        let siblings = "<a></a>".repeat(10 * MAX_DEPTH);
        assert!(check_depth(&siblings, "f").is_ok());
        let deep = format!("\n  {}", "<b x='>'>".repeat(MAX_DEPTH + 1));
        match check_depth(&deep, "f") {
            Err(RigError::TooDeep {
                line,
                column,
                element,
                ..
            }) => {
                assert_eq!((line, element.as_str()), (2, "b"));
                assert_eq!(column as usize, 3 + MAX_DEPTH * "<b x='>'>".len());
            }
            other => panic!("{other:?}"),
        }
        // Unterminated constructs end the scan without panicking.
        for t in [
            "<",
            "<!--",
            "<![CDATA[",
            "<?",
            "<!DOCTYPE [",
            "</",
            "<a \"",
            "<a/",
        ] {
            assert!(check_depth(t, "f").is_ok(), "{t}");
        }
    }

    #[test]
    fn vectors_need_exactly_n_finite_numbers() {
        assert_eq!(parse_vec::<3>(" 1  2\t3 "), Ok([1.0, 2.0, 3.0]));
        assert!(parse_vec::<3>("1 2").is_err());
        assert!(parse_vec::<3>("1 2 3 4").is_err());
        assert!(parse_vec::<3>("1 2 x").is_err());
        assert!(parse_vec::<3>("1 2 inf").is_err());
        assert!(parse_vec::<3>("").is_err());
        assert!(parse_number("NaN").is_err());
        assert_eq!(parse_number(" -1e-3 "), Ok(-1e-3));
    }

    #[test]
    fn dotted_parameter_names_split_into_element_name_attribute() {
        let s = |d: &str| {
            let (a, b, c) = split_param_name(d);
            (a, b, c)
        };
        assert_eq!(
            s("valve.v1.sonic_conductance"),
            ("valve".into(), "v1".into(), "sonic_conductance".into())
        );
        assert_eq!(
            s("gas.temperature"),
            ("gas".into(), String::new(), "temperature".into())
        );
        assert_eq!(
            s("circuit.initial_pressure"),
            ("initial_pressure".into(), String::new(), "value".into())
        );
        assert_eq!(
            s("node.a.b.extra_volume"),
            ("node".into(), "a.b".into(), "extra_volume".into())
        );
    }

    #[test]
    fn joint_kinds_round_trip() {
        for k in JointKind::ALL {
            assert_eq!(JointKind::from_urdf(k.as_str()), Some(k));
        }
        assert_eq!(JointKind::from_urdf("spherical"), None);
    }
}
