//! Force transparency against obstacles (issue 4): does the operator feel what the slave
//! touches, how faithfully, and where does it stop being stable? Expected values come from
//! closed-form steady states (docs/model.md), the isothermal gas law, and the linear model of
//! `analysis` (an independent computation: exact Jacobians, no Rapier), never from earlier runs.

use pneumatic_teleop::analysis::loops::{held_stiffness, Timing};
use pneumatic_teleop::analysis::plant::Load;
use pneumatic_teleop::analysis::stiffness_loop;
use pneumatic_teleop::scenario::config::{Obstacle, SlidingBox, SpringPlate, Wall};
use pneumatic_teleop::scenario::{self, RunResult, Scenario, Simulation};
use pneumatic_teleop::transparency::impedance::{predicted_zt, ImpedanceEstimate};
use pneumatic_teleop::transparency::steady::{felt_stiffness, series, window_mean};
use pneumatic_teleop::transparency::zwidth::{max_stable_ks, Environment};
use pneumatic_teleop::transparency::PassivityObserver;
use rayon::prelude::*;
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn scenario(name: &str) -> Scenario {
    Scenario::from_file(&root().join("assets/scenarios").join(name))
        .expect("shipped scenario loads")
}

fn run(sc: &Scenario) -> RunResult {
    scenario::run(sc, |_| {}).expect("scenario runs")
}

/// Sets `K_s` [N/m] of the scenario's (only) controller, as `[controller] ks_n_per_m` does.
fn with_ks(mut sc: Scenario, ks: f64) -> Scenario {
    sc.config.controller.ks_n_per_m = Some(ks);
    sc.circuit.controllers[0].ks.value = ks;
    sc
}

#[test]
fn wall_steady_felt_force_equals_contact_force_on_5_10_15_m_lines() {
    // Steady contact: no flow, centred spools, the same pressure difference on both pistons, so
    // F_hand = F_contact exactly in the model. 1 %: the issue's bound; the contact reading is
    // corrected for Rapier's (n+1)/n impulse bias and checked against a resting weight to 0.1 %.
    let cases = ["wall_5m.toml", "wall_10m.toml", "wall_15m.toml"];
    let results: Vec<_> = cases.par_iter().map(|c| (c, run(&scenario(c)))).collect();
    for (c, r) in results {
        let s = &r.summary.steady;
        assert!(r.summary.bounded, "{c}");
        assert!(
            s.f_contact_n > 10.0,
            "{c}: the slave must push the wall ({s:?})"
        );
        assert!(
            (s.f_hand_n - s.f_contact_n).abs() < 0.01 * s.f_contact_n,
            "{c}: felt {} N vs wall {} N",
            s.f_hand_n,
            s.f_contact_n
        );
    }
}

#[test]
fn pushed_box_feels_coulomb_friction_plus_the_viscous_terms() {
    // A 2 kg box, μ = 0.3, pushed at two constant speeds. In steady sliding the box needs μ·m·g;
    // each piston adds β·v; each line adds its Hagen–Poiseuille drop: with a volume flow A_p·v
    // the mean velocity in the line is A_p·v/A and ΔP = 32·μ_air·L·A_p·v/(A·D²), which acts on
    // A_p (docs/model.md line friction; the drop is independent of density). So
    //   F_hand = μ·m·g + (2β + Σ_lines 32·μ_air·L·A_p²/(A·D²))·v.
    // 5 %: the issue's bound. The semi-implicit coupling adds a numerical damping of the order
    // of (local gas stiffness)·Δt ≈ 3 N·s/m at 1 ms (docs/coupling.md), about 2 % of the felt
    // force at 40 mm/s; Rapier's Coulomb friction is exact in the mean while sliding.
    let sc = scenario("box_push_5m.toml");
    let Obstacle::Box(SlidingBox { mass, friction, .. }) = sc.config.slave.obstacles[0] else {
        panic!("box scenario")
    };
    let c = &sc.circuit;
    let beta: f64 = c.cylinders.iter().map(|cy| cy.friction.value).sum();
    let ap = c.cylinders[0].area.value;
    let mu_air = c.gas.viscosity.value;
    let b_lines: f64 = c
        .lines
        .iter()
        .map(|l| {
            let a = std::f64::consts::PI * l.diameter.value * l.diameter.value / 4.0;
            32.0 * mu_air * l.length.value * ap * ap / (a * l.diameter.value * l.diameter.value)
        })
        .sum();
    let r = run(&sc);
    assert!(r.summary.bounded);
    let g = 9.81;
    // Windows inside the two constant-speed phases (hand at 20 mm/s over 0.5–3.5 s and 40 mm/s
    // over 3.5–5 s), after the acceleration transients.
    for (t0, t1) in [(2.0, 3.4), (4.2, 4.9)] {
        let v = window_mean(&r.trace, t0, t1, |row| row.v_slave_m_s);
        let f = window_mean(&r.trace, t0, t1, |row| row.f_hand_n);
        let fc = window_mean(&r.trace, t0, t1, |row| row.f_contact_n);
        let expect = friction * mass * g + (beta + b_lines) * v;
        assert!(v > 0.015, "the box must slide ({v} m/s)");
        assert!(
            (fc - friction * mass * g).abs() < 0.02 * friction * mass * g,
            "contact {fc} N vs μmg (2 %: Rapier's sliding friction in the mean)"
        );
        // 2 %: the contact's own allowance (Rapier's sliding friction in the mean, above); the
        // coupling adds no numerical damping since issue 12 (measured −0.14 % and +0.38 %; 1.0 %
        // and 2.9 % before, when the bound was 5 %).
        assert!(
            (f - expect).abs() < 0.02 * expect,
            "[{t0}, {t1}] s at {v} m/s: felt {f} N vs μmg + B·v = {expect} N"
        );
    }
}

/// Felt stiffness against a spring plate of stiffness `k` [N/m], controller on or off.
fn plate_case(k: f64, controller: bool) -> (f64, f64) {
    let text = format!(
        r#"rig = "../../urdf/teleop_5m.urdf"
duration = 6.0
physics_step = 0.001
contact_frequency = 300.0
[controller]
enabled = {controller}
[operator]
drive = "rod_force"
profile = {{ kind = "table", points = [[0.0, 0.0], [0.7, 1.0], [3.0, 1.0], [3.5, 3.0], [6.0, 3.0]] }}
[slave]
mode = "obstacles"
obstacles = [{{ kind = "spring_plate", position = 0.145, stiffness = {k}, damping = 20.0, mass = 0.1 }}]
"#
    );
    let sc = Scenario::from_str(&text, "plate.toml", &root().join("assets/scenarios")).unwrap();
    let r = run(&sc);
    assert!(r.summary.bounded);
    let felt = felt_stiffness(&r.trace, (2.5, 3.0), (5.5, 6.0));
    // The transmission stiffness from the linear model: K_s with the controller, the trapped-gas
    // spring A_p²·P·(1/V_A + 1/V_B) without (K_p = 0), slave held, force on the master.
    let l = stiffness_loop(&sc).unwrap();
    let ks = sc.circuit.controllers[0].ks.value;
    let kt = held_stiffness(
        &l,
        if controller {
            sc.circuit.controllers[0].kp.value
        } else {
            0.0
        },
        ks,
    );
    (felt, series(kt, k))
}

#[test]
fn soft_object_felt_stiffness_is_transmission_and_environment_in_series() {
    // Steady states at 1 N and 3 N: F = K_t·(x_m − x_s) and F = K_e·(x_s − x_0), so
    // ΔF/Δx_m = K_t·K_e/(K_t + K_e). K_t = K_s with the controller (its steady state is exact:
    // the valves integrate), the gas spring without. Contact softness 300 Hz keeps Rapier's
    // contact compliance (≈ m_eff·(2π·f)² ≈ 2e5 N/m) below 0.3 % of the series spring at 20 kN/m
    // (the default 30 Hz would put ≈ 7 kN/m in series, a 10 % error at 1 kN/m). 5 %: the issue's
    // bound; the passive spring is linearised at P_eq while the 3 N preload moves the pressures
    // by 1.3 %.
    let mut cases = Vec::new();
    for k in [200.0, 1000.0, 5000.0, 20000.0] {
        for on in [true, false] {
            cases.push((k, on));
        }
    }
    let out: Vec<_> = cases
        .par_iter()
        .map(|&(k, on)| (k, on, plate_case(k, on)))
        .collect();
    for (k, on, (felt, expect)) in out {
        assert!(
            (felt - expect).abs() < 0.05 * expect,
            "K_e = {k} N/m, controller {on}: felt {felt} N/m vs series {expect} N/m"
        );
    }
}

#[test]
fn impact_penetration_is_bounded_and_the_felt_force_peaks_then_settles() {
    // The slave meets the wall at about 0.4 m/s. Rapier's contact against a fixed body is a
    // spring of natural frequency 60 Hz: an undamped one would penetrate v/ω ≈ 1 mm; the bound
    // 2 mm only excludes tunnelling or a soft blow-through (measured: 0.23 mm, it is damped). The felt force must peak
    // above its steady value (the impact) and settle to the contact force within 1 % (steady
    // transparency) before the release, and the slave must leave the wall after it.
    let sc = scenario("wall_impact_5m.toml");
    let Obstacle::Wall(Wall { position }) = sc.config.slave.obstacles[0] else {
        panic!("wall")
    };
    let r = run(&sc);
    assert!(r.summary.bounded);
    let pen = r
        .trace
        .iter()
        .map(|row| row.x_slave_m - position)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(pen < 2e-3, "penetration {pen} m");
    let peak = |y: fn(&pneumatic_teleop::scenario::TraceRow) -> f64| {
        r.trace
            .iter()
            .filter(|row| row.t_s < 1.5)
            .map(y)
            .fold(0.0, f64::max)
    };
    let fh = window_mean(&r.trace, 2.2, 2.6, |row| row.f_hand_n);
    let fc = window_mean(&r.trace, 2.2, 2.6, |row| row.f_contact_n);
    assert!(fc > 5.0, "steady push {fc} N");
    // The impact: the slave (rod + end effector, m_s) arriving at v is stopped by the contact
    // spring of natural frequency f_c = 60 Hz; an undamped spring would add m_s·v·2π·f_c to the
    // steady force. Rapier's contact is heavily damped (ζ = 10), so only half of that is asked.
    let first = r
        .trace
        .iter()
        .position(|row| row.f_contact_n > 0.01)
        .expect("contact");
    let v_impact = r.trace[first - 1].v_slave_m_s;
    let m_s =
        pneumatic_teleop::analysis::rod_mass(&sc.rig, &sc.circuit.cylinders[1].joint).unwrap();
    let kick = m_s * v_impact * 2.0 * std::f64::consts::PI * 60.0;
    assert!(v_impact > 0.1, "impact at speed: {v_impact} m/s");
    assert!(
        peak(|row| row.f_contact_n) > fc + 0.5 * kick,
        "contact peak {} N vs steady {fc} N + {kick} N",
        peak(|row| row.f_contact_n)
    );
    // The operator feels the impact through the hand's spring–damper: the felt force must
    // overshoot its steady value, then settle.
    assert!(
        peak(|row| row.f_hand_n) > 1.01 * fh,
        "felt peak vs steady {fh} N"
    );
    assert!((fh - fc).abs() < 0.01 * fc, "felt {fh} vs contact {fc}");
    let end = r.trace.last().unwrap();
    assert!(
        end.f_contact_n.abs() < 0.01,
        "released: {} N",
        end.f_contact_n
    );
    assert!(end.x_slave_m < position - 5e-3, "slave left the wall");
}

#[test]
fn passive_fallback_keeps_the_force_and_transmits_through_the_trapped_gas_spring() {
    // The controller switches off at 3 s in steady wall contact: spools centre, the gas of each
    // side (master chamber + line + slave chamber) is trapped, and since the state was already
    // an equilibrium with no flow, the force stays. Then the hand moves 20 mm further. With the
    // slave at the wall, the new steady state is the isothermal equilibrium of the trapped gas:
    //   k_h·(x_h − x_m) = A_p·(P_B − P_A),  P_side = m_side·R·T/V_side(x_m, x_s),
    // solved here by bisection from the masses at 3 s (an independent computation of the
    // steady force; x_s is taken from the run, which includes the wall's contact compliance).
    let sc = scenario("passive_fallback_5m.toml");
    let t_off = sc.config.controller.switch_off_at_s.unwrap();
    let mut sim = Simulation::new(&sc).unwrap();
    let mut rows = vec![sim.row()];
    let mut masses = None;
    while sim.time < 6.5 - 1e-9 {
        rows.push(sim.step());
        if masses.is_none() && sim.time >= t_off {
            masses = Some(sim.system().state.node_mass.clone());
        }
    }
    assert!(rows.iter().all(|r| r.all_finite()));
    let m = masses.unwrap();
    let before = window_mean(&rows, 2.8, 3.0, |r| r.f_hand_n);
    let after = window_mean(&rows, 3.2, 3.5, |r| r.f_hand_n);
    // 0.5 %: the trapped state is the equilibrium already; what remains is the settling of the
    // hand–master transient left from the ramp (≈ 0.1 %).
    assert!(
        (after - before).abs() < 0.005 * before,
        "force before switch-off {before} N, after {after} N"
    );
    // The pushed-on steady state.
    let ch = sim.channel().clone();
    let net = &sim.system().network;
    let gas = net.gas().rt();
    let [m1, m2, s1, s2] = ch.nodes;
    let (mi, si) = (ch.master, ch.slave);
    let ap = net.cylinder_area(mi);
    let x_s = window_mean(&rows, 6.0, 6.5, |r| r.x_slave_m);
    let x_h = 0.22;
    let k_h = sc.hand.stiffness;
    let force_gap = |x_m: f64| {
        let mut x = sim.system().positions().to_vec();
        x[mi] = x_m;
        x[si] = x_s;
        let p = |a: usize, b: usize| {
            (m[a] + m[b]) * gas / (net.node_volume(a, &x) + net.node_volume(b, &x))
        };
        // Side A: master chamber 1 + line 1 + slave chamber 2; side B: master 2 + line 2 + slave 1.
        let (pa, pb) = (p(m1, s2), p(m2, s1));
        k_h.value * (x_h - x_m) - ap * (pb - pa)
    };
    let (mut lo, mut hi) = (x_s - 0.1, x_h);
    assert!(force_gap(lo) > 0.0 && force_gap(hi) < 0.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if force_gap(mid) > 0.0 {
            lo = mid
        } else {
            hi = mid
        }
    }
    let expect = k_h.value * (x_h - lo);
    let felt = window_mean(&rows, 6.0, 6.5, |r| r.f_hand_n);
    let contact = window_mean(&rows, 6.0, 6.5, |r| r.f_contact_n);
    assert!(expect > before + 2.0, "the push must add force");
    // 1 %: unsettled transient in the window and f32 positions in Rapier.
    assert!(
        (felt - expect).abs() < 0.01 * expect,
        "felt {felt} N vs isothermal trapped-gas prediction {expect} N"
    );
    assert!(
        (felt - contact).abs() < 0.01 * contact,
        "passive steady ratio: felt {felt} vs contact {contact}"
    );
    // Stable: the felt force at rest does not oscillate (std below 0.5 % of the mean).
    let var = window_mean(&rows, 6.0, 6.5, |r| (r.f_hand_n - felt).powi(2));
    assert!(var.sqrt() < 0.005 * felt, "std {} N", var.sqrt());
}

#[test]
fn passivity_observer_stays_nonnegative_when_stable_and_catches_an_unstable_gain() {
    // Started at rest with no stored energy, a passive port never returns more energy than it
    // received: ∫F_hand·dx_m ≥ 0, summed by the trapezoidal rule over one trace row per physics
    // step (error O(Δt²)); ε covers that quadrature error and round-off and is set to 1e-3 of
    // the energy throughput. The controller makes the port active in
    // principle (the supply is an energy source), but the stable closed loop is observed to
    // absorb; an unstable gain (1.3× the linear stability limit on the wall) must be caught.
    let names = [
        "wall_5m.toml",
        "box_push_5m.toml",
        "soft_plate_5m.toml",
        "held_ramp_5m.toml",
        "held_ramp_passive_5m.toml",
        "tracking_5m.toml",
    ];
    let out: Vec<_> = names
        .par_iter()
        .map(|n| {
            let sc = scenario(n);
            let r = run(&sc);
            (
                n,
                PassivityObserver::master_port(&r.trace, sc.config.physics_step),
            )
        })
        .collect();
    for (n, o) in out {
        assert!(o.throughput_j > 1e-3, "{n}: the operator must do work");
        assert!(o.passive(1e-3 * o.throughput_j), "{n}: {o:?}");
    }
    // The impact cycle is the exception: on release (t ≈ 2.9 s) the port returns slightly more
    // energy than it took, supply energy through the controller. Step-converged: the minimum is
    // −1.50, −1.43, −1.23 mJ at 1, 0.5, 0.25 ms (≈ 0.12 % of the 1.16 J throughput); before
    // issue 12 the coupling's numerical damping (K·h) hid it. Required: active, but by less than
    // 1 % of the throughput.
    let impact = run(&scenario("wall_impact_5m.toml"));
    let o = PassivityObserver::master_port(&impact.trace, 1e-3);
    assert!(
        o.min_energy_j < 0.0 && o.passive(0.01 * o.throughput_j),
        "wall_impact_5m.toml: {o:?}"
    );
    let sc = scenario("wall_5m.toml");
    let l = stiffness_loop(&sc).unwrap();
    let hand = Load::Spring {
        stiffness: sc.hand.stiffness.value,
        damping: sc.hand.damping.value,
    };
    let c = &sc.circuit.controllers[0];
    let k_max = max_stable_ks(
        &l,
        hand,
        &Environment::RIGID,
        c.kp.value,
        Timing::Sampled,
        1e5,
    );
    let mut bad = with_ks(sc.clone(), 1.3 * k_max);
    bad.config.duration = 4.0;
    let r = run(&bad);
    let o = PassivityObserver::master_port(&r.trace, bad.config.physics_step);
    assert!(
        !o.passive(1e-3 * o.throughput_j),
        "unstable gain not caught: {o:?}"
    );
}

#[test]
fn longer_lines_lower_the_stable_wall_gain_as_the_linear_model_predicts() {
    // Linear model (exact Jacobians, sampled controller, hand holding the master, slave on the
    // wall): the largest stable K_s. It falls with line length for a rigid environment (the
    // longer line's lag at the ≈ 22 Hz master-side mode). Each length's limit is then checked
    // on the nonlinear Rapier rig: 0.85× settles, 1.15× grows. ±15 %: a bracket, not a
    // measurement of the limit (the linearisation is about the steady wall contact, while the
    // run starts with a ramp onto the wall). "Grows": the force's standard deviation over the
    // last 0.5 s exceeds 1.5× its value right after the ramp (2.0–2.5 s); with the second-order
    // coupling the unstable runs reach the spool's saturation by ≈ 3.5 s (measured 1.9–3×).
    let names = ["wall_5m.toml", "wall_10m.toml", "wall_15m.toml"];
    let mut limits = Vec::new();
    for n in names {
        let sc = scenario(n);
        let l = stiffness_loop(&sc).unwrap();
        let hand = Load::Spring {
            stiffness: sc.hand.stiffness.value,
            damping: sc.hand.damping.value,
        };
        let kp = sc.circuit.controllers[0].kp.value;
        limits.push(max_stable_ks(
            &l,
            hand,
            &Environment::RIGID,
            kp,
            Timing::Sampled,
            1e5,
        ));
    }
    assert!(
        limits[0] > limits[1] && limits[1] > limits[2],
        "linear wall limits 5/10/15 m: {limits:?}"
    );
    let cases: Vec<(usize, f64)> = (0..3).flat_map(|i| [(i, 0.85), (i, 1.15)]).collect();
    let out: Vec<_> = cases
        .par_iter()
        .map(|&(i, f)| {
            let mut sc = with_ks(scenario(names[i]), f * limits[i]);
            sc.config.duration = 4.0;
            let r = run(&sc);
            let sd = |a: f64, b: f64| {
                let m = window_mean(&r.trace, a, b, |r| r.f_hand_n);
                window_mean(&r.trace, a, b, |r| (r.f_hand_n - m).powi(2)).sqrt()
            };
            (i, f, sd(2.0, 2.5), sd(3.5, 4.0))
        })
        .collect();
    for (i, f, early, late) in out {
        if f < 1.0 {
            assert!(
                late < 0.01,
                "{}: 0.85× limit must settle (std {late} N)",
                names[i]
            );
        } else {
            assert!(
                late > 1.5 * early && late > 0.1,
                "{}: 1.15× limit must grow (std {early} → {late} N)",
                names[i]
            );
        }
    }
}

#[test]
fn measured_transmitted_impedance_matches_the_linear_model() {
    // Multisine force on the master against a spring plate (impedance_5m.toml). The measured
    // Z_t = F_hand/V_m at each line is compared with the linear model's Z_t for the same
    // environment (sampled controller, master prescribed, F_hand from the rod's equation), and
    // Z_e = F_contact/V_s with K_e/(jω) + b_e + jω·m_e. Tolerances: complex relative error on Z_t
    // of 1 % + ω·Δt where |Z_t| > 20 N·s/m (the excitation is 0.25 N per line against a 3 N
    // preload, so nonlinearity is small, ~1 %; the coupling is first order in time, its error
    // scales with ω·Δt: 5 % at 8 Hz and 1 ms, measured 3.6 %; at 0.25 ms it is 1 %), 15 % at the impedance notch near 4 Hz where |Z_t| ≈ 8 N·s/m (there Z_t is a
    // small difference of large terms and the coupling error is magnified); 2 % on Z_e (contact
    // reading and the plate's own discretisation).
    let sc = scenario("impedance_5m.toml");
    let Obstacle::SpringPlate(SpringPlate {
        stiffness,
        damping,
        mass,
        ..
    }) = sc.config.slave.obstacles[0]
    else {
        panic!("plate")
    };
    let env = Environment {
        stiffness,
        damping,
        mass: mass.unwrap_or(0.1),
    };
    let freqs = [0.25, 0.5, 1.0, 2.0, 4.0, 8.0];
    let r = run(&sc);
    assert!(r.summary.bounded);
    assert!(
        r.trace
            .iter()
            .filter(|row| row.t_s >= 4.0)
            .all(|row| row.f_contact_n > 0.5),
        "contact must persist over the window"
    );
    let est = ImpedanceEstimate::from_trace(&r.trace, 4.0, 12.0, &freqs).unwrap();
    let l = stiffness_loop(&sc).unwrap();
    let c = &sc.circuit.controllers[0];
    let pred = predicted_zt(&l, &env, c.kp.value, c.ks.value, Timing::Sampled, &freqs);
    for (p, zp) in est.points.iter().zip(&pred) {
        let err = (p.zt() - zp).norm() / zp.norm();
        let w_dt = 2.0 * std::f64::consts::PI * p.freq_hz * sc.config.physics_step;
        let tol = if zp.norm() > 20.0 { 0.01 + w_dt } else { 0.15 };
        assert!(
            err < tol,
            "{} Hz: Z_t {:?} vs {zp}: {err}",
            p.freq_hz,
            p.zt()
        );
        let ze = env.impedance(p.freq_hz);
        let e_err = (p.ze() - ze).norm() / ze.norm();
        assert!(
            e_err < 0.02,
            "{} Hz: Z_e {:?} vs {ze}: {e_err}",
            p.freq_hz,
            p.ze()
        );
    }
}

#[test]
fn suite_writes_its_report_figures_and_json() {
    // The suite on a folder with one short wall scenario (sweeps off): the report, the summary
    // JSON and the figure must exist, the figure must be a PNG, and the table must carry the
    // scenario's steady transparency (felt = contact: the same physics as the wall test).
    use pneumatic_teleop::report::suite::{run_suite, SuiteOptions};
    let tmp = std::env::temp_dir().join(format!("pt_suite_{}", std::process::id()));
    let dir = tmp.join("scenarios");
    std::fs::create_dir_all(&dir).unwrap();
    let rig = root().join("urdf/teleop_5m.urdf");
    let text = std::fs::read_to_string(root().join("assets/scenarios/wall_5m.toml"))
        .unwrap()
        .replace(
            "../../urdf/teleop_5m.urdf",
            &rig.display().to_string().replace('\\', "/"),
        )
        .replace("duration = 5.0", "duration = 2.5");
    std::fs::write(dir.join("wall_short.toml"), text).unwrap();
    let opts = SuiteOptions {
        dir: dir.clone(),
        out: tmp.join("out"),
        traces: true,
        sweeps: false,
        shard: None,
    };
    let r = run_suite(&opts, &|_, _, _| {}).unwrap();
    assert_eq!(r.scenarios.len(), 1);
    let s = &r.scenarios[0];
    assert!(
        (s.steady_ratio.unwrap() - 1.0).abs() < 0.01,
        "{:?}",
        s.steady_ratio
    );
    let md = std::fs::read_to_string(opts.out.join("suite.md")).unwrap();
    assert!(md.contains("| `wall_short` | yes |"), "{md}");
    let png = std::fs::read(opts.out.join("figures/wall_short.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert!(opts.out.join("wall_short/trace.csv").exists());
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(opts.out.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(json["scenarios"][0]["name"], "wall_short");
    let _ = std::fs::remove_dir_all(&tmp);
}
