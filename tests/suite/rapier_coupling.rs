//! The pneumatic rig inside Rapier: stiffness, transparency, action = reaction, mass
//! conservation, joint representations and large steps. Expected values come from the model's
//! closed-form steady states (docs/model.md), not from earlier runs.

use pneumatic_teleop::coupling::contact::impulse_bias_correction;
use pneumatic_teleop::coupling::{
    ContactSensor, PneumaticSystem, PrismaticForceGenerator, PrismaticJointHandle,
};
use pneumatic_teleop::pneumatics::line;
use pneumatic_teleop::pneumatics::params::Param;
use pneumatic_teleop::pneumatics::Network;
use pneumatic_teleop::scenario::{self, Scenario};
use rapier3d::prelude::*;
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn scenario(name: &str) -> Scenario {
    Scenario::from_file(&root().join("assets/scenarios").join(name))
        .expect("shipped scenario loads")
}

/// A shipped scenario with extra TOML lines spliced in before the first table.
fn scenario_with(name: &str, top: &str, extra_tables: &str) -> Scenario {
    let path = root().join("assets/scenarios").join(name);
    let text = std::fs::read_to_string(&path).unwrap();
    let (head, tail) = text.split_at(text.find("\n[").unwrap());
    let text = format!("{head}\n{top}\n{tail}\n{extra_tables}\n");
    Scenario::from_str(&text, &path.display().to_string(), path.parent().unwrap())
        .expect("variant loads")
}

#[test]
fn held_slave_closed_loop_stiffness_is_ks() {
    // Slave held, 10 N ramp on the master rod (paper Fig. 11). The inner loop is proportional
    // and there is no leakage, so in steady state the spools are centred, P_mn = P_ref,n exactly
    // and F = A_p·ΔP_ref = K_s·(x_m − x_s). Issue floor: 2 %. The residual is the unsettled
    // transient in the averaging window (last 10 % of the run) plus the slave's contact slop,
    // which the measured x_s already includes.
    let sc = scenario("held_ramp_5m.toml");
    let ks = sc.circuit.controllers[0].ks.value;
    let r = scenario::run(&sc, |_| {}).unwrap();
    let k = r.summary.steady_stiffness_n_per_m.unwrap();
    assert!(
        (k - ks).abs() / ks < 0.02,
        "stiffness {k} N/m vs K_s {ks} N/m"
    );
    // The hold reacts the full force: what the slave pushes on the vise equals the hand force.
    let s = &r.summary.steady;
    assert!(
        (s.f_contact_n - s.f_hand_n).abs() < 0.01 * s.f_hand_n,
        "{s:?}"
    );
}

#[test]
fn passive_stiffness_is_the_isothermal_gas_spring() {
    // Controller off: each side (master chamber + line + slave chamber) is a closed isothermal
    // gas volume at P_eq. A relative displacement e compresses one side and expands the other by
    // A_p·e, so F = 2·P_eq·A_p²·e/V_side for small e. With e ≈ 10 mm the second-order term is
    // (A_p·e/V_side)² ≈ 5e-4, far inside the issue's 3 %.
    let sc = scenario("held_ramp_passive_5m.toml");
    let net = Network::new(&sc.circuit).unwrap();
    let p_eq = net.controllers()[0].p_eq;
    let m = &sc.circuit.cylinders[0];
    let l = &sc.circuit.lines[0];
    let v_side = 2.0 * (m.dead_volume.value + m.area.value * 0.5 * m.stroke.value)
        + line::volume(l.diameter.value, l.length.value);
    let k_gas = 2.0 * p_eq * m.area.value * m.area.value / v_side;
    let r = scenario::run(&sc, |_| {}).unwrap();
    let k = r.summary.steady_stiffness_n_per_m.unwrap();
    assert!(
        (k - k_gas).abs() / k_gas < 0.03,
        "passive stiffness {k} N/m vs gas spring {k_gas} N/m"
    );
    // Valves shut: no gas enters or leaves.
    assert!(
        r.summary.gas_mass_drift_rel.abs() < 1e-9,
        "{}",
        r.summary.gas_mass_drift_rel
    );
}

#[test]
fn rigid_wall_steady_contact_is_transparent() {
    // Steady contact: no flow, spools centred, the same pressure difference on both pistons and
    // no velocity-dependent friction, so f_hand = f_contact. Issue floor: 1 %. The contact
    // reading is independently calibrated in `contact_sensor_reads_resting_weight`.
    let sc = scenario("wall_5m.toml");
    let r = scenario::run(&sc, |_| {}).unwrap();
    let s = &r.summary.steady;
    assert!(s.f_contact_n > 5.0, "slave must press the wall: {s:?}");
    assert!(
        (s.f_hand_n - s.f_contact_n).abs() < 0.01 * s.f_contact_n,
        "{s:?}"
    );
    // Series springs: the hand spring k_h and the transmission K_s carry the same force,
    // F = (x_h − x_s)/(1/k_h + 1/K_s) with the slave stopped at the wall.
    let kh = sc.hand.stiffness;
    let ks = sc.circuit.controllers[0].ks.value;
    let x_h = r.trace.last().unwrap().x_hand_m;
    let f = (x_h - s.x_slave_m) / (1.0 / kh.value + 1.0 / ks);
    assert!(
        (s.f_hand_n - f).abs() < 0.01 * f,
        "hand {} N vs series-spring {f} N",
        s.f_hand_n
    );
}

#[test]
fn valves_shut_conserve_gas_mass_over_ten_seconds() {
    // Controller off, pistons moving: gas moves between nodes only through the lines, whose
    // flow leaves one node and enters another with identical weights, so total mass is
    // conserved to round-off (issue floor 1e-9 relative).
    let sc = scenario_with("tracking_5m.toml", "", "[controller]\nenabled = false\n");
    let r = scenario::run(&sc, |_| {}).unwrap();
    assert!(r.summary.duration_s >= 10.0);
    assert!(
        r.summary.gas_mass_drift_rel.abs() < 1e-9,
        "{}",
        r.summary.gas_mass_drift_rel
    );
    assert!(
        r.summary.tracking_error_max_m > 1e-4,
        "the pistons must actually move"
    );
}

#[test]
fn impulse_and_multibody_rigs_agree() {
    // Same rig, two Rapier joint representations. The pneumatic side is identical; only the
    // constraint solvers differ, so the steady stiffness must agree closely (0.5 %) and the
    // transient master trajectories within 0.2 mm (a few % of the 4 mm deflection).
    let a = scenario::run(&scenario("held_ramp_5m.toml"), |_| {}).unwrap();
    let b = scenario::run(
        &scenario_with("held_ramp_5m.toml", "joints = \"multibody\"", ""),
        |_| {},
    )
    .unwrap();
    let (ka, kb) = (
        a.summary.steady_stiffness_n_per_m.unwrap(),
        b.summary.steady_stiffness_n_per_m.unwrap(),
    );
    assert!(
        (ka - kb).abs() / ka < 0.005,
        "impulse {ka} vs multibody {kb}"
    );
    let max_dx = a
        .trace
        .iter()
        .zip(&b.trace)
        .map(|(p, q)| (p.x_master_m - q.x_master_m).abs())
        .fold(0.0, f64::max);
    assert!(max_dx < 2e-4, "master trajectories differ by {max_dx} m");
    // Free tracking too.
    let a = scenario::run(&scenario("tracking_5m.toml"), |_| {}).unwrap();
    let b = scenario::run(
        &scenario_with("tracking_5m.toml", "joints = \"multibody\"", ""),
        |_| {},
    )
    .unwrap();
    let d = (a.summary.tracking_error_rms_m - b.summary.tracking_error_rms_m).abs();
    assert!(
        d < 0.1 * a.summary.tracking_error_rms_m,
        "{} vs {}",
        a.summary.tracking_error_rms_m,
        b.summary.tracking_error_rms_m
    );
}

#[test]
fn bevy_frame_step_stays_bounded() {
    // 1/60 s physics step (Bevy's default frame): the gas spring is implicit, so the rig must
    // stay bounded and still settle on the physical steady state against the wall.
    for joints in ["impulse", "multibody"] {
        let top = format!("physics_step = 0.016666666666666666\njoints = \"{joints}\"");
        let text = std::fs::read_to_string(root().join("assets/scenarios/wall_5m.toml")).unwrap();
        let text = text
            .replace("physics_step = 0.001\n", "")
            .replace("output_period = 0.001\n", "");
        let (head, tail) = text.split_at(text.find("\n[").unwrap());
        let text = format!("{head}\n{top}\nduration = 8.0\n{tail}").replace("duration = 5.0\n", "");
        let sc = Scenario::from_str(&text, "wall_60hz", &root().join("assets/scenarios")).unwrap();
        let r = scenario::run(&sc, |_| {}).unwrap();
        assert!(r.summary.bounded, "{joints}: not bounded");
        let s = &r.summary.steady;
        // Bounded energy: velocities at the end are at rest-level, pressures stay in the band
        // between exhaust and supply.
        let last = r.trace.last().unwrap();
        assert!(
            last.v_master_m_s.abs() < 1e-3 && last.v_slave_m_s.abs() < 1e-3,
            "{joints}: {last:?}"
        );
        assert!(r.summary.min_pressure_pa > 101_325.0 && r.summary.max_pressure_pa < 701_325.0);
        // The steady state does not depend on the step (no flow, spools centred): 2 %, the
        // extra allowance over 1 ms covering the coarser contact slop.
        assert!(
            (s.f_hand_n - s.f_contact_n).abs() < 0.02 * s.f_contact_n,
            "{joints}: {s:?}"
        );
    }
}

#[test]
fn contact_sensor_reads_resting_weight() {
    // Independent measure for the contact reading: a box of known mass resting on a fixed
    // floor under gravity. The floor pushes up with m·g; the box pushes down with m·g. Rapier
    // reports the accumulated impulse (n+1)/n too high for steady loads; the sensor's
    // correction must bring it to m·g within 0.5 % (solver slop on a settled stack is far
    // smaller). Checked for several iteration counts so the correction is not a tuned constant.
    for iters in [1usize, 2, 4, 8] {
        let mut w = PhysicsWorld::new();
        w.gravity = Vector::new(0.0, 0.0, -9.81);
        w.integration_parameters.dt = 1e-3;
        w.integration_parameters.num_solver_iterations = iters;
        let (_, _) = w.insert(
            RigidBodyBuilder::fixed(),
            ColliderBuilder::cuboid(1.0, 1.0, 0.1),
        );
        let m = 2.5f32;
        let (_, c) = w.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(0.0, 0.0, 0.2))
                .can_sleep(false),
            ColliderBuilder::cuboid(0.1, 0.1, 0.1).density(m / 0.008),
        );
        let mut sensor = ContactSensor::new(vec![c]);
        // The same sensor made by filling the public field of a default one reads the same.
        let mut filled = ContactSensor::default();
        filled.colliders.push(c);
        for _ in 0..2000 {
            w.step();
            sensor.after_step(&w.narrow_phase, &w.colliders, &w.integration_parameters);
            filled.after_step(&w.narrow_phase, &w.colliders, &w.integration_parameters);
        }
        assert_eq!(
            sensor.step_force(),
            filled.step_force(),
            "iters {iters}: a sensor whose colliders were set after construction"
        );
        let f = sensor.axial_force(&w.narrow_phase, &w.integration_parameters, Vector::Z);
        let f_step = sensor.step_axial_force(Vector::Z);
        let expect = -(m as f64) * 9.81; // the box pushes the floor down
        for (what, f) in [("steady-corrected", f), ("seed-subtracted", f_step)] {
            assert!(
                (f - expect).abs() < 0.005 * expect.abs(),
                "iters {iters}, {what}: {f} N vs {expect} N (corr {})",
                impulse_bias_correction(&w.integration_parameters)
            );
        }
    }
}

/// The reading of a transient: a free box (no gravity, no friction) flies into a fixed wall,
/// rests against it, then is pushed into it by a constant force. The only force on the box
/// besides the push is the wall's, so in every step the wall's impulse is the box's momentum
/// change minus the push's impulse: `−(m·Δv − F·Δt)` (an independent measure; the box's
/// velocity is Rapier's own state, f32). The seed-subtracted reading (`after_step`) must match
/// it in every step — the impact's first step, the step after it, and the steady push — to
/// 1e-4 of the step's largest impulse (f32 round-off of impulses and velocities summed over
/// four sub-steps, well above 1e-6 relative). The steady-corrected reading (`force`) is checked
/// to be the one that misses the impact (it reads the first step n/(n+1) low: the seed is 0
/// there), so that this test would fail on it.
#[test]
fn contact_sensor_reads_the_impulse_of_an_impact() {
    for iters in [1usize, 2, 4, 8] {
        let mut w = PhysicsWorld::new();
        w.gravity = Vector::ZERO;
        w.integration_parameters.dt = 1e-3;
        w.integration_parameters.num_solver_iterations = iters;
        let _wall = w.insert(
            RigidBodyBuilder::fixed().translation(Vector::new(0.05, 0.0, 0.0)),
            ColliderBuilder::cuboid(0.05, 1.0, 1.0).friction(0.0),
        );
        let m = 0.5f32;
        let (b, c) = w.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(-0.06, 0.0, 0.0))
                .linvel(Vector::new(0.5, 0.0, 0.0))
                .can_sleep(false),
            ColliderBuilder::cuboid(0.04, 0.04, 0.04)
                .mass(m)
                .friction(0.0),
        );
        let mut sensor = ContactSensor::new(vec![c]);
        let push = 10.0f64;
        let (mut v_prev, mut first_contact) = (0.5f64, None);
        let mut worst = 0.0f64;
        let mut largest = 0.0f64;
        for step in 0..200 {
            let f_push = if step >= 60 { push } else { 0.0 };
            if let Some(rb) = w.bodies.get_mut(b) {
                rb.reset_forces(true);
                rb.add_force(Vector::new(f_push as Real, 0.0, 0.0), true);
            }
            w.step();
            sensor.after_step(&w.narrow_phase, &w.colliders, &w.integration_parameters);
            let v = w.bodies[b].linvel().x as f64;
            let dt = w.integration_parameters.dt as f64;
            // The box pushes the wall along +x with the wall's impulse on the box reversed.
            let expect = -(m as f64 * (v - v_prev) - f_push * dt) / dt;
            v_prev = v;
            let got = sensor.step_axial_force(Vector::X);
            if first_contact.is_none() && expect.abs() > 1.0 {
                first_contact = Some((step, expect, got));
                let steady =
                    sensor.axial_force(&w.narrow_phase, &w.integration_parameters, Vector::X);
                let n = iters as f64;
                assert!(
                    (steady - expect * n / (n + 1.0)).abs() < 1e-3 * expect.abs(),
                    "iters {iters}: the steady-corrected reading of the impact's first step \
                     {steady} N is not n/(n+1) of {expect} N"
                );
            }
            worst = worst.max((got - expect).abs());
            largest = largest.max(expect.abs());
        }
        let (step, expect, got) = first_contact.expect("the box reaches the wall");
        assert!(step < 60, "iters {iters}: contact at step {step}");
        assert!(
            worst < 1e-4 * largest,
            "iters {iters}: worst step error {worst} N of {largest} N \
             (impact's first step: {got} N vs {expect} N)"
        );
    }
}

/// A cylinder whose barrel and rod are both free (no gravity, no anchor), joined by the
/// prismatic joint carrying the pneumatic force, at mid-stroke, 3 bar in both chambers, 1 ms.
fn free_floating_cylinder() -> (
    PhysicsWorld,
    PneumaticSystem,
    RigidBodyHandle,
    RigidBodyHandle,
) {
    use pneumatic_teleop::pneumatics::circuit::*;
    use pneumatic_teleop::pneumatics::params::Source;
    let mut w = PhysicsWorld::new();
    w.gravity = Vector::ZERO;
    w.integration_parameters.dt = 1e-3;
    let barrel = w.insert_body(
        RigidBodyBuilder::dynamic()
            .can_sleep(false)
            .additional_mass(1.5),
    );
    let rod = w.insert_body(
        RigidBodyBuilder::dynamic()
            .can_sleep(false)
            .additional_mass(0.2),
    );
    let joint = PrismaticJointBuilder::new(Vector::X)
        .limits([0.0, 0.275])
        .build();
    let jh = w.impulse_joints.insert(barrel, rod, joint, true);
    // Move the rod to mid-stroke.
    w.bodies[rod].set_translation(Vector::new(0.1375, 0.0, 0.0), true);
    let src = || Source::Derived("test");
    let spec = CircuitSpec {
        gas: Default::default(),
        reservoirs: vec![],
        nodes: vec![
            NodeSpec {
                name: "a".into(),
                extra_volume: Param::new(0.0, src()),
            },
            NodeSpec {
                name: "b".into(),
                extra_volume: Param::new(0.0, src()),
            },
        ],
        cylinders: vec![CylinderSpec::fpmc2013("c", "j", "a", "b").stroke(0.275)],
        valves: vec![],
        lines: vec![],
        sensors: vec![],
        controllers: vec![],
        initial_pressure: Some(3e5),
    };
    let net = Network::new(&spec).unwrap();
    let g = PrismaticForceGenerator::new(
        PrismaticJointHandle::Impulse(jh),
        0.0,
        &w.bodies,
        &w.impulse_joints,
        &w.multibody_joints,
    )
    .unwrap();
    let mut sys = PneumaticSystem::new(
        net,
        vec![g],
        &w.bodies,
        &w.impulse_joints,
        &w.multibody_joints,
    )
    .unwrap();
    // The network integrates over the exact 1 ms (Rapier's f32 dt rounds it).
    sys.set_step(1e-3);
    (w, sys, barrel, rod)
}

#[test]
fn action_equals_reaction_on_a_free_floating_cylinder() {
    // Barrel and rod both free (no gravity, no world anchor), joined by the prismatic joint
    // that carries the pneumatic force. Chamber 1 starts above chamber 2, so the force pushes
    // them apart. Internal forces only: total linear momentum stays zero (to f32 round-off of
    // the bodies' velocities), and the rod and barrel move in opposite directions.
    let (mut w, mut sys, barrel, rod) = free_floating_cylinder();
    // Raise chamber 1: double its gas mass.
    sys.state.node_mass[0] *= 2.0;
    for _ in 0..200 {
        sys.pre_step(
            &w.integration_parameters,
            &mut w.bodies,
            &mut w.impulse_joints,
            &mut w.multibody_joints,
        );
        // Explicit part: the rod's and barrel's user forces cancel exactly.
        let net_user = w.bodies[rod].user_force() + w.bodies[barrel].user_force();
        assert!(
            net_user.length() < 1e-4 * sys.pressure_force[0].abs() as f32,
            "{net_user:?}"
        );
        w.step();
        sys.post_step(&w.bodies, &w.impulse_joints, &w.multibody_joints);
    }
    let p_tot = w.bodies[rod].linvel() * w.bodies[rod].mass()
        + w.bodies[barrel].linvel() * w.bodies[barrel].mass();
    let p_rod = (w.bodies[rod].linvel() * w.bodies[rod].mass()).length();
    assert!(p_rod > 0.01, "the force must act: rod momentum {p_rod}");
    assert!(
        p_tot.length() < 1e-3 * p_rod,
        "net momentum {p_tot:?} vs rod {p_rod}"
    );
    assert!(w.bodies[rod].linvel().x > 0.0 && w.bodies[barrel].linvel().x < 0.0);
}

#[test]
fn post_step_integrated_over_a_step_pre_step_never_saw() {
    // Regression: pre_step read Rapier's f32 dt and post_step took the step again as an argument,
    // unchecked. Now the system holds it: the caller's exact step when it rounds to Rapier's dt
    // (1e-3, not f32(1e-3) = 1.0000000475e-3, so controller samples stay on step boundaries),
    // else Rapier's own dt.
    let (mut w, mut sys, _, _) = free_floating_cylinder();
    let step = |w: &mut PhysicsWorld, sys: &mut PneumaticSystem| {
        sys.pre_step(
            &w.integration_parameters,
            &mut w.bodies,
            &mut w.impulse_joints,
            &mut w.multibody_joints,
        );
        w.step();
        sys.post_step(&w.bodies, &w.impulse_joints, &w.multibody_joints);
    };
    step(&mut w, &mut sys);
    assert_eq!(sys.network_step(), 1e-3);
    let t0 = sys.state.time;
    step(&mut w, &mut sys);
    assert_eq!(sys.state.time - t0, 1e-3);
    // The world's step changes without telling the system: the network follows Rapier's.
    w.integration_parameters.dt = 2e-3;
    step(&mut w, &mut sys);
    assert_eq!(sys.network_step(), 2e-3f32 as f64);
}

const OBSTACLE_BASE: &str = r#"
rig = "../../urdf/teleop_5m.urdf"
duration = 6.0
physics_step = 0.001
"#;

fn run_text(text: &str) -> scenario::RunResult {
    let sc = Scenario::from_str(text, "inline.toml", &root().join("assets/scenarios")).unwrap();
    scenario::run(&sc, |_| {}).unwrap()
}

#[test]
fn spring_plate_steady_force_is_k_times_deflection() {
    // A plate on a spring k = 2000 N/m, pushed by the slave with a 6 N rod force. Steady: the
    // plate spring carries exactly the contact force, F = k·Δx_plate (Rapier's force-based
    // prismatic motor is an exact implicit spring at rest), and the operator feels F. The
    // plate's own displacement is used, not x_s: Rapier's contact compliance between the light
    // plate and the end effector sits in series and is not part of the spring. 1 %: the
    // contact-reading accuracy (see `contact_sensor_reads_resting_weight`) plus unsettled
    // transient in the averaging window.
    use pneumatic_teleop::scenario::Simulation;
    let k = 2000.0;
    let text = format!(
        "{OBSTACLE_BASE}[operator]\ndrive = \"rod_force\"\nprofile = {{ kind = \"ramp\", to = 6.0, duration = 2.0 }}\n[slave]\nmode = \"obstacles\"\nobstacles = [{{ kind = \"spring_plate\", position = 0.15, stiffness = {k}, damping = 20.0 }}]\n"
    );
    let sc = Scenario::from_str(&text, "inline.toml", &root().join("assets/scenarios")).unwrap();
    let mut sim = Simulation::new(&sc).unwrap();
    let plate = sim.obstacle_bodies()[0];
    let x0 = sim.world.bodies[plate].translation().x as f64;
    let mut row = sim.row();
    while sim.time < 6.0 {
        row = sim.step();
    }
    let dx = sim.world.bodies[plate].translation().x as f64 - x0;
    assert!(row.all_finite());
    assert!(
        (row.f_contact_n - 6.0).abs() < 0.01 * 6.0,
        "contact {} N",
        row.f_contact_n
    );
    assert!(
        (k * dx - row.f_contact_n).abs() < 0.01 * 6.0,
        "spring {} N from {dx} m vs contact {} N",
        k * dx,
        row.f_contact_n
    );
    assert!((row.f_hand_n - row.f_contact_n).abs() < 0.01 * 6.0);
}

#[test]
fn pushed_box_feels_coulomb_friction() {
    // A 2 kg box with μ = 0.3 on the floor, pushed by the slave while the hand moves at
    // constant speed. While sliding steadily the box needs μ·m·g = 5.886 N; the mean contact
    // force over the sliding phase must match it within 5 % (box acceleration is zero on
    // average; the rig friction β·v ≈ 0.007 N is negligible).
    let (m, mu) = (2.0, 0.3);
    let text = format!(
        "{OBSTACLE_BASE}[operator]\ndrive = \"hand_position\"\nprofile = {{ kind = \"ramp\", to = 0.25, start = 0.0, duration = 5.0 }}\n[slave]\nmode = \"obstacles\"\nobstacles = [{{ kind = \"box\", position = 0.15, mass = {m}, friction = {mu} }}]\n"
    );
    let r = run_text(&text);
    assert!(r.summary.bounded);
    let sliding: Vec<f64> = r
        .trace
        .iter()
        .filter(|row| row.t_s > 3.0 && row.t_s < 4.8 && row.v_slave_m_s > 1e-3)
        .map(|row| row.f_contact_n)
        .collect();
    assert!(
        sliding.len() > 500,
        "box must be pushed for a while ({} rows)",
        sliding.len()
    );
    let mean = sliding.iter().sum::<f64>() / sliding.len() as f64;
    let expect = mu * m * 9.81;
    assert!(
        (mean - expect).abs() < 0.05 * expect,
        "mean push {mean} N vs μmg {expect} N"
    );
}

#[test]
fn force_driven_hand_settles_on_its_muscle_force() {
    // Muscle force F_h = 5 N on the hand mass, slave against a wall, passive coupling
    // (controller off). Static equilibrium of the hand: it passes all of F_h to the master, and
    // the slave passes it to the wall (no flow, no velocity). 1 %: unsettled transient.
    // (With the controller on, this hand–master mode is lightly damped; see the closing note of
    // issue 2 — the inner loop's lag acts as negative damping on the floating hand mass.)
    let text = format!(
        "{OBSTACLE_BASE}[controller]\nenabled = false\n[operator]\ndrive = \"hand_force\"\nprofile = {{ kind = \"ramp\", to = 5.0, duration = 1.0 }}\n[slave]\nmode = \"obstacles\"\nobstacles = [{{ kind = \"wall\", position = 0.145 }}]\n"
    );
    let r = run_text(&text);
    let s = &r.summary.steady;
    assert!(
        (s.f_hand_n - 5.0).abs() < 0.01 * 5.0,
        "hand {} N",
        s.f_hand_n
    );
    assert!(
        (s.f_contact_n - 5.0).abs() < 0.01 * 5.0,
        "wall {} N",
        s.f_contact_n
    );
}

#[test]
fn world_mounted_barrels_are_fixed_bodies_and_carried_ones_stay_dynamic() {
    // Issue 17: a barrel held to the world by a fixed joint becomes a fixed body (no joint for
    // the solver to hold); one mounted on a moving carriage must stay dynamic, or its reaction
    // force (and the carriage's motion) would be lost.
    use pneumatic_teleop::rig::DEFAULT_RIG_URDF;
    let build = |urdf: &str| {
        let dir = std::env::temp_dir().join(format!("pt-carriage-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let rig = dir.join(format!("rig{}.urdf", urdf.len()));
        std::fs::write(&rig, urdf).unwrap();
        let text = format!(
            "rig = {:?}\nduration = 0.1\n[operator]\ndrive = \"rod_force\"\n\
             profile = {{ kind = \"hold\" }}\n[slave]\nmode = \"free\"\n",
            rig.display().to_string()
        );
        let sc = Scenario::from_str(&text, "carriage.toml", Path::new(".")).unwrap();
        pneumatic_teleop::scenario::Simulation::new(&sc).unwrap()
    };
    let sim = build(DEFAULT_RIG_URDF);
    for g in &sim.system().generators {
        assert!(
            sim.world.bodies[g.barrel].is_fixed(),
            "world-mounted barrel not fixed"
        );
        assert!(sim.world.bodies[g.rod].is_dynamic());
    }
    let carried = DEFAULT_RIG_URDF
        .replacen(
            "<link name=\"master_barrel\">",
            "<link name=\"carriage\">\n    <inertial><mass value=\"2.0\"/>\
             <inertia ixx=\"1e-3\" ixy=\"0\" ixz=\"0\" iyy=\"1e-3\" iyz=\"0\" izz=\"1e-3\"/>\
             </inertial>\n  </link>\n  <joint name=\"carriage_slide\" type=\"prismatic\">\n    \
             <origin xyz=\"0 0 0\" rpy=\"0 0 0\"/>\n    <parent link=\"world\"/>\n    \
             <child link=\"carriage\"/>\n    <axis xyz=\"0 0 1\"/>\n    \
             <limit lower=\"-0.1\" upper=\"0.1\" effort=\"100\" velocity=\"1\"/>\n  </joint>\n\n  \
             <link name=\"master_barrel\">",
            1,
        )
        .replacen(
            "<parent link=\"world\"/>\n    <child link=\"master_barrel\"/>",
            "<parent link=\"carriage\"/>\n    <child link=\"master_barrel\"/>",
            1,
        );
    assert!(carried.contains("carriage_slide") && carried.contains("<parent link=\"carriage\"/>"));
    let sim = build(&carried);
    let g = &sim.system().generators;
    assert!(
        sim.world.bodies[g[0].barrel].is_dynamic(),
        "carried barrel made fixed"
    );
    assert!(
        sim.world.bodies[g[1].barrel].is_fixed(),
        "slave barrel still world-mounted"
    );
}

/// Regression (found by issue 25's trim of the step): `add_force_at_point` adds a torque about
/// the body's centre of mass as well as the force, and `PneumaticSystem::pre_step` cleared the
/// forces alone (`reset_forces`), so on a rod whose centre of mass is off its axis every step's
/// torque stayed on the body and the user torque grew step after step. Now the user torque of
/// every rod, after any number of steps, is the moment of that step's forces alone: all of them
/// act along the axis at the rod's joint anchor, so it is `(anchor − com) × F_user`.
#[test]
fn rod_user_torque_was_never_reset_and_accumulated_over_steps() {
    let mut sc = Scenario::default_wall().unwrap();
    // The master rod's centre of mass 3 cm off its axis (its inertial origin is the rig's first
    // `0.2 0 0` origin); everything else as shipped.
    let rod_com = r#"<origin xyz="0.2 0 0" rpy="0 0 0"/>"#;
    assert!(pneumatic_teleop::rig::DEFAULT_RIG_URDF.contains(rod_com));
    let text = pneumatic_teleop::rig::DEFAULT_RIG_URDF.replacen(
        rod_com,
        r#"<origin xyz="0.2 0.03 0" rpy="0 0 0"/>"#,
        1,
    );
    sc.rig = pneumatic_teleop::rig::load_rig_str(&text, "off_axis_com.urdf").unwrap();
    let mut sim = scenario::Simulation::new(&sc).unwrap();
    let mut checked = 0;
    for step in 1..=400 {
        sim.step();
        if step % 100 != 0 {
            continue;
        }
        let w = &sim.world;
        for g in &sim.rig.system.generators {
            let s = g
                .sample(&w.bodies, &w.impulse_joints, &w.multibody_joints)
                .unwrap();
            let rb = &w.bodies[g.rod];
            let (f, t) = (rb.user_force(), rb.user_torque());
            let expected = (s.anchor - rb.center_of_mass()).cross(f);
            // f32 sums of a few force increments per step: round-off of order 1e-6·|r|·|F|;
            // 1e-4·|r|·|F| + 1e-9 N·m bounds it with room. One accumulated earlier step (the bug)
            // would be an error of order |r × F| itself.
            let r = (s.anchor - rb.center_of_mass()).length();
            let tol = 1e-4 * r * f.length() + 1e-9;
            assert!(
                (t - expected).length() <= tol,
                "step {step}: user torque {t:?}, moment of this step's forces {expected:?}"
            );
            if (s.anchor - rb.center_of_mass()).cross(s.axis).length() > 1e-3 {
                checked += 1;
            }
        }
    }
    // The off-axis rod was among those checked (4 checkpoints).
    assert!(checked >= 4, "off-axis rod checked {checked} times");
}
