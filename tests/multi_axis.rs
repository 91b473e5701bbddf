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

/// Margins and closed-loop stability of `scenario`'s channel (sampled, the controller's gains).
fn margins(sc: &Scenario) -> (f64, f64, bool) {
    use pneumatic_teleop::analysis::{self, Timing};
    let l = analysis::stiffness_loop(sc).unwrap();
    let c = l.plant.network.controllers()[l.controller].clone();
    let a = l.analyse(
        c.kp,
        c.ks,
        Timing::Sampled,
        &l.default_grid(Timing::Sampled),
    );
    (
        a.margins.phase_margin_deg,
        a.margins.gain_margin_db,
        a.closed_loop_stable,
    )
}

#[test]
fn each_gantry_axis_is_the_one_axis_rig_with_the_mass_it_moves() {
    // Orthogonal translations: the gantry's mass matrix is diagonal in the joint coordinates,
    // and the axes share only the fixed-pressure reservoirs, so each channel's loop is exactly
    // the one-axis rig's with that axis's moving mass: x carries its rod, the y barrel and the
    // y rod (0.2 + 0.5 + 0.2 kg), y its rod (0.2 kg). Built independently: the shipped one-axis
    // rig with those rod masses and that axis's K_p. Same equations, so equal to round-off
    // (1e-9 of the margin).
    use pneumatic_teleop::analysis::rod_mass;
    let gantry = load_rig_file(&shipped("urdf/gantry_xy_5m.urdf")).unwrap();
    assert!((rod_mass(&gantry, "master_x_slide").unwrap() - 0.9).abs() < 1e-12);
    assert!((rod_mass(&gantry, "slave_y_slide").unwrap() - 0.2).abs() < 1e-12);
    let one_axis = std::fs::read_to_string(shipped("urdf/teleop_5m.urdf")).unwrap();
    let dir = std::env::temp_dir().join(format!("multi_axis_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (channel, mass, kp) in [("x", 0.9, 5e-6), ("y", 0.2, 2.9e-5)] {
        let scenario = |rig: &str, extra: &str| {
            format!(
                "rig = \"{rig}\"\nduration = 1.0\n{extra}\n[controller]\nkp_v_per_pa = {kp}\n\
                 [operator]\ndrive = \"hand_position\"\nprofile = {{ kind = \"hold\" }}\n"
            )
        };
        let g = Scenario::from_str(
            &scenario(
                &shipped("urdf/gantry_xy_5m.urdf").display().to_string(),
                &format!("channel = \"{channel}\""),
            ),
            "gantry.toml",
            &dir,
        )
        .unwrap();
        let rig = one_axis.replace(
            "<mass value=\"0.2\"/>",
            &format!("<mass value=\"{mass}\"/>"),
        );
        std::fs::write(dir.join("one_axis.urdf"), rig).unwrap();
        let o = Scenario::from_str(&scenario("one_axis.urdf", ""), "one_axis.toml", &dir).unwrap();
        let (pg, gg, sg) = margins(&g);
        let (po, go, so) = margins(&o);
        assert!(sg && so, "{channel}: stable");
        assert!(
            (pg - po).abs() <= 1e-9 * po.abs() && (gg - go).abs() <= 1e-9 * go.abs(),
            "{channel}: gantry {pg}° / {gg} dB, one-axis {po}° / {go} dB"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_paper_gains_on_the_heavy_x_axis_are_unstable_in_the_model_and_in_rapier() {
    // The reason for the gantry's lower x K_p, in both worlds: at the paper's 2.9 V/bar the
    // 0.9 kg x loop has a negative gain margin, and the Rapier run diverges from rest into a
    // growing oscillation (the hand holds still; nothing else excites it).
    let dir = shipped("assets/scenarios/multi_axis");
    let text = std::fs::read_to_string(dir.join("gantry_x_only_5m.toml"))
        .unwrap()
        .replace(
            "[operator]",
            "[controller]\nkp_v_per_pa = 2.9e-5\n\n[operator]",
        );
    let sc = Scenario::from_str(&text, "paper_gains.toml", &dir).unwrap();
    let (_, gm, stable) = margins(&sc);
    assert!(!stable && gm < 0.0, "gain margin {gm} dB");
    let r = scenario::run(&sc, |_| {}).unwrap();
    let swing = r
        .trace
        .iter()
        .map(|row| (row.x_slave_m - row.x_master_m).abs())
        .fold(0.0, f64::max);
    // The stable gantry's largest |x_m − x_s| on this run is 0.58 mm; unstable, the error
    // grows past 5 mm (or the run is stopped as diverged).
    assert!(
        swing > 5e-3 || !r.summary.bounded,
        "largest error {swing} m"
    );
}

#[test]
fn against_a_45_degree_wall_the_operator_feels_the_contact_force_vector() {
    // Frictionless plane at 45° (normal −(1, 1)/√2), the tool's front corner 10 mm from it
    // along each axis; both hands move 20 mm per axis and hold. At rest the slave is on the
    // wall (it travelled 10 mm per axis; frictionless, it slides until the tangential forces
    // balance, which by symmetry is where it meets the wall), each axis a series of the hand
    // spring k_h and the stiffness K_s, so per axis
    //   F = (x_h − x_s)/(1/k_h + 1/K_s) = 10 mm/(1/k_h + 1/K_s),
    // equal on x and y, felt = contact per component. Bounds: felt vs contact 1 % per component
    // (the figure; measured 0.003 %); x vs y 1 %; F vs the closed form 1 %: Rapier's
    // soft contact stops the tool ≈ 0.05 mm short of the exact plane (measured 0.45 %).
    let sc = load("assets/scenarios/multi_axis/gantry_wall45_5m.toml");
    let k_h = sc.hand.stiffness.value;
    let ks = sc.circuit.controllers[0].ks.value;
    assert_eq!(ks, sc.circuit.controllers[1].ks.value);
    let expect = 0.010 / (1.0 / k_h + 1.0 / ks);
    let r = scenario::run(&sc, |_| {}).unwrap();
    assert!(r.summary.bounded && r.channels[0].summary.bounded);
    let (x, y) = (&r.summary.steady, &r.channels[0].summary.steady);
    let felt = [x.f_hand_n, y.f_hand_n];
    let contact = [x.f_contact_n, y.f_contact_n];
    for i in 0..2 {
        assert!(
            (felt[i] - contact[i]).abs() <= 0.01 * contact[i].abs(),
            "axis {i}: felt {} N vs contact {} N",
            felt[i],
            contact[i]
        );
        assert!(
            (contact[i] - expect).abs() <= 0.01 * expect,
            "axis {i}: contact {} N vs closed form {expect} N",
            contact[i]
        );
    }
    assert!((contact[0] - contact[1]).abs() <= 0.01 * contact[0]);
    // Vector transparency |F_felt − F_contact|/|F_contact|.
    let diff = ((felt[0] - contact[0]).powi(2) + (felt[1] - contact[1]).powi(2)).sqrt();
    let mag = (contact[0].powi(2) + contact[1].powi(2)).sqrt();
    assert!(
        diff <= 0.01 * mag,
        "vector transparency error {}",
        diff / mag
    );
}

#[test]
fn a_plane_that_cuts_the_tool_at_the_start_is_refused() {
    let dir = shipped("assets/scenarios/multi_axis");
    let text = std::fs::read_to_string(dir.join("gantry_wall45_5m.toml"))
        .unwrap()
        .replace(
            "point = [0.315, 0.3275, 0.3]",
            "point = [0.295, 0.3075, 0.3]",
        );
    let e = Scenario::from_str(&text, "cut.toml", &dir)
        .and_then(|sc| scenario::Simulation::new(&sc).map(|_| ()))
        .unwrap_err();
    assert!(e.to_string().contains("cuts the end effector"), "{e}");
    let zero = std::fs::read_to_string(dir.join("gantry_wall45_5m.toml"))
        .unwrap()
        .replace("normal = [-1.0, -1.0, 0.0]", "normal = [0.0, 0.0, 0.0]");
    let e = Scenario::from_str(&zero, "zero.toml", &dir).unwrap_err();
    assert!(e.to_string().contains("slave.obstacles[0].normal"), "{e}");
}
