//! Multi-axis rigs (issue 15, first part): every channel of a rig driven, per-channel traces
//! and summaries, on the shipped x-y gantry (`urdf/gantry_xy_5m.urdf`).

use pneumatic_teleop::rig::load_rig_file;
use pneumatic_teleop::scenario::{self, Scenario};
use std::path::{Path, PathBuf};

fn shipped(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

fn load(rel: &str) -> Scenario {
    Scenario::from_file(&shipped(rel)).unwrap()
}

#[test]
fn the_gantry_is_two_paper_channels() {
    let rig = load_rig_file(&shipped("urdf/gantry_xy_5m.urdf")).unwrap();
    let names: Vec<&str> = rig.channels.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["x", "y"]);
    let c = &rig.circuit;
    assert_eq!(
        (
            c.cylinders.len(),
            c.valves.len(),
            c.lines.len(),
            c.controllers.len()
        ),
        (4, 4, 4, 2)
    );
    // Each axis is the paper's channel, the felt stiffness K_s the paper's on both; the x axis
    // moves 0.9 kg and has the lower K_p its stability needs (see the URDF's comment).
    assert_eq!(c.controllers[0].ks.value, c.controllers[1].ks.value);
    assert_eq!(c.controllers[1].kp.value, 2.9e-5);
    assert_eq!(c.controllers[0].kp.value, 5e-6);
}

#[test]
fn a_diagonal_hand_motion_moves_the_tool_along_the_diagonal() {
    // Both axes driven (x by [operator], y by [drives.y]) from mid-stroke to 0.2 m; the tool
    // is free. With no load on a slave, its steady error is zero for the proportional
    // stiffness law (F = K_s·(x_m − x_s) = 0 at rest), and the master sits at the hand (the
    // hand spring carries no force at rest). So at the end, 2.8 s after the ramp, each slave
    // is at 0.2 m within the settling left over: the single-axis rig's free-slave rest error
    // in the suite is 0.04 mm; bound 0.1 mm (0.16 % of the 62.5 mm motion).
    let r = scenario::run(
        &load("assets/scenarios/multi_axis/gantry_diagonal_5m.toml"),
        |_| {},
    )
    .unwrap();
    assert!(r.summary.bounded);
    assert_eq!(r.channels.len(), 1);
    assert_eq!(r.channels[0].name, "y");
    assert!(r.channels[0].summary.bounded);
    for (name, trace) in [("x", &r.trace), ("y", &r.channels[0].trace)] {
        let last = trace.last().unwrap();
        assert!(
            (last.x_hand_m - 0.2).abs() < 1e-12,
            "{name}: hand at {}",
            last.x_hand_m
        );
        for (what, x) in [("master", last.x_master_m), ("slave", last.x_slave_m)] {
            assert!(
                (x - 0.2).abs() < 1e-4,
                "{name}: {what} at {x} m, not at the hand's 0.2 m"
            );
        }
        // The slave moved through the whole motion (not stuck at mid-stroke).
        let first = trace.first().unwrap();
        assert!(
            (first.x_slave_m - 0.1375).abs() < 1e-6,
            "{name}: starts at mid-stroke"
        );
    }
}

#[test]
fn driving_x_alone_leaves_the_held_y_axis_where_it_is() {
    // The hand moves x by 62.5 mm and holds y. The axes are perpendicular translations, so no
    // force of the x motion (nor gravity, along −z) has a component along y: in the rigid model
    // the y slave does not move at all. The scenario uses multibody joints, which are exact;
    // what is left is f32 round-off of Rapier's positions (one ulp at 0.14 m is 1.5e-8 m).
    // Bound: 1 µm, 1/60 000 of the x motion.
    let r = scenario::run(
        &load("assets/scenarios/multi_axis/gantry_x_only_5m.toml"),
        |_| {},
    )
    .unwrap();
    let y = &r.channels[0].trace;
    let x_end = r.trace.last().unwrap().x_slave_m;
    assert!((x_end - 0.2).abs() < 1e-4, "x slave at {x_end}");
    let y0 = y[0].x_slave_m;
    let drift = y
        .iter()
        .map(|r| (r.x_slave_m - y0).abs())
        .fold(0.0, f64::max);
    assert!(
        drift < 1e-6,
        "y slave moved {drift:e} m while x moved 62.5 mm"
    );
}

#[test]
fn a_rig_of_one_channel_reports_no_other_channel() {
    let r = scenario::run(&load("assets/scenarios/wall_5m.toml"), |_| {}).unwrap();
    assert!(r.channels.is_empty());
}

#[test]
fn drives_name_other_channels_of_the_rig() {
    let base = std::fs::read_to_string(shipped(
        "assets/scenarios/multi_axis/gantry_diagonal_5m.toml",
    ))
    .unwrap();
    let dir = shipped("assets/scenarios/multi_axis");
    for (from, to, key) in [
        ("[drives.y]", "[drives.x]", "drives.x"),
        ("[drives.y]", "[drives.z]", "drives.z"),
    ] {
        let text = base.replace(from, to);
        let e = Scenario::from_str(&text, "drives.toml", &dir).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("drives.toml") && msg.contains(key), "{msg}");
    }
}
