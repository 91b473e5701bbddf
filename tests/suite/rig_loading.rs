//! Rig description loading: the shipped rigs, and one test per class of bad input, each asserting
//! the error variant and the element and attribute it names.

use pneumatic_teleop::pneumatics::{LineLump, SensorKind, Source};
use pneumatic_teleop::rig::{
    load_rig_file, load_rig_str, JointKind, RigDescription, RigError, DEFAULT_RIG_URDF, MAX_DEPTH,
};
use std::path::{Path, PathBuf};

const LABEL: &str = "bad_rig.urdf";

fn shipped(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("urdf")
        .join(name)
}

/// The default rig with the first occurrence of `from` replaced by `to`.
fn edit(from: &str, to: &str) -> String {
    assert!(
        DEFAULT_RIG_URDF.contains(from),
        "test bug: `{from}` not in the default rig"
    );
    DEFAULT_RIG_URDF.replacen(from, to, 1)
}

fn load_err(text: &str) -> RigError {
    match load_rig_str(text, LABEL) {
        Ok(_) => panic!("expected an error"),
        Err(e) => {
            assert!(
                e.to_string().contains(LABEL),
                "error does not name the file: {e}"
            );
            e
        }
    }
}

/// Asserts an `Invalid` error naming `element` and `attribute` (and `name`, when given).
#[track_caller]
fn assert_invalid(e: &RigError, element: &str, name: Option<&str>, attribute: &str) {
    assert!(matches!(e, RigError::Invalid { .. }), "not Invalid: {e:?}");
    assert_eq!(e.element(), Some(element), "element of: {e}");
    assert_eq!(e.attribute(), Some(attribute), "attribute of: {e}");
    if let Some(n) = name {
        assert_eq!(e.name(), Some(n), "name of: {e}");
    }
    let shown = e.to_string();
    assert!(
        shown.contains(element) && shown.contains(attribute),
        "{shown}"
    );
}

#[track_caller]
fn bad(text: &str, element: &str, name: Option<&str>, attribute: &str) -> RigError {
    let e = load_err(text);
    assert_invalid(&e, element, name, attribute);
    e
}

/// A small inline URDF with no circuit: `a` → `b` → `c` through joints `j1`, `j2`.
fn chain(extra_joints: &str) -> String {
    format!(
        r#"<robot name="chain">
  <link name="a"/><link name="b"/><link name="c"/>
  <joint name="j1" type="fixed"><parent link="a"/><child link="b"/></joint>
  <joint name="j2" type="fixed"><parent link="b"/><child link="c"/></joint>
  {extra_joints}
</robot>"#
    )
}

#[expect(
    clippy::too_many_lines,
    reason = "checks every element of a shipped rig one after another"
)]
fn check_shipped(rig: &RigDescription, robot: &str, length: f64) {
    assert_eq!(rig.robot_name, robot);
    let c = &rig.circuit;
    assert_eq!(c.nodes.len(), 4);
    assert_eq!(c.valves.len(), 2);
    assert_eq!(c.lines.len(), 2);
    assert_eq!(c.reservoirs.len(), 2);
    assert_eq!(c.cylinders.len(), 2);
    assert_eq!(c.sensors.len(), 4);
    assert_eq!(c.controllers.len(), 1);
    // Cross-coupled lines (docs/model.md): l1 m1→s2, l2 m2→s1, volume lumped at the slave end.
    let l1 = &c.lines[0];
    let l2 = &c.lines[1];
    assert_eq!(
        (l1.name.as_str(), l1.from.as_str(), l1.to.as_str()),
        ("l1", "m1", "s2")
    );
    assert_eq!(
        (l2.name.as_str(), l2.from.as_str(), l2.to.as_str()),
        ("l2", "m2", "s1")
    );
    for l in [l1, l2] {
        assert_eq!(l.lump, LineLump::To);
        assert_eq!(l.length.value, length);
        assert!(
            matches!(&l.length.source, Source::Rig(s) if s.contains("line") && s.contains("length"))
        );
        assert!(matches!(l.diameter.source, Source::Paper(_)));
        assert_eq!(l.diameter.value, 0.004);
    }
    for (cyl, joint) in [("master", "master_slide"), ("slave", "slave_slide")] {
        let i = c.cylinder_index(cyl).expect(cyl);
        let cy = &c.cylinders[i];
        assert_eq!(cy.joint, joint);
        assert!((cy.stroke.value - 0.275).abs() < 1e-12);
        assert!(matches!(cy.area.source, Source::Paper(_)), "area source");
        assert!(
            matches!(&cy.stroke.source, Source::Rig(s) if s.contains(joint) && s.contains("limits"))
        );
        assert_eq!(cy.area.value, 420e-6);
    }
    assert_eq!(
        c.cylinders[0].chamber1.as_str(),
        "m1",
        "master chamber 1 on node m1"
    );
    let v1 = &c.valves[0];
    assert_eq!(
        (v1.port.as_str(), v1.supply.as_str(), v1.exhaust.as_str()),
        ("m1", "supply", "exhaust")
    );
    assert_eq!(v1.flow.sonic_conductance.value, 4.5e-9);
    assert!(matches!(v1.flow.sonic_conductance.source, Source::Paper(_)));
    assert!(matches!(
        v1.flow.critical_ratio.source,
        Source::Assumption(_)
    ));
    assert!(
        matches!(c.gas.temperature.source, Source::Rig(_)),
        "gas temperature is given"
    );
    assert!(matches!(c.gas.r.source, Source::Standard(_)));
    let ctrl = &c.controllers[0];
    assert_eq!(ctrl.p_eq, None);
    assert_eq!(ctrl.ks.value, 2400.0);
    assert!(ctrl.enabled);
    assert!(
        matches!(&c.sensors[0].kind, SensorKind::Position { cylinder } if cylinder == "master")
    );

    assert_eq!(rig.channels.len(), 1);
    let ch = &rig.channels[0];
    assert_eq!(ch.name, "x");
    assert_eq!((ch.master.as_str(), ch.slave.as_str()), ("master", "slave"));
    assert_eq!(ch.end_effector, "slave_rod");
    assert_eq!(ch.controller.as_deref(), Some("stiffness"));

    let names: Vec<&str> = rig.links.iter().map(|l| l.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "world",
            "master_barrel",
            "master_rod",
            "slave_barrel",
            "slave_rod"
        ]
    );
    let names: Vec<&str> = rig.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(
        names,
        ["master_mount", "master_slide", "slave_mount", "slave_slide"]
    );
    assert_eq!(rig.link("world").unwrap().mass, None);
    assert_eq!(rig.link("master_rod").unwrap().mass, Some(0.2));
    assert_eq!(rig.link("slave_rod").unwrap().mass, Some(0.2));
    assert!(rig.link("slave_rod").unwrap().has_collision);
    for j in ["master_slide", "slave_slide"] {
        let j = rig.joint(j).unwrap();
        assert_eq!(j.kind, JointKind::Prismatic);
        assert_eq!(j.limit, Some((0.0, 0.275)));
        assert_eq!(j.axis, [1.0, 0.0, 0.0]);
    }
    let m = rig.joint("master_mount").unwrap();
    assert_eq!(m.kind, JointKind::Fixed);
    assert_eq!(m.origin_xyz, [-0.3375, 0.25, 0.3]);
    assert_eq!(m.limit, None);
    assert_eq!(
        rig.joint("slave_mount").unwrap().origin_xyz,
        [-0.3375, -0.25, 0.3]
    );
    assert!(rig.joint("nope").is_none());
    assert!(rig.circuit.validate().is_ok());
}

#[test]
fn shipped_5m_rig_loads() {
    let path = shipped("teleop_5m.urdf");
    let rig = load_rig_file(&path).unwrap();
    check_shipped(&rig, "teleop_5m", 5.0);
    assert_eq!(rig.file, path.display().to_string());
    assert_eq!(rig.urdf.text(), std::fs::read_to_string(&path).unwrap());
}

#[test]
fn shipped_15m_rig_loads() {
    let rig = load_rig_file(&shipped("teleop_15m.urdf")).unwrap();
    check_shipped(&rig, "teleop_15m", 15.0);
}

#[test]
fn shipped_distributed_rigs_load_and_differ_only_in_the_line_model() {
    use pneumatic_teleop::pneumatics::circuit::LineModel;
    for (f, base, length) in [
        ("teleop_5m_distributed.urdf", "teleop_5m.urdf", 5.0),
        ("teleop_15m_distributed.urdf", "teleop_15m.urdf", 15.0),
    ] {
        let rig = load_rig_file(&shipped(f)).unwrap();
        let lumped = load_rig_file(&shipped(base)).unwrap();
        let mut c = rig.circuit.clone();
        for l in &mut c.lines {
            assert!(
                matches!(&l.model, LineModel::Distributed { max_frequency } if max_frequency.value == 30.0),
                "{f}: {:?}",
                l.model
            );
            assert_eq!(l.length.value, length);
            l.model = LineModel::Lumped;
            l.segments = 1;
        }
        // Parameter sources name the file; compare values.
        let values = |c: &pneumatic_teleop::pneumatics::CircuitSpec| {
            let mut lister = pneumatic_teleop::pneumatics::params::ParamLister::default();
            c.clone().visit_params(&mut lister);
            lister
                .rows
                .into_iter()
                .map(|r| (r.name, r.value))
                .collect::<Vec<_>>()
        };
        assert_eq!(values(&c), values(&lumped.circuit), "{f}");
    }
}

#[test]
fn embedded_default_is_the_5m_file() {
    let from_file = std::fs::read_to_string(shipped("teleop_5m.urdf")).unwrap();
    assert_eq!(DEFAULT_RIG_URDF, from_file);
    let rig = load_rig_str(DEFAULT_RIG_URDF, "embedded").unwrap();
    assert_eq!(rig.file, "embedded");
    let Source::Rig(s) = &rig.circuit.lines[0].length.source else {
        panic!("line length must have a Rig source");
    };
    assert_eq!(s, "embedded: <line name=\"l1\"> length");
}

#[test]
fn shipped_rigs_load_in_rapier3d_urdf() {
    for f in ["teleop_5m.urdf", "teleop_15m.urdf"] {
        let rig = load_rig_file(&shipped(f)).unwrap();
        let (robot, urdf) = rapier3d_urdf::UrdfRobot::from_str(
            rig.urdf.text(),
            rapier3d_urdf::UrdfLoaderOptions {
                // Keep link and joint indices matching the description (the `world` link is
                // an empty link on fixed joints, which the default would squeeze away).
                squeeze_empty_fixed_links: false,
                ..Default::default()
            },
            Path::new("."),
        )
        .unwrap();
        assert_eq!(urdf.links.len(), rig.links.len());
        assert_eq!(robot.joints.len(), rig.joints.len());
    }
}

#[test]
fn given_attributes_get_rig_sources_and_overrides() {
    let text = edit(
        r#"<valve name="v1" port="m1""#,
        r#"<valve name="v1" sonic_conductance="3e-9" natural_frequency="500" port="m1""#,
    );
    let rig = load_rig_str(&text, LABEL).unwrap();
    let v = &rig.circuit.valves[0];
    assert_eq!(v.flow.sonic_conductance.value, 3e-9);
    assert_eq!(v.spool.natural_frequency.value, 500.0);
    assert_eq!(
        v.flow.sonic_conductance.source,
        Source::Rig(format!("{LABEL}: <valve name=\"v1\"> sonic_conductance"))
    );
    assert_eq!(
        v.spool.natural_frequency.source,
        Source::Rig(format!("{LABEL}: <valve name=\"v1\"> natural_frequency"))
    );
    assert!(matches!(
        rig.circuit.valves[1].flow.sonic_conductance.source,
        Source::Paper(_)
    ));
}

#[test]
fn matching_stroke_attribute_is_accepted() {
    let text = edit(r#"chamber2="m2""#, r#"chamber2="m2" stroke="0.275""#);
    load_rig_str(&text, LABEL).unwrap();
}

#[test]
fn channel_is_inferred_when_unambiguous() {
    let text = edit(
        r#"<channel name="x" master="master" slave="slave" end_effector="slave_rod" controller="stiffness"/>"#,
        "",
    );
    let rig = load_rig_str(&text, LABEL).unwrap();
    assert_eq!(rig.channels.len(), 1);
    let ch = &rig.channels[0];
    assert_eq!((ch.master.as_str(), ch.slave.as_str()), ("master", "slave"));
    assert_eq!(ch.end_effector, "slave_rod");
    assert_eq!(ch.controller.as_deref(), Some("stiffness"));
}

#[test]
fn urdf_without_circuit_loads_with_empty_circuit() {
    let rig = load_rig_str(&chain(""), LABEL).unwrap();
    assert!(rig.circuit.nodes.is_empty() && rig.channels.is_empty());
    assert_eq!(rig.links.len(), 3);
}

// ----------------------------------------------------------------------------------------------
// Bad cylinder bindings
// ----------------------------------------------------------------------------------------------

#[test]
fn unknown_joint_in_cylinder() {
    bad(
        &edit(r#"joint="slave_slide""#, r#"joint="slave_slid""#),
        "cylinder",
        Some("slave"),
        "joint",
    );
}

#[test]
fn cylinder_joint_not_prismatic() {
    let e = bad(
        &edit(r#"joint="slave_slide""#, r#"joint="slave_mount""#),
        "cylinder",
        Some("slave"),
        "joint",
    );
    assert!(e.to_string().contains("fixed"), "{e}");
}

#[test]
fn two_cylinders_on_one_joint() {
    bad(
        &edit(r#"joint="slave_slide""#, r#"joint="master_slide""#),
        "cylinder",
        Some("slave"),
        "joint",
    );
}

#[test]
fn stroke_attribute_disagreeing_with_limits() {
    bad(
        &edit(r#"chamber2="m2""#, r#"chamber2="m2" stroke="0.3""#),
        "cylinder",
        Some("master"),
        "stroke",
    );
}

// ----------------------------------------------------------------------------------------------
// Bad joints
// ----------------------------------------------------------------------------------------------

const LIMIT: &str = r#"<limit lower="0" upper="0.275" effort="100" velocity="2"/>"#;

#[test]
fn prismatic_without_limit() {
    bad(&edit(LIMIT, ""), "joint", Some("master_slide"), "limit");
}

#[test]
fn prismatic_limit_without_upper() {
    bad(
        &edit(LIMIT, r#"<limit lower="0" effort="100" velocity="2"/>"#),
        "joint",
        Some("master_slide"),
        "upper",
    );
}

#[test]
fn limit_without_velocity() {
    bad(
        &edit(LIMIT, r#"<limit lower="0" upper="0.275" effort="100"/>"#),
        "joint",
        Some("master_slide"),
        "velocity",
    );
}

#[test]
fn inverted_limits() {
    bad(
        &edit(
            LIMIT,
            r#"<limit lower="0.3" upper="0.1" effort="100" velocity="2"/>"#,
        ),
        "joint",
        Some("master_slide"),
        "upper",
    );
}

#[test]
fn equal_limits() {
    bad(
        &edit(
            LIMIT,
            r#"<limit lower="0.1" upper="0.1" effort="100" velocity="2"/>"#,
        ),
        "joint",
        Some("master_slide"),
        "upper",
    );
}

#[test]
fn revolute_needs_limits_too() {
    bad(
        &chain(
            r#"<link name="d"/><joint name="r" type="revolute"><parent link="c"/><child link="d"/></joint>"#,
        ),
        "joint",
        Some("r"),
        "limit",
    );
}

#[test]
fn zero_axis() {
    let e = bad(
        &edit(r#"<axis xyz="1 0 0"/>"#, r#"<axis xyz="0 0 0"/>"#),
        "joint",
        Some("master_slide"),
        "xyz",
    );
    assert!(e.to_string().contains("axis"), "{e}");
}

#[test]
fn malformed_number_in_xyz() {
    bad(
        &edit(r#"<axis xyz="1 0 0"/>"#, r#"<axis xyz="1 0 x"/>"#),
        "joint",
        Some("master_slide"),
        "xyz",
    );
    bad(
        &edit(r#"xyz="-0.3375 0.25 0.3""#, r#"xyz="-0.3375 0.25 x""#),
        "joint",
        Some("master_mount"),
        "xyz",
    );
    bad(
        &edit(r#"rpy="0 0 0""#, r#"rpy="0 0 zero""#),
        "link",
        Some("master_barrel"),
        "rpy",
    );
}

#[test]
fn too_few_tokens() {
    bad(
        &edit(r#"<axis xyz="1 0 0"/>"#, r#"<axis xyz="1 0"/>"#),
        "joint",
        Some("master_slide"),
        "xyz",
    );
    bad(
        &edit(r#"<axis xyz="1 0 0"/>"#, r#"<axis xyz="1 0 0 0"/>"#),
        "joint",
        Some("master_slide"),
        "xyz",
    );
    bad(
        &edit(
            r#"<box size="0.40 0.05 0.05"/>"#,
            r#"<box size="0.40 0.05"/>"#,
        ),
        "link",
        Some("master_barrel"),
        "size",
    );
}

#[test]
fn unknown_joint_type() {
    bad(
        &chain(
            r#"<link name="d"/><joint name="s" type="spherical"><parent link="c"/><child link="d"/></joint>"#,
        ),
        "joint",
        Some("s"),
        "type",
    );
}

// ----------------------------------------------------------------------------------------------
// Non-finite and non-positive values
// ----------------------------------------------------------------------------------------------

#[test]
fn nan_and_inf_values() {
    bad(
        &edit(r#"<axis xyz="1 0 0"/>"#, r#"<axis xyz="NaN 0 0"/>"#),
        "joint",
        Some("master_slide"),
        "xyz",
    );
    bad(
        &edit(r#"<mass value="0.2"/>"#, r#"<mass value="inf"/>"#),
        "link",
        Some("master_rod"),
        "value",
    );
    bad(
        &edit(
            LIMIT,
            r#"<limit lower="-inf" upper="0.275" effort="100" velocity="2"/>"#,
        ),
        "joint",
        Some("master_slide"),
        "lower",
    );
    bad(
        &edit(r#"chamber2="m2""#, r#"chamber2="m2" area="NaN""#),
        "cylinder",
        Some("master"),
        "area",
    );
    bad(
        &edit(r#"length="5""#, r#"length="inf""#),
        "line",
        Some("l1"),
        "length",
    );
    bad(
        &edit(r#"pressure="701325""#, r#"pressure="NaN""#),
        "reservoir",
        Some("supply"),
        "pressure",
    );
    bad(
        &edit(
            r#"<gas temperature="293.15"/>"#,
            r#"<gas temperature="infinity"/>"#,
        ),
        "gas",
        None,
        "temperature",
    );
}

#[test]
fn non_positive_physical_values() {
    bad(
        &edit(r#"chamber2="m2""#, r#"chamber2="m2" area="-1""#),
        "cylinder",
        Some("master"),
        "area",
    );
    bad(
        &edit(r#"length="5""#, r#"length="0""#),
        "line",
        Some("l1"),
        "length",
    );
    bad(
        &edit(r#"chamber2="s2""#, r#"chamber2="s2" dead_volume="0""#),
        "cylinder",
        Some("slave"),
        "dead_volume",
    );
    bad(
        &edit(
            r#"<valve name="v2""#,
            r#"<valve name="v2" critical_ratio="1.5""#,
        ),
        "valve",
        Some("v2"),
        "critical_ratio",
    );
    bad(
        &edit(
            r#"<valve name="v2""#,
            r#"<valve name="v2" sonic_conductance="0""#,
        ),
        "valve",
        Some("v2"),
        "sonic_conductance",
    );
    bad(
        &edit(r#"<mass value="0.2"/>"#, r#"<mass value="0"/>"#),
        "link",
        Some("master_rod"),
        "value",
    );
    bad(
        &edit(r#"pressure="101325""#, r#"pressure="-5""#),
        "reservoir",
        Some("exhaust"),
        "pressure",
    );
    bad(
        &edit(
            r#"<node name="m1"/>"#,
            r#"<node name="m1" extra_volume="-1e-6"/>"#,
        ),
        "node",
        Some("m1"),
        "extra_volume",
    );
    bad(
        &edit(r#"valve2="v2""#, r#"valve2="v2" period="0""#),
        "controller",
        Some("stiffness"),
        "period",
    );
    bad(
        &edit(
            r#"<gas temperature="293.15"/>"#,
            r#"<gas temperature="293.15"/><initial_pressure value="0"/>"#,
        ),
        "initial_pressure",
        None,
        "value",
    );
}

#[test]
fn supply_not_above_exhaust() {
    bad(
        &edit(r#"pressure="701325""#, r#"pressure="101325""#),
        "valve",
        Some("v1"),
        "supply",
    );
    bad(
        &edit(r#"pressure="701325""#, r#"pressure="90000""#),
        "valve",
        Some("v1"),
        "supply",
    );
}

// ----------------------------------------------------------------------------------------------
// Structure: links, joints, names
// ----------------------------------------------------------------------------------------------

#[test]
fn missing_child_link() {
    bad(
        &edit(
            r#"<child link="slave_rod"/>"#,
            r#"<child link="slave_tip"/>"#,
        ),
        "joint",
        Some("slave_slide"),
        "child",
    );
    bad(
        &edit(r#"<child link="slave_rod"/>"#, ""),
        "joint",
        Some("slave_slide"),
        "child",
    );
    bad(
        &edit(r#"<child link="slave_rod"/>"#, "<child/>"),
        "joint",
        Some("slave_slide"),
        "child",
    );
}

#[test]
fn missing_parent_link() {
    bad(
        &edit(
            r#"<parent link="slave_barrel"/>"#,
            r#"<parent link="slave_barel"/>"#,
        ),
        "joint",
        Some("slave_slide"),
        "parent",
    );
    bad(
        &edit(r#"<parent link="slave_barrel"/>"#, ""),
        "joint",
        Some("slave_slide"),
        "parent",
    );
}

#[test]
fn link_child_of_two_joints() {
    bad(
        &chain(r#"<joint name="j3" type="fixed"><parent link="a"/><child link="c"/></joint>"#),
        "joint",
        Some("j3"),
        "child",
    );
}

#[test]
fn duplicate_link_names() {
    bad(
        &edit(
            r#"<link name="slave_barrel">"#,
            r#"<link name="master_barrel">"#,
        ),
        "link",
        Some("master_barrel"),
        "name",
    );
}

#[test]
fn duplicate_joint_names() {
    bad(
        &edit(r#"name="slave_mount""#, r#"name="master_mount""#),
        "joint",
        Some("master_mount"),
        "name",
    );
}

#[test]
fn missing_names() {
    bad(
        &edit(r#"<robot name="teleop_5m">"#, "<robot>"),
        "robot",
        None,
        "name",
    );
    bad(
        &edit(r#"<link name="world"/>"#, "<link/>"),
        "link",
        None,
        "name",
    );
    bad(
        &edit(
            r#"<joint name="master_mount" type="fixed">"#,
            r#"<joint type="fixed">"#,
        ),
        "joint",
        None,
        "name",
    );
}

#[test]
fn cycle_in_joints() {
    // a → b → c → a: every link has exactly one parent, and none is a root.
    bad(
        &chain(r#"<joint name="j3" type="fixed"><parent link="c"/><child link="a"/></joint>"#),
        "joint",
        None,
        "parent",
    );
    // Self loop.
    bad(
        &chain(
            r#"<link name="d"/><joint name="j3" type="fixed"><parent link="d"/><child link="d"/></joint>"#,
        ),
        "joint",
        Some("j3"),
        "child",
    );
}

#[test]
fn duplicate_node_names() {
    bad(
        &edit(r#"<node name="s2"/>"#, r#"<node name="s1"/>"#),
        "node",
        Some("s1"),
        "name",
    );
    // A node may not share its name with a reservoir either.
    bad(
        &edit(
            r#"<node name="s2"/>"#,
            r#"<node name="s2"/><node name="supply"/>"#,
        ),
        "node",
        Some("supply"),
        "name",
    );
}

#[test]
fn duplicate_valve_names() {
    bad(
        &edit(r#"<valve name="v2""#, r#"<valve name="v1""#),
        "valve",
        Some("v1"),
        "name",
    );
}

// ----------------------------------------------------------------------------------------------
// Typo protection in <pneumatic_circuit>
// ----------------------------------------------------------------------------------------------

#[test]
fn unknown_attribute_in_circuit_element() {
    bad(
        &edit(
            r#"<valve name="v1""#,
            r#"<valve name="v1" sonic_conductanse="1e-9""#,
        ),
        "valve",
        Some("v1"),
        "sonic_conductanse",
    );
    bad(
        &edit(r#"<node name="m1"/>"#, r#"<node name="m1" volume="1e-6"/>"#),
        "node",
        Some("m1"),
        "volume",
    );
    bad(
        &edit(
            r#"parameters="fpmc2013""#,
            r#"parameters="fpmc2013" version="2""#,
        ),
        "pneumatic_circuit",
        None,
        "version",
    );
}

#[test]
fn unknown_child_element_in_circuit() {
    bad(
        &edit(
            r#"<node name="m1"/>"#,
            r#"<node name="m1"/><pipe name="p1"/>"#,
        ),
        "pneumatic_circuit",
        None,
        "pipe",
    );
    bad(
        &edit(
            r#"<node name="m1"/>"#,
            r#"<node name="m1"><volume/></node>"#,
        ),
        "node",
        Some("m1"),
        "volume",
    );
}

#[test]
fn unknown_parameter_set() {
    bad(
        &edit(r#"parameters="fpmc2013""#, r#"parameters="fpmc2014""#),
        "pneumatic_circuit",
        None,
        "parameters",
    );
}

#[test]
fn missing_required_attribute() {
    bad(
        &edit(
            r#"<reservoir name="exhaust" pressure="101325"/>"#,
            r#"<reservoir name="exhaust"/>"#,
        ),
        "reservoir",
        Some("exhaust"),
        "pressure",
    );
    bad(&edit(r#" port="m2""#, ""), "valve", Some("v2"), "port");
    bad(
        &edit(r#"<line name="l2" from="m2""#, r#"<line name="l2""#),
        "line",
        Some("l2"),
        "from",
    );
}

#[test]
fn malformed_number_in_circuit_attribute() {
    bad(
        &edit(r#"length="5""#, r#"length="5 m""#),
        "line",
        Some("l1"),
        "length",
    );
    bad(
        &edit(r#"valve2="v2""#, r#"valve2="v2" ks="2.4e3N""#),
        "controller",
        Some("stiffness"),
        "ks",
    );
}

#[test]
fn bad_enumerations() {
    bad(
        &edit(r#"length="5""#, r#"length="5" lump="middle""#),
        "line",
        Some("l1"),
        "lump",
    );
    bad(
        &edit(
            r#"type="position" cylinder="master""#,
            r#"type="velocity" cylinder="master""#,
        ),
        "sensor",
        Some("xm"),
        "type",
    );
    bad(
        &edit(r#"valve2="v2""#, r#"valve2="v2" enabled="yes""#),
        "controller",
        Some("stiffness"),
        "enabled",
    );
    bad(
        &edit(r#"type="cascaded_stiffness""#, r#"type="pid""#),
        "controller",
        Some("stiffness"),
        "type",
    );
}

// ----------------------------------------------------------------------------------------------
// Unknown references
// ----------------------------------------------------------------------------------------------

#[test]
fn unknown_reference_in_line() {
    bad(&edit(r#"to="s2""#, r#"to="s3""#), "line", Some("l1"), "to");
    bad(
        &edit(r#"from="m2""#, r#"from="m3""#),
        "line",
        Some("l2"),
        "from",
    );
}

#[test]
fn unknown_reference_in_valve() {
    bad(
        &edit(r#"supply="supply""#, r#"supply="suply""#),
        "valve",
        Some("v1"),
        "supply",
    );
    bad(
        &edit(r#"port="m2""#, r#"port="m9""#),
        "valve",
        Some("v2"),
        "port",
    );
    // A valve's supply must be a reservoir, not a node.
    bad(
        &edit(r#"supply="supply""#, r#"supply="s1""#),
        "valve",
        Some("v1"),
        "supply",
    );
}

#[test]
fn unknown_reference_in_cylinder_chamber() {
    bad(
        &edit(r#"chamber1="s1""#, r#"chamber1="x1""#),
        "cylinder",
        Some("slave"),
        "chamber1",
    );
}

#[test]
fn unknown_reference_in_sensor() {
    bad(
        &edit(r#"cylinder="master""#, r#"cylinder="maser""#),
        "sensor",
        Some("xm"),
        "cylinder",
    );
    bad(
        &edit(r#"node="m1""#, r#"node="q1""#),
        "sensor",
        Some("pm1"),
        "node",
    );
}

#[test]
fn unknown_reference_in_controller() {
    bad(
        &edit(r#"valve2="v2""#, r#"valve2="v3""#),
        "controller",
        Some("stiffness"),
        "valve2",
    );
    bad(
        &edit(r#"slave_position="xs""#, r#"slave_position="ys""#),
        "controller",
        Some("stiffness"),
        "slave_position",
    );
    // A pressure sensor where a position sensor is needed.
    bad(
        &edit(r#"master_position="xm""#, r#"master_position="pm1""#),
        "controller",
        Some("stiffness"),
        "master_position",
    );
}

#[test]
fn unknown_reference_in_channel() {
    bad(
        &edit(
            r#"master="master" slave="slave""#,
            r#"master="master" slave="slav""#,
        ),
        "channel",
        Some("x"),
        "slave",
    );
    bad(
        &edit(r#"end_effector="slave_rod""#, r#"end_effector="gripper""#),
        "channel",
        Some("x"),
        "end_effector",
    );
    bad(
        &edit(r#"controller="stiffness""#, r#"controller="stifness""#),
        "channel",
        Some("x"),
        "controller",
    );
    // Master and slave swapped: the controller senses the other way round.
    bad(
        &edit(
            r#"master="master" slave="slave""#,
            r#"master="slave" slave="master""#,
        ),
        "channel",
        Some("x"),
        "controller",
    );
}

#[test]
fn end_effector_without_collision() {
    bad(
        &edit(r#"end_effector="slave_rod""#, r#"end_effector="world""#),
        "channel",
        Some("x"),
        "end_effector",
    );
}

#[test]
fn circuit_without_channel_or_inferable_one() {
    let text = edit(
        r#"<channel name="x" master="master" slave="slave" end_effector="slave_rod" controller="stiffness"/>"#,
        "",
    );
    let controller = r#"<controller name="stiffness" type="cascaded_stiffness" master_position="xm" slave_position="xs"
                pressure1="pm1" pressure2="pm2" valve1="v1" valve2="v2"/>"#;
    assert!(text.contains(controller));
    let text = text.replacen(controller, "", 1);
    bad(&text, "pneumatic_circuit", None, "channel");
}

#[test]
fn two_circuits() {
    bad(
        &edit("</robot>", "<pneumatic_circuit/></robot>"),
        "robot",
        Some("teleop_5m"),
        "pneumatic_circuit",
    );
}

// ----------------------------------------------------------------------------------------------
// Unreadable input
// ----------------------------------------------------------------------------------------------

#[test]
fn malformed_xml() {
    let e = load_err(r#"<robot name="x"><link name="a"></robot>"#);
    assert!(matches!(e, RigError::Xml { line: 1, .. }), "{e:?}");
    assert_eq!(e.element(), None);
    let e = load_err(&DEFAULT_RIG_URDF[..DEFAULT_RIG_URDF.len() / 2]);
    assert!(matches!(e, RigError::Xml { .. }), "{e:?}");
    let e = load_err(r#"<robot name="x" name="y"/>"#);
    assert!(matches!(e, RigError::Xml { .. }), "{e:?}");
}

#[test]
fn wrong_root_element() {
    bad(r#"<sdf name="x"/>"#, "robot", None, "root");
}

#[test]
fn empty_string() {
    let e = load_err("");
    assert!(matches!(e, RigError::Xml { .. }), "{e:?}");
    let e = load_err("   \n ");
    assert!(matches!(e, RigError::Xml { .. }), "{e:?}");
}

#[test]
fn deeply_nested_xml() {
    let n = 10_000;
    let text = format!("{}{}", "<a>".repeat(n), "</a>".repeat(n));
    let e = load_err(&text);
    match &e {
        RigError::TooDeep { element, limit, .. } => {
            assert_eq!(element, "a");
            assert_eq!(*limit, MAX_DEPTH);
        }
        other => panic!("expected TooDeep, got {other:?}"),
    }
    assert_eq!(e.element(), Some("a"));
    // Unclosed, inside a valid robot.
    let text = edit(
        "</robot>",
        &format!("<gazebo>{}</gazebo></robot>", "<x>".repeat(n)),
    );
    assert!(matches!(load_err(&text), RigError::TooDeep { .. }));
    // Exactly at the limit is fine for the depth check (the <a> root is then refused as a
    // wrong root element, not for depth).
    let text = format!("{}{}", "<a>".repeat(MAX_DEPTH), "</a>".repeat(MAX_DEPTH));
    assert!(matches!(load_err(&text), RigError::Invalid { .. }));
}

#[test]
fn depth_scan_ignores_comments_cdata_and_quoted_brackets() {
    let deep_comment = format!("<!-- {} -->", "<a>".repeat(1000));
    let text = edit(
        "<link name=\"world\"/>",
        &format!(
            "{deep_comment}<link name=\"world\"/><gazebo><![CDATA[{}]]><plugin attr=\"x>y\" other='>'/></gazebo>",
            "<c>".repeat(1000)
        ),
    );
    load_rig_str(&text, LABEL).unwrap();
}

#[test]
fn file_not_found() {
    let path = Path::new("/nonexistent/dir/rig.urdf");
    let e = load_rig_file(path).unwrap_err();
    assert!(matches!(e, RigError::Io { .. }), "{e:?}");
    assert!(e.to_string().contains("/nonexistent/dir/rig.urdf"), "{e}");
    assert_eq!(e.file(), "/nonexistent/dir/rig.urdf");
}

#[test]
fn truncated_and_mutated_inputs_never_panic() {
    let text = DEFAULT_RIG_URDF;
    let mut boundaries: Vec<usize> = (0..text.len()).step_by(13).collect();
    boundaries.push(text.len() - 1);
    for i in boundaries {
        if text.is_char_boundary(i) {
            let _ = load_rig_str(&text[..i], LABEL);
        }
    }
    // Replace each quoted attribute value in turn by a hostile one.
    let mut count = 0;
    for (i, _) in text.match_indices("=\"") {
        let start = i + 2;
        let Some(len) = text[start..].find('"') else {
            continue;
        };
        for hostile in ["", "-1", "NaN", "1e999", "0 0 0", "a b c", "supply"] {
            let mutated = format!("{}{}{}", &text[..start], hostile, &text[start + len..]);
            let _ = load_rig_str(&mutated, LABEL);
            count += 1;
        }
    }
    assert!(count > 100);
}

#[test]
fn the_fpmc2013_channel_built_in_code_is_the_shipped_5_m_rigs_circuit() {
    // Independent description of the same rig: the URDF's `<pneumatic_circuit>` (parsed) against
    // `CircuitSpec::fpmc2013_channel` (built in code from the fpmc2013 set). Every named
    // parameter must have the same value (exactly: both come from the same numbers, and the
    // URDF states them in SI), and the topology must match: the cross-coupled lines, the valve
    // ports and the compiled controller's P_eq.
    use pneumatic_teleop::pneumatics::params::ParamLister;
    use pneumatic_teleop::pneumatics::{CircuitSpec, Network};
    let urdf = pneumatic_teleop::rig::load_rig_file(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/teleop_5m.urdf"),
    )
    .unwrap()
    .circuit;
    let mut code = CircuitSpec::fpmc2013_channel("master_slide", "slave_slide");
    let rows = |c: &mut CircuitSpec| {
        let mut l = ParamLister::default();
        c.visit_params(&mut l);
        l.rows
            .into_iter()
            .map(|r| (r.name, r.value))
            .collect::<Vec<_>>()
    };
    assert_eq!(rows(&mut code), rows(&mut urdf.clone()));
    let ends = |c: &CircuitSpec| {
        c.lines
            .iter()
            .map(|l| (l.from.clone(), l.to.clone(), l.lump))
            .collect::<Vec<_>>()
    };
    assert_eq!(ends(&code), ends(&urdf));
    let ports = |c: &CircuitSpec| c.valves.iter().map(|v| v.port.clone()).collect::<Vec<_>>();
    assert_eq!(ports(&code), ports(&urdf));
    let p_eq = |c: &CircuitSpec| Network::new(c).unwrap().controllers()[0].p_eq;
    assert_eq!(p_eq(&code), p_eq(&urdf));
}

#[test]
fn valve_offset_underlap_and_seal_leakage_are_read_with_their_source_and_bounds() {
    let text = edit(
        "<valve name=\"v1\" port=\"m1\" supply=\"supply\" exhaust=\"exhaust\"/>",
        "<valve name=\"v1\" port=\"m1\" supply=\"supply\" exhaust=\"exhaust\" \
         null_offset=\"0.02\" underlap=\"0.01\"/>",
    )
    .replacen(
        "<cylinder name=\"slave\" joint=\"slave_slide\" chamber1=\"s1\" chamber2=\"s2\"/>",
        "<cylinder name=\"slave\" joint=\"slave_slide\" chamber1=\"s1\" chamber2=\"s2\" \
         piston_leakage=\"1.5e-16\" ambient_leakage=\"2e-17\"/>",
        1,
    );
    let rig = load_rig_str(&text, "leaky").unwrap();
    let v = &rig.circuit.valves[0].imperfections;
    assert_eq!((v.null_offset.value, v.underlap.value), (0.02, 0.01));
    assert_eq!(
        v.null_offset.source,
        Source::Rig("leaky: <valve name=\"v1\"> null_offset".into())
    );
    let s = &rig.circuit.cylinders[1].leakage;
    assert_eq!((s.piston.value, s.ambient.value), (1.5e-16, 2e-17));
    // v2 keeps the ideal valve, the master tight seals.
    assert!(rig.circuit.valves[1].imperfections.is_ideal());
    assert_eq!(rig.circuit.cylinders[0].leakage.piston.value, 0.0);
    // Out of bounds: typed, naming the element and attribute.
    for (attr, bad) in [
        ("underlap", "1.5"),
        ("null_offset", "-1"),
        ("underlap", "-0.1"),
    ] {
        let e = load_rig_str(
            &edit(
                "<valve name=\"v1\" port=\"m1\" supply=\"supply\" exhaust=\"exhaust\"/>",
                &format!(
                    "<valve name=\"v1\" port=\"m1\" supply=\"supply\" exhaust=\"exhaust\" \
                     {attr}=\"{bad}\"/>"
                ),
            ),
            "bad",
        )
        .unwrap_err();
        assert_eq!(
            (e.element(), e.name(), e.attribute()),
            (Some("valve"), Some("v1"), Some(attr)),
            "{e}"
        );
    }
}

#[test]
fn seal_friction_attributes_are_read_and_a_breakaway_below_coulomb_is_refused() {
    let slave = "<cylinder name=\"slave\" joint=\"slave_slide\" chamber1=\"s1\" chamber2=\"s2\"/>";
    let rig = load_rig_str(
        &edit(
            slave,
            "<cylinder name=\"slave\" joint=\"slave_slide\" chamber1=\"s1\" chamber2=\"s2\" \
             coulomb_friction=\"1.7\" breakaway_friction=\"2.2\" stribeck_velocity=\"0.005\"/>",
        ),
        "friction",
    )
    .unwrap();
    let f = &rig.circuit.cylinders[1].seal_friction;
    assert_eq!(
        (
            f.coulomb.value,
            f.breakaway.value,
            f.stribeck_velocity.value
        ),
        (1.7, 2.2, 0.005)
    );
    // Only F_c given: no Stribeck peak (break-away = Coulomb, with the same source).
    let rig = load_rig_str(
        &edit(
            slave,
            "<cylinder name=\"slave\" joint=\"slave_slide\" chamber1=\"s1\" chamber2=\"s2\" \
             coulomb_friction=\"1.7\"/>",
        ),
        "friction",
    )
    .unwrap();
    let f = &rig.circuit.cylinders[1].seal_friction;
    assert_eq!(f.breakaway, f.coulomb);
    let e = load_rig_str(
        &edit(
            slave,
            "<cylinder name=\"slave\" joint=\"slave_slide\" chamber1=\"s1\" chamber2=\"s2\" \
             coulomb_friction=\"2\" breakaway_friction=\"1\"/>",
        ),
        "friction",
    )
    .unwrap_err();
    assert_eq!(
        (e.element(), e.name(), e.attribute()),
        (Some("cylinder"), Some("slave"), Some("breakaway_friction")),
        "{e}"
    );
}

#[test]
fn line_segments_are_read_and_bad_counts_refused() {
    let l1 = "<line name=\"l1\" from=\"m1\" to=\"s2\" length=\"5\"/>";
    let rig = load_rig_str(
        &edit(
            l1,
            "<line name=\"l1\" from=\"m1\" to=\"s2\" length=\"5\" segments=\"16\"/>",
        ),
        "seg",
    )
    .unwrap();
    assert_eq!(rig.circuit.lines[0].segments, 16);
    assert_eq!(
        rig.circuit.lines[1].segments, 1,
        "default: the paper's single element"
    );
    for bad in ["0", "2.5", "1000", "-3"] {
        let e = load_rig_str(
            &edit(
                l1,
                &format!(
                    "<line name=\"l1\" from=\"m1\" to=\"s2\" length=\"5\" segments=\"{bad}\"/>"
                ),
            ),
            "seg",
        )
        .unwrap_err();
        assert_eq!(
            (e.element(), e.name(), e.attribute()),
            (Some("line"), Some("l1"), Some("segments")),
            "{bad}: {e}"
        );
    }
}

#[test]
fn distributed_lines_are_read_and_contradictions_refused() {
    use pneumatic_teleop::pneumatics::circuit::LineModel;
    let l1 = "<line name=\"l1\" from=\"m1\" to=\"s2\" length=\"5\"/>";
    let with = |attrs: &str| {
        load_rig_str(
            &edit(
                l1,
                &format!("<line name=\"l1\" from=\"m1\" to=\"s2\" length=\"5\" {attrs}/>"),
            ),
            "dist",
        )
    };
    let rig = with("model=\"distributed\" max_frequency=\"12\"").unwrap();
    let l = &rig.circuit.lines[0];
    assert!(
        matches!(&l.model, LineModel::Distributed { max_frequency } if max_frequency.value == 12.0)
    );
    assert_eq!(l.segments, 0, "segment count from the band");
    assert_eq!(rig.circuit.lines[1].model, LineModel::Lumped);
    // Default band 30 Hz; an explicit segment count is kept.
    let rig = with("model=\"distributed\" segments=\"20\"").unwrap();
    assert_eq!(rig.circuit.lines[0].segments, 20);
    assert!(matches!(&rig.circuit.lines[0].model,
        LineModel::Distributed { max_frequency } if max_frequency.value == 30.0));
    for (attrs, field) in [
        ("model=\"bessel\"", "model"),
        ("max_frequency=\"10\"", "max_frequency"),
        (
            "model=\"distributed\" max_frequency=\"-1\"",
            "max_frequency",
        ),
        (
            "model=\"distributed\" max_frequency=\"5000\"",
            "max_frequency",
        ),
        ("model=\"distributed\" segments=\"2000\"", "segments"),
    ] {
        let e = with(attrs).unwrap_err();
        assert_eq!(
            (e.element(), e.name(), e.attribute()),
            (Some("line"), Some("l1"), Some(field)),
            "{attrs}: {e}"
        );
    }
}

#[test]
fn thermal_chambers_are_read_and_contradictions_refused() {
    use pneumatic_teleop::pneumatics::thermal::ChamberThermal;
    let c = "<cylinder name=\"master\" joint=\"master_slide\" chamber1=\"m1\" chamber2=\"m2\"/>";
    let with = |attrs: &str| {
        load_rig_str(
            &edit(
                c,
                &format!(
                    "<cylinder name=\"master\" joint=\"master_slide\" chamber1=\"m1\" \
                     chamber2=\"m2\" {attrs}/>"
                ),
            ),
            "thermal",
        )
    };
    let rig = with("thermal=\"energy\" heat_transfer=\"25\"").unwrap();
    assert_eq!(rig.circuit.cylinders[0].thermal.heat_transfer(), Some(25.0));
    assert_eq!(rig.circuit.cylinders[1].thermal, ChamberThermal::Isothermal);
    assert_eq!(
        with("thermal=\"isothermal\"").unwrap().circuit.cylinders[0].thermal,
        ChamberThermal::Isothermal
    );
    for (attrs, field) in [
        ("thermal=\"polytropic\"", "thermal"),
        ("heat_transfer=\"25\"", "heat_transfer"),
        ("thermal=\"energy\"", "heat_transfer"),
        ("thermal=\"energy\" heat_transfer=\"hot\"", "heat_transfer"),
        ("thermal=\"energy\" heat_transfer=\"NaN\"", "heat_transfer"),
    ] {
        let e = with(attrs).unwrap_err();
        assert_eq!(
            (e.element(), e.name(), e.attribute()),
            (Some("cylinder"), Some("master"), Some(field)),
            "{attrs}: {e}"
        );
    }
    // Out of [0, 1e5] W/(m²·K): refused by the shared parameter bounds, naming the parameter.
    for h in ["-1", "1e7"] {
        let e = with(&format!("thermal=\"energy\" heat_transfer=\"{h}\"")).unwrap_err();
        assert!(
            e.to_string().contains("cylinder.master.heat_transfer"),
            "{h}: {e}"
        );
    }
}

/// Regression (issue 24): `build_rig_at` with multibody joints put the whole rig back at the
/// world origin (Rapier's multibody starts from an identity root pose unless it reads the root
/// body's). Built at a translated and rotated origin, every link of the multibody rig sits where
/// the impulse-joint rig's does, which is `origin · (its pose at the identity origin)`; bound
/// 1e-5 m (f32 positions about a metre from the origin).
#[test]
fn a_multibody_rig_built_at_an_origin_is_placed_there() {
    use pneumatic_teleop::rig::build::{build_rig_at, JointMode};
    use pneumatic_teleop::rig::urdf::{load_rig_str, DEFAULT_RIG_URDF};
    use rapier3d::prelude::*;
    let desc = load_rig_str(DEFAULT_RIG_URDF, "builtin").unwrap();
    let origin = Pose::from_parts(
        Vector::new(0.5, 1.0, -2.0),
        Rotation::from_rotation_x(-std::f32::consts::FRAC_PI_2),
    );
    let place = |mode, origin| {
        let mut w = PhysicsWorld::new();
        let inst = build_rig_at(
            &desc,
            &desc.circuit,
            mode,
            &std::collections::HashMap::new(),
            origin,
            &mut w.bodies,
            &mut w.colliders,
            &mut w.impulse_joints,
            &mut w.multibody_joints,
        )
        .unwrap();
        inst.links
            .iter()
            .map(|(n, h)| (n.clone(), *w.bodies[*h].position()))
            .collect::<std::collections::HashMap<_, _>>()
    };
    let at_identity = place(JointMode::Impulse, Pose::IDENTITY);
    for mode in [JointMode::Impulse, JointMode::Multibody] {
        let placed = place(mode, origin);
        for (name, p0) in &at_identity {
            let want = origin * *p0;
            let got = placed[name];
            let d = (got.translation - want.translation).length();
            assert!(
                d < 1e-5,
                "{mode:?} {name}: {:?} vs {:?}",
                got.translation,
                want.translation
            );
        }
    }
}

#[test]
fn the_kept_urdf_rs_robot_is_the_one_rapier3d_urdf_would_read() {
    // The loader reads the text with urdf-rs once and the build hands that robot to
    // `UrdfRobot::from_robot`; `from_str` would first rewrite empty `<geometry>` blocks. The
    // two robots must agree in every field (compared through their `Debug` form, as
    // `urdf_rs::Robot` has no `PartialEq`), for every shipped rig.
    for f in [
        "teleop_5m.urdf",
        "teleop_15m.urdf",
        "teleop_5m_distributed.urdf",
        "teleop_15m_distributed.urdf",
        "gantry_xy_5m.urdf",
        "gantry_xyz_5m.urdf",
    ] {
        let rig = load_rig_file(&shipped(f)).unwrap();
        let (_, read_again) = rapier3d_urdf::UrdfRobot::from_str(
            rig.urdf.text(),
            rapier3d_urdf::UrdfLoaderOptions::default(),
            Path::new("."),
        )
        .unwrap();
        assert_eq!(
            format!("{:?}", rig.urdf.robot()),
            format!("{read_again:?}"),
            "{f}"
        );
        // Descriptions compare by text: the same text loads equal, another does not.
        assert_eq!(load_rig_str(rig.urdf.text(), &rig.file).unwrap(), rig);
    }
    let a = load_rig_str(DEFAULT_RIG_URDF, LABEL).unwrap();
    let b = load_rig_str(&format!("{DEFAULT_RIG_URDF}\n"), LABEL).unwrap();
    assert_ne!(a.urdf, b.urdf);
}
