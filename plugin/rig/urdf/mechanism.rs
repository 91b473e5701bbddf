//! The mechanism: links, geometry, materials, joints, the kinematic topology and the one urdf-rs
//! read (cross-checked against ours).

use super::xml::{required_name, At};
use super::{
    bad, elements, parse_vec, HashMap, HashSet, JointInfo, JointKind, LinkInfo, Node, RigError,
    UrdfDocument,
};
use crate::rig::gate;

pub(super) fn parse_link(file: &str, node: Node) -> Result<LinkInfo, RigError> {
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
        mass = Some(at.gated(m, "value", value, gate::mass)?);
        let i = at.required(inertial, "inertia")?;
        for attr in ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"] {
            let v = at.req_num(i, attr)?;
            let diagonal = matches!(attr, "ixx" | "iyy" | "izz");
            at.gated(
                i,
                attr,
                v,
                if diagonal {
                    gate::inertia
                } else {
                    gate::scalar
                },
            )?;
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
pub(super) fn parse_geometry(at: &At, parent: Node) -> Result<bool, RigError> {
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
        at.gated(*shape, attr, v, gate::size).map(|_| ())
    };
    match shape.tag_name().name() {
        "box" => {
            let size = at
                .vec3(*shape, "size")?
                .ok_or_else(|| at.err(*shape, "size", "<box> has no `size` attribute".into()))?;
            for s in size {
                at.gated(*shape, "size", s, gate::size)?;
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
            for k in at.vec3(*shape, "scale")?.unwrap_or([1.0; 3]) {
                at.gated(*shape, "scale", k, gate::positive)?;
            }
            Ok(false)
        }
        other => Err(at.err(
            *shape,
            "geometry",
            format!("unknown shape <{other}>; expected box, cylinder, sphere, capsule or mesh"),
        )),
    }
}

pub(super) fn parse_material(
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

pub(super) fn link_ref(at: &At, joint: Node, tag: &str) -> Result<String, RigError> {
    let n = at.required(joint, tag)?;
    match n.attribute("link") {
        Some(l) if !l.trim().is_empty() => Ok(l.to_string()),
        _ => Err(at.err(n, tag, format!("<{tag}> has no `link` attribute"))),
    }
}

#[expect(
    clippy::too_many_lines,
    reason = "one URDF <joint> element: its attributes and children in the order the format lists them, each validated where it is read"
)]
pub(super) fn parse_joint(file: &str, node: Node) -> Result<JointInfo, RigError> {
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
        for (attr, v) in [("lower", lower), ("upper", upper)] {
            v.map_or(Ok(0.0), |v| at.gated(l, attr, v, gate::position))?;
        }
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

#[expect(
    clippy::too_many_lines,
    reason = "the tree checks one after another (roots, cycles, parents, prismatic limits), each with its own typed error"
)]
pub(super) fn check_topology(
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

/// Reads the text with urdf-rs, once: the document whose robot the rig is built from (`rig::build`,
/// `rapier3d_urdf::UrdfRobot::from_robot`), checked to hold the same links and joints in the
/// same order as this loader read.
///
/// rapier3d-urdf's own `from_str` first rewrites empty `<geometry></geometry>` blocks into a
/// zero box; the loader has already refused those ([`parse_geometry`] wants exactly one shape),
/// so reading the text as is gives the robot `from_str` would have built from.
///
/// urdf-rs runs under `catch_unwind`: its XML layer (RustyXML, which it re-serialises the
/// document through, and serde-xml-rs) holds `expect`s on internal invariants — a namespace
/// prefix bound on every element it writes back, the parser's "Internal error" states — that
/// no one has shown unreachable for hostile text, and a loader must return an error, not panic.
pub(super) fn read_with_urdf_rs(
    file: &str,
    text: &str,
    robot_name: &str,
    links: &[LinkInfo],
    joints: &[JointInfo],
) -> Result<UrdfDocument, RigError> {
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
    Ok(UrdfDocument {
        text: text.to_string(),
        robot,
    })
}

// ---------------------------------------------------------------------------------------------
// <pneumatic_circuit>
// ---------------------------------------------------------------------------------------------
