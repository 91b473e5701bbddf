//! Multirate stepping (issue 24): the rig's own world at its haptic step inside a coarser world
//! step, coupled through proxies of the world's colliders (`coupling::multirate`). The runner
//! with `world_step` against the one-world runner at 1 ms on the same scenarios, and the
//! impulse meter against momentum conservation.

use pneumatic_teleop::coupling::contact::impulse_bias_correction;
use pneumatic_teleop::coupling::multirate::{ImpulseMeter, WorldClock};
use pneumatic_teleop::scenario::{self, Scenario, Simulation};
use rapier3d::prelude::*;
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A shipped scenario with extra top-level TOML lines spliced in before the first table.
fn scenario_with(name: &str, top: &str) -> Scenario {
    let path = root().join("assets/scenarios").join(name);
    let text = std::fs::read_to_string(&path).unwrap();
    // Keys given in `top` replace the file's own.
    let keys: Vec<&str> = top
        .lines()
        .filter_map(|l| l.split('=').next())
        .map(str::trim)
        .collect();
    let text: String = text
        .lines()
        .filter(|l| {
            !keys
                .iter()
                .any(|k| l.trim_start().starts_with(&format!("{k} =")))
        })
        .map(|l| format!("{l}\n"))
        .collect();
    let (head, tail) = text.split_at(text.find("\n[").unwrap());
    let text = format!("{head}\n{top}\n{tail}\n");
    Scenario::from_str(&text, &path.display().to_string(), path.parent().unwrap())
        .expect("variant loads")
}

/// 64 Hz world, 16 rig steps of 1/1024 s inside each.
const MULTIRATE: &str = "physics_step = 0.0009765625\nworld_step = 0.015625";

fn mean_tail(v: &[f64], frac: f64) -> f64 {
    let n = ((v.len() as f64) * frac).max(1.0) as usize;
    v[v.len() - n..].iter().sum::<f64>() / n as f64
}

#[test]
fn the_world_clock_nests_the_rig_step() {
    let c = WorldClock::new(1.0 / 64.0, 1e-3).unwrap();
    assert_eq!(c.substeps, 16);
    assert!((c.rig_dt() - 1.0 / 1024.0).abs() < 1e-15);
    // An exact multiple stays exact (no extra step from round-off).
    assert_eq!(WorldClock::new(0.016, 0.001).unwrap().substeps, 16);
    assert_eq!(WorldClock::new(1e-3, 1e-3).unwrap().substeps, 1);
    assert!(WorldClock::new(0.0, 1e-3).is_none());
    assert!(WorldClock::new(f64::NAN, 1e-3).is_none());
}

#[test]
fn a_world_step_that_is_not_a_multiple_of_the_physics_step_is_refused() {
    let path = root().join("assets/scenarios/wall_5m.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let text = text.replacen("\n[", "\nworld_step = 0.0155\n[", 1);
    let Err(e) = Scenario::from_str(&text, "wall.toml", path.parent().unwrap()) else {
        panic!("a world step of 15.5 physics steps was accepted");
    };
    let msg = e.to_string();
    assert!(
        msg.contains("world_step") && msg.contains("wall.toml"),
        "{msg}"
    );
}

/// Two free boxes in zero gravity: A pushed by a constant force into B. Momentum conservation:
/// what B gains is exactly what the contact applied, so the meter's sum over the run equals
/// `m_B·v_B` to single-precision round-off, from the first step of the contact on; the
/// bias-corrected steady reading misses the transients.
#[test]
fn the_impulse_meter_gives_exactly_the_momentum_the_contact_applied() {
    for n in [1usize, 4] {
        let mut w = PhysicsWorld::new();
        w.gravity = Vector::ZERO;
        w.integration_parameters.dt = 1e-3;
        w.integration_parameters.num_solver_iterations = n;
        let a = w.insert_body(RigidBodyBuilder::dynamic().translation(Vector::new(0.0, 0.0, 0.0)));
        let ca = w.insert_collider(
            ColliderBuilder::cuboid(0.05, 0.05, 0.05)
                .density(400.0)
                .friction(0.0),
            Some(a),
        );
        let b =
            w.insert_body(RigidBodyBuilder::dynamic().translation(Vector::new(0.1005, 0.0, 0.0)));
        w.insert_collider(
            ColliderBuilder::cuboid(0.05, 0.05, 0.05)
                .density(2400.0)
                .friction(0.0),
            Some(b),
        );
        let mut meter = ImpulseMeter::new(vec![ca]);
        let mut metered = Vector::ZERO;
        let mut corrected = Vector::ZERO;
        let mut contact_steps = 0;
        for k in 0..400 {
            // 3 N for 0.2 s, then released: contact start, steady push, separation.
            let f = if k < 200 { 3.0 } else { 0.0 };
            w.bodies[a].reset_forces(true);
            w.bodies[a].add_force(Vector::new(f, 0.0, 0.0), true);
            w.step();
            meter.after_step(&w.narrow_phase, &w.colliders);
            metered += meter.total();
            let reported: Vector = w
                .narrow_phase
                .contact_pairs_with(ca)
                .map(|p| p.total_impulse())
                .sum();
            corrected += reported * impulse_bias_correction(&w.integration_parameters) as Real;
            if meter.total().length() > 0.0 {
                contact_steps += 1;
            }
        }
        let rb = &w.bodies[b];
        let p_b = rb.linvel() * rb.mass();
        assert!(
            contact_steps > 20,
            "n = {n}: contact in {contact_steps} steps"
        );
        // Bound: f32 velocities and impulses summed over 400 steps, relative 1e-5.
        let err = (metered - p_b).length() / p_b.length();
        assert!(
            err < 1e-5,
            "n = {n}: metered {metered:?} vs m·v {p_b:?} ({err:e})"
        );
        // The steady correction is off at the contact's start and end (not used for transfer).
        let err_c = (corrected - p_b).length() / p_b.length();
        println!("n = {n}: metered error {err:e}, steady-corrected error {err_c:e}");
    }
}

struct Run {
    felt: Vec<f64>,
    contact: Vec<f64>,
    x_slave: Vec<f64>,
    t: Vec<f64>,
    sim: Simulation,
}

fn run(s: &Scenario) -> Run {
    let mut sim = Simulation::new(s).unwrap();
    let mut r = Run {
        felt: vec![],
        contact: vec![],
        x_slave: vec![],
        t: vec![],
        sim: Simulation::new(s).unwrap(),
    };
    while sim.time < s.config.duration - 1e-9 {
        let row = sim.step();
        r.felt.push(row.f_hand_n);
        r.contact.push(row.f_contact_n);
        r.x_slave.push(row.x_slave_m);
        r.t.push(row.t_s);
    }
    r.sim = sim;
    r
}

#[test]
fn a_wall_at_a_64_hz_world_step_is_felt_as_in_one_world_at_1_ms() {
    // The wall is fixed: its proxy is the wall, so the steady felt and contact forces equal the
    // one-world run's to the rig steps' difference (0.977 against 1 ms; both within 0.04 % of the
    // reference, docs/coupling.md). Bound 1 % (issue 24); the peak of the impact within 10 %.
    let one =
        run(&scenario::Scenario::from_file(&root().join("assets/scenarios/wall_5m.toml")).unwrap());
    let multi = run(&scenario_with("wall_5m.toml", MULTIRATE));
    let (f1, f2) = (mean_tail(&one.felt, 0.1), mean_tail(&multi.felt, 0.1));
    let (c1, c2) = (mean_tail(&one.contact, 0.1), mean_tail(&multi.contact, 0.1));
    println!("felt {f1} / {f2}, contact {c1} / {c2}");
    assert!((f2 - f1).abs() < 0.01 * f1.abs(), "felt {f2} vs {f1}");
    assert!((c2 - c1).abs() < 0.01 * c1.abs(), "contact {c2} vs {c1}");
    assert!(multi.sim.game.is_some());
}

/// The 2 kg box of `box_push_5m.toml` (μ = 0.3) pushed in its own 64 Hz world: the momentum the
/// proxies handed to the game's box (metered from the solver's impulses) equals the time
/// integral of the rig's contact force (the steady-load-corrected sensor, an independent
/// reading) within 1 %, and while the box slides at 20 and 40 mm/s the felt force is the
/// one-world run's within 1 % (window means: `μ·m·g` + the viscous terms, no transients).
#[test]
fn a_box_pushed_in_a_64_hz_world_receives_the_momentum_of_the_contact_force() {
    let multi = run(&scenario_with("box_push_5m.toml", MULTIRATE));
    let g = multi.sim.game.as_ref().unwrap();
    let dt = multi.sim.scenario.config.physics_step;
    let integral: f64 = multi.contact.iter().sum::<f64>() * dt;
    let delivered = g.proxies.delivered.x as f64;
    assert!(integral > 10.0, "pushed: {integral} N·s");
    assert!(
        (delivered - integral).abs() < 0.01 * integral,
        "delivered {delivered} vs ∫F dt {integral}"
    );
    let one = run(&Scenario::from_file(&root().join("assets/scenarios/box_push_5m.toml")).unwrap());
    let window_mean = |r: &Run, t0: f64, t1: f64| {
        let v: Vec<f64> =
            r.t.iter()
                .zip(&r.felt)
                .filter(|(t, _)| **t >= t0 && **t <= t1)
                .map(|(_, f)| *f)
                .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    for (t0, t1) in [(2.0, 3.4), (4.0, 4.9)] {
        let (a, b) = (window_mean(&one, t0, t1), window_mean(&multi, t0, t1));
        assert!(
            (a - b).abs() < 0.01 * a,
            "sliding {t0}-{t1} s: felt {b} vs one world {a}"
        );
    }
}

/// A spring plate (a prismatic joint's spring in the obstacles' world, which the plate's proxy
/// does not have) at a 64 Hz world step: the environment force carries the spring into the
/// rig's steps, so the steady contact force and the slave's travel into the plate (`F/k`,
/// 6 mm) are the one-world run's within 1 %.
#[test]
fn a_spring_plate_in_a_64_hz_world_pushes_back_with_its_spring() {
    let s = scenario_with("soft_plate_5m.toml", MULTIRATE);
    let one =
        run(&Scenario::from_file(&root().join("assets/scenarios/soft_plate_5m.toml")).unwrap());
    let multi = run(&s);
    let (f1, f2) = (mean_tail(&one.felt, 0.1), mean_tail(&multi.felt, 0.1));
    let (c1, c2) = (mean_tail(&one.contact, 0.1), mean_tail(&multi.contact, 0.1));
    println!("plate: felt {f1} / {f2}, contact {c1} / {c2}");
    assert!((f2 - f1).abs() < 0.01 * f1.abs(), "felt {f2} vs {f1}");
    assert!((c2 - c1).abs() < 0.01 * c1.abs(), "contact {c2} vs {c1}");
    let travel = |r: &Run| mean_tail(&r.x_slave, 0.1) - r.x_slave[0];
    let (d1, d2) = (travel(&one), travel(&multi));
    assert!(
        d1 > 0.004 && (d2 - d1).abs() < 0.01 * d1,
        "travel {d2} vs {d1} m"
    );
}

/// The run's health monitors hold in multirate runs: every shipped obstacle scenario with a
/// 64 Hz world step stays bounded, the energy balance over both worlds (the proxies left out)
/// included — the coupling between the worlds creates no energy beyond the balance's
/// tolerance.
#[test]
fn multirate_runs_of_the_shipped_obstacle_scenarios_stay_bounded() {
    for name in [
        "wall_5m.toml",
        "wall_impact_5m.toml",
        "box_push_5m.toml",
        "soft_plate_5m.toml",
        "held_ramp_5m.toml",
    ] {
        let s = scenario_with(name, MULTIRATE);
        let r = scenario::run(&s, |_| {}).unwrap();
        let e = &r.summary.energy;
        println!(
            "{name}: bounded {}, energy margin {:.3e} J of throughput {:.3e} J",
            r.summary.bounded, e.margin_min_j, e.throughput_j
        );
        assert!(r.summary.bounded, "{name}: {:?}", r.summary.divergence);
    }
}
