//! The distributed line (`pneumatics::line_distributed`, issue 16 part 3): its transfer against
//! the exact laminar line (Bessel functions, `pneumatics::line_exact`), the network's own
//! linearisation against that ladder, and its steady and conservative behaviour in the time
//! domain. Every expected value comes from the exact line, a closed form or a conservation law.

use crate::common;

use nalgebra::Complex;
use pneumatic_teleop::pneumatics::line_distributed::{self, Design, LineGas};
use pneumatic_teleop::pneumatics::line_exact::{lumped_blocked_transfer, LineState};
use pneumatic_teleop::pneumatics::params::Param;
use pneumatic_teleop::pneumatics::{
    CircuitSpec, Gas, LineSpec, Network, NetworkState, NodeSpec, ReservoirSpec, Source,
};

/// Mean pressure of the comparisons: the paper rig's bias pressure `P_eq` ≈ 5.3 bar \[Pa\].
const P_BAR: f64 = 5.3e5;

fn node(name: &str, extra_volume: f64) -> NodeSpec {
    NodeSpec {
        name: name.into(),
        extra_volume: Param::new(extra_volume, Source::Assumption("test")),
    }
}

fn line_state(length: f64) -> LineState {
    let g = Gas::default();
    LineState {
        diameter: 0.004,
        length,
        p_mean: P_BAR,
        rt: g.rt(),
        mu: g.viscosity.value,
        kappa: g.kappa.value,
        prandtl: g.prandtl.value,
    }
}

fn line_gas() -> LineGas {
    let g = Gas::default();
    LineGas {
        rt: g.rt(),
        mu: g.viscosity.value,
        kappa: g.kappa.value,
        prandtl: g.prandtl.value,
    }
}

/// A circuit of two closed nodes joined by one distributed 4 mm line, at `P_BAR`.
fn two_node_circuit(length: f64, f_max: f64, v_in: f64, v_out: f64) -> CircuitSpec {
    CircuitSpec {
        gas: Gas::default(),
        nodes: vec![node("in", v_in), node("out", v_out)],
        lines: vec![LineSpec::fpmc2013("l", "in", "out")
            .length(length)
            .distributed(f_max)],
        reservoirs: vec![ReservoirSpec {
            name: "ref".into(),
            pressure: Param::new(P_BAR, Source::Assumption("test")),
        }],
        cylinders: vec![],
        valves: vec![],
        sensors: vec![],
        controllers: vec![],
        initial_pressure: Some(P_BAR),
    }
}

/// The four terminal transfers of a 2-port `[P₁; Q₁] = M·[P₂; Q₂]`: blocked end (`Q₂ = 0`)
/// `P₂/P₁ = 1/a` and `Q₁/P₁ = c/a`; open end (`P₂ = 0`) `Q₂/Q₁ = 1/d` and `P₁/Q₁ = b/d`.
fn transfers(m: [[Complex<f64>; 2]; 2]) -> [Complex<f64>; 4] {
    let one = Complex::new(1.0, 0.0);
    [
        one / m[0][0],
        m[1][0] / m[0][0],
        one / m[1][1],
        m[0][1] / m[1][1],
    ]
}

#[test]
fn distributed_line_meets_the_exact_line_within_2_percent_and_2_degrees_up_to_30_hz() {
    // Issue 16's floor: magnitude within 2 % (of the exact magnitude) and phase within 2°, for
    // pressure and flow transfers, at every frequency of a 600-point grid over 0.05–30 Hz, for
    // 5, 10 and 15 m of 4 mm line at 5.3 bar. The design is the one the network builds
    // (`CircuitSpec::distributed_design`, max_frequency 30 Hz, terms at the circuit's 5.3 bar).
    let mut worst = (0.0f64, 0.0f64);
    for length in [5.0, 10.0, 15.0] {
        let spec = two_node_circuit(length, 30.0, 1e-6, 1e-6);
        let design = spec.distributed_design(&spec.lines[0], 30.0);
        let l = line_state(length);
        for i in 0..600 {
            let f = 0.05 + (30.0 - 0.05) * i as f64 / 599.0;
            let s = Complex::new(0.0, 2.0 * std::f64::consts::PI * f);
            let exact = transfers(l.transfer_matrix(s));
            let model = transfers(line_distributed::transfer_matrix(&l, &design, s));
            for (k, (e, m)) in exact.iter().zip(&model).enumerate() {
                let mag = (m.norm() / e.norm() - 1.0).abs();
                let phase = (m / e).arg().to_degrees().abs();
                worst = (worst.0.max(mag), worst.1.max(phase));
                assert!(
                    mag <= 0.02 && phase <= 2.0,
                    "{length} m, {f:.2} Hz, transfer {k}: {:.2} % / {phase:.2}° (N = {})",
                    100.0 * mag,
                    design.segments
                );
            }
        }
    }
    // The documented figure (line_distributed.rs, docs/lines.md): 1.6 % / 1.0° (the worst
    // magnitude is the open-end input impedance of 15 m near 30 Hz). A regression that keeps
    // inside 2 % but loses the margin shows here.
    assert!(worst.0 < 0.0165 && worst.1 < 1.05, "{worst:?}");
}

#[test]
fn below_the_papers_bound_the_distributed_line_recovers_the_lumped_element() {
    // Paper eq. 11: the single lumped element is valid below 4ν/A ≈ 0.75 Hz. There the
    // distributed line and the lumped element must agree to within the lumped element's own
    // error against the exact line (≤ 2.6 % / 2.1° at 15 m, 0.75 Hz, docs/lines.md) plus the
    // distributed line's (≤ 0.1 % there): 3 % / 2.5°; and at 0.05 Hz to 0.1 % / 0.2°, where
    // both are the quasi-static Poiseuille–isothermal line.
    for length in [5.0, 10.0, 15.0] {
        let spec = two_node_circuit(length, 30.0, 1e-6, 1e-6);
        let design = spec.distributed_design(&spec.lines[0], 30.0);
        let l = line_state(length);
        for (f, tol_mag, tol_deg) in [(0.05, 1e-3, 0.2), (0.25, 0.03, 2.5), (0.75, 0.03, 2.5)] {
            let s = Complex::new(0.0, 2.0 * std::f64::consts::PI * f);
            let d = transfers(line_distributed::transfer_matrix(&l, &design, s))[0];
            let p = lumped_blocked_transfer(&l, s);
            let (mag, deg) = (
                (d.norm() / p.norm() - 1.0).abs(),
                (d / p).arg().to_degrees().abs(),
            );
            assert!(
                mag <= tol_mag && deg <= tol_deg,
                "{length} m {f} Hz: {:.3} % / {deg:.3}°",
                100.0 * mag
            );
        }
    }
}

#[test]
fn the_network_linearises_to_the_distributed_ladder_transfer() {
    // The time-domain element is the ladder of `line_distributed::transfer_matrix`: the
    // network's right-hand side, linearised with dual numbers at rest, with the inlet node's
    // pressure as input and a small closed outlet volume V_out (Q₂ = (V_out/P̄)·s·P₂), must give
    // P₂/P₁ = 1/(a + b·s·V_out/P̄) from that chain matrix. Bands 5 and 10 Hz keep the state
    // count small (≈ 40 and 230).
    let g = Gas::default();
    let v_out = 2e-6;
    for (length, f_max) in [(5.0, 5.0), (15.0, 10.0)] {
        let spec = two_node_circuit(length, f_max, 1e-6, v_out);
        let net = Network::new(&spec).unwrap();
        let design = spec.distributed_design(&spec.lines[0], f_max);
        let state = net.initial_state(Some(P_BAR), &[]);
        let y0 = net.pack_state(&state);
        assert_eq!(
            y0.len(),
            2 + design.num_states(),
            "states: the two end nodes and the line's"
        );
        let jac = common::jacobian(&net, &y0);
        let l = line_state(length);
        for f in [0.5, 2.0, 0.5 * f_max, f_max] {
            let s = Complex::new(0.0, 2.0 * std::f64::consts::PI * f);
            let p_out = common::node_pressure_transfer(&net, &jac, g.rt(), s);
            let t = line_distributed::transfer_matrix(&l, &design, s);
            let ladder = Complex::new(1.0, 0.0) / (t[0][0] + t[0][1] * s * (v_out / P_BAR));
            // The same linear system written two ways; LU on ≤ 230 states with time constants
            // from 1e-4 to 1 s (condition ≈ 1e7): 1e-6 relative.
            assert!(
                (p_out - ladder).norm() <= 1e-6 * ladder.norm(),
                "{length} m, {f} Hz: network {p_out}, ladder {ladder}"
            );
        }
    }
}

#[test]
fn steady_flow_through_a_distributed_line_is_hagen_poiseuille_and_mass_is_conserved() {
    // Two 100 m³ nodes 100 Pa apart at 4 bar: after 3 s (≈ 16 of the slowest friction time
    // constant τ₀/j₁² ≈ 0.18 s, and of the slowest heat term) the inlet and outlet flows are
    // the Hagen–Poiseuille flow ΔP·ρ·A·D²/(32·μ·L) of the current ΔP. Remainders: e^{−16} ≈
    // 1e-7 of the transient, the drift of ΔP over the lag (τ/τ_RC ≈ 1e-4): 3e-4 relative.
    let g = Gas::default();
    let (rt, mu) = (g.rt(), g.viscosity.value);
    let (p_mean, dp0, big, length, dia) = (4.0e5, 100.0, 100.0, 5.0, 0.004);
    let mut spec = two_node_circuit(length, 30.0, big, big);
    spec.initial_pressure = Some(p_mean);
    let net = Network::new(&spec).unwrap();
    let mut state = net.initial_state(Some(p_mean), &[]);
    let (va, vb) = (net.node_volume(0, &[]), net.node_volume(1, &[]));
    state.node_mass[0] = (p_mean + 0.5 * dp0) * va / rt;
    state.node_mass[1] = (p_mean - 0.5 * dp0) * vb / rt;
    let m0 = net.total_mass(&state);
    for _ in 0..3000 {
        net.advance(&mut state, &[], 1e-3);
    }
    let dp = net.node_pressure(&state, 0, &[]) - net.node_pressure(&state, 1, &[]);
    let rho = p_mean / rt;
    let area = std::f64::consts::PI * dia * dia / 4.0;
    let hp = dp * rho * area * dia * dia / (32.0 * mu * length);
    let inlet = net.line_inlet_flow(&state, 0);
    assert!(
        ((inlet - hp) / hp).abs() < 3e-4,
        "inlet {inlet:e} vs HP {hp:e}"
    );
    // Mass: every element moves gas between two nodes; 475 kg of states, 12 000 sub-steps of
    // rounding (≈ 1e-16·m each): 1e-12 relative.
    let m1 = net.total_mass(&state);
    assert!(((m1 - m0) / m0).abs() < 1e-12, "{m0} → {m1}");
}

#[test]
fn a_fast_pressure_step_sees_the_adiabatic_line_and_a_slow_one_the_isothermal_line() {
    // The heat side nodes' two limits. Fast (heat frozen): the compliance is that of the main
    // nodes alone, whose volumes must sum to V_line/κ (adiabatic). Slow: with the side nodes,
    // V_line (isothermal) — and a mass pulse given to a closed 5 m line settles, long after
    // the slowest heat time constant σ·τ₀/j₁² ≈ 0.13 s, at Boyle's pressure
    // P̄ + Δm·R·T/V_total in every node. (The frequency-dependent path between the limits is
    // the transfer test above.)
    let length = 5.0;
    let spec = two_node_circuit(length, 30.0, 1e-7, 1e-7);
    let net = Network::new(&spec).unwrap();
    let design = spec.distributed_design(&spec.lines[0], 30.0);
    let v_line = std::f64::consts::PI * 0.004f64.powi(2) / 4.0 * length;
    let kappa = Gas::default().kappa.value;
    let per_main = 1 + design.thermal.len();
    let (mut v_main, mut v_all) = (0.0, 0.0);
    for n in 2..net.num_nodes() {
        let v = net.node_volume(n, &[]);
        v_all += v;
        if (n - 2) % per_main == 0 {
            v_main += v;
        }
    }
    assert!(
        ((v_main - v_line / kappa) / v_line).abs() < 1e-12,
        "{v_main}"
    );
    assert!(((v_all - v_line) / v_line).abs() < 1e-12, "{v_all}");
    // Isothermal end state of a pulse, from mass conservation and Boyle's law.
    let g = Gas::default();
    let mut state: NetworkState = net.initial_state(Some(P_BAR), &[]);
    let dm = 1e-9;
    state.node_mass[0] += dm;
    for _ in 0..3000 {
        net.advance(&mut state, &[], 1e-3);
    }
    let v_total = v_line + 2e-7;
    let p_iso = P_BAR + dm * g.rt() / v_total;
    for n in 0..net.num_nodes() {
        let p = net.node_pressure(&state, n, &[]);
        // 3 s ≈ 20 slowest heat time constants: e^{−20} of the 0.17 Pa step.
        assert!(
            (p - p_iso).abs() < 1e-6 * (p_iso - P_BAR),
            "node {n}: {p} vs {p_iso}"
        );
    }
}

#[test]
fn the_design_follows_the_band() {
    // Segment rule N = ceil(ω_max·L/(0.15·c)) with c = sqrt(κRT) ≈ 343 m/s.
    let g = line_gas();
    let c = (g.kappa * g.rt).sqrt();
    for (l, f) in [(5.0, 30.0), (15.0, 30.0), (15.0, 10.0)] {
        let d = Design::new(0.004, l, &g, P_BAR, f, None);
        let n = (2.0 * std::f64::consts::PI * f * l / (0.15 * c)).ceil() as usize;
        assert_eq!(d.segments, n);
        // Every kept exact term is inside 3·ω_max; the remainder (last) is faster.
        let tau0 = line_distributed::viscous_tau0(0.004, P_BAR, &g);
        let w = 2.0 * std::f64::consts::PI * f;
        for t in &d.viscous[..d.viscous.len() - 1] {
            assert!(
                1.0 / (t.tau_factor * tau0) <= 3.0 * w || t.tau_factor == d.viscous[0].tau_factor
            );
        }
        assert!(1.0 / (d.viscous.last().unwrap().tau_factor * tau0) > 3.0 * w);
    }
}

#[test]
fn the_rig_with_distributed_lines_keeps_the_closed_form_rest_error_of_a_valve_offset() {
    // At rest no gas flows, so the line model cannot matter: the rest error of a null-offset
    // pair is A_p·(x₀,₁ − x₀,₂)/(K_s·K_v·K_p) (tests/suite/model_extensions.rs) whatever the line.
    // Here on the whole Rapier rig with both 5 m lines distributed (band 10 Hz, 2 × ≈ 110
    // states): the time-domain element runs stably in the coupled rig and settles to it.
    use pneumatic_teleop::pneumatics::circuit::LineModel;
    use pneumatic_teleop::scenario::{self, Scenario};
    let text = "rig = \"builtin:teleop_5m\"\nduration = 6.0\n[parameters]\n\
                \"valve.v1.null_offset\" = 0.01\n\"valve.v2.null_offset\" = -0.01\n\
                [operator]\ndrive = \"hand_position\"\nprofile = { kind = \"hold\" }\n\
                [slave]\nmode = \"free\"\n";
    let mut sc = Scenario::from_str(text, "distributed.toml", std::path::Path::new(".")).unwrap();
    for l in &mut sc.circuit.lines {
        l.model = LineModel::Distributed {
            max_frequency: Param::new(10.0, Source::Code),
        };
        l.segments = 0;
    }
    let c = &sc.circuit;
    let expect = c.cylinders[0].area.value * 0.02
        / (c.controllers[0].ks.value * c.valves[0].spool.gain.value * c.controllers[0].kp.value);
    let r = scenario::run(&sc, |_| {}).unwrap();
    assert!(r.summary.bounded);
    let e = r.summary.steady.error_m;
    // As in model_extensions.rs: 0.5 % for the settling left after 6 s and the f32 floor.
    assert!(
        (e - expect).abs() <= 0.005 * expect.abs(),
        "rest error {e:e} m, closed form {expect:e} m"
    );
}

/// The 5 m distributed rig as a scenario, its lines' `max_frequency` left out (`None`) or set.
fn distributed_5m(band: Option<f64>) -> pneumatic_teleop::scenario::Scenario {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("urdf/teleop_5m_distributed.urdf")).unwrap();
    let attr = band.map_or(String::new(), |f| format!(" max_frequency=\"{f}\""));
    let text = text.replace(" max_frequency=\"30\"", &attr);
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"));
    let name = format!(
        "band_{}.urdf",
        band.map_or("auto".into(), |f| f.to_string())
    );
    std::fs::write(dir.join(&name), text).unwrap();
    let sc = format!(
        "rig = \"{name}\"\nduration = 1.0\n[operator]\ndrive = \"hand_position\"\n\
         profile = {{ kind = \"hold\" }}\n"
    );
    pneumatic_teleop::scenario::Scenario::from_str(&sc, &name, dir).expect("rig loads")
}

#[test]
fn a_left_out_line_band_is_chosen_from_the_margins_within_the_stated_accuracy() {
    use pneumatic_teleop::analysis::{self, line_band, Timing};
    let margins = |sc: &pneumatic_teleop::scenario::Scenario| {
        let l = analysis::stiffness_loop(sc).unwrap();
        let c = &l.plant.network.controllers()[l.controller];
        let inner = l.inner(c.kp, Timing::Sampled);
        let ev = inner.evaluator();
        let freqs = l.default_grid(Timing::Sampled);
        let h = ev.freq_responses(&freqs, 0, 0);
        (l.margins_with(&ev, &h, c.ks, &freqs), l.plant.lti.order())
    };
    // Set in the rig: never changed.
    let (_, none) = line_band::resolve(&distributed_5m(Some(30.0)), Timing::Sampled).unwrap();
    assert_eq!(none, None);
    // Left out: a smaller model whose margins match the full 30 Hz band (the simulation's
    // default, 832 states) to the stated accuracy. The comparison is against the larger model,
    // not the band the rule compared with.
    let (sc, choice) = line_band::resolve(&distributed_5m(None), Timing::Sampled).unwrap();
    let choice = choice.expect("the lines leave their band out");
    assert_eq!(choice.lines, ["l1", "l2"]);
    let (full, full_states) = margins(&distributed_5m(Some(30.0)));
    let (chosen, states) = margins(&sc);
    assert_eq!(states, choice.states);
    assert!(choice.band_hz < 30.0 && states < full_states, "{choice:?}");
    assert!(
        (chosen.phase_margin_deg - full.phase_margin_deg).abs() <= line_band::PHASE_MARGIN_TOL_DEG,
        "{chosen:?} vs {full:?}"
    );
    assert!(
        (chosen.gain_margin_db - full.gain_margin_db).abs() <= line_band::GAIN_MARGIN_TOL_DB,
        "{chosen:?} vs {full:?}"
    );
}
