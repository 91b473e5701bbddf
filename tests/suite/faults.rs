//! Fault modes (issue 7): each fault is a scenario option; each test states what must hold and
//! takes its expected value from physics or from the same scenario without the fault.

use pneumatic_teleop::scenario::config::{Fault, FaultKind};
use pneumatic_teleop::scenario::{self, RunResult, Scenario, TraceRow};
use pneumatic_teleop::transparency::steady::{tracking_error, window_mean};
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn scenario(name: &str) -> Scenario {
    Scenario::from_file(&root().join("assets/scenarios").join(name)).expect("loads")
}

fn run(sc: &Scenario) -> RunResult {
    scenario::run(sc, |_| {}).expect("runs")
}

fn without_faults(sc: &Scenario) -> Scenario {
    let mut s = sc.clone();
    s.config.faults.clear();
    s
}

fn faults_at(rows: &[TraceRow], t: f64) -> f64 {
    rows.iter().find(|r| r.t_s >= t).unwrap().faults_active
}

fn supply_and_exhaust(sc: &Scenario) -> (f64, f64) {
    let p: Vec<f64> = sc
        .circuit
        .reservoirs
        .iter()
        .map(|r| r.pressure.value)
        .collect();
    (
        p.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        p.iter().cloned().fold(f64::INFINITY, f64::min),
    )
}

#[test]
fn controller_failure_mid_contact_keeps_the_felt_force_passively() {
    // At the failure the state is a no-flow equilibrium; centred spools trap it, so the force
    // stays (0.5 %: settling of the ramp's transient), felt = contact (1 %, steady
    // transparency), and it does not oscillate (std < 0.5 % of the force).
    let sc = scenario("fault_controller_failure_5m.toml");
    let r = run(&sc);
    assert!(r.summary.bounded);
    let before = window_mean(&r.trace, 2.8, 3.0, |r| r.f_hand_n);
    let after = window_mean(&r.trace, 4.5, 5.0, |r| r.f_hand_n);
    let contact = window_mean(&r.trace, 4.5, 5.0, |r| r.f_contact_n);
    assert!(
        (after - before).abs() < 0.005 * before,
        "{before} → {after} N"
    );
    assert!(
        (after - contact).abs() < 0.01 * contact,
        "felt {after} vs {contact}"
    );
    let sd = window_mean(&r.trace, 4.5, 5.0, |r| (r.f_hand_n - after).powi(2)).sqrt();
    assert!(sd < 0.005 * after, "std {sd} N");
    assert_eq!(faults_at(&r.trace, 2.9), 0.0);
    assert_eq!(faults_at(&r.trace, 3.1), 1.0);
    assert_eq!(r.summary.faults[0].kind, "controller_failure");
}

#[test]
fn supply_loss_stays_bounded_and_recovers_to_the_fault_free_equilibrium() {
    // With the supply vented the valves can only vent: pressures stay within [exhaust, supply]
    // (the 10 mm push compresses a chamber by < 20 %, not enough to exceed supply from ≈ 5 bar).
    // After recovery the controller's equilibrium is unique for the hand position
    // (F = K_s·(x_m − x_s) = k_h·(x_h − x_m), slave at the wall), so the final force equals the
    // fault-free run's within 0.5 % (settling), and felt = contact within 1 %.
    let sc = scenario("fault_supply_loss_5m.toml");
    let (ps, pt) = supply_and_exhaust(&sc);
    let r = run(&sc);
    let clean = run(&without_faults(&sc));
    assert!(r.summary.bounded);
    assert!(
        r.summary.min_pressure_pa >= pt,
        "min {} Pa",
        r.summary.min_pressure_pa
    );
    assert!(
        r.summary.max_pressure_pa <= ps,
        "max {} Pa",
        r.summary.max_pressure_pa
    );
    // The fault did something: the felt force departs from the fault-free run while it lasts.
    let dev = r
        .trace
        .iter()
        .zip(&clean.trace)
        .filter(|(a, _)| a.t_s > 3.0 && a.t_s < 4.0)
        .map(|(a, b)| (a.f_hand_n - b.f_hand_n).abs())
        .fold(0.0, f64::max);
    assert!(dev > 1.0, "supply loss had no effect ({dev} N)");
    let f = window_mean(&r.trace, 6.5, 7.0, |r| r.f_hand_n);
    let f0 = window_mean(&clean.trace, 6.5, 7.0, |r| r.f_hand_n);
    let c = window_mean(&r.trace, 6.5, 7.0, |r| r.f_contact_n);
    assert!(
        (f - f0).abs() < 0.005 * f0,
        "after recovery {f} N vs fault-free {f0} N"
    );
    assert!((f - c).abs() < 0.01 * c, "felt {f} vs contact {c}");
    assert_eq!(faults_at(&r.trace, 3.5), 1.0);
    assert_eq!(faults_at(&r.trace, 4.5), 0.0);
}

#[test]
fn leak_flow_shows_as_the_laminar_line_drop_between_felt_and_contact() {
    // A leak in slave chamber 1 draws a steady flow through line 2 (the controller makes it up
    // at the master). Steady: the leak's ISO 6358 flow at P_s1 (choked here: P_a/P_s1 < b),
    // ṁ = C_l·ρ_0·P_s1·sqrt(T_0/T), runs through line 2 with the Hagen–Poiseuille drop
    // ΔP = 32·μ·L·ṁ/(ρ·A·D²), and since line 1 carries no flow,
    // F_hand − F_contact = A_p·ΔP (docs/model.md: the same pressure difference acts on both pistons
    // but for the line drops). 2 %: the drop uses the mean line density (0.1 % from P_s1) and
    // the contact reading (≈ 0.1 %).
    let sc = scenario("fault_leak_5m.toml");
    let FaultKind::Leak { conductance, .. } = sc.config.faults[0].kind else {
        panic!("leak")
    };
    let r = run(&sc);
    assert!(r.summary.bounded);
    let (t0, t1) = (5.0, 6.0);
    let ps1 = window_mean(&r.trace, t0, t1, |r| r.p_s1_pa);
    let g = &sc.circuit.gas;
    let (_, pa) = supply_and_exhaust(&sc);
    assert!(pa / ps1 < 0.3, "choked");
    let mdot = conductance * g.rho0.value * ps1 * (g.t0.value / g.temperature.value).sqrt();
    let line = sc.circuit.lines.iter().find(|l| l.to == "s1").unwrap();
    let a = std::f64::consts::PI * line.diameter.value * line.diameter.value / 4.0;
    let rho = ps1 / g.rt();
    let drop = 32.0 * g.viscosity.value * line.length.value * mdot
        / (rho * a * line.diameter.value * line.diameter.value);
    let expect = sc.circuit.cylinders[0].area.value * drop;
    let fh = window_mean(&r.trace, t0, t1, |r| r.f_hand_n);
    let fc = window_mean(&r.trace, t0, t1, |r| r.f_contact_n);
    assert!(expect > 0.1, "the leak must be visible ({expect} N)");
    assert!(
        ((fh - fc) - expect).abs() < 0.02 * expect,
        "felt − contact {} N vs A_p·ΔP_line {expect} N",
        fh - fc
    );
    // The line flow in the trace is the leak flow (line 2 runs master → slave).
    let q = window_mean(&r.trace, t0, t1, |r| r.mdot_l2_kg_s);
    assert!(
        (q - mdot).abs() < 0.01 * mdot,
        "line flow {q} vs leak {mdot} kg/s"
    );
}

#[test]
fn stuck_spool_stays_bounded_and_tracking_recovers() {
    // Valve 1 sticks 20 % open towards supply for 1.5 s during free tracking. Its chamber fills
    // towards supply (no higher: the valve only connects to supply) and the slave is pushed off;
    // after the spool frees, the extra gas drains back (through the line and the valve; the
    // master side recovers at once, the slave side slowly: the mean error over 2.5 s windows
    // falls by ≈ 2.5× per window, measured step-converged at 1 and 0.25 ms), so the run is
    // extended to 20 s and the tracking error over the last whole periods (17.5–20 s) must
    // return to the fault-free run's (10 %), and fall window by window until then.
    // (Before issue 12 the coupling's numerical damping made the recovery look complete by 8 s;
    // the old scheme at 0.1 ms already gives 3× the error it gave at 1 ms there.)
    let mut sc = scenario("fault_stuck_spool_5m.toml");
    sc.config.duration = 20.0;
    let (ps, pt) = supply_and_exhaust(&sc);
    let r = run(&sc);
    let clean = run(&without_faults(&sc));
    assert!(r.summary.bounded);
    assert!(r.summary.min_pressure_pa >= pt && r.summary.max_pressure_pa <= ps);
    let stuck: Vec<&TraceRow> = r
        .trace
        .iter()
        .filter(|x| x.t_s > 2.61 && x.t_s < 4.09)
        .collect();
    assert!(stuck
        .iter()
        .all(|x| x.spool_1 == 0.2 && x.faults_active == 1.0));
    let during = tracking_error(&r.trace, 2.6, 4.1, 1e-3);
    let base = tracking_error(&clean.trace, 2.6, 4.1, 1e-3);
    assert!(
        during.max_abs_m > 10.0 * base.max_abs_m,
        "the fault must disturb tracking"
    );
    let windows: Vec<f64> = [5.0, 7.5, 10.0, 12.5, 15.0]
        .iter()
        .map(|&a| tracking_error(&r.trace, a, a + 2.5, 1e-3).mean_abs_m)
        .collect();
    assert!(
        windows.windows(2).all(|w| w[1] < w[0]),
        "recovery must be monotone: {windows:?}"
    );
    let after = tracking_error(&r.trace, 17.5, 20.0, 1e-3);
    let ref_after = tracking_error(&clean.trace, 17.5, 20.0, 1e-3);
    assert!(
        (after.mean_abs_m - ref_after.mean_abs_m).abs() < 0.1 * ref_after.mean_abs_m,
        "after recovery {} mm vs fault-free {} mm",
        after.mean_abs_m * 1e3,
        ref_after.mean_abs_m * 1e3
    );
}

#[test]
fn sensor_bias_noise_and_dropout_act_as_modelled() {
    // Slave held, 10 N on the master. Bias b on the master sensor: the controller's steady
    // state K_s·(x_m + b − x_s) = F moves the master by exactly −b (2 %: settling). Noise (σ =
    // 0.05 mm, zero mean): the mean position stays within σ of the biased one, and the run
    // stays bounded. Dropout of the slave sensor: the held slave does not move, so holding its
    // last reading changes nothing (0.01 mm); the trace counts 3 faults during it.
    let sc = scenario("fault_sensors_5m.toml");
    let b = sc
        .config
        .faults
        .iter()
        .find_map(|f| match &f.kind {
            FaultKind::SensorBias { bias, .. } => Some(*bias),
            _ => None,
        })
        .unwrap();
    let r = run(&sc);
    assert!(r.summary.bounded);
    let x = |a: f64, c: f64| window_mean(&r.trace, a, c, |r| r.x_master_m);
    let shift = x(4.5, 5.0) - x(2.5, 3.0);
    assert!(
        (shift + b).abs() < 0.02 * b,
        "shift {shift} m vs −b = {}",
        -b
    );
    assert!(
        (x(5.5, 7.0) - x(4.5, 5.0)).abs() < 5e-5,
        "noise moved the mean"
    );
    assert!(
        (x(7.0, 7.5) - x(6.5, 7.0)).abs() < 1e-5,
        "dropout of a held sensor"
    );
    assert_eq!(faults_at(&r.trace, 7.2), 3.0);
    assert_eq!(faults_at(&r.trace, 8.0), 2.0);
    assert_eq!(r.summary.faults.len(), 3);
    // Noise is seeded: a second run is bitwise identical.
    let r2 = run(&sc);
    assert!(r
        .trace
        .iter()
        .zip(&r2.trace)
        .all(|(a, c)| a.values().map(f64::to_bits) == c.values().map(f64::to_bits)));
}

#[test]
fn fault_names_and_values_are_checked_with_the_key() {
    let base = std::fs::read_to_string(root().join("assets/scenarios/fault_leak_5m.toml")).unwrap();
    let dir = root().join("assets/scenarios");
    let cases = [
        ("node = \"s1\"", "node = \"s9\"", "faults[0].node"),
        (
            "conductance = 5e-10",
            "conductance = -1.0",
            "faults[0].conductance",
        ),
        ("at = 3.0", "at = nan", "faults[0].at"),
        (
            "kind = \"leak\"",
            "kind = \"meteor\"",
            "unknown variant `meteor`",
        ),
    ];
    for (from, to, key) in cases {
        let text = base.replace(from, to);
        let e = Scenario::from_str(&text, "faulty.toml", &dir)
            .unwrap_err()
            .to_string();
        assert!(e.contains("faulty.toml") && e.contains(key), "{to}: {e}");
    }
}

/// `sc` with `faults` (kind, start [s], duration [s]) in place of its own.
fn with_faults(sc: &Scenario, faults: &[(FaultKind, f64, f64)]) -> Scenario {
    let mut s = sc.clone();
    s.config.faults = faults
        .iter()
        .map(|(kind, at, d)| Fault {
            at: *at,
            duration: Some(*d),
            kind: kind.clone(),
        })
        .collect();
    s
}

/// The bits of every trace column but the last (`faults_active`, which counts instances) of the
/// rows with `t` in `[a, b)`.
fn bits(rows: &[TraceRow], a: f64, b: f64) -> Vec<Vec<u64>> {
    rows.iter()
        .filter(|r| r.t_s >= a && r.t_s < b)
        .map(|r| r.values()[..18].iter().map(|v| v.to_bits()).collect())
        .collect()
}

#[test]
fn overlapping_controller_failures_act_as_one_failure_over_their_union() {
    // Free tracking (the controller matters at every instant). Failures [1, 3] and [2, 4]: the
    // controller is off while either is, so the run is the run of one failure [1, 4] bit for
    // bit (the same calls in the same order; only the instance count differs), and not the run
    // of [1, 3] alone (the first end must not switch the controller back on).
    let sc = scenario("tracking_5m.toml");
    let mut sc = with_faults(&sc, &[]);
    sc.config.duration = 5.0;
    let cf = || FaultKind::ControllerFailure;
    let two = run(&with_faults(&sc, &[(cf(), 1.0, 2.0), (cf(), 2.0, 2.0)]));
    let one = run(&with_faults(&sc, &[(cf(), 1.0, 3.0)]));
    let first = run(&with_faults(&sc, &[(cf(), 1.0, 2.0)]));
    assert_eq!(bits(&two.trace, 0.0, 5.0), bits(&one.trace, 0.0, 5.0));
    assert_ne!(bits(&two.trace, 3.0, 5.0), bits(&first.trace, 3.0, 5.0));
    assert_eq!(faults_at(&two.trace, 1.5), 1.0);
    assert_eq!(faults_at(&two.trace, 2.5), 2.0);
    assert_eq!(faults_at(&two.trace, 3.5), 1.0);
    assert_eq!(faults_at(&two.trace, 4.5), 0.0);
}

#[test]
fn overlapping_leaks_add_their_conductances() {
    // Leaks of C on s1 over [3, 5) and [4, 6). Before the second starts the run is the single
    // leak's, bit for bit. Over the overlap the node sees one orifice of 2C, and after it one of
    // C again: the run equals the one of three back-to-back single leaks C [3, 4), 2C [4, 5),
    // C [5, 6) bit for bit (C + C = 2C exactly in binary floating point, and one orifice of the
    // sum is what the composition builds). The second leak does something (the overlap differs
    // from the single leak's run) and outlives the first (after 5 s the run differs from the
    // run of the first leak alone). faults_active counts 2 in the overlap.
    let sc = scenario("fault_leak_5m.toml");
    let FaultKind::Leak { conductance: c, .. } = sc.config.faults[0].kind.clone() else {
        panic!("leak")
    };
    let leak = |g: f64| FaultKind::Leak {
        node: "s1".into(),
        conductance: g,
        critical_ratio: None,
    };
    let two = run(&with_faults(
        &sc,
        &[(leak(c), 3.0, 2.0), (leak(c), 4.0, 2.0)],
    ));
    let single = run(&with_faults(&sc, &[(leak(c), 3.0, 3.0)]));
    let first = run(&with_faults(&sc, &[(leak(c), 3.0, 2.0)]));
    let pieces = run(&with_faults(
        &sc,
        &[
            (leak(c), 3.0, 1.0),
            (leak(2.0 * c), 4.0, 1.0),
            (leak(c), 5.0, 1.0),
        ],
    ));
    assert_eq!(bits(&two.trace, 0.0, 4.0), bits(&single.trace, 0.0, 4.0));
    assert_eq!(bits(&two.trace, 0.0, 6.0), bits(&pieces.trace, 0.0, 6.0));
    assert_ne!(bits(&two.trace, 4.5, 5.0), bits(&single.trace, 4.5, 5.0));
    assert_ne!(bits(&two.trace, 5.5, 6.0), bits(&first.trace, 5.5, 6.0));
    assert_eq!(faults_at(&two.trace, 3.5), 1.0);
    assert_eq!(faults_at(&two.trace, 4.5), 2.0);
    assert_eq!(faults_at(&two.trace, 5.5), 1.0);
}

#[test]
fn overlapping_supply_losses_take_the_lowest_pressure() {
    // Supply losses to 3 bar over [3, 5) and 2 bar over [4, 6): while both act the valves see
    // the lower, so the run equals the one of 3 bar over [3, 4) then 2 bar over [4, 6) bit for
    // bit (the same supply pressure at every step), and not the run of the first alone.
    let sc = scenario("fault_supply_loss_5m.toml");
    let loss = |p: f64| FaultKind::SupplyLoss { pressure: Some(p) };
    let two = run(&with_faults(
        &sc,
        &[(loss(3e5), 3.0, 2.0), (loss(2e5), 4.0, 2.0)],
    ));
    let pieces = run(&with_faults(
        &sc,
        &[(loss(3e5), 3.0, 1.0), (loss(2e5), 4.0, 2.0)],
    ));
    let first = run(&with_faults(&sc, &[(loss(3e5), 3.0, 2.0)]));
    assert_eq!(bits(&two.trace, 0.0, 7.0), bits(&pieces.trace, 0.0, 7.0));
    assert_ne!(bits(&two.trace, 4.0, 5.0), bits(&first.trace, 4.0, 5.0));
    assert_eq!(faults_at(&two.trace, 4.5), 2.0);
}
