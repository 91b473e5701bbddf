//! The run's energy balance (issue 14; `plugin/scenario/energy.rs`, `plugin/pneumatics/exergy.rs`)
//! against closed forms: a closed chamber stores exactly the work done on it (isothermal and
//! adiabatic), a valve delivers its reservoir's flow exergy and the throttle destroys
//! `ṁ·R·T·ln(P_s/P)`, the operator's work is the applied force times the rod's travel, a run's
//! dissipation is at least its viscous friction loss, and a run that creates energy stops.

use pneumatic_teleop::pneumatics::network::Workspace;
use pneumatic_teleop::pneumatics::thermal::ChamberThermal;
use pneumatic_teleop::pneumatics::{CircuitSpec, CylinderMotion, Network};
use pneumatic_teleop::scenario::{self, Scenario};
use std::f64::consts::PI;
use std::path::Path;

const KAPPA: f64 = 1.4;
const R: f64 = 287.05;
const T0: f64 = 293.15;
const P_AMB: f64 = 101_325.0;

use crate::common;

fn cylinder(thermal: ChamberThermal, p0: f64, valves: bool) -> CircuitSpec {
    common::one_cylinder(thermal, p0, valves)
}

#[test]
fn a_closed_cylinder_stores_exactly_the_work_done_on_it() {
    // No valves, no leaks: the gas exchanges energy only with the piston, and compression is
    // reversible both isothermally (heat at T_0 carries no exergy) and adiabatically (h = 0).
    // So X(x) − X(x_0) = −∫ (P_1 − P_2)·A dx in closed form: isothermal P_i = P_0·V_i0/V_i
    // gives ∫ P_1 dV_1 = P_0·V_10·ln(V_1/V_10); adiabatic P_i = P_0·(V_i0/V_i)^κ gives
    // P_0·V_10^κ·(V_1^(1−κ) − V_10^(1−κ))/(1 − κ). The network's masses (isothermal) or
    // temperatures (adiabatic) are RK4-integrated along a sine path, so the match is to the
    // integrator's accuracy: 1e-8 of the work (RK4 at 0.25 ms errs ≈ 1e-12 here).
    let p0 = 3e5;
    for (label, thermal) in [
        ("isothermal", ChamberThermal::Isothermal),
        ("adiabatic", ChamberThermal::energy(0.0)),
    ] {
        let spec = cylinder(thermal, p0, false);
        let cyl = spec.cylinders[0].clone();
        let net = Network::new(&spec).unwrap();
        assert_eq!(net.dead_state(), (P_AMB, T0), "no reservoir: ambient 1 atm");
        let (a, stroke, vd) = (cyl.area.value, cyl.stroke.value, cyl.dead_volume.value);
        let vol = |x: f64| (a * x + vd, a * (stroke - x) + vd);
        let xs = |t: f64| 0.1375 + 0.08 * (2.0 * PI * 0.7 * t).sin();
        let x0 = xs(0.0);
        let mut st = net.initial_state(None, &[x0]);
        let e0 = net.stored_exergy(&st, &[x0]);
        let dt = 1e-3;
        let mut x = x0;
        for k in 0..1500 {
            let x1 = xs((k + 1) as f64 * dt);
            net.advance(
                &mut st,
                &[CylinderMotion {
                    x0: x,
                    v: (x1 - x) / dt,
                }],
                dt,
            );
            x = x1;
        }
        let (v10, v20) = vol(x0);
        let (v1, v2) = vol(x);
        let gas_work = |vi0: f64, vi: f64| match label {
            "isothermal" => p0 * vi0 * (vi / vi0).ln(),
            _ => {
                p0 * vi0.powf(KAPPA) * (vi.powf(1.0 - KAPPA) - vi0.powf(1.0 - KAPPA))
                    / (1.0 - KAPPA)
            }
        };
        // Work done BY the gas: ∫P_1 dV_1 + ∫P_2 dV_2; stored exergy falls by it.
        let by_gas = gas_work(v10, v1) + gas_work(v20, v2);
        let dx = net.stored_exergy(&st, &[x]) - e0;
        // P_0·ΔV cancels (ΔV_1 = −ΔV_2), so ΔX = −by_gas.
        assert!(
            (dx + by_gas).abs() <= 1e-8 * by_gas.abs(),
            "{label}: ΔX = {dx} J, work on the gas = {} J",
            -by_gas
        );
        assert!(
            by_gas.abs() > 0.1,
            "{label}: a real compression ({by_gas} J)"
        );
    }
}

#[test]
fn a_valve_delivers_its_flow_exergy_and_the_throttle_destroys_rt_ln_ps_over_p() {
    // Piston held, both spools held open to the supply (voltage held, no controller), chambers
    // filling from 2 bar. Only the supply edges flow, so the delivered exergy is
    // ψ_s·Δm with ψ_s = R·T_0·ln(P_s/P_0), integrated with the same RK4 weights as the mass:
    // equal to 1e-10. At fixed volume an isothermal node's exergy rises by R·T_0·ln(P/P_0)
    // per kg, so the throttle destroys ṁ·R·T_0·ln(P_s/P): integrated independently by the
    // trapezoidal rule on 50 µs samples of the public valve flow and pressure (error
    // ≈ (Δt·λ)²/12 ≈ 1e-6 for the fill rate λ ≈ 20 1/s), matched to 1e-4.
    let spec = cylinder(ChamberThermal::Isothermal, 2e5, true);
    let net = Network::new(&spec).unwrap();
    let x = [0.1375];
    let mut st = net.initial_state(None, &x);
    st.voltage = vec![4.0, 4.0];
    // Let the spools open first (no flow is counted before tracking starts).
    net.advance(&mut st, &[CylinderMotion { x0: x[0], v: 0.0 }], 0.05);
    let mut ws = Workspace::new(&net);
    ws.track_exergy = true;
    let (m0, e0) = (net.total_mass(&st), net.stored_exergy(&st, &x));
    let ps = 701_325.0;
    let rt = R * T0;
    let loss_rate = |st: &pneumatic_teleop::pneumatics::NetworkState| -> f64 {
        (0..2)
            .map(|n| net.valve_flow(st, n, &x) * rt * (ps / net.node_pressure(st, n, &x)).ln())
            .sum()
    };
    let (dt, mut loss, mut r_prev) = (5e-5, 0.0, loss_rate(&st));
    for _ in 0..4000 {
        net.advance_with(&mut st, &[CylinderMotion { x0: x[0], v: 0.0 }], dt, &mut ws);
        let r = loss_rate(&st);
        loss += 0.5 * dt * (r_prev + r);
        r_prev = r;
    }
    let dm = net.total_mass(&st) - m0;
    assert!(dm > 0.0 && st.spools.iter().all(|s| s.x > 0.0));
    let psi = rt * (ps / P_AMB).ln();
    assert!(
        (ws.exergy_in - psi * dm).abs() <= 1e-10 * psi * dm,
        "{} J vs ψ·Δm = {} J",
        ws.exergy_in,
        psi * dm
    );
    let destroyed = ws.exergy_in - (net.stored_exergy(&st, &x) - e0);
    eprintln!(
        "delivered {} J, destroyed {destroyed} J, ∫ṁRT·ln(P_s/P) {loss} J",
        ws.exergy_in
    );
    assert!(
        (destroyed - loss).abs() <= 1e-4 * loss,
        "destroyed {destroyed} J vs ∫ṁ·RT·ln(P_s/P) = {loss} J"
    );
}

fn scenario_at(path: &str, step: Option<&str>) -> Scenario {
    let text = std::fs::read_to_string(path).unwrap();
    let text = match step {
        Some(s) => {
            let body: Vec<&str> = text
                .lines()
                .filter(|l| !l.starts_with("physics_step"))
                .collect();
            format!("physics_step = {s}\n{}", body.join("\n"))
        }
        None => text,
    };
    Scenario::from_str(&text, path, Path::new(path).parent().unwrap()).unwrap()
}

#[test]
fn a_passive_rig_at_a_30_ms_step_created_energy_and_said_bounded() {
    // Regression: the passive held ramp (controller off, the gas springs alone couple master and
    // slave) at physics_step = 0.03, inside the hand's stable step, created 13.5 J over 10 s —
    // 32 % of the 43 J its pistons and operator exchanged — while every state stayed in its
    // bounds, and summary.json said "bounded": true. Now the energy balance stops it, naming
    // the quantity, and the same scenario at 1 ms and 1/60 s stays bounded.
    let sc = scenario_at("assets/scenarios/held_ramp_passive_5m.toml", Some("0.03"));
    let r = scenario::run(&sc, |_| {}).unwrap();
    assert!(!r.summary.bounded);
    let d = r.summary.divergence.expect("a divergence record");
    assert_eq!(d.quantity, "energy", "{d:?}");
    assert!(
        d.value < 0.0 && d.bound.contains("dissipated energy"),
        "{d:?}"
    );
    assert!(r.summary.energy.margin_min_j < 0.0);
    for step in ["0.001", "0.0166666667"] {
        let sc = scenario_at("assets/scenarios/held_ramp_passive_5m.toml", Some(step));
        let r = scenario::run(&sc, |_| {}).unwrap();
        assert!(r.summary.bounded, "{step}: {:?}", r.summary.divergence);
    }
}

#[test]
fn shipped_scenarios_dissipate_at_1_ms_and_60_hz() {
    // Every element but the ports is passive, so D = W − ΔE ≥ 0 up to the lag bound; measured
    // margins are ≥ 0 with D itself above −1e-9 of the throughput. Scenarios: a wall, free
    // tracking, a spring plate (its spring's energy), a pushed box (its kinetic energy and
    // friction), the impedance sweep, the xyz gantry holding its z axis against gravity.
    for path in [
        "assets/scenarios/wall_5m.toml",
        "assets/scenarios/tracking_5m.toml",
        "assets/scenarios/soft_plate_5m.toml",
        "assets/scenarios/box_push_5m.toml",
        "assets/scenarios/impedance_5m.toml",
        "assets/scenarios/multi_axis/gantry_xyz_hold_5m.toml",
    ] {
        for step in [None, Some("0.0166666667")] {
            let r = scenario::run(&scenario_at(path, step), |_| {}).unwrap();
            let e = &r.summary.energy;
            assert!(
                r.summary.bounded,
                "{path} {step:?}: {:?}",
                r.summary.divergence
            );
            assert!(e.margin_min_j >= 0.0, "{path} {step:?}: {e:?}");
            assert!(
                e.terms.dissipated_j >= -1e-9 * e.throughput_j,
                "{path} {step:?}: {e:?}"
            );
        }
    }
}

#[test]
fn the_dissipation_is_at_least_the_viscous_friction_loss_and_the_operator_work_is_f_dx() {
    // A constant 20 N push on the master rod (rod_force drive, from t = 0) of the free-moving
    // 5 m rig: the operator's work is F·(x_m(T) − x_m(0)) (the load is constant over every
    // step and Rapier's sub-steps; the anchor positions are single precision: 1e-6 of the
    // travel). The rig dissipates at least the cylinders' viscous friction
    // Σ β·v² dt (trapezoidal on the per-step mean rates; valves, lines and the end stop
    // dissipate more), so D ≥ that loss·(1 − 1e-3) (1e-3: the quadrature of v² on 1 ms
    // steps of a motion with ≈ 10 ms time constants).
    let text = "rig = \"builtin:teleop_5m\"\nduration = 1.0\n[operator]\ndrive = \"rod_force\"\n\
                profile = { kind = \"hold\", value = 20.0 }\n[slave]\nmode = \"free\"\n";
    let sc = Scenario::from_str(text, "push.toml", Path::new(".")).unwrap();
    let r = scenario::run(&sc, |_| {}).unwrap();
    assert!(r.summary.bounded, "{:?}", r.summary.divergence);
    let tr = &r.trace;
    let travel = tr.last().unwrap().x_master_m - tr[0].x_master_m;
    let e = &r.summary.energy;
    let expect = 20.0 * travel;
    assert!(travel.abs() > 1e-3, "the rod moved ({travel} m)");
    assert!(
        (e.terms.operator_j - expect).abs() <= 1e-6 * expect.abs() + 1e-9,
        "W_op = {} J vs F·Δx = {expect} J",
        e.terms.operator_j
    );
    let net = Network::new(&sc.circuit).unwrap();
    let (beta_m, beta_s) = (net.cylinder_friction(0), net.cylinder_friction(1));
    let dt = r.summary.physics_step_s;
    let loss: f64 = tr
        .windows(2)
        .map(|w| {
            let f = |row: &pneumatic_teleop::scenario::trace::TraceRow| {
                beta_m * row.v_master_m_s.powi(2) + beta_s * row.v_slave_m_s.powi(2)
            };
            0.5 * dt * (f(&w[0]) + f(&w[1]))
        })
        .sum();
    assert!(loss > 0.0);
    eprintln!(
        "W_op {} J (F·Δx {expect} J), D {} J, friction loss {loss} J",
        e.terms.operator_j, e.terms.dissipated_j
    );
    assert!(
        e.terms.dissipated_j >= loss * (1.0 - 1e-3),
        "D = {} J below the friction loss {loss} J",
        e.terms.dissipated_j
    );
}
