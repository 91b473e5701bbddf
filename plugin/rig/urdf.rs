//! URDF + `<pneumatic_circuit>` rig description loader: parse and validate, no Rapier.
//!
//! [`load_rig_str`] turns a rig file into a [`RigDescription`]: the URDF's links and joints as
//! plain data, the [`CircuitSpec`] of the `<pneumatic_circuit>` extension element and the
//! teleoperation [`ChannelSpec`]s. The XML is parsed here with `roxmltree` (urdf-rs silently
//! drops unknown elements and bad vector tokens), every value is checked, and finally
//! `urdf_rs::read_from_string` is run on the same text, so that a description that loads here
//! also loads in `rapier3d_urdf::UrdfRobot::from_str`. No input makes the loader panic.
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
//! - every number finite and within the `f32` range ([`MAX_NUMBER_MAGNITUDE`]);
//! - `<origin xyz rpy>`, `<axis xyz>`: exactly three finite numbers; the axis is not zero;
//!   `quat_xyzw` is refused (use `rpy`);
//! - prismatic and revolute joints have `<limit lower upper velocity>` with `lower < upper`
//!   (rapier3d-urdf would silently lock a prismatic joint without limits);
//! - `<inertial>`: `<mass value>` finite and > 0, `<inertia>` six finite numbers with a
//!   non-negative diagonal;
//! - geometry: one shape, positive finite sizes.
//!
//! # The `<pneumatic_circuit>` element
//! At most one, as a child of `<robot>`. Children: `gas`, `reservoir`, `node`, `cylinder`,
//! `valve`, `line`, `sensor`, `controller`, `channel`, `initial_pressure`; unknown children and
//! unknown attributes are errors (typo protection). Attributes not given take the `fpmc2013`
//! value ([`crate::pneumatics::params::fpmc2013`]) with its [`Source`]; attributes given get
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
use crate::pneumatics::params::{fpmc2013, Sourced};
use crate::pneumatics::{
    CircuitError, CircuitSpec, CylinderSpec, Gas, LineLump, LineSpec, NodeSpec, ReservoirSpec,
    SensorKind, SensorSpec, Source, SpoolParams, StiffnessControllerSpec, ValveParams, ValveSpec,
};

/// Deepest element nesting accepted (the `<robot>` element is level 1).
pub const MAX_DEPTH: usize = 64;

/// The embedded default rig: the paper's one-channel rig with 5 m lines
/// (`urdf/teleop_5m.urdf`).
pub const DEFAULT_RIG_URDF: &str = include_str!("../../urdf/teleop_5m.urdf");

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
    /// The full original text (for `rapier3d_urdf::UrdfRobot::from_str`).
    pub urdf_text: String,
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

    check_with_urdf_rs(file, text, &robot_name, &links, &joints)?;

    Ok(RigDescription {
        file: file.to_string(),
        robot_name,
        urdf_text: text.to_string(),
        links,
        joints,
        circuit,
        channels,
    })
}

fn empty_circuit() -> CircuitSpec {
    CircuitSpec {
        gas: Gas::default(),
        reservoirs: Vec::new(),
        nodes: Vec::new(),
        cylinders: Vec::new(),
        valves: Vec::new(),
        lines: Vec::new(),
        sensors: Vec::new(),
        controllers: Vec::new(),
        initial_pressure: None,
    }
}

// ---------------------------------------------------------------------------------------------
// Low-level helpers
// ---------------------------------------------------------------------------------------------

/// Rejects nesting deeper than [`MAX_DEPTH`] with a linear scan of the raw text (comments,
/// CDATA, processing instructions, declarations and quoted attribute values are skipped).
fn check_depth(text: &str, file: &str) -> Result<(), RigError> {
    let b = text.as_bytes();
    let n = b.len();
    let find = |from: usize, pat: &[u8]| -> usize {
        if from >= n {
            return n;
        }
        b[from..]
            .windows(pat.len())
            .position(|w| w == pat)
            .map_or(n, |p| from + p + pat.len())
    };
    let mut i = 0;
    let mut depth = 0usize;
    while i < n {
        if b[i] != b'<' {
            i += 1;
            continue;
        }
        let rest = &b[i..];
        if rest.starts_with(b"<!--") {
            i = find(i + 4, b"-->");
        } else if rest.starts_with(b"<![CDATA[") {
            i = find(i + 9, b"]]>");
        } else if rest.starts_with(b"<?") {
            i = find(i + 2, b"?>");
        } else if rest.starts_with(b"<!") {
            let mut j = i + 2;
            let mut brackets = 0usize;
            while j < n {
                match b[j] {
                    b'[' => brackets += 1,
                    b']' => brackets = brackets.saturating_sub(1),
                    b'>' if brackets == 0 => break,
                    _ => {}
                }
                j += 1;
            }
            i = j + 1;
        } else if rest.starts_with(b"</") {
            depth = depth.saturating_sub(1);
            i = find(i + 2, b">");
        } else {
            let mut j = i + 1;
            let mut quote: Option<u8> = None;
            while j < n {
                let c = b[j];
                match quote {
                    Some(q) if c == q => quote = None,
                    Some(_) => {}
                    None => match c {
                        b'"' | b'\'' => quote = Some(c),
                        b'>' => break,
                        _ => {}
                    },
                }
                j += 1;
            }
            let self_closing = j < n && j > i + 1 && b[j - 1] == b'/';
            if !self_closing {
                depth += 1;
                if depth > MAX_DEPTH {
                    let before = &text[..i];
                    let line = before.bytes().filter(|&c| c == b'\n').count() + 1;
                    let col_start = before.rfind('\n').map_or(0, |p| p + 1);
                    let column = text[col_start..i].chars().count() + 1;
                    let tag_end = b[i + 1..]
                        .iter()
                        .position(|c| c.is_ascii_whitespace() || matches!(c, b'/' | b'>'))
                        .map_or(n, |p| i + 1 + p)
                        .min(i + 1 + 64);
                    let element = String::from_utf8_lossy(&b[i + 1..tag_end]).into_owned();
                    return Err(RigError::TooDeep {
                        file: file.to_string(),
                        line: u32::try_from(line).unwrap_or(u32::MAX),
                        column: u32::try_from(column).unwrap_or(u32::MAX),
                        element,
                        limit: MAX_DEPTH,
                    });
                }
            }
            i = j + 1;
        }
    }
    Ok(())
}

fn elements<'a, 'i>(n: Node<'a, 'i>) -> impl Iterator<Item = Node<'a, 'i>> {
    n.children().filter(|c| c.is_element())
}

fn line_of(n: Node) -> u32 {
    n.document().text_pos_at(n.range().start).row
}

/// An [`RigError::Invalid`] located at `node`.
fn bad(
    file: &str,
    node: Node,
    element: &str,
    name: &str,
    attribute: &str,
    message: String,
) -> RigError {
    RigError::Invalid {
        file: file.to_string(),
        element: element.to_string(),
        name: name.to_string(),
        attribute: attribute.to_string(),
        message: format!("{message} (line {})", line_of(node)),
    }
}

/// Largest magnitude of a number in a rig file: `f32::MAX` ≈ 3.4e38, because Rapier computes
/// in `f32` and a larger value (e.g. a mass of 1e40 kg) would silently become infinite there.
pub const MAX_NUMBER_MAGNITUDE: f64 = f32::MAX as f64;

fn parse_number(s: &str) -> Result<f64, String> {
    let t = s.trim();
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() && v.abs() > MAX_NUMBER_MAGNITUDE => Err(format!(
            "`{s}` is beyond the f32 range (±{MAX_NUMBER_MAGNITUDE:e}) that Rapier computes in"
        )),
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(format!("`{s}` is not a finite number")),
        Err(_) => Err(format!("`{s}` is not a number")),
    }
}

fn parse_vec<const N: usize>(s: &str) -> Result<[f64; N], String> {
    let tokens: Vec<&str> = s.split_whitespace().collect();
    if tokens.len() != N {
        return Err(format!(
            "expected {N} numbers, found {} in `{s}`",
            tokens.len()
        ));
    }
    let mut out = [0.0; N];
    for (o, t) in out.iter_mut().zip(&tokens) {
        *o = parse_number(t).map_err(|m| format!("{m} (in `{s}`)"))?;
    }
    Ok(out)
}

/// Context for errors about a sub-element of a named URDF element.
#[derive(Clone, Copy)]
struct At<'f> {
    file: &'f str,
    element: &'static str,
    name: &'f str,
}

impl At<'_> {
    fn err(&self, node: Node, attribute: &str, message: String) -> RigError {
        bad(self.file, node, self.element, self.name, attribute, message)
    }

    /// The only `<tag>` child of `parent`, if any.
    fn single<'a, 'i>(
        &self,
        parent: Node<'a, 'i>,
        tag: &str,
    ) -> Result<Option<Node<'a, 'i>>, RigError> {
        let mut it = elements(parent).filter(|c| c.has_tag_name(tag));
        let first = it.next();
        if let Some(second) = it.next() {
            return Err(self.err(second, tag, format!("more than one <{tag}>")));
        }
        Ok(first)
    }

    /// The only `<tag>` child of `parent`, required.
    fn required<'a, 'i>(&self, parent: Node<'a, 'i>, tag: &str) -> Result<Node<'a, 'i>, RigError> {
        self.single(parent, tag)?.ok_or_else(|| {
            self.err(
                parent,
                tag,
                format!("<{}> has no <{tag}>", parent.tag_name().name()),
            )
        })
    }

    fn num(&self, node: Node, attr: &str) -> Result<Option<f64>, RigError> {
        match node.attribute(attr) {
            None => Ok(None),
            Some(s) => parse_number(s).map(Some).map_err(|m| {
                self.err(
                    node,
                    attr,
                    format!("<{} {attr}>: {m}", node.tag_name().name()),
                )
            }),
        }
    }

    fn req_num(&self, node: Node, attr: &str) -> Result<f64, RigError> {
        self.num(node, attr)?.ok_or_else(|| {
            self.err(
                node,
                attr,
                format!("<{}> has no `{attr}` attribute", node.tag_name().name()),
            )
        })
    }

    fn vec3(&self, node: Node, attr: &str) -> Result<Option<[f64; 3]>, RigError> {
        match node.attribute(attr) {
            None => Ok(None),
            Some(s) => parse_vec::<3>(s).map(Some).map_err(|m| {
                self.err(
                    node,
                    attr,
                    format!("<{} {attr}>: {m}", node.tag_name().name()),
                )
            }),
        }
    }

    /// `<origin xyz rpy>` child of `parent` (zeros when absent).
    fn origin(&self, parent: Node) -> Result<([f64; 3], [f64; 3]), RigError> {
        let Some(o) = self.single(parent, "origin")? else {
            return Ok(([0.0; 3], [0.0; 3]));
        };
        if o.attribute("quat_xyzw").is_some() {
            return Err(self.err(
                o,
                "quat_xyzw",
                "<origin quat_xyzw> is not supported by this loader; use `rpy`".into(),
            ));
        }
        Ok((
            self.vec3(o, "xyz")?.unwrap_or([0.0; 3]),
            self.vec3(o, "rpy")?.unwrap_or([0.0; 3]),
        ))
    }
}

// ---------------------------------------------------------------------------------------------
// URDF part
// ---------------------------------------------------------------------------------------------

fn required_name(file: &str, node: Node, element: &'static str) -> Result<String, RigError> {
    match node.attribute("name") {
        Some(n) if !n.trim().is_empty() => Ok(n.to_string()),
        _ => Err(bad(
            file,
            node,
            element,
            "",
            "name",
            format!("<{element}> without a `name` attribute"),
        )),
    }
}

fn parse_link(file: &str, node: Node) -> Result<LinkInfo, RigError> {
    let name = required_name(file, node, "link")?;
    let at = At {
        file,
        element: "link",
        name: &name,
    };
    let mut mass = None;
    if let Some(inertial) = at.single(node, "inertial")? {
        at.origin(inertial)?;
        let m = at.required(inertial, "mass")?;
        let value = at.req_num(m, "value")?;
        if value <= 0.0 {
            return Err(at.err(
                m,
                "value",
                format!("<inertial><mass value=\"{value}\"> must be > 0"),
            ));
        }
        mass = Some(value);
        let i = at.required(inertial, "inertia")?;
        for attr in ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"] {
            let v = at.req_num(i, attr)?;
            if matches!(attr, "ixx" | "iyy" | "izz") && v < 0.0 {
                return Err(at.err(i, attr, format!("<inertia {attr}=\"{v}\"> must be >= 0")));
            }
        }
    }
    for v in elements(node).filter(|c| c.has_tag_name("visual")) {
        at.origin(v)?;
        parse_geometry(&at, v)?;
        if let Some(m) = at.single(v, "material")? {
            parse_material(file, m, "link", &name)?;
        }
    }
    let mut has_collision = false;
    for c in elements(node).filter(|c| c.has_tag_name("collision")) {
        at.origin(c)?;
        has_collision |= parse_geometry(&at, c)?;
    }
    Ok(LinkInfo {
        name,
        mass,
        has_collision,
    })
}

/// Checks the `<geometry>` of a visual or collision; returns whether it is a primitive shape.
fn parse_geometry(at: &At, parent: Node) -> Result<bool, RigError> {
    let g = at.required(parent, "geometry")?;
    let shapes: Vec<Node> = elements(g).collect();
    let [shape] = shapes.as_slice() else {
        return Err(at.err(
            g,
            "geometry",
            format!(
                "<geometry> must hold exactly one shape, found {}",
                shapes.len()
            ),
        ));
    };
    let positive = |attr: &str| -> Result<(), RigError> {
        let v = at.req_num(*shape, attr)?;
        if v <= 0.0 {
            return Err(at.err(
                *shape,
                attr,
                format!("<{} {attr}=\"{v}\"> must be > 0", shape.tag_name().name()),
            ));
        }
        Ok(())
    };
    match shape.tag_name().name() {
        "box" => {
            let size = at
                .vec3(*shape, "size")?
                .ok_or_else(|| at.err(*shape, "size", "<box> has no `size` attribute".into()))?;
            if size.iter().any(|&s| s <= 0.0) {
                return Err(at.err(
                    *shape,
                    "size",
                    format!("<box size> must be positive, got {size:?}"),
                ));
            }
            Ok(true)
        }
        "cylinder" | "capsule" => {
            positive("radius")?;
            positive("length")?;
            Ok(true)
        }
        "sphere" => {
            positive("radius")?;
            Ok(true)
        }
        "mesh" => {
            if shape
                .attribute("filename")
                .is_none_or(|f| f.trim().is_empty())
            {
                return Err(at.err(*shape, "filename", "<mesh> has no `filename`".into()));
            }
            at.vec3(*shape, "scale")?;
            Ok(false)
        }
        other => Err(at.err(
            *shape,
            "geometry",
            format!("unknown shape <{other}>; expected box, cylinder, sphere, capsule or mesh"),
        )),
    }
}

fn parse_material(
    file: &str,
    node: Node,
    element: &'static str,
    name: &str,
) -> Result<(), RigError> {
    let at = At {
        file,
        element,
        name,
    };
    if node.attribute("name").is_none() {
        return Err(at.err(node, "name", "<material> without a `name` attribute".into()));
    }
    if let Some(c) = at.single(node, "color")? {
        let s = c
            .attribute("rgba")
            .ok_or_else(|| at.err(c, "rgba", "<color> has no `rgba` attribute".into()))?;
        parse_vec::<4>(s).map_err(|m| at.err(c, "rgba", format!("<color rgba>: {m}")))?;
    }
    if let Some(t) = at.single(node, "texture")? {
        if t.attribute("filename").is_none() {
            return Err(at.err(t, "filename", "<texture> has no `filename`".into()));
        }
    }
    Ok(())
}

fn link_ref(at: &At, joint: Node, tag: &str) -> Result<String, RigError> {
    let n = at.required(joint, tag)?;
    match n.attribute("link") {
        Some(l) if !l.trim().is_empty() => Ok(l.to_string()),
        _ => Err(at.err(n, tag, format!("<{tag}> has no `link` attribute"))),
    }
}

fn parse_joint(file: &str, node: Node) -> Result<JointInfo, RigError> {
    let name = required_name(file, node, "joint")?;
    let at = At {
        file,
        element: "joint",
        name: &name,
    };
    let kind = match node.attribute("type") {
        None => return Err(at.err(node, "type", "<joint> has no `type` attribute".into())),
        Some(t) => JointKind::from_urdf(t).ok_or_else(|| {
            at.err(
                node,
                "type",
                format!(
                    "unknown joint type `{t}`; expected one of fixed, prismatic, revolute, \
                     continuous, floating, planar"
                ),
            )
        })?,
    };
    let (origin_xyz, origin_rpy) = at.origin(node)?;
    let parent = link_ref(&at, node, "parent")?;
    let child = link_ref(&at, node, "child")?;
    let axis = match at.single(node, "axis")? {
        None => [1.0, 0.0, 0.0],
        Some(a) => {
            let v = at
                .vec3(a, "xyz")?
                .ok_or_else(|| at.err(a, "xyz", "<axis> has no `xyz` attribute".into()))?;
            let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if !(norm.is_finite() && norm > 1e-9) {
                return Err(at.err(a, "xyz", format!("<axis xyz> has zero length: {v:?}")));
            }
            v.map(|x| x / norm)
        }
    };
    let limit_node = at.single(node, "limit")?;
    let mut limit = None;
    if let Some(l) = limit_node {
        let lower = at.num(l, "lower")?;
        let upper = at.num(l, "upper")?;
        at.num(l, "effort")?;
        at.req_num(l, "velocity")?;
        if kind.needs_limits() {
            let lower = lower.ok_or_else(|| {
                at.err(
                    l,
                    "lower",
                    format!("a {} joint needs <limit lower>", kind.as_str()),
                )
            })?;
            let upper = upper.ok_or_else(|| {
                at.err(
                    l,
                    "upper",
                    format!("a {} joint needs <limit upper>", kind.as_str()),
                )
            })?;
            if lower >= upper {
                return Err(at.err(
                    l,
                    "upper",
                    format!("<limit upper=\"{upper}\"> must be above lower=\"{lower}\""),
                ));
            }
            limit = Some((lower, upper));
        }
    } else if kind.needs_limits() {
        return Err(at.err(
            node,
            "limit",
            format!(
                "a {} joint needs <limit lower upper velocity> (without it rapier3d-urdf \
                 locks the joint)",
                kind.as_str()
            ),
        ));
    }
    if let Some(d) = at.single(node, "dynamics")? {
        at.num(d, "damping")?;
        at.num(d, "friction")?;
    }
    if let Some(c) = at.single(node, "calibration")? {
        at.num(c, "rising")?;
        at.num(c, "falling")?;
    }
    if let Some(m) = at.single(node, "mimic")? {
        if m.attribute("joint").is_none() {
            return Err(at.err(m, "joint", "<mimic> has no `joint` attribute".into()));
        }
        at.num(m, "multiplier")?;
        at.num(m, "offset")?;
    }
    if let Some(s) = at.single(node, "safety_controller")? {
        at.num(s, "soft_lower_limit")?;
        at.num(s, "soft_upper_limit")?;
        at.num(s, "k_position")?;
        at.req_num(s, "k_velocity")?;
    }
    Ok(JointInfo {
        name,
        kind,
        parent,
        child,
        origin_xyz,
        origin_rpy,
        axis,
        limit,
    })
}

fn check_topology(
    file: &str,
    links: &[LinkInfo],
    link_nodes: &[Node],
    joints: &[JointInfo],
    joint_nodes: &[Node],
) -> Result<(), RigError> {
    let mut link_index: HashMap<&str, usize> = HashMap::new();
    for (i, l) in links.iter().enumerate() {
        if link_index.insert(&l.name, i).is_some() {
            return Err(bad(
                file,
                link_nodes[i],
                "link",
                &l.name,
                "name",
                format!("duplicate link name `{}`", l.name),
            ));
        }
    }
    let mut joint_names = HashSet::new();
    for (i, j) in joints.iter().enumerate() {
        if !joint_names.insert(j.name.as_str()) {
            return Err(bad(
                file,
                joint_nodes[i],
                "joint",
                &j.name,
                "name",
                format!("duplicate joint name `{}`", j.name),
            ));
        }
    }
    // parent_of[link] = (parent link, joint index)
    let mut parent_of: Vec<Option<(usize, usize)>> = vec![None; links.len()];
    for (i, j) in joints.iter().enumerate() {
        let err = |attr: &str, message: String| {
            bad(file, joint_nodes[i], "joint", &j.name, attr, message)
        };
        let p = *link_index.get(j.parent.as_str()).ok_or_else(|| {
            err(
                "parent",
                format!("<parent link=\"{}\"> names no link", j.parent),
            )
        })?;
        let c = *link_index.get(j.child.as_str()).ok_or_else(|| {
            err(
                "child",
                format!("<child link=\"{}\"> names no link", j.child),
            )
        })?;
        if p == c {
            return Err(err(
                "child",
                format!("link `{}` is both parent and child (a cycle)", j.child),
            ));
        }
        if let Some((_, other)) = parent_of[c] {
            return Err(err(
                "child",
                format!(
                    "link `{}` is already the child of joint `{}`",
                    j.child, joints[other].name
                ),
            ));
        }
        parent_of[c] = Some((p, i));
    }
    // Cycle detection: 0 = unvisited, 1 = on the current path, 2 = done.
    let mut state = vec![0u8; links.len()];
    for start in 0..links.len() {
        let mut path = Vec::new();
        let mut cur = start;
        loop {
            match state[cur] {
                2 => break,
                1 => {
                    // `cur` is on the current path, so it has a parent joint.
                    let Some((_, ji)) = parent_of[cur] else {
                        break;
                    };
                    let j = &joints[ji];
                    let pos = path.iter().position(|&x| x == cur).unwrap_or(0);
                    let cycle: Vec<&str> = path[pos..]
                        .iter()
                        .chain(std::iter::once(&cur))
                        .map(|&x| links[x].name.as_str())
                        .collect();
                    return Err(bad(
                        file,
                        joint_nodes[ji],
                        "joint",
                        &j.name,
                        "parent",
                        format!(
                            "the joints form a cycle: {} (child → parent)",
                            cycle.join(" → ")
                        ),
                    ));
                }
                _ => {}
            }
            state[cur] = 1;
            path.push(cur);
            match parent_of[cur] {
                Some((p, _)) => cur = p,
                None => break,
            }
        }
        for x in path {
            state[x] = 2;
        }
    }
    Ok(())
}

/// Runs urdf-rs on the text so that the later rapier3d-urdf load cannot fail, and checks it
/// sees the same links and joints in the same order.
fn check_with_urdf_rs(
    file: &str,
    text: &str,
    robot_name: &str,
    links: &[LinkInfo],
    joints: &[JointInfo],
) -> Result<(), RigError> {
    let err = |message: String| RigError::Invalid {
        file: file.to_string(),
        element: "robot".into(),
        name: robot_name.to_string(),
        attribute: "urdf".into(),
        message,
    };
    let result = std::panic::catch_unwind(|| urdf_rs::read_from_string(text));
    let robot = match result {
        Ok(Ok(r)) => r,
        Ok(Err(e)) => return Err(err(format!("urdf-rs rejects the document: {e}"))),
        Err(_) => return Err(err("urdf-rs panicked on the document".into())),
    };
    let same_links = robot.links.len() == links.len()
        && robot.links.iter().zip(links).all(|(a, b)| a.name == b.name);
    let same_joints =
        robot.joints.len() == joints.len()
            && robot.joints.iter().zip(joints).all(|(a, b)| {
                a.name == b.name && a.child.link == b.child && a.parent.link == b.parent
            });
    if !(same_links && same_joints) {
        return Err(err(
            "urdf-rs reads different links or joints than this loader".into(),
        ));
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// <pneumatic_circuit>
// ---------------------------------------------------------------------------------------------

/// One element of the circuit, with its attributes checked against a whitelist.
struct El<'a, 'i, 'f> {
    file: &'f str,
    node: Node<'a, 'i>,
    kind: &'static str,
    name: String,
}

impl<'a, 'i, 'f> El<'a, 'i, 'f> {
    /// Checks `node`'s attributes against `allowed` (plus `name` when `named`) and that it has
    /// no child elements or text.
    fn new(
        file: &'f str,
        node: Node<'a, 'i>,
        kind: &'static str,
        named: bool,
        allowed: &[&str],
    ) -> Result<Self, RigError> {
        let name = if named {
            required_name(file, node, kind)?
        } else {
            String::new()
        };
        let el = El {
            file,
            node,
            kind,
            name,
        };
        for a in node.attributes() {
            let an = a.name();
            if !(allowed.contains(&an) || (named && an == "name")) {
                let mut list: Vec<&str> = allowed.to_vec();
                if named {
                    list.insert(0, "name");
                }
                return Err(el.err(
                    an,
                    format!("unknown attribute; <{kind}> takes {}", list.join(", ")),
                ));
            }
        }
        if kind != "pneumatic_circuit" {
            for c in node.children() {
                if c.is_element() {
                    return Err(el.err(
                        c.tag_name().name(),
                        format!("unexpected child element <{}>", c.tag_name().name()),
                    ));
                }
                if c.is_text() && c.text().is_some_and(|t| !t.trim().is_empty()) {
                    return Err(el.err("text", "unexpected text content".into()));
                }
            }
        }
        Ok(el)
    }

    fn err(&self, attribute: &str, message: String) -> RigError {
        bad(
            self.file, self.node, self.kind, &self.name, attribute, message,
        )
    }

    fn source(&self, attribute: &str) -> Source {
        if self.name.is_empty() {
            Source::Rig(format!("{}: <{}> {attribute}", self.file, self.kind))
        } else {
            Source::Rig(format!(
                "{}: <{} name=\"{}\"> {attribute}",
                self.file, self.kind, self.name
            ))
        }
    }

    fn opt(&self, attr: &str) -> Option<&'a str> {
        self.node.attribute(attr)
    }

    fn req(&self, attr: &str) -> Result<String, RigError> {
        match self.node.attribute(attr) {
            Some(v) if !v.trim().is_empty() => Ok(v.to_string()),
            Some(_) => Err(self.err(attr, "empty value".into())),
            None => Err(self.err(attr, "missing required attribute".into())),
        }
    }

    fn num(&self, attr: &str) -> Result<Option<f64>, RigError> {
        match self.node.attribute(attr) {
            None => Ok(None),
            Some(s) => parse_number(s).map(Some).map_err(|m| self.err(attr, m)),
        }
    }

    fn req_num(&self, attr: &str) -> Result<f64, RigError> {
        self.num(attr)?
            .ok_or_else(|| self.err(attr, "missing required attribute".into()))
    }

    /// The attribute's value with a `Rig` source, or the default with its source.
    fn sourced(&self, attr: &str, default: &Sourced) -> Result<Sourced, RigError> {
        Ok(match self.num(attr)? {
            Some(v) => (v, self.source(attr)),
            None => default.clone(),
        })
    }
}

fn parse_circuit(
    file: &str,
    node: Node,
    links: &[LinkInfo],
    joints: &[JointInfo],
) -> Result<(CircuitSpec, Vec<ChannelSpec>), RigError> {
    let top = El::new(file, node, "pneumatic_circuit", false, &["parameters"])?;
    if let Some(p) = top.opt("parameters") {
        if p != "fpmc2013" {
            return Err(top.err(
                "parameters",
                format!("unknown parameter set `{p}`; the only set is `fpmc2013`"),
            ));
        }
    }
    let fp = fpmc2013();
    let mut circuit = empty_circuit();
    let mut channels = Vec::new();
    let mut channel_nodes = Vec::new();
    let mut seen_gas = false;
    let mut seen_initial = false;

    for c in node.children() {
        if c.is_text() && c.text().is_some_and(|t| !t.trim().is_empty()) {
            return Err(top.err("text", "unexpected text content".into()));
        }
        if !c.is_element() {
            continue;
        }
        match c.tag_name().name() {
            "gas" => {
                let e = El::new(
                    file,
                    c,
                    "gas",
                    false,
                    &["r", "temperature", "viscosity", "rho0", "t0"],
                )?;
                if seen_gas {
                    return Err(top.err("gas", "more than one <gas>".into()));
                }
                seen_gas = true;
                let g = &mut circuit.gas;
                let [s0, s1, s2, s3, s4] = &mut g.sources;
                for (attr, v, s) in [
                    ("r", &mut g.r, s0),
                    ("temperature", &mut g.temperature, s1),
                    ("viscosity", &mut g.viscosity, s2),
                    ("rho0", &mut g.rho0, s3),
                    ("t0", &mut g.t0, s4),
                ] {
                    if let Some(x) = e.num(attr)? {
                        *v = x;
                        *s = e.source(attr);
                    }
                }
            }
            "reservoir" => {
                let e = El::new(file, c, "reservoir", true, &["pressure"])?;
                let pressure = e.req_num("pressure")?;
                if pressure <= 0.0 {
                    return Err(e.err("pressure", format!("{pressure} Pa must be > 0 (absolute)")));
                }
                circuit.reservoirs.push(ReservoirSpec {
                    name: e.name.clone(),
                    pressure,
                    pressure_source: e.source("pressure"),
                });
            }
            "node" => {
                let e = El::new(file, c, "node", true, &["extra_volume"])?;
                let (extra_volume, extra_volume_source) = e.sourced(
                    "extra_volume",
                    &(
                        0.0,
                        Source::Derived(
                            "no extra volume given: 0 m³ (valve-to-chamber tubes neglected, \
                             docs/model.md)",
                        ),
                    ),
                )?;
                circuit.nodes.push(NodeSpec {
                    name: e.name.clone(),
                    extra_volume,
                    extra_volume_source,
                });
            }
            "cylinder" => {
                let e = El::new(
                    file,
                    c,
                    "cylinder",
                    true,
                    &[
                        "joint",
                        "chamber1",
                        "chamber2",
                        "area",
                        "dead_volume",
                        "friction",
                        "stroke",
                    ],
                )?;
                let joint_name = e.req("joint")?;
                let joint = joints
                    .iter()
                    .find(|j| j.name == joint_name)
                    .ok_or_else(|| e.err("joint", format!("names no joint: `{joint_name}`")))?;
                let Some((lower, upper)) =
                    joint.limit.filter(|_| joint.kind == JointKind::Prismatic)
                else {
                    return Err(e.err(
                        "joint",
                        format!(
                            "joint `{joint_name}` is {}, a cylinder needs a prismatic joint",
                            joint.kind.as_str()
                        ),
                    ));
                };
                let stroke = upper - lower;
                if let Some(s) = e.num("stroke")? {
                    if (s - stroke).abs() > STROKE_TOLERANCE {
                        return Err(e.err(
                            "stroke",
                            format!(
                                "stroke {s} m disagrees with joint `{joint_name}` limits \
                                 (upper − lower = {stroke} m)"
                            ),
                        ));
                    }
                }
                let area = e.sourced("area", &fp.area)?;
                let dead = e.sourced("dead_volume", &fp.dead_volume)?;
                let friction = e.sourced("friction", &fp.friction)?;
                circuit.cylinders.push(CylinderSpec {
                    name: e.name.clone(),
                    joint: joint_name.clone(),
                    chamber1: e.req("chamber1")?,
                    chamber2: e.req("chamber2")?,
                    area: area.0,
                    dead_volume: dead.0,
                    friction: friction.0,
                    stroke,
                    sources: [
                        area.1,
                        dead.1,
                        friction.1,
                        Source::Rig(format!("{file}: joint `{joint_name}` limits")),
                    ],
                });
            }
            "valve" => {
                let e = El::new(
                    file,
                    c,
                    "valve",
                    true,
                    &[
                        "port",
                        "supply",
                        "exhaust",
                        "sonic_conductance",
                        "critical_ratio",
                        "laminar_ratio",
                        "natural_frequency",
                        "damping_ratio",
                        "gain",
                        "max_voltage",
                    ],
                )?;
                let cc = e.sourced("sonic_conductance", &fp.sonic_conductance)?;
                let b = e.sourced("critical_ratio", &fp.critical_ratio)?;
                let rl = e.sourced("laminar_ratio", &fp.laminar_ratio)?;
                if b.0 > 0.0 && b.0 < 1.0 && rl.0 < 1.0 && rl.0 <= b.0 {
                    return Err(e.err(
                        "laminar_ratio",
                        format!(
                            "laminar_ratio {} must be above critical_ratio {}",
                            rl.0, b.0
                        ),
                    ));
                }
                let om = e.sourced("natural_frequency", &fp.spool_natural_frequency)?;
                let ze = e.sourced("damping_ratio", &fp.spool_damping_ratio)?;
                let ga = e.sourced("gain", &fp.spool_gain)?;
                let mv = e.sourced("max_voltage", &fp.max_voltage)?;
                circuit.valves.push(ValveSpec {
                    name: e.name.clone(),
                    port: e.req("port")?,
                    supply: e.req("supply")?,
                    exhaust: e.req("exhaust")?,
                    flow: ValveParams {
                        sonic_conductance: cc.0,
                        critical_ratio: b.0,
                        laminar_ratio: rl.0,
                        sources: [cc.1, b.1, rl.1],
                    },
                    spool: SpoolParams {
                        natural_frequency: om.0,
                        damping_ratio: ze.0,
                        gain: ga.0,
                        max_voltage: mv.0,
                        sources: [om.1, ze.1, ga.1, mv.1],
                    },
                });
            }
            "line" => {
                let e = El::new(
                    file,
                    c,
                    "line",
                    true,
                    &["from", "to", "length", "diameter", "lump"],
                )?;
                let length = e.sourced("length", &fp.line_length)?;
                let diameter = e.sourced("diameter", &fp.line_diameter)?;
                let lump = match e.opt("lump") {
                    None | Some("to") => LineLump::To,
                    Some("from") => LineLump::From,
                    Some("split") => LineLump::Split,
                    Some(other) => {
                        return Err(
                            e.err("lump", format!("`{other}` is not one of to, from, split"))
                        )
                    }
                };
                circuit.lines.push(LineSpec {
                    name: e.name.clone(),
                    from: e.req("from")?,
                    to: e.req("to")?,
                    length: length.0,
                    diameter: diameter.0,
                    lump,
                    sources: [length.1, diameter.1],
                });
            }
            "sensor" => {
                let e = El::new(file, c, "sensor", true, &["type", "cylinder", "node"])?;
                let ty = e.req("type")?;
                let kind = match ty.as_str() {
                    "position" => {
                        if e.opt("node").is_some() {
                            return Err(e.err(
                                "node",
                                "a position sensor names a `cylinder`, not a `node`".into(),
                            ));
                        }
                        SensorKind::Position {
                            cylinder: e.req("cylinder")?,
                        }
                    }
                    "pressure" => {
                        if e.opt("cylinder").is_some() {
                            return Err(e.err(
                                "cylinder",
                                "a pressure sensor names a `node`, not a `cylinder`".into(),
                            ));
                        }
                        SensorKind::Pressure {
                            node: e.req("node")?,
                        }
                    }
                    other => {
                        return Err(e.err(
                            "type",
                            format!("unknown sensor type `{other}`; expected position or pressure"),
                        ))
                    }
                };
                circuit.sensors.push(SensorSpec {
                    name: e.name.clone(),
                    kind,
                });
            }
            "controller" => {
                let e = El::new(
                    file,
                    c,
                    "controller",
                    true,
                    &[
                        "type",
                        "master_position",
                        "slave_position",
                        "pressure1",
                        "pressure2",
                        "valve1",
                        "valve2",
                        "kp",
                        "ks",
                        "period",
                        "p_eq",
                        "area",
                        "enabled",
                    ],
                )?;
                let ty = e.req("type")?;
                if ty != "cascaded_stiffness" {
                    return Err(e.err(
                        "type",
                        format!(
                            "unknown controller type `{ty}`; the only type is cascaded_stiffness"
                        ),
                    ));
                }
                let kp = e.sourced("kp", &fp.kp)?;
                let ks = e.sourced("ks", &fp.ks)?;
                let period = e.sourced("period", &fp.control_period)?;
                let p_eq = e.num("p_eq")?;
                let p_eq_source = if p_eq.is_some() {
                    e.source("p_eq")
                } else {
                    Source::Derived("paper eq. 17")
                };
                let enabled = match e.opt("enabled") {
                    None | Some("true") => true,
                    Some("false") => false,
                    Some(other) => {
                        return Err(e.err("enabled", format!("`{other}` is not true or false")))
                    }
                };
                circuit.controllers.push(StiffnessControllerSpec {
                    name: e.name.clone(),
                    master_position: e.req("master_position")?,
                    slave_position: e.req("slave_position")?,
                    pressures: [e.req("pressure1")?, e.req("pressure2")?],
                    valves: [e.req("valve1")?, e.req("valve2")?],
                    kp: kp.0,
                    ks: ks.0,
                    period: period.0,
                    p_eq,
                    area: e.num("area")?,
                    enabled,
                    sources: [kp.1, ks.1, period.1, p_eq_source],
                });
            }
            "channel" => {
                let e = El::new(
                    file,
                    c,
                    "channel",
                    true,
                    &["master", "slave", "end_effector", "controller"],
                )?;
                channels.push(ChannelSpec {
                    name: e.name.clone(),
                    master: e.req("master")?,
                    slave: e.req("slave")?,
                    end_effector: e.req("end_effector")?,
                    controller: e.opt("controller").map(str::to_string),
                });
                channel_nodes.push(c);
            }
            "initial_pressure" => {
                let e = El::new(file, c, "initial_pressure", false, &["value"])?;
                if seen_initial {
                    return Err(top.err(
                        "initial_pressure",
                        "more than one <initial_pressure>".into(),
                    ));
                }
                seen_initial = true;
                let v = e.req_num("value")?;
                if v <= 0.0 {
                    return Err(e.err("value", format!("{v} Pa must be > 0 (absolute)")));
                }
                circuit.initial_pressure = Some(v);
            }
            other => {
                return Err(top.err(
                    other,
                    format!(
                        "unknown element <{other}> in <pneumatic_circuit>; expected gas, \
                         reservoir, node, cylinder, valve, line, sensor, controller, channel or \
                         initial_pressure"
                    ),
                ))
            }
        }
    }

    circuit.validate().map_err(|e| {
        let mut err = map_circuit_error(file, &circuit, e);
        // Point at the element's line where it can be found.
        if let RigError::Invalid {
            element,
            name,
            message,
            ..
        } = &mut err
        {
            let tag = element.as_str();
            let found = if tag == "pneumatic_circuit" {
                Some(node)
            } else {
                elements(node).find(|c| {
                    c.has_tag_name(tag) && (name.is_empty() || c.attribute("name") == Some(name))
                })
            };
            if let Some(n) = found {
                message.push_str(&format!(" (line {})", line_of(n)));
            }
        }
        err
    })?;

    if channels.is_empty() {
        channels.push(infer_channel(&top, &circuit, links, joints)?);
    }
    check_channels(file, &channel_nodes, &channels, &circuit, links)?;
    Ok((circuit, channels))
}

fn infer_channel(
    top: &El,
    circuit: &CircuitSpec,
    links: &[LinkInfo],
    joints: &[JointInfo],
) -> Result<ChannelSpec, RigError> {
    let none = || {
        top.err(
            "channel",
            "no <channel> given (one can only be inferred from exactly two cylinders and one \
             controller)"
                .into(),
        )
    };
    let [ctrl] = circuit.controllers.as_slice() else {
        return Err(none());
    };
    if circuit.cylinders.len() != 2 {
        return Err(none());
    }
    let cylinder_of = |sensor: &str| {
        circuit.sensors.iter().find_map(|s| match &s.kind {
            SensorKind::Position { cylinder } if s.name == sensor => Some(cylinder.clone()),
            _ => None,
        })
    };
    let (Some(master), Some(slave)) = (
        cylinder_of(&ctrl.master_position),
        cylinder_of(&ctrl.slave_position),
    ) else {
        return Err(none());
    };
    let end_effector = circuit
        .cylinders
        .iter()
        .find(|c| c.name == slave)
        .and_then(|c| joints.iter().find(|j| j.name == c.joint))
        .map(|j| j.child.clone())
        .ok_or_else(none)?;
    if !links
        .iter()
        .any(|l| l.name == end_effector && l.has_collision)
    {
        return Err(top.err(
            "channel",
            format!(
                "no <channel> given, and the inferred end effector `{end_effector}` (the slave \
                 rod link) has no primitive <collision>"
            ),
        ));
    }
    Ok(ChannelSpec {
        name: ctrl.name.clone(),
        master,
        slave,
        end_effector,
        controller: Some(ctrl.name.clone()),
    })
}

fn check_channels(
    file: &str,
    nodes: &[Node],
    channels: &[ChannelSpec],
    circuit: &CircuitSpec,
    links: &[LinkInfo],
) -> Result<(), RigError> {
    let mut names = HashSet::new();
    let mut used_cylinders: HashMap<&str, &str> = HashMap::new();
    for (i, ch) in channels.iter().enumerate() {
        let err = |attr: &str, message: String| match nodes.get(i) {
            Some(&n) => bad(file, n, "channel", &ch.name, attr, message),
            None => RigError::Invalid {
                file: file.to_string(),
                element: "channel".into(),
                name: ch.name.clone(),
                attribute: attr.to_string(),
                message,
            },
        };
        if !names.insert(ch.name.as_str()) {
            return Err(err("name", format!("duplicate channel name `{}`", ch.name)));
        }
        for (attr, cyl) in [("master", &ch.master), ("slave", &ch.slave)] {
            if circuit.cylinder_index(cyl).is_none() {
                return Err(err(attr, format!("names no cylinder: `{cyl}`")));
            }
            if let Some(other) = used_cylinders.insert(cyl, &ch.name) {
                return Err(err(
                    attr,
                    format!("cylinder `{cyl}` is already used by channel `{other}`"),
                ));
            }
        }
        match links.iter().find(|l| l.name == ch.end_effector) {
            None => {
                return Err(err(
                    "end_effector",
                    format!("names no link: `{}`", ch.end_effector),
                ))
            }
            Some(l) if !l.has_collision => {
                return Err(err(
                    "end_effector",
                    format!(
                        "link `{}` has no <collision> with a primitive shape, so it cannot \
                         sense contact",
                        l.name
                    ),
                ))
            }
            Some(_) => {}
        }
        if let Some(cn) = &ch.controller {
            let Some(ctrl) = circuit.controllers.iter().find(|c| &c.name == cn) else {
                return Err(err("controller", format!("names no controller: `{cn}`")));
            };
            let cylinder_of = |sensor: &str| {
                circuit.sensors.iter().find_map(|s| match &s.kind {
                    SensorKind::Position { cylinder } if s.name == sensor => {
                        Some(cylinder.as_str())
                    }
                    _ => None,
                })
            };
            if cylinder_of(&ctrl.master_position) != Some(ch.master.as_str())
                || cylinder_of(&ctrl.slave_position) != Some(ch.slave.as_str())
            {
                return Err(err(
                    "controller",
                    format!(
                        "controller `{cn}` senses other cylinders than master `{}` / slave `{}`",
                        ch.master, ch.slave
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Maps a [`CircuitError`] to the element kind, name and attribute it concerns.
fn map_circuit_error(file: &str, circuit: &CircuitSpec, e: CircuitError) -> RigError {
    let message = e.to_string();
    let (element, name, attribute): (String, String, String) = match e {
        CircuitError::Duplicate { kind, name } => match kind {
            "cylinder joint" => {
                let cyl = circuit
                    .cylinders
                    .iter()
                    .rev()
                    .find(|c| c.joint == name)
                    .map_or(name.clone(), |c| c.name.clone());
                ("cylinder".into(), cyl, "joint".into())
            }
            "node/reservoir" => ("node".into(), name, "name".into()),
            k => (k.into(), name, "name".into()),
        },
        CircuitError::UnknownReference {
            kind,
            element,
            field,
            ..
        } => (kind.into(), element, field.into()),
        CircuitError::OutOfBounds(v) => split_param_name(&v.name),
        CircuitError::Inconsistent {
            kind,
            element,
            message,
        } => {
            let field = message
                .strip_prefix('`')
                .and_then(|m| m.split_once('`'))
                .map(|(f, _)| f.to_string());
            let attribute = field.unwrap_or_else(|| {
                match kind {
                    "valve" => "supply",
                    "cylinder" => "chamber2",
                    "line" => "to",
                    _ => "name",
                }
                .to_string()
            });
            (kind.into(), element, attribute)
        }
    };
    RigError::Invalid {
        file: file.to_string(),
        element,
        name,
        attribute,
        message,
    }
}

/// `valve.v1.sonic_conductance` → (`valve`, `v1`, `sonic_conductance`).
fn split_param_name(dotted: &str) -> (String, String, String) {
    if dotted == "circuit.initial_pressure" {
        return ("initial_pressure".into(), String::new(), "value".into());
    }
    match (dotted.split_once('.'), dotted.rsplit_once('.')) {
        (Some((kind, rest)), Some((_, attr))) => {
            let name = rest.strip_suffix(attr).unwrap_or("").trim_end_matches('.');
            (kind.into(), name.into(), attr.into())
        }
        _ => ("pneumatic_circuit".into(), String::new(), dotted.into()),
    }
}

#[cfg(test)]
mod tests {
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
