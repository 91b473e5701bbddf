//! Property tests of physical invariants over random states and inputs.
//!
//! Pneumatics level (no Rapier), on the shipped 5 m rig's network (nodes m1, m2, s1, s2; lines
//! l1: m1→s2, l2: m2→s1; valves v1 at m1, v2 at m2):
//! - valves shut (controller disabled, spools centred): total gas mass is constant over random
//!   piston motions; and over a closed piston path followed by settling, the pressures return
//!   to where they started and the gas has absorbed, not delivered, net work;
//! - random valve commands with the pistons at rest: pressures stay non-negative, finite and
//!   below supply plus one overshoot, and within [exhaust, supply] when no line inertance is
//!   involved;
//! - with motion: pressures non-negative and finite, chamber volumes never below the dead
//!   volume.
//!
//! Rapier level: random (also violent) operator inputs on the default scenario never put a
//! NaN/inf into a rigid body, and no body goes missing.

use pneumatic_teleop::pneumatics::{CircuitSpec, CylinderMotion, Network, NetworkState};
use pneumatic_teleop::rig::{load_rig_str, DEFAULT_RIG_URDF};
use pneumatic_teleop::scenario::runner::DEFAULT_SCENARIO_TOML;
use pneumatic_teleop::scenario::{Scenario, Simulation};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use std::path::Path;

/// Fixed seed: CI runs the same cases every time (no flaky failures); change it locally to
/// explore other cases.
const SEED: RngSeed = RngSeed::Fixed(0x7e1e_0b5e);

/// Supply and exhaust of the shipped rig [Pa].
const SUPPLY: f64 = 701_325.0;
const EXHAUST: f64 = 101_325.0;
/// Stroke of both cylinders [m].
const STROKE: f64 = 0.275;
/// Dead volume per chamber (fpmc2013) [m³].
const DEAD_VOLUME: f64 = 5e-6;
/// Fastest piston speed used [m/s]: the URDF joint velocity limit.
const V_MAX: f64 = 2.0;

fn circuit() -> CircuitSpec {
    load_rig_str(DEFAULT_RIG_URDF, "urdf/teleop_5m.urdf")
        .expect("default rig")
        .circuit
}

/// The shipped network with its controller disabled: at every sample the valve voltages are
/// set to 0, so spools that start centred stay centred and the valves are shut.
fn shut_network() -> Network {
    let mut net = Network::new(&circuit()).expect("network");
    net.set_controller_enabled(0, false);
    net
}

/// The shipped network without controllers: valve voltages stay as the test sets them.
fn open_loop_network(without_lines: bool) -> Network {
    let mut c = circuit();
    c.controllers.clear();
    if without_lines {
        c.lines.clear();
    }
    Network::new(&c).expect("network")
}

/// A state with node `n` at pressure `p[n]`, lines at rest, spools centred, at positions `x`.
fn state_at(net: &Network, p: &[f64], x: &[f64]) -> NetworkState {
    let mut s = net.initial_state(Some(EXHAUST), x);
    let rt = net.gas().rt();
    for (n, &pn) in p.iter().enumerate().take(net.num_nodes()) {
        s.node_mass[n] = pn * net.node_volume(n, x) / rt;
    }
    s
}

fn pressures(net: &Network, s: &NetworkState, x: &[f64]) -> Vec<f64> {
    (0..net.num_nodes())
        .map(|n| net.node_pressure(s, n, x))
        .collect()
}

/// A piston path: segments of (master target, slave target) [m] reached at `V_MAX` or slower.
fn path_strategy(len: usize) -> impl Strategy<Value = Vec<(f64, f64, f64)>> {
    prop::collection::vec((0.0..=STROKE, 0.0..=STROKE, 0.1f64..=1.0), 1..=len)
}

/// Moves the pistons from `x` along `path` (each segment at `speed_fraction·V_MAX` for the
/// cylinder that moves further), advancing in steps of at most `dt` [s]. Calls `each` after
/// every step with the state, the positions before and after.
fn drive(
    net: &Network,
    s: &mut NetworkState,
    x: &mut [f64; 2],
    path: &[(f64, f64, f64)],
    dt: f64,
    mut each: impl FnMut(&NetworkState, [f64; 2], [f64; 2]),
) {
    for &(xm, xs, frac) in path {
        let target = [xm, xs];
        let dist = (target[0] - x[0]).abs().max((target[1] - x[1]).abs());
        let duration = (dist / (frac * V_MAX)).max(dt);
        let n = (duration / dt).ceil() as usize;
        let h = duration / n as f64;
        let v = [(target[0] - x[0]) / duration, (target[1] - x[1]) / duration];
        let start = *x;
        for k in 0..n {
            let before = [
                start[0] + v[0] * h * k as f64,
                start[1] + v[1] * h * k as f64,
            ];
            let motion = [
                CylinderMotion {
                    x0: before[0],
                    v: v[0],
                },
                CylinderMotion {
                    x0: before[1],
                    v: v[1],
                },
            ];
            net.advance(s, &motion, h);
            let after = [before[0] + v[0] * h, before[1] + v[1] * h];
            each(s, before, after);
        }
        *x = target;
    }
}

/// Holds the pistons at `x` for `t` [s].
fn rest(net: &Network, s: &mut NetworkState, x: [f64; 2], t: f64) {
    let motion = [
        CylinderMotion { x0: x[0], v: 0.0 },
        CylinderMotion { x0: x[1], v: 0.0 },
    ];
    net.advance(s, &motion, t);
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 256,
        failure_persistence: None,
        rng_seed: SEED,
        ..ProptestConfig::default()
    })]

    /// Valves shut: no gas enters or leaves, whatever the pistons do. The network integrates
    /// node masses; the lines move mass between nodes with equal and opposite terms, so the
    /// total changes only by round-off: each RK4 sub-step (≤ 0.25 ms) adds a few ulp
    /// (≈ 1e-16 relative) per node; the longest path here has ≈ 2000 sub-steps, so 1e-11
    /// relative is a bound with a margin of ~10×. A leak through a "shut" valve at 1 % of its
    /// full-open flow would change the mass by ~1e-3 within a millisecond.
    #[test]
    fn gas_mass_is_constant_with_valves_shut(
        p0 in prop::collection::vec(EXHAUST..=SUPPLY, 4),
        x_start in (0.0..=STROKE, 0.0..=STROKE),
        path in path_strategy(6),
    ) {
        let net = shut_network();
        let mut x = [x_start.0, x_start.1];
        let mut s = state_at(&net, &p0, &x);
        let m0 = net.total_mass(&s);
        let mut worst = 0.0f64;
        drive(&net, &mut s, &mut x, &path, 1e-3, |s, _, _| {
            worst = worst.max(((net.total_mass(s) - m0) / m0).abs());
        });
        prop_assert!(worst < 1e-11, "relative mass drift {worst:e}");
        // The valves really stayed shut.
        for sp in &s.spools {
            prop_assert_eq!(sp.x, 0.0);
        }
    }

    /// Closed piston path with valves shut: the pistons go out and come back to where they
    /// started, then rest until the lines have settled. The two gas volumes (m1 + l1 + s2 and
    /// m2 + l2 + s1) are closed and isothermal, so at rest each returns to the pressure
    /// `p = m·R·T/V` it started at (mass conserved, same volume): no energy was created. The
    /// work done on the gas, `W = −∮ Σ_c A_p·(P_1 − P_2)·dx_c`, equals the energy dissipated in
    /// the lines' viscous friction (the free energy `Σ m·R·T·ln(P/P_ref)` returns to its start
    /// value and the line flows to rest), so `W ≥ 0`: the gas never gives back more than it
    /// received.
    ///
    /// Tolerances: settling. The line + chamber loop is an RLC resonance of ≈ 9 Hz with the
    /// friction time constant τ_f = ρ·D²/(32·μ) ≈ 0.1–0.2 s (line.rs); after 4 s of rest the
    /// oscillation has decayed by e^(−4/(2·0.2)) ≈ 5e-5 of its amplitude (≤ the supply-exhaust
    /// span, 6e5 Pa, at the start), i.e. ≤ 30 Pa: 1e-4 relative (≥ 10 Pa at the lowest
    /// pressure, 1e5 Pa) covers it. Work: trapezoidal quadrature of `F·dx` over 0.2 ms steps
    /// has a relative error ≈ (ω·h)²/12 ≈ 1e-5 at ω = 2π·9 Hz; the bound `W ≥ −1e-4·Σ|F·dx|`
    /// is ten times that, while an energy-creating error of 1 % of the gross work would fail.
    #[test]
    fn closed_path_returns_pressures_and_absorbs_work(
        p_pairs in (EXHAUST..=SUPPLY, EXHAUST..=SUPPLY),
        x_start in (0.0..=STROKE, 0.0..=STROKE),
        path in path_strategy(4),
    ) {
        let net = shut_network();
        let x0 = [x_start.0, x_start.1];
        // Pair A: m1 (0) with s2 (3); pair B: m2 (1) with s1 (2). Equal pressure within a pair,
        // lines at rest: an equilibrium.
        let p0 = [p_pairs.0, p_pairs.1, p_pairs.1, p_pairs.0];
        let mut s = state_at(&net, &p0, &x0);
        let mut x = x0;
        let mut closed = path.clone();
        closed.push((x0[0], x0[1], 0.5));
        let area = [net.cylinder_area(0), net.cylinder_area(1)];
        let force = |s: &NetworkState, x: [f64; 2], c: usize| {
            area[c] * (net.node_pressure(s, net.cylinder_nodes(c)[0], &x)
                - net.node_pressure(s, net.cylinder_nodes(c)[1], &x))
        };
        let mut prev = s.clone();
        let (mut w_on_gas, mut gross) = (0.0, 0.0);
        drive(&net, &mut s, &mut x, &closed, 2e-4, |s, before, after| {
            for c in 0..2 {
                let f = 0.5 * (force(&prev, before, c) + force(s, after, c));
                let dx = after[c] - before[c];
                w_on_gas -= f * dx;
                gross += (f * dx).abs();
            }
            prev = s.clone();
        });
        prop_assert!((x[0] - x0[0]).abs() < 1e-12 && (x[1] - x0[1]).abs() < 1e-12);
        rest(&net, &mut s, x, 4.0);
        let p = pressures(&net, &s, &x);
        for n in 0..4 {
            prop_assert!(
                ((p[n] - p0[n]) / p0[n]).abs() < 1e-4,
                "node {n}: {} Pa after the cycle, {} Pa before", p[n], p0[n]
            );
        }
        prop_assert!(
            w_on_gas >= -1e-4 * gross,
            "the gas delivered {:.3e} J net over a closed cycle (gross {gross:.3e} J)", -w_on_gas
        );
    }

    /// Pistons at rest, no lines (each master node connects only to its valve): the valve's
    /// port flow always drives the node pressure towards the supply (spool > 0) or the exhaust
    /// (spool < 0), never past it, so pressures that start in [exhaust, supply] stay there.
    /// Tolerance 1e-9 relative: round-off of the RK4 update near the reservoir pressure, where
    /// the regularised (laminar) flow law goes smoothly to zero.
    #[test]
    fn pressures_stay_within_exhaust_and_supply_at_rest_without_lines(
        p0 in prop::collection::vec(EXHAUST..=SUPPLY, 4),
        commands in prop::collection::vec((-6.0f64..=6.0, -6.0f64..=6.0, -1.0f64..=1.0, -1.0f64..=1.0, 1e-4f64..0.05), 1..8),
        x_rest in (0.0..=STROKE, 0.0..=STROKE),
    ) {
        let net = open_loop_network(true);
        let x = [x_rest.0, x_rest.1];
        let mut s = state_at(&net, &p0, &x);
        for (u1, u2, xv1, xv2, t) in commands {
            s.voltage = vec![u1, u2];
            s.spools[0].x = xv1;
            s.spools[1].x = xv2;
            rest(&net, &mut s, x, t);
            for (n, p) in pressures(&net, &s, &x).into_iter().enumerate() {
                prop_assert!(
                    (EXHAUST * (1.0 - 1e-9)..=SUPPLY * (1.0 + 1e-9)).contains(&p),
                    "node {n}: {p} Pa"
                );
            }
        }
    }

    /// Pistons at rest, full network with its lines: random valve voltages and spool
    /// positions. The lines have inertance (paper eq. 10–14), so the gas column can overshoot:
    /// a node fed through a line may pass the pressure of the node feeding it, exactly as an
    /// underdamped second-order system passes its set-point. A lossless second-order response
    /// overshoots by at most the size of the step, and here every step is at most the span
    /// `supply − exhaust`, so the pressures stay in [0, supply + (supply − exhaust)] and
    /// finite (0: a column that drained a node stalls against the vacuum, see the next
    /// property).
    #[test]
    fn pressures_stay_finite_and_bounded_under_random_valve_commands(
        p0 in prop::collection::vec(EXHAUST..=SUPPLY, 4),
        commands in prop::collection::vec((-6.0f64..=6.0, -6.0f64..=6.0, -1.0f64..=1.0, -1.0f64..=1.0, 1e-4f64..0.2), 1..8),
        x_rest in (0.0..=STROKE, 0.0..=STROKE),
    ) {
        let net = open_loop_network(false);
        let x = [x_rest.0, x_rest.1];
        let mut s = state_at(&net, &p0, &x);
        let ceiling = SUPPLY + (SUPPLY - EXHAUST);
        for (u1, u2, xv1, xv2, t) in commands {
            s.voltage = vec![u1, u2];
            s.spools[0].x = xv1;
            s.spools[1].x = xv2;
            rest(&net, &mut s, x, t);
            for (n, p) in pressures(&net, &s, &x).into_iter().enumerate() {
                prop_assert!(p.is_finite() && p >= 0.0 && p <= ceiling, "node {n}: {p} Pa");
            }
            for q in &s.line_flow {
                prop_assert!(q.is_finite());
            }
        }
    }

    /// Random motions with random valve commands: compressing a closed chamber can legitimately
    /// raise its pressure above supply (Boyle: up to `P·V_max/V_d`), so the invariant is that
    /// pressures stay non-negative and finite, and chamber volumes never drop below the dead
    /// volume (the piston cannot pass the end stops). Non-negative, not positive: expanding a
    /// chamber while its line's gas column is flowing out can drain it completely in the
    /// one-element line model (a step far above its ≈ 0.75 Hz validity, line.rs), and then the
    /// column stalls against the vacuum (network.rs), with the gas mass conserved.
    #[test]
    fn pressures_finite_and_volumes_above_dead_volume_under_motion(
        p0 in prop::collection::vec(EXHAUST..=SUPPLY, 4),
        x_start in (0.0..=STROKE, 0.0..=STROKE),
        path in path_strategy(5),
        u in (-6.0f64..=6.0, -6.0f64..=6.0),
    ) {
        let net = open_loop_network(false);
        let mut x = [x_start.0, x_start.1];
        let mut s = state_at(&net, &p0, &x);
        s.voltage = vec![u.0, u.1];
        let mut bad = None;
        drive(&net, &mut s, &mut x, &path, 1e-3, |s, _, after| {
            for n in 0..net.num_nodes() {
                let p = net.node_pressure(s, n, &after);
                let v = net.node_volume(n, &after);
                if !(p.is_finite() && p >= 0.0 && v >= DEAD_VOLUME * (1.0 - 1e-12)) && bad.is_none() {
                    bad = Some((n, p, v, after));
                }
            }
        });
        prop_assert!(bad.is_none(), "node, p [Pa], V [m^3], x [m]: {bad:?}");
    }
}

// ---- Rapier level -----------------------------------------------------------------------------

/// Operator inputs, from gentle to violent: a hand position sine (amplitude up to 0.5 m, past
/// both end stops), a hand force step, or a direct rod force step of up to 5 kN (25 g on the
/// 0.2 kg rod: slams the end stop within ~30 ms).
fn operator_strategy() -> impl Strategy<Value = String> {
    prop_oneof![
        (0.0f64..0.5, 0.1f64..20.0).prop_map(|(a, f)| format!(
            "drive = \"hand_position\"\nprofile = {{ kind = \"sine\", amplitude = {a}, frequency = {f} }}"
        )),
        (-500.0f64..500.0, 0.0f64..0.1).prop_map(|(to, at)| format!(
            "drive = \"hand_force\"\nprofile = {{ kind = \"step\", from = 0.0, to = {to}, at = {at} }}"
        )),
        (-5000.0f64..5000.0, 0.0f64..0.1).prop_map(|(to, at)| format!(
            "drive = \"rod_force\"\nprofile = {{ kind = \"step\", from = 0.0, to = {to}, at = {at} }}"
        )),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 16,
        failure_persistence: None,
        rng_seed: SEED,
        ..ProptestConfig::default()
    })]

    /// No NaN/inf reaches Rapier: every rig body's position and velocity stays finite after
    /// every step, and every body is still there. 0.25 s per case at the 1 ms step (250 steps)
    /// covers the end-stop impacts of the strongest inputs.
    #[test]
    fn no_nan_or_inf_reaches_rapier(
        operator in operator_strategy(),
        controller_on in any::<bool>(),
        multibody in any::<bool>(),
        wall in prop::option::of(0.14f64..0.27),
    ) {
        let slave = match wall {
            Some(w) => format!("[slave]\nmode = \"obstacles\"\nobstacles = [{{ kind = \"wall\", position = {w} }}]"),
            None => "[slave]\nmode = \"free\"".into(),
        };
        let joints = if multibody { "multibody" } else { "impulse" };
        let text = format!(
            "rig = \"builtin:teleop_5m\"\nduration = 0.25\njoints = \"{joints}\"\n[controller]\nenabled = {controller_on}\n[operator]\n{operator}\n{slave}\n"
        );
        let sc = Scenario::from_str(&text, "prop.toml", Path::new(".")).expect("scenario");
        let mut sim = Simulation::new(&sc).expect("simulation");
        let handles: Vec<_> = sim.rig.links.values().copied().collect();
        let n_bodies = sim.world.bodies.len();
        for step in 0..250 {
            let row = sim.step();
            prop_assert!(row.values().iter().all(|v| v.is_finite()), "step {step}: {row:?}");
            prop_assert_eq!(sim.world.bodies.len(), n_bodies);
            for h in &handles {
                let b = sim.world.bodies.get(*h);
                prop_assert!(b.is_some(), "step {step}: a rig body is missing");
                let b = b.unwrap();
                let t = b.translation();
                let v = b.linvel();
                let w = b.angvel();
                prop_assert!(
                    t.is_finite() && v.is_finite() && w.is_finite(),
                    "step {step}: body at {t:?} moving {v:?}, {w:?}"
                );
            }
        }
    }
}

#[test]
fn the_default_scenario_is_the_one_the_rapier_property_starts_from() {
    // The Rapier property builds its scenarios from scratch on the builtin rig; the default
    // scenario must also load that way (it is what `cargo run` uses).
    assert!(DEFAULT_SCENARIO_TOML.contains("rig = "));
    Scenario::default_wall().expect("default scenario");
}

/// Regression (found by `gas_mass_is_constant_with_valves_shut`): a 6.9 bar → 1 bar step
/// across line l2 (m2 → s1) with the valves shut. The line's gas column, accelerated by the
/// step, drained the small master chamber m2 completely within ~25 ms; the integrator then
/// clamped m2's negative mass to zero, creating 4.5 % of the network's gas. Now the column
/// stalls against the vacuum and the deficit is taken back from s1: the total mass is
/// conserved to round-off (1e-11 relative, as in the property) and every pressure stays finite
/// and non-negative.
#[test]
fn inertial_line_draining_a_chamber_created_gas() {
    let net = shut_network();
    let mut x = [0.1094971353178205, 0.11332593111291749];
    let p0 = [101325.0, 686433.6148947092, 101325.0, 101325.0];
    let mut s = state_at(&net, &p0, &x);
    let m0 = net.total_mass(&s);
    let path = [
        (0.1562431959124946, 0.14914634247555833, 0.7105551834092905),
        (0.0, 0.0, 0.1),
    ];
    let mut p_min = f64::INFINITY;
    drive(&net, &mut s, &mut x, &path, 1e-3, |s, _, after| {
        for n in 0..4 {
            let p = net.node_pressure(s, n, &after);
            assert!(p.is_finite() && p >= 0.0, "node {n}: {p} Pa");
            p_min = p_min.min(p);
        }
        let drift = ((net.total_mass(s) - m0) / m0).abs();
        assert!(drift < 1e-11, "relative mass drift {drift:e}");
    });
    rest(&net, &mut s, x, 2.0);
    let drift = ((net.total_mass(&s) - m0) / m0).abs();
    assert!(
        drift < 1e-11,
        "relative mass drift {drift:e} after settling"
    );
    // The case does exercise the limiter: m2 is pulled (close) to vacuum.
    assert!(p_min < 0.2 * EXHAUST, "lowest pressure {p_min} Pa");
}
