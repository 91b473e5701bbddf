//! The linearised model (analysis): exact Jacobians, closed-form steady states, and agreement
//! with the nonlinear Rapier simulation. Expected values come from closed-form physics
//! (docs/model.md) or from an independent computation (finite differences, the nonlinear run).

use pneumatic_teleop::analysis::loops::{held_stiffness, tracking_bandwidth, STABILITY_TOL};
use pneumatic_teleop::analysis::map::phase_margin_map;
use pneumatic_teleop::analysis::{self, RigPlant, Timing};
use pneumatic_teleop::scenario::{self, Scenario};
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The 5 m rig, hand-held master, free slave, with extra TOML lines.
fn rig_scenario(extra_top: &str, extra_tables: &str) -> Scenario {
    let text = format!(
        "rig = \"../../urdf/teleop_5m.urdf\"\nduration = 1.0\n{extra_top}\n\
         [operator]\ndrive = \"hand_position\"\nprofile = {{ kind = \"hold\" }}\n{extra_tables}\n"
    );
    let base = root().join("assets/scenarios");
    Scenario::from_str(&text, "test.toml", &base).expect("scenario loads")
}

#[test]
fn dual_number_jacobian_matches_central_differences() {
    // Independent check of A = ∂f/∂z: central differences of the f64 right-hand side, which
    // is the same generic function evaluated in f64. Central differences have truncation
    // error O(h²·f''') and round-off O(ε·|f|/h); with h = 1e-6 of each state's scale the
    // agreement is ~1e-6 of each column's largest entry, so 1e-4 is a safe bound.
    let sc = rig_scenario("", "");
    let l = analysis::stiffness_loop(&sc).unwrap();
    let p: &RigPlant = &l.plant;
    let n = p.z0.len();
    let nw = p.inputs.len();
    let w0 = vec![0.0; nw];
    // Operating point slightly off equilibrium (spools open, flows nonzero) so every branch
    // has nonzero slopes.
    let mut z = p.z0.clone();
    let off = p.network_offset();
    z[off + 4] = 1e-5; // a line flow [kg/s]
    z[off + 6] = 0.05; // spool 1
    z[off + 7] = -0.03; // spool 2
    z[1] = 0.01; // master velocity
    let f = |z: &[f64]| {
        let mut d = vec![0.0; n];
        p.rhs(z, &w0, &mut d);
        d
    };
    use pneumatic_teleop::pneumatics::dual::Dual;
    // Typical magnitude of each state: positions and velocities 0.1, masses their value, line
    // flows 1e-5 kg/s, spools 0.1, spool velocities 10 1/s.
    let typical = |j: usize| {
        let name = &p.states[j].name;
        if name.starts_with("m(") {
            z[j].abs()
        } else if name.starts_with("mdot(") {
            1e-5
        } else if name.starts_with("vv(") {
            10.0
        } else {
            0.1
        }
    };
    for j in 0..n {
        let h = 1e-6 * z[j].abs().max(typical(j));
        let mut zp = z.clone();
        let mut zm = z.clone();
        zp[j] += h;
        zm[j] -= h;
        let (fp, fm) = (f(&zp), f(&zm));
        let zd: Vec<Dual> = z
            .iter()
            .enumerate()
            .map(|(i, &v)| Dual::new(v, if i == j { 1.0 } else { 0.0 }))
            .collect();
        let wd = vec![Dual::default(); nw];
        let mut dd = vec![Dual::default(); n];
        p.rhs(&zd, &wd, &mut dd);
        let scale = dd.iter().map(|d| d.d.abs()).fold(1e-300, f64::max);
        for i in 0..n {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            assert!(
                (fd - dd[i].d).abs() <= 1e-4 * scale,
                "∂f[{}]/∂z[{}] ({}): dual {} vs FD {}",
                i,
                j,
                p.states[j].name,
                dd[i].d,
                fd
            );
        }
    }
}

#[test]
fn operating_point_is_an_equilibrium() {
    // Mid-stroke, all pressures P_eq, spools centred, no flow: every term of f vanishes.
    let l = analysis::stiffness_loop(&rig_scenario("", "")).unwrap();
    assert_eq!(l.plant.residual, 0.0);
    assert_eq!(l.plant.states.len(), 14);
}

#[test]
fn held_stiffness_closed_loop_is_ks_and_passive_is_the_gas_spring() {
    // docs/model.md: with the slave held, F = A_p·ΔP_ref = K_s·(x_m − x_s) in steady state, so the
    // closed-loop stiffness is K_s exactly (the linear model has no other static path).
    // Passive (K_p = 0: spools centred, gas trapped): the master compresses each side's gas
    // (master half + line + slave half): k = A_p²·P_eq·(1/V_1 + 1/V_2), V_1 = V_2 at mid-stroke.
    // Both are algebraic identities of the linear model up to round-off (1e-9).
    let sc = rig_scenario("", "");
    let l = analysis::stiffness_loop(&sc).unwrap();
    let ctrl = l.plant.network.controllers()[l.controller].clone();
    let k = held_stiffness(&l, ctrl.kp, ctrl.ks);
    assert!((k / ctrl.ks - 1.0).abs() < 1e-9, "{k} vs {}", ctrl.ks);
    let c = &sc.circuit.cylinders[0];
    let line = &sc.circuit.lines[0];
    let v_side = 2.0 * (c.dead_volume.value + c.area.value * 0.5 * c.stroke.value)
        + std::f64::consts::PI * line.diameter.value * line.diameter.value / 4.0
            * line.length.value;
    let k_gas = c.area.value * c.area.value * ctrl.p_eq * 2.0 / v_side;
    let kp0 = held_stiffness(&l, 0.0, ctrl.ks);
    assert!((kp0 / k_gas - 1.0).abs() < 1e-9, "{kp0} vs {k_gas}");
}

#[test]
fn linear_step_response_matches_nonlinear_rapier_run() {
    // Issue 3: a 0.2 N step on the master (hand holding it, slave free, controller on) — the
    // sampled linear model against the full nonlinear Rapier simulation over the first second.
    // The linear model is the ZOH discretisation of the plant at the 1 ms control period, so it
    // is exact in time for the sampled controller. The response is dominated by a lightly
    // damped (ζ ≈ 0.01) slave gas-spring mode, which makes it sensitive to the simulation's own
    // errors; measured (x_m − x_s, 1 N step): 4 solver iterations leave ≈ 2.2 % at any step
    // ≤ 0.1 ms, 16 iterations 0.6 %; the coupling's first-order error is ≈ 16 % at 1 ms and
    // 5 % at 0.25 ms with 4 iterations. Hence 0.25 ms, 16 iterations, RK4 sub-steps 0.05 ms.
    // (The rigs sit with the rods' centres of mass at world x = 0: Rapier's f32 positions
    // otherwise bias sub-millimetre motions by several %, see the URDF header.)
    // Floor: the largest deviation over 1 s is within 2 % of the peak linear response, for
    // x_m, x_s and x_m − x_s.
    let sc = rig_scenario(
        "physics_step = 0.00025\noutput_period = 0.001\npneumatic_substep = 0.00005\nsolver_iterations = 16",
        "disturbance = { kind = \"step\", from = 0.0, to = 0.2, at = 0.0 }\n",
    );
    for (name, worst, peak) in step_response_deviation(&sc) {
        assert!(
            worst < 0.02 * peak,
            "{name}: worst deviation {worst:e} m against peak {peak:e} m"
        );
    }
}

#[test]
fn linear_step_response_matches_at_the_default_step_with_both_joint_kinds() {
    // The same 0.2 N step at the default 1 ms physics step and Rapier's default 4 solver
    // iterations, on impulse and on multibody joints. Before issue 12 the coupling's first-order
    // error was ≈ 16 % here (and 25 % with multibody joints), which is why the test above runs
    // at 0.25 ms with 16 iterations; the second-order coupling must meet the same 2 % floor at
    // the default step with either joint kind (the rest is Rapier's constraint error at 4
    // iterations, ≈ 2.2 % measured at small steps, see above).
    for joints in ["impulse", "multibody"] {
        let sc = rig_scenario(
            &format!(
                "physics_step = 0.001
joints = \"{joints}\""
            ),
            "disturbance = { kind = \"step\", from = 0.0, to = 0.2, at = 0.0 }\n",
        );
        for (name, worst, peak) in step_response_deviation(&sc) {
            assert!(
                worst < 0.02 * peak,
                "{joints} {name}: worst deviation {worst:e} m against peak {peak:e} m"
            );
        }
    }
}

/// For a 0.2 N step scenario: the largest deviation between the sampled linear model and the
/// Rapier run over the first second, and the linear peak, for `x_m − x_s`, `x_m`, `x_s` [m].
fn step_response_deviation(sc: &Scenario) -> Vec<(&'static str, f64, f64)> {
    let f0 = 0.2;
    let l = analysis::stiffness_loop(sc).unwrap();
    let ctrl = l.plant.network.controllers()[l.controller].clone();
    let cl = l.closed(ctrl.kp, ctrl.ks, Timing::Sampled);
    let n = (1.0 / l.period).round() as usize;
    let inputs = vec![vec![0.0, f0, 0.0, 0.0]; n];
    let y = cl.simulate(&vec![0.0; cl.order()], &inputs, l.period);
    let run = scenario::run(sc, |_| {}).unwrap();
    let x_m0 = l.plant.x0[l.master];
    let x_s0 = l.plant.x0[l.slave];
    let mut out_rows = Vec::new();
    for (out, name) in [(0usize, "x_m - x_s"), (1, "x_m"), (2, "x_s")] {
        let lin: Vec<f64> = y.iter().map(|r| r[out]).collect();
        let peak = lin.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(peak > 0.0);
        let mut worst = 0.0f64;
        // Trace row 0 is the initial state; row k + 1 is at t = (k + 1)·1 ms, the state after
        // k + 1 periods (lin[k]).
        assert!(run.trace[0].t_s.abs() < 1e-12);
        for (k, row) in run.trace.iter().skip(1).enumerate().take(n) {
            assert!((row.t_s - (k + 1) as f64 * l.period).abs() < 1e-9);
            let nl = match out {
                0 => (row.x_master_m - x_m0) - (row.x_slave_m - x_s0),
                1 => row.x_master_m - x_m0,
                _ => row.x_slave_m - x_s0,
            };
            worst = worst.max((nl - lin[k]).abs());
            if k % 50 == 0 && std::env::var("DBG").is_ok() {
                eprintln!("{name} t={} lin {:e} nl {:e}", row.t_s, lin[k], nl);
            }
        }
        out_rows.push((name, worst, peak));
    }
    out_rows
}

#[test]
fn sampled_margins_converge_to_continuous_as_the_period_shrinks() {
    // A ZOH adds about ω_c·T/2 of phase lag at crossover (FPW §4.3): the sampled phase margin
    // must be below the continuous one by ≈ 360°·f_c·T/2, and approach it as T → 0. Checked for
    // T = 1 ms and 0.1 ms to within 30 % of the predicted lag, the rest being the small change
    // of f_c.
    let cont = {
        let l = analysis::stiffness_loop(&rig_scenario("", "")).unwrap();
        let c = l.plant.network.controllers()[l.controller].clone();
        l.analyse(
            c.kp,
            c.ks,
            Timing::Continuous,
            &l.default_grid(Timing::Continuous),
        )
    };
    for period in [1e-3, 1e-4] {
        let sc = rig_scenario("", &format!("[controller]\nperiod_s = {period}\n"));
        let l = analysis::stiffness_loop(&sc).unwrap();
        let c = l.plant.network.controllers()[l.controller].clone();
        let s = l.analyse(
            c.kp,
            c.ks,
            Timing::Sampled,
            &l.default_grid(Timing::Sampled),
        );
        let lag = cont.margins.phase_margin_deg - s.margins.phase_margin_deg;
        let predicted = 360.0 * cont.margins.crossover_hz * period / 2.0;
        assert!(
            (lag - predicted).abs() < 0.3 * predicted,
            "T = {period}: lag {lag}° vs {predicted}°"
        );
    }
}

#[test]
fn map_rows_equal_pointwise_analysis_and_stability_boundary_matches_poles() {
    // The parallel map reuses H(f) per K_p; each point must equal a fresh analysis.
    let l = analysis::stiffness_loop(&rig_scenario("", "")).unwrap();
    let kps = [1e-5, 2.9e-5, 6e-5];
    let kss = [600.0, 2400.0, 6000.0];
    let map = phase_margin_map(&l, &kps, &kss, Timing::Sampled, &|_| {});
    let grid = l.default_grid(Timing::Sampled);
    for (i, &kp) in kps.iter().enumerate() {
        for (j, &ks) in kss.iter().enumerate() {
            let a = l.analyse(kp, ks, Timing::Sampled, &grid);
            let m = map[i][j];
            assert_eq!(m.closed_loop_stable, a.closed_loop_stable);
            let same = |x: f64, y: f64| (x.is_nan() && y.is_nan()) || x == y;
            assert!(same(m.phase_margin_deg, a.margins.phase_margin_deg));
            assert!(same(m.gain_margin_db, a.margins.gain_margin_db));
        }
    }
}

#[test]
fn tracking_bandwidth_is_finite_and_above_the_test_motion() {
    // The paper tracks a 0.4 Hz motion closely; the closed-loop |x_s/x_m| must still be within
    // 3 dB there, i.e. the bandwidth is above 0.4 Hz, and the low-frequency gain is 1 (no
    // static error with the master prescribed: F = K_s·(x_m − x_s) = 0 on a free slave).
    let l = analysis::stiffness_loop(&rig_scenario("", "")).unwrap();
    let c = l.plant.network.controllers()[l.controller].clone();
    let bw = tracking_bandwidth(&l, c.kp, c.ks, Timing::Continuous);
    assert!(bw.is_finite() && bw > 0.4, "{bw}");
}

/// Integrates the nonlinear plant `f(z, w)` (the same equations, f64, no Rapier) with RK4 at
/// `h` and the controller sampled every `period` (ZOH), from `z0`, with a constant force `f`
/// on the master; returns the state after each period.
fn nonlinear_f64_run(l: &analysis::StiffnessLoop, f: f64, periods: usize, h: f64) -> Vec<Vec<f64>> {
    use pneumatic_teleop::pneumatics::controller::stiffness_law;
    let p = &l.plant;
    let c = p.network.controllers()[l.controller].clone();
    let n = p.z0.len();
    let nw = p.inputs.len();
    let mut z = p.z0.clone();
    let sub = (l.period / h).round() as usize;
    let mut out = Vec::new();
    let mut y = vec![0.0; p.outputs.len()];
    for _ in 0..periods {
        p.outputs_s(&z, &vec![0.0; nw], &mut y);
        let u = stiffness_law(
            y[p.output_position(l.master)],
            y[p.output_position(l.slave)],
            [y[p.output_sensor(c.p[0])], y[p.output_sensor(c.p[1])]],
            c.area,
            c.kp,
            c.ks,
            c.p_eq,
        );
        let mut w = vec![0.0; nw];
        w[p.input_valve(c.valves[0])] = u[0];
        w[p.input_valve(c.valves[1])] = u[1];
        w[p.input_force(l.master)] = f;
        let hh = l.period / sub as f64;
        for _ in 0..sub {
            let k = |z: &[f64]| {
                let mut d = vec![0.0; n];
                p.rhs(z, &w, &mut d);
                d
            };
            let k1 = k(&z);
            let z2: Vec<f64> = (0..n).map(|i| z[i] + 0.5 * hh * k1[i]).collect();
            let k2 = k(&z2);
            let z3: Vec<f64> = (0..n).map(|i| z[i] + 0.5 * hh * k2[i]).collect();
            let k3 = k(&z3);
            let z4: Vec<f64> = (0..n).map(|i| z[i] + hh * k3[i]).collect();
            let k4 = k(&z4);
            for i in 0..n {
                z[i] += hh / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        out.push(z.clone());
    }
    out
}

#[test]
fn linear_step_response_matches_nonlinear_f64_model() {
    // The same 0.2 N step, against the nonlinear equations integrated in f64 without Rapier
    // (RK4 at 10 µs, controller sampled at 1 ms): this isolates the linearisation error, which
    // is second order in the amplitude (ΔP/P_eq ≈ 1e-3 here), so agreement is expected to
    // ~0.1 %; bound 0.5 % of the peak.
    let l = analysis::stiffness_loop(&rig_scenario("", "")).unwrap();
    let ctrl = l.plant.network.controllers()[l.controller].clone();
    let cl = l.closed(ctrl.kp, ctrl.ks, Timing::Sampled);
    let n = 1000;
    let y = cl.simulate(
        &vec![0.0; cl.order()],
        &vec![vec![0.0, 0.2, 0.0, 0.0]; n],
        l.period,
    );
    let nl = nonlinear_f64_run(&l, 0.2, n, 1e-5);
    let im = l.plant.state_position(l.master).unwrap();
    let is = l.plant.state_position(l.slave).unwrap();
    let lin_e: Vec<f64> = y.iter().map(|r| r[0]).collect();
    let peak = lin_e.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let worst = nl
        .iter()
        .zip(&lin_e)
        .map(|(z, e)| ((z[im] - l.plant.z0[im]) - (z[is] - l.plant.z0[is]) - e).abs())
        .fold(0.0f64, f64::max);
    assert!(worst < 0.005 * peak, "worst {worst:e} vs peak {peak:e}");
}

#[test]
fn prescribed_master_reaction_was_dropped_from_the_inner_loop() {
    // Regression (found in issue 4): `StiffnessLoop::inner` added the controller's reaction to a
    // prescribed master motion (through the pressure sensors' feed-through, −K_p·B_u·D_P) and
    // then overwrote those input columns with the plant's own, so the valves ignored how the
    // motion compresses the master chambers. Symptoms: a free slave followed a slow master motion
    // 2.24× too far, and the felt stiffness on a rigid slave read K_s plus the master's gas
    // spring. Closed-form quasi-static answers (docs/model.md steady state): free slave x_s/X = 1;
    // slave on a spring K_e: F/X = K_s·K_e/(K_s + K_e); held slave: F/X = K_s. 1e-3: the
    // residual dynamics at 10 mHz (the slowest closed-loop pole is ≈ 100× faster).
    use pneumatic_teleop::analysis::plant::Load;
    use pneumatic_teleop::transparency::impedance::predicted_zt;
    use pneumatic_teleop::transparency::steady::series;
    use pneumatic_teleop::transparency::zwidth::{environment_loop, Environment};
    let sc = rig_scenario("", "");
    let l = analysis::stiffness_loop(&sc).unwrap();
    let (kp, ks) = (
        sc.circuit.controllers[0].kp.value,
        sc.circuit.controllers[0].ks.value,
    );
    let f = 0.01;
    let free = environment_loop(&l, Load::Fixed, &Environment::FREE).unwrap();
    let g = free.closed(kp, ks, Timing::Continuous);
    let v = g.freq_var(f);
    let w = 2.0 * std::f64::consts::PI * f;
    let xs = g.eval_at(v, 2, 2) + g.eval_at(v, 2, 3) * nalgebra::Complex::new(0.0, w);
    assert!((xs.re - 1.0).abs() < 1e-3, "free slave x_s/X = {xs}");
    for ke in [100.0, 2000.0, f64::INFINITY] {
        let env = Environment::spring(ke);
        let z = predicted_zt(&l, &env, kp, ks, Timing::Continuous, &[f])[0];
        // Quasi-statically Z_t = K/(jω): K = −Im(Z_t)·ω.
        let k = -z.im * w;
        let expect = series(ks, ke);
        assert!(
            (k - expect).abs() < 1e-3 * expect,
            "K_e = {ke}: {k} vs {expect}"
        );
    }
}

#[test]
fn map_rows_decided_by_boundary_crossings_equal_every_points_eigenvalues() {
    // analysis::crossing: along a K_s row the closed-loop poles cross the stability boundary
    // only where H(f) is real (k* = 1/H); two eigenvalue decompositions anchor and check the
    // count. Every point of rows across the boundary (both timings, 5 m and 15 m rigs) must
    // agree with its own eigenvalues, and the crossings (not the fallback) must decide.
    use pneumatic_teleop::analysis::crossing;
    for (rig, timing) in [
        ("teleop_5m.urdf", Timing::Sampled),
        ("teleop_5m.urdf", Timing::Continuous),
        ("teleop_15m.urdf", Timing::Sampled),
    ] {
        let text = format!(
            "rig = \"{rig}\"\nduration = 1.0\n[operator]\ndrive = \"hand_position\"\n\
             profile = {{ kind = \"hold\" }}\n"
        );
        let sc = Scenario::from_str(&text, rig, &root().join("urdf")).expect("rig loads");
        let l = analysis::stiffness_loop(&sc).unwrap();
        let freqs = l.default_grid(timing);
        let kss: Vec<f64> = (1..=60).map(|i| i as f64 * 200.0).collect();
        let mut changes = 0;
        for kp in [0.5e-5, 2.9e-5, 8e-5] {
            let inner = l.inner(kp, timing);
            let ev = inner.evaluator();
            let h = ev.freq_responses(&freqs, 0, 0);
            let gains: Vec<f64> = kss.iter().map(|ks| ks / l.area).collect();
            let close = |k: f64| l.close_outer(&inner, k * l.area);
            let along = crossing::stable_along(&ev, &freqs, &h, &gains, &close, STABILITY_TOL);
            // Two eigenvalue decompositions for the row, the rest from the crossings.
            assert!(along.by_crossings, "{rig} {timing:?} K_p {kp}: {along:?}");
            assert_eq!(along.eigen_decompositions, 2);
            let eig: Vec<bool> = gains
                .iter()
                .map(|&k| close(k).is_stable(STABILITY_TOL))
                .collect();
            assert_eq!(along.stable, eig, "{rig} {timing:?} K_p {kp}");
            changes += eig.windows(2).filter(|w| w[0] != w[1]).count();
        }
        // The rows cross the boundary (else the test would not test the counting).
        assert!(changes > 0, "{rig} {timing:?}: no row crosses the boundary");
    }
}
