//! Multi-axis rigs (issue 15): every channel of a rig driven (one drive per channel, or one
//! world-space hand path), per-channel traces and summaries, world force vectors, on the
//! shipped gantries (`urdf/gantry_xy_5m.urdf`, `urdf/gantry_xyz_5m.urdf`).

use pneumatic_teleop::rig::load_rig_file;
use pneumatic_teleop::scenario::{self, Scenario};
use std::path::{Path, PathBuf};

fn shipped(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

fn load(rel: &str) -> Scenario {
    Scenario::from_file(&shipped(rel)).unwrap()
}

/// Per-axis stiffness of the hand spring k_h in series with controller `c`'s K_s [N/m].
fn k_eff(sc: &Scenario, c: usize) -> f64 {
    1.0 / (1.0 / sc.hand.stiffness.value + 1.0 / sc.circuit.controllers[c].ks.value)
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

#[test]
fn the_xyz_gantry_carries_the_weight_through_the_air_and_the_hand_feels_it() {
    // z vertical, gravity g = 9.81 m/s² along −z (the scenario world's), every hand holding
    // still, slave free. At rest the lines carry no flow, so the slave's chambers have the
    // master's pressures crossed (P_s1 = P_m2, P_s2 = P_m1) and
    //   slave:  A·(P_s1 − P_s2) = m_s·g            (the air holds the slave rod up)
    //   master: F_hand + A·(P_m1 − P_m2) = m_m·g  ⇒ F_hand = (m_m + m_s)·g
    //   controller at rest (P = P_ref): A·(P_m1 − P_m2) = −K_s·(x_m − x_s) ⇒ x_m − x_s = m_s·g/K_s
    //   hand spring: x_h − x_m = F_hand/k_h.
    // Masses from the URDF (analysis::rod_mass: the z rods carry nothing). Bounds 0.5 % of each
    // figure: the steady window's mean after 8 s (slowest closed-loop mode ≈ 1 s) and the
    // f32 position floor (1e-7 m against 0.8 mm).
    use pneumatic_teleop::analysis::rod_mass;
    let sc = load("assets/scenarios/multi_axis/gantry_xyz_hold_5m.toml");
    let g = 9.81;
    let m_m = rod_mass(&sc.rig, "master_z_slide").unwrap();
    let m_s = rod_mass(&sc.rig, "slave_z_slide").unwrap();
    let ks = sc
        .circuit
        .controllers
        .iter()
        .find(|c| c.name == "stiffness_z")
        .unwrap()
        .ks
        .value;
    let k_h = sc.hand.stiffness.value;
    let r = scenario::run(&sc, |_| {}).unwrap();
    assert!(r.summary.bounded);
    let z = &r.summary.steady;
    let f_expect = (m_m + m_s) * g;
    let e_expect = m_s * g / ks;
    assert!(
        (z.f_hand_n - f_expect).abs() <= 0.005 * f_expect,
        "felt {} N vs the two rods' weight {f_expect} N",
        z.f_hand_n
    );
    assert!(
        (z.error_m - e_expect).abs() <= 0.005 * e_expect,
        "x_m − x_s = {} m vs m_s·g/K_s = {e_expect} m",
        z.error_m
    );
    let last = r.trace.last().unwrap();
    let sag = last.x_hand_m - last.x_master_m;
    assert!(
        (sag - f_expect / k_h).abs() <= 0.005 * f_expect / k_h,
        "hand − master {sag} m vs F/k_h = {} m",
        f_expect / k_h
    );
    // The horizontal axes carry no load: they stay where the hand holds them.
    for c in &r.channels {
        assert!(c.summary.bounded);
        assert!(
            c.summary.steady.f_hand_n.abs() < 1e-3,
            "{}: {:?}",
            c.name,
            c.summary.steady
        );
    }
}

/// Least-squares fit of `a·sin(ωt) + b·cos(ωt) + c` to `(t, v)`: the amplitude `√(a² + b²)`.
fn sine_amplitude(samples: &[(f64, f64)], w: f64) -> f64 {
    use nalgebra::{DMatrix, DVector};
    let a = DMatrix::from_fn(samples.len(), 3, |i, j| {
        let t = samples[i].0;
        [(w * t).sin(), (w * t).cos(), 1.0][j]
    });
    let b = DVector::from_iterator(samples.len(), samples.iter().map(|s| s.1));
    let x = a.svd(true, true).solve(&b, 1e-12).unwrap();
    x[0].hypot(x[1])
}

#[test]
fn tracing_a_circle_each_axis_lags_as_its_linear_model_predicts() {
    // 12.5 mm circle at 0.4 Hz, tool free. With the master's motion X (fitted), the slave
    // follows as G(jω) = x_s/x_m of the channel's linear model (master prescribed, slave free;
    // analysis::tracking_response with that channel's masses and gains), so the steady
    // tracking error x_m − x_s has amplitude |1 − G|·X. Fitted over [5, 10) s (two whole
    // periods, 5 s after the start: the slowest closed-loop mode, ≈ 1 s, has died out).
    // The continuous-controller model is the right one here: the error is the difference of
    // two 12.7 mm motions, and the sampled model holds the *prescribed master motion* over each
    // 1 ms period (a half-sample delay of x_m, ω·T/2·X ≈ 0.016 mm, 16 % of this error), while
    // the rig's master moves continuously; the controller's own sampling changes the loop at
    // 0.4 Hz by O((ω·T)²) ≈ 6e-6. Measured: 0.04 % (x) and 0.005 % (y) from the prediction, the
    // same ratio with a 1 mm circle (so not an amplitude effect). Bound 2 %.
    use pneumatic_teleop::analysis::{self, loops::tracking_response, Timing};
    let sc = load("assets/scenarios/multi_axis/gantry_circle_5m.toml");
    let r = scenario::run(&sc, |_| {}).unwrap();
    assert!(r.summary.bounded);
    let w = 2.0 * std::f64::consts::PI * 0.4;
    let dir = shipped("assets/scenarios/multi_axis");
    for (name, trace) in [("x", &r.trace), ("y", &r.channels[0].trace)] {
        let window: Vec<_> = trace.iter().filter(|row| row.t_s >= 5.0).collect();
        let xm: Vec<(f64, f64)> = window.iter().map(|r| (r.t_s, r.x_master_m)).collect();
        let err: Vec<(f64, f64)> = window
            .iter()
            .map(|r| (r.t_s, r.x_master_m - r.x_slave_m))
            .collect();
        let (a_m, a_e) = (sine_amplitude(&xm, w), sine_amplitude(&err, w));
        // The channel's loop: the same scenario with this channel as the scenario's.
        let text = std::fs::read_to_string(dir.join("gantry_circle_5m.toml"))
            .unwrap()
            .replace("channel = \"x\"", &format!("channel = \"{name}\""))
            .replace(
                "[drives.y]",
                if name == "x" {
                    "[drives.y]"
                } else {
                    "[drives.x]"
                },
            );
        let l = analysis::stiffness_loop(&Scenario::from_str(&text, "circle.toml", &dir).unwrap())
            .unwrap();
        let c = l.plant.network.controllers()[l.controller].clone();
        let g = tracking_response(&l, c.kp, c.ks, Timing::Continuous, 0.4);
        let expect = (nalgebra::Complex::new(1.0, 0.0) - g).norm() * a_m;
        assert!(
            (a_e - expect).abs() <= 0.02 * expect,
            "{name}: error amplitude {a_e:e} m vs |1 − G|·X = {expect:e} m (X = {a_m:e} m)"
        );
    }
}

#[test]
fn in_a_corner_each_wall_takes_one_axis_and_the_operator_feels_the_reaction_vector() {
    // Two frictionless walls facing −x and −y, 5 mm and 10 mm ahead of the tool; both hands
    // move 20 mm. Each axis then meets its own wall: per axis the hand spring and K_s in series,
    // F_x = 15 mm/(1/k_h + 1/K_s), F_y = 10 mm/(1/k_h + 1/K_s). Bounds as for the 45° wall: felt
    // vs contact 1 % per component, contact vs closed form 1 % (Rapier's soft contact; measured
    // 0.07 % and 0.35 % low).
    let sc = load("assets/scenarios/multi_axis/gantry_corner_5m.toml");
    let k_eff = k_eff(&sc, 0);
    let r = scenario::run(&sc, |_| {}).unwrap();
    for (steady, expect) in [
        (&r.summary.steady, 0.015 * k_eff),
        (&r.channels[0].summary.steady, 0.010 * k_eff),
    ] {
        assert!((steady.f_hand_n - steady.f_contact_n).abs() <= 0.01 * steady.f_contact_n);
        assert!(
            (steady.f_contact_n - expect).abs() <= 0.01 * expect,
            "contact {} N vs closed form {expect} N",
            steady.f_contact_n
        );
    }
}

#[test]
fn against_a_turned_box_the_felt_force_is_normal_to_its_face() {
    // Frictionless box face turned 30° (outward normal −(cos 30°, sin 30°)), 10 mm ahead of the
    // tool's front corner along both axes, the hands 20 mm along both. With equal per-axis
    // stiffness K_eff = 1/(1/k_h + 1/K_s), the steady force is K_eff times the hand's
    // penetration of the face along its normal: |F| = K_eff·(0.02 − 0.01)·(cos 30° + sin 30°),
    // pointing along the normal, F_y/F_x = tan 30°. Bounds: direction 0.5 % (measured 0.004 %),
    // magnitude 1 % (Rapier's soft contact; measured 0.3 %), felt = contact 1 % per component.
    let sc = load("assets/scenarios/multi_axis/gantry_box30_5m.toml");
    let k_eff = k_eff(&sc, 0);
    let th = 30f64.to_radians();
    let f = k_eff * 0.01 * (th.cos() + th.sin());
    let r = scenario::run(&sc, |_| {}).unwrap();
    let (x, y) = (&r.summary.steady, &r.channels[0].summary.steady);
    for (s, expect) in [(x, f * th.cos()), (y, f * th.sin())] {
        assert!((s.f_hand_n - s.f_contact_n).abs() <= 0.01 * s.f_contact_n);
        assert!(
            (s.f_contact_n - expect).abs() <= 0.01 * expect,
            "contact {} N vs {expect} N",
            s.f_contact_n
        );
    }
    let ratio = y.f_contact_n / x.f_contact_n;
    assert!((ratio / th.tan() - 1.0).abs() < 0.005, "F_y/F_x = {ratio}");
}

#[test]
fn a_sphere_ahead_of_the_tool_pushes_back_along_y_only() {
    // A fixed frictionless sphere (r = 50 mm) 10 mm ahead of the centre of the tool's +y face;
    // the y hand moves 20 mm, the x hand holds. The sphere touches the flat face, whose normal is
    // +y, so F_y = K_eff·10 mm and F_x = 0 (bounds: 1 % and 1 % of F_y).
    let dir = shipped("assets/scenarios/multi_axis");
    let text = std::fs::read_to_string(dir.join("gantry_box30_5m.toml"))
        .unwrap()
        .replace(
            "profile = { kind = \"ramp\", to = 0.1575, start = 0.2, duration = 2.0 }\n\n[drives.y]",
            "profile = { kind = \"hold\" }\n\n[drives.y]",
        );
    let a = text.find("obstacles = [").unwrap();
    // Stiff contact (300 Hz; see impedance_5m.toml): at Rapier's default the one-point contact
    // is a ≈ 7 kN/m spring in series with K_eff, 1.4 % here; at 300 Hz 0.06 %.
    let text = format!(
        "contact_frequency = 300.0\n{}obstacles = [{{ kind = \"sphere\", centre = [0.275, 0.3775, 0.3], radius = 0.05 }}]\n",
        &text[..a]
    );
    let sc = Scenario::from_str(&text, "sphere.toml", &dir).unwrap();
    let k_eff = k_eff(&sc, 1);
    let r = scenario::run(&sc, |_| {}).unwrap();
    let (x, y) = (&r.summary.steady, &r.channels[0].summary.steady);
    let expect = 0.010 * k_eff;
    assert!(
        (y.f_contact_n - expect).abs() <= 0.01 * expect,
        "F_y {} N vs {expect} N",
        y.f_contact_n
    );
    assert!((y.f_hand_n - y.f_contact_n).abs() <= 0.01 * expect);
    assert!(
        x.f_contact_n.abs() <= 0.01 * expect,
        "F_x {} N",
        x.f_contact_n
    );
    // A sphere that starts inside the tool is refused.
    let inside = text.replace(
        "centre = [0.275, 0.3775, 0.3]",
        "centre = [0.275, 0.35, 0.3]",
    );
    let e = Scenario::from_str(&inside, "inside.toml", &dir)
        .and_then(|sc| scenario::Simulation::new(&sc).map(|_| ()))
        .unwrap_err();
    assert!(e.to_string().contains("overlaps the end effector"), "{e}");
}

#[test]
fn a_wall_read_as_a_triangle_mesh_gives_the_planes_forces() {
    // assets/meshes/wall45.obj is a 2 mm slab whose front face is the plane of
    // gantry_wall45_5m.toml; the tool only meets that face, so the steady forces are the
    // plane's (1 %: a mesh face and a half-space are different contact generators in Rapier).
    let mesh = scenario::run(
        &load("assets/scenarios/multi_axis/gantry_mesh_wall_5m.toml"),
        |_| {},
    )
    .unwrap();
    let plane = scenario::run(
        &load("assets/scenarios/multi_axis/gantry_wall45_5m.toml"),
        |_| {},
    )
    .unwrap();
    for (m, p) in [
        (&mesh.summary.steady, &plane.summary.steady),
        (
            &mesh.channels[0].summary.steady,
            &plane.channels[0].summary.steady,
        ),
    ] {
        assert!(p.f_contact_n > 1.0);
        assert!(
            (m.f_contact_n - p.f_contact_n).abs() <= 0.01 * p.f_contact_n,
            "mesh {} N vs plane {} N",
            m.f_contact_n,
            p.f_contact_n
        );
        assert!((m.f_hand_n - m.f_contact_n).abs() <= 0.01 * m.f_contact_n);
    }
    // A missing or broken mesh file is a typed error naming the scenario key and the file.
    let dir = shipped("assets/scenarios/multi_axis");
    let text = std::fs::read_to_string(dir.join("gantry_mesh_wall_5m.toml")).unwrap();
    let e = Scenario::from_str(&text.replace("wall45.obj", "nope.obj"), "m.toml", &dir)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("slave.obstacles[0].file") && e.contains("nope.obj"),
        "{e}"
    );
}

/// `(t, hand, master, slave, v_master, v_slave, felt, contact)` per row of a two-channel run,
/// each a per-axis pair.
type Row2 = (
    f64,
    [f64; 2],
    [f64; 2],
    [f64; 2],
    [f64; 2],
    [f64; 2],
    [f64; 2],
    [f64; 2],
);

fn rows2(r: &scenario::RunResult) -> Vec<Row2> {
    let (x, y) = (&r.trace, &r.channels[0].trace);
    x.iter()
        .zip(y)
        .map(|(a, b)| {
            (
                a.t_s,
                [a.x_hand_m, b.x_hand_m],
                [a.x_master_m, b.x_master_m],
                [a.x_slave_m, b.x_slave_m],
                [a.v_master_m_s, b.v_master_m_s],
                [a.v_slave_m_s, b.v_slave_m_s],
                [a.f_hand_n, b.f_hand_n],
                [a.f_contact_n, b.f_contact_n],
            )
        })
        .collect()
}

/// Viscous friction coefficients `[master, slave]` [N·s/m] of channel `c`.
fn betas(sc: &Scenario, c: usize) -> [f64; 2] {
    let net = pneumatic_teleop::pneumatics::Network::new(&sc.circuit).unwrap();
    let ch = &sc.rig.channels[c];
    let idx = |name: &str| {
        sc.circuit
            .cylinders
            .iter()
            .position(|k| k.name == name)
            .unwrap()
    };
    [
        net.cylinder_friction(idx(&ch.master)),
        net.cylinder_friction(idx(&ch.slave)),
    ]
}

/// The force [N] by which the lines' steady Hagen–Poiseuille drop separates master and slave
/// pistons of a channel whose line flows are `mdot_1`, `mdot_2` [kg/s] at mean pressure `p`:
/// `A_p·R_L·(ṁ_1 − ṁ_2)`, `R_L = 32·μ·L/(ρ·A_L·D²)` (docs/model.md, line), all lines alike
/// (for the gantries' cross-connected lines the felt side is `ṁ_2 − ṁ_1`: pass them swapped).
fn line_drop_force(sc: &Scenario, mdot_1: f64, mdot_2: f64, p: f64) -> f64 {
    let c = &sc.circuit;
    let l = &c.lines[0];
    assert!(c
        .lines
        .iter()
        .all(|k| k.length.value == l.length.value && k.diameter.value == l.diameter.value));
    let (d, len) = (l.diameter.value, l.length.value);
    let rho = p / (c.gas.r.value * c.gas.temperature.value);
    let a_l = std::f64::consts::PI * d * d / 4.0;
    let r_l = 32.0 * c.gas.viscosity.value * len / (rho * a_l * d * d);
    c.cylinders[0].area.value * r_l * (mdot_1 - mdot_2)
}

#[test]
fn a_world_hand_path_moves_each_channels_hand_by_its_axis_share() {
    // [hand_path] gives one displacement d(t) in world space; each channel's hand is
    // x_c0 + a_c·d(t) with a_c its master's world axis (+x and +y on the gantry). Checked against
    // the path evaluated independently here, to round-off (the trace stores f64).
    let sc = load("assets/scenarios/multi_axis/gantry_circle_wall_5m.toml");
    let path = sc.config.hand_path.clone().unwrap();
    let r = scenario::run(&sc, |_| {}).unwrap();
    assert!(r.summary.bounded, "{:?}", r.summary.divergence);
    // Single-precision joint frames: unit to 1e-7.
    for (a, e) in [
        (r.axes.0, [1.0, 0.0, 0.0]),
        (r.channels[0].axes.0, [0.0, 1.0, 0.0]),
    ] {
        assert!((0..3).all(|i| (a[i] - e[i]).abs() < 1e-6), "{a:?}");
    }
    let rows = rows2(&r);
    let x0 = rows[0].2;
    for row in &rows {
        let (d, _) = path.eval(row.0);
        for i in 0..2 {
            assert!((row.1[i] - (x0[i] + d[i])).abs() < 1e-12, "{row:?}");
        }
    }
    // A path with [operator] or [drives.*], or a scenario with neither, is refused by key.
    let text = std::fs::read_to_string(shipped(
        "assets/scenarios/multi_axis/gantry_circle_wall_5m.toml",
    ))
    .unwrap();
    let base = shipped("assets/scenarios/multi_axis");
    let key = |t: &str| match Scenario::from_str(t, "s.toml", &base) {
        Err(scenario::error::ScenarioError::Invalid { key, .. }) => key,
        other => panic!("{:?}", other.map(|_| ())),
    };
    let op = "[operator]\ndrive = \"hand_position\"\nprofile = { kind = \"hold\" }\n";
    assert_eq!(key(&format!("{text}\n{op}")), "hand_path");
    let dr = "[drives.y]\ndrive = \"hand_position\"\nprofile = { kind = \"hold\" }\n";
    assert_eq!(key(&format!("{text}\n{dr}")), "hand_path");
    let start = text.find("\n[hand_path]").unwrap();
    let end = text.find("\n[slave]").unwrap();
    let without = format!("{}{}", &text[..start], &text[end..]);
    assert_eq!(key(&without), "operator");
    let bad = text.replace("frequency = 0.1", "frequency = -1.0");
    assert_eq!(key(&bad), "hand_path.frequency");
}

#[test]
fn tracing_a_circle_along_a_wall_the_tool_slides_on_it_and_the_hand_feels_its_normal_force() {
    // The hand circles (r = 8 mm, 0.1 Hz) and over the top of the circle presses up to 11 mm
    // beyond a frictionless wall 5 mm ahead in y. In contact:
    // - the tool stays on the wall: y_s within 0.1 mm of it (Rapier's soft contact sinks
    //   ≈ 0.05 mm under these forces) and the contact force has no x part (frictionless);
    // - the wall force is the quasi-static series spring K_eff·(y_h − y_wall), K_eff = (1/k_h +
    //   1/K_s)⁻¹, within 2 % where it exceeds 2 N (there the hand's y speed is below 4 mm/s and
    //   0.1 Hz is 100× below the loop's bandwidth; the soft contact's 0.05 mm is ≤ 1 % of the
    //   5–11 mm press; nearer the contact's start the press lags the moving hand by ≈ 2 %);
    // - the felt vector is the contact vector up to 1 % (the figure) plus what moving
    //   costs: the rods' viscous friction Σ β·|v| and the lines' Poiseuille drop
    //   A_p·R_L·|ṁ_1 − ṁ_2| on both axes ([`line_drop_force`]).
    let sc = load("assets/scenarios/multi_axis/gantry_circle_wall_5m.toml");
    let k_y = k_eff(&sc, 1);
    let (bx, by) = (betas(&sc, 0), betas(&sc, 1));
    let r = scenario::run(&sc, |_| {}).unwrap();
    assert!(r.summary.bounded, "{:?}", r.summary.divergence);
    let rows = rows2(&r);
    let y_wall = rows[0].3[1] + 0.005;
    let (mut contact_rows, mut peak) = (0, 0.0f64);
    for (k, row) in rows.iter().enumerate() {
        let (_, h, _, s, vm, vs, felt, fc) = *row;
        if fc[1] <= 0.5 {
            continue;
        }
        contact_rows += 1;
        peak = peak.max(fc[1]);
        assert!((s[1] - y_wall).abs() < 1e-4, "off the wall: {row:?}");
        assert!(fc[0].abs() < 1e-9, "a tangential contact force: {row:?}");
        if fc[1] <= 2.0 {
            // The first ≈ 0.8 s of contact: the tool meets the wall at 3 mm/s, its contact
            // force jumps and the loop builds the felt force up behind it.
            continue;
        }
        let expect = k_y * (h[1] - y_wall);
        assert!(
            (fc[1] - expect).abs() <= 0.02 * expect,
            "{} vs {expect}: {row:?}",
            fc[1]
        );
        let mut friction =
            bx[0] * vm[0].abs() + bx[1] * vs[0].abs() + by[0] * vm[1].abs() + by[1] * vs[1].abs();
        for t in [&r.trace[k], &r.channels[0].trace[k]] {
            friction += line_drop_force(&sc, t.mdot_l1_kg_s, t.mdot_l2_kg_s, t.p_s1_pa).abs();
        }
        let diff = ((felt[0] - fc[0]).powi(2) + (felt[1] - fc[1]).powi(2)).sqrt();
        assert!(
            diff <= 0.01 * fc[1] + friction,
            "{diff} > 1 % + {friction}: {row:?}"
        );
    }
    // About 3.3 of the 10 s circle presses on the wall; the peak press is 11 mm.
    assert!(contact_rows > 3000, "{contact_rows}");
    assert!((peak - k_y * 0.011).abs() <= 0.02 * k_y * 0.011, "{peak}");
    let v = r.summary.vector.as_ref().unwrap();
    assert_eq!(v.channels, ["x", "y"]);
    assert!(v.transparency_error_max.unwrap() > 0.0);
}

#[test]
fn pushing_a_box_diagonally_the_contact_force_is_the_floor_friction_along_the_diagonal() {
    // A 0.3 kg box on a floor (μ = 0.4) pushed at its face centre along the diagonal at a
    // constant 7.1 mm/s: while it slides (4–6 s, after the start transient) the tool's force on
    // it balances the kinetic friction, |F_c| = μ·m·g = 1.177 N, along the push (45°). Bounds:
    // 1 % on the magnitude (Rapier's Coulomb friction with its default solver is exact at the
    // sliding limit: measured 0.05 %), 0.5° on the direction. The operator feels that plus what
    // moving costs (below).
    let sc = load("assets/scenarios/multi_axis/gantry_box_diagonal_5m.toml");
    let r = scenario::run(&sc, |_| {}).unwrap();
    assert!(r.summary.bounded, "{:?}", r.summary.divergence);
    let mu_m_g = 0.4 * 0.3 * 9.81;
    let b = [betas(&sc, 0), betas(&sc, 1)];
    let rows = rows2(&r);
    let (mut n, mut gap, mut cost) = (0, [0.0; 2], [0.0; 2]);
    for (k, row) in rows
        .iter()
        .enumerate()
        .filter(|(_, r)| r.0 >= 4.0 && r.0 <= 6.0)
    {
        let (_, _, _, _, vm, vs, felt, fc) = *row;
        let mag = (fc[0].powi(2) + fc[1].powi(2)).sqrt();
        assert!(
            (mag - mu_m_g).abs() <= 0.01 * mu_m_g,
            "|F_c| = {mag}: {row:?}"
        );
        let ang = fc[1].atan2(fc[0]).to_degrees();
        assert!((ang - 45.0).abs() <= 0.5, "{ang}°: {row:?}");
        for (i, t) in [&r.trace[k], &r.channels[0].trace[k]]
            .into_iter()
            .enumerate()
        {
            gap[i] += felt[i] - fc[i];
            cost[i] += b[i][0] * vm[i]
                + b[i][1] * vs[i]
                + line_drop_force(&sc, t.mdot_l2_kg_s, t.mdot_l1_kg_s, t.p_s1_pa);
        }
        n += 1;
    }
    assert!(n > 1500);
    // Moving costs the operator: over the sliding window the mean felt − contact per axis is the
    // rods' viscous friction plus the lines' Poiseuille drop (cross-connected lines:
    // A_p·R_L·(ṁ_2 − ṁ_1)) evaluated row by row from the trace's line flows, within 5 %
    // (measured 1.5 % on x, 1.1 % on y; row by row the two scatter by ±30 % with the valves'
    // flow pulses, which the window's mean removes), and below 6 % of the contact force.
    for i in 0..2 {
        let (g, c) = (gap[i] / n as f64, cost[i] / n as f64);
        eprintln!("axis {i}: mean felt − contact {g} N, friction + line drop {c} N");
        assert!(
            (g - c).abs() <= 0.05 * c && g <= 0.06 * mu_m_g,
            "axis {i}: {g} vs {c}"
        );
    }
    // The box moved with the tool: 30 mm of hand travel per axis, 10 mm/√2 of gap closed first.
    let last = rows.last().unwrap();
    assert!(last.3[0] - rows[0].3[0] > 0.02, "{last:?}");
}

#[test]
#[expect(
    clippy::too_many_lines,
    reason = "one test: two hand-driven runs, the impedance matrix and its checks against the per-axis model"
)]
fn the_gantrys_transmitted_impedance_is_a_diagonal_matrix_of_its_axes_impedances() {
    // Two runs of the free x-y gantry (multibody joints), run e moving channel e's hand with a
    // multisine (0.25–4 Hz, 1 mm per line), the other hand holding its master. Z_t = F̂·V̂⁻¹
    // over [4 s, 12 s) (two whole base periods): the master port's impedance whatever the hand
    // that drives it (the hands anchor the free rig, which a force drive would let drift). The
    // linear model's Z_t is diagonal for orthogonal axes, each entry the channel's predicted
    // Z_t (free slave, its own moved mass). Checked: the off-diagonal below 1 % of the smaller
    // diagonal entry (no coupling in the model; Rapier's carried masses are exact with
    // multibody joints); each diagonal against the continuous-time model; the y axis against
    // the one-axis rig measured the same way. (The sampled-controller model, Timing::Sampled,
    // once put 1.5 N·s/m more damping into the free-slave Z_t than the runs and the Rapier-free
    // reference show — 7.25 against 5.75 N·s/m at 0.25 Hz — by holding the master's motion
    // between samples; it is now the sampled-data response, tests/suite/sampled_data.rs.)
    use pneumatic_teleop::analysis::loops::Timing;
    use pneumatic_teleop::transparency::impedance::{predicted_zt, ImpedanceMatrix};
    use pneumatic_teleop::transparency::zwidth::Environment;
    let freqs = [0.25, 0.5, 1.0, 2.0, 4.0];
    let comps: Vec<String> = freqs.iter().map(|f| format!("[{f}, 0.001]")).collect();
    let base = shipped("assets/scenarios/multi_axis");
    let text = |ch: &str, other: &str| {
        format!(
            "rig = \"../../../urdf/gantry_xy_5m.urdf\"\nchannel = \"{ch}\"\nduration = 12.0\n\
             joints = \"multibody\"\n[operator]\ndrive = \"hand_position\"\n\
             profile = {{ kind = \"multisine\", start = 1.0, fade = 1.0, components = [{}] }}\n\
             [drives.{other}]\ndrive = \"hand_position\"\nprofile = {{ kind = \"hold\" }}\n\
             [slave]\nmode = \"free\"\n",
            comps.join(", ")
        )
    };
    let scs: Vec<Scenario> = [("x", "y"), ("y", "x")]
        .iter()
        .map(|(c, o)| Scenario::from_str(&text(c, o), &format!("z_{c}.toml"), &base).unwrap())
        .collect();
    let rs: Vec<scenario::RunResult> = scs
        .iter()
        .map(|s| scenario::run(s, |_| {}).unwrap())
        .collect();
    // runs[e][c]: channel c's trace in run e (each run's own channel is its main trace).
    let trace_of =
        |r: &scenario::RunResult, name: &str| -> Vec<pneumatic_teleop::scenario::TraceRow> {
            if r.channel == name {
                r.trace.clone()
            } else {
                r.channels
                    .iter()
                    .find(|c| c.name == name)
                    .unwrap()
                    .trace
                    .clone()
            }
        };
    let owned: Vec<Vec<Vec<_>>> = rs
        .iter()
        .map(|r| vec![trace_of(r, "x"), trace_of(r, "y")])
        .collect();
    let runs: Vec<Vec<&[_]>> = owned
        .iter()
        .map(|r| r.iter().map(|t| t.as_slice()).collect())
        .collect();
    let m = ImpedanceMatrix::from_runs(&runs, 4.0, 12.0, &freqs).unwrap();
    // The one-axis rig (teleop_5m: the gantry's y axis moves the same masses) measured the same
    // way, for the full Z_yy.
    let one = Scenario::from_str(
        &format!(
            "rig = \"builtin:teleop_5m\"\nduration = 12.0\n[operator]\ndrive = \"hand_position\"\n\
             profile = {{ kind = \"multisine\", start = 1.0, fade = 1.0, components = [{}] }}\n\
             [slave]\nmode = \"free\"\n",
            comps.join(", ")
        ),
        "one.toml",
        &base,
    )
    .unwrap();
    let one_r = scenario::run(&one, |_| {}).unwrap();
    let one_z = pneumatic_teleop::transparency::impedance::ImpedanceEstimate::from_trace(
        &one_r.trace,
        4.0,
        12.0,
        &freqs,
    )
    .unwrap();
    for (c, sc) in scs.iter().enumerate() {
        assert!(rs[c].summary.bounded);
        let l = pneumatic_teleop::analysis::stiffness_loop(sc).unwrap();
        let ctl = &sc.circuit.controllers[c];
        let pred = predicted_zt(
            &l,
            &Environment::FREE,
            ctl.kp.value,
            ctl.ks.value,
            Timing::Continuous,
            &freqs,
        );
        for (k, (p, zp)) in m.points.iter().zip(&pred).enumerate() {
            let z = p.at(c, c);
            // Against the continuous-time model: 1 % + ω·Δt (the coupling's step error, as the
            // one-axis impedance test).
            let w_dt = 2.0 * std::f64::consts::PI * p.freq_hz * sc.config.physics_step;
            let err = (z - zp).norm() / zp.norm();
            eprintln!("{} Hz Z[{c}{c}] {z} vs model {zp}: {err:.4}", p.freq_hz);
            assert!(
                err < 0.01 + w_dt,
                "{} Hz: Z[{c}{c}] {z} vs {zp}: {err}",
                p.freq_hz
            );
            // The y axis whole against the one-axis rig (same masses and pneumatics; 0.5 %: the
            // rigs differ in the x axis only, which the y axis does not see).
            if c == 1 {
                let zo = one_z.points[k].zt();
                assert!(
                    (z - zo).norm() <= 0.005 * zo.norm(),
                    "{} Hz: {z} vs one-axis {zo}",
                    p.freq_hz
                );
            }
        }
    }
    for p in &m.points {
        let small = p.at(0, 0).norm().min(p.at(1, 1).norm());
        for (i, j) in [(0, 1), (1, 0)] {
            eprintln!(
                "{} Hz |Z[{i}{j}]| / min diag = {:e}",
                p.freq_hz,
                p.at(i, j).norm() / small
            );
            assert!(
                p.at(i, j).norm() <= 0.01 * small,
                "{} Hz: Z[{i}{j}] = {}",
                p.freq_hz,
                p.at(i, j)
            );
        }
    }
}

#[test]
fn a_channels_renumbered_references_are_what_resolving_it_gives() {
    // The analysis resolves the whole circuit once and renumbers one channel's part from those
    // indices (`channel_circuit`) instead of resolving the part by name again; the two must
    // agree exactly, on every channel of the multi-channel gantries and on the one-channel
    // rigs, where the part is the whole circuit.
    use pneumatic_teleop::analysis::channel_circuit;
    for f in [
        "urdf/gantry_xy_5m.urdf",
        "urdf/gantry_xyz_5m.urdf",
        "urdf/teleop_5m.urdf",
        "urdf/teleop_5m_distributed.urdf",
    ] {
        let rig = load_rig_file(&shipped(f)).unwrap();
        let whole = rig.circuit.resolve().unwrap();
        for ch in &rig.channels {
            let ctrl = ch.controller.as_deref().unwrap();
            let part = channel_circuit(&rig.circuit, &whole, &ch.master, &ch.slave, ctrl)
                .unwrap_or_else(|| panic!("{f} {}", ch.name));
            assert_eq!(
                part.resolved,
                part.spec.resolve().unwrap(),
                "{f} {}",
                ch.name
            );
            assert_eq!(part.spec.cylinders.len(), 2, "{f} {}", ch.name);
            assert_eq!(part.spec.controllers.len(), 1, "{f} {}", ch.name);
            if rig.channels.len() == 1 {
                assert_eq!(part.spec, rig.circuit, "{f}");
            }
        }
    }
}
