//! Thermal cylinder chambers (issue 16, part 4; `plugin/pneumatics/thermal.rs`) against closed
//! forms: the adiabatic limit (`P·V^κ`, `T·V^(κ−1)` constant), the wall-heat relaxation at rest
//! (exponential with `τ = m·c_v/(h·A_w)`), the isothermal limit (the isothermal network, with
//! the gap shrinking as 1/h), the first law closed over a valve-driven run, the rig's steady
//! wall contact unchanged (thermal equilibrium is isothermal), and the URDF's typed errors.

use pneumatic_teleop::pneumatics::thermal::ChamberThermal;
use pneumatic_teleop::pneumatics::{
    CircuitSpec, CylinderMotion, CylinderSpec, Network, NetworkState,
};
use pneumatic_teleop::rig::DEFAULT_RIG_URDF;
use pneumatic_teleop::scenario::{self, Scenario};
use std::f64::consts::PI;

const KAPPA: f64 = 1.4;
const R: f64 = 287.05;
const T_WALL: f64 = 293.15;

use crate::common;

/// One fpmc2013 cylinder on nodes `a` (chamber 1) and `b`, nothing else, all at `p0` \[Pa\].
fn closed_cylinder(thermal: ChamberThermal, p0: f64) -> CircuitSpec {
    common::one_cylinder(thermal, p0, false)
}

/// The cylinder of [`closed_cylinder`] at 4 bar with chamber `a` fed by valve `va` and `b` by
/// `vb` (fpmc2013 valves, 7 bar supply, 1 atm exhaust), no controller.
fn valve_cylinder(thermal: ChamberThermal) -> CircuitSpec {
    common::one_cylinder(thermal, 4e5, true)
}

fn volume(x: f64, side_one: bool, cyl: &CylinderSpec) -> f64 {
    let len = if side_one { x } else { cyl.stroke.value - x };
    cyl.area.value * len + cyl.dead_volume.value
}

/// Moves the piston from `x0` at `v` for `t` seconds in 1 ms steps.
fn drive(net: &Network, st: &mut NetworkState, x0: f64, v: f64, t: f64) -> f64 {
    let dt = 1e-3;
    let n = (t / dt).round() as usize;
    for k in 0..n {
        let x = x0 + v * dt * k as f64;
        net.advance(st, &[CylinderMotion { x0: x, v }], dt);
    }
    x0 + v * dt * n as f64
}

#[test]
fn an_adiabatic_chamber_keeps_p_v_kappa_and_t_v_kappa_minus_one() {
    // h = 0 and no fixed volume: a closed chamber is an isentropic gas spring, so
    // P·V^κ and T·V^(κ−1) stay at their start values for any piston path. The temperature
    // state makes the volume change explicit (unlike the isothermal mass state), so this is
    // an integration-accuracy check: RK4 at 0.25 ms on rates of ≈ 3 1/s errs ≈ 1e-12; the
    // bound 1e-6 is the 0.5 % floor tightened to what an exact limit should give.
    let spec = closed_cylinder(ChamberThermal::energy(0.0), 3e5);
    let cyl = spec.cylinders[0].clone();
    let net = Network::new(&spec).unwrap();
    let x0 = 0.2;
    let mut st = net.initial_state(None, &[x0]);
    // Compress chamber 1 to x = 0.05, then expand to 0.25.
    let x1 = drive(&net, &mut st, x0, -0.3, 0.5);
    for (side_one, n) in [(true, 0), (false, 1)] {
        let (va, vb) = (volume(x0, side_one, &cyl), volume(x1, side_one, &cyl));
        let p = net.node_pressure(&st, n, &[x1]);
        let expect = 3e5 * (va / vb).powf(KAPPA);
        assert!(
            (p / expect - 1.0).abs() < 1e-6,
            "node {n}: {p} Pa vs {expect} Pa"
        );
        let t = net.node_temperature(&st, n);
        let expect_t = T_WALL * (va / vb).powf(KAPPA - 1.0);
        assert!(
            (t / expect_t - 1.0).abs() < 1e-6,
            "node {n}: {t} K vs {expect_t} K"
        );
    }
    let x2 = drive(&net, &mut st, x1, 0.4, 0.5);
    let p = net.node_pressure(&st, 0, &[x2]);
    let expect = 3e5 * (volume(x0, true, &cyl) / volume(x2, true, &cyl)).powf(KAPPA);
    assert!(
        (p / expect - 1.0).abs() < 1e-6,
        "after expansion: {p} vs {expect}"
    );
    // The gas mass is untouched (mass states).
    let m0: f64 = net.initial_state(None, &[x0]).node_mass.iter().sum();
    assert!((net.total_mass(&st) - m0).abs() <= 1e-15 * m0);
}

#[test]
fn wall_heat_relaxes_a_hot_chamber_at_rest_exponentially() {
    // Piston at rest, chamber 1 started at 350 K, no flow: m·c_v·Ṫ = h·A_w·(T_w − T), so
    // T(t) = T_w + (T_0 − T_w)·exp(−t/τ), τ = m·c_v/(h·A_w), A_w = 2·A_p + π·D·V/A_p, and the
    // pressure follows P = m·R·T/V. Computed here from the cylinder's geometry, not from the
    // model's helpers. RK4 at 0.25 ms on 1/τ ≈ 2.5 1/s: error ≈ 1e-11; bound 1e-7 of ΔT_0.
    let h = 25.0;
    let spec = closed_cylinder(ChamberThermal::energy(h), 3e5);
    let cyl = spec.cylinders[0].clone();
    let net = Network::new(&spec).unwrap();
    let x = 0.1;
    let mut st = net.initial_state(None, &[x]);
    st.chamber_temperature[0] = 350.0;
    let v = volume(x, true, &cyl);
    let m = st.node_mass[0];
    let a = cyl.area.value;
    let bore = (4.0 * a / PI).sqrt();
    let a_w = 2.0 * a + PI * bore * v / a;
    let tau = m * R / (KAPPA - 1.0) / (h * a_w);
    for _ in 1..=4 {
        drive(&net, &mut st, x, 0.0, 0.25 * tau);
        let t = T_WALL + (350.0 - T_WALL) * (-st.time / tau).exp();
        let got = net.node_temperature(&st, 0);
        assert!(
            (got - t).abs() < 1e-7 * (350.0 - T_WALL),
            "t = {} s: {got} K vs {t} K",
            st.time
        );
        let p = net.node_pressure(&st, 0, &[x]);
        assert!((p / (m * R * t / v) - 1.0).abs() < 1e-9);
    }
    // Chamber 2 started at T_w stays there.
    assert!((net.node_temperature(&st, 1) - T_WALL).abs() < 1e-9);
}

/// Largest relative pressure difference of chambers 1 and 2 between a thermal network with
/// coefficient `h` and the isothermal one over the same slow piston cycle.
fn isothermal_gap(h: f64) -> f64 {
    let iso = Network::new(&closed_cylinder(ChamberThermal::Isothermal, 3e5)).unwrap();
    let th = Network::new(&closed_cylinder(ChamberThermal::energy(h), 3e5)).unwrap();
    let (mut si, mut st) = (
        iso.initial_state(None, &[0.2]),
        th.initial_state(None, &[0.2]),
    );
    let mut gap: f64 = 0.0;
    let (dt, v) = (1e-3, -0.05);
    for k in 0..3000 {
        let x = 0.2 + v * dt * k as f64;
        let mo = [CylinderMotion { x0: x, v }];
        iso.advance(&mut si, &mo, dt);
        th.advance(&mut st, &mo, dt);
        let xe = [x + v * dt];
        for n in 0..2 {
            let (pi, pt) = (
                iso.node_pressure(&si, n, &xe),
                th.node_pressure(&st, n, &xe),
            );
            gap = gap.max((pt / pi - 1.0).abs());
        }
    }
    gap
}

#[test]
fn a_well_cooled_chamber_approaches_the_isothermal_chamber_as_one_over_h() {
    // A 0.05 m/s compression over 3 s (chamber 1 from 94 to 32 cm³). For τ ≪ the motion the
    // thermal chamber lags the isothermal one by ΔP/P ≈ (κ−1)·τ·|V̇|/V ∝ 1/h: the gap must be
    // within the 0.5 % at h = 2e4 W/(m²·K) and halve (within 10 %, the O(1/h²) rest)
    // when h doubles.
    let (g1, g2) = (isothermal_gap(1e4), isothermal_gap(2e4));
    eprintln!("isothermal gap: {g1:e} at h = 1e4, {g2:e} at 2e4");
    assert!(g2 < 0.005, "gap at h = 2e4: {g2}");
    let ratio = g1 / g2;
    assert!(
        (ratio - 2.0).abs() < 0.2,
        "gap ratio {ratio} (h = 1e4: {g1}, 2e4: {g2})"
    );
}

#[test]
fn the_first_law_closes_for_valve_driven_chambers() {
    // Two thermal chambers (h = 30 W/(m²·K)), each fed by its own valve, driven open loop
    // (spool commands ±, a 2 Hz sine) while the piston oscillates. With no fixed volume the
    // gas entering or leaving chamber n is the valve's flow, so the energy flows are, from
    // public quantities only:
    //   H = c_p·T_up·ṁ_valve (T_up = T_w in, T_c out), Q̇ = h·A_w·(T_w − T_c), W = P·V̇,
    // and U_c = P·V/(κ−1). Over 0.6 s, U_c(t) − U_c(0) − ∫(H + Q̇ − W) dt, divided by ∫(|H| +
    // |Q̇| + |W|) dt, must be below 1e-6 (the figure).
    let h = 30.0;
    let spec = valve_cylinder(ChamberThermal::energy(h));
    let cyl = spec.cylinders[0].clone();
    let net = Network::new(&spec).unwrap();
    let (a, stroke) = (cyl.area.value, cyl.stroke.value);
    let bore = (4.0 * a / PI).sqrt();
    let cp = KAPPA * R / (KAPPA - 1.0);
    let xm = |t: f64| 0.1375 - 0.05 * (2.0 * PI * 1.5 * t).cos() + 0.05;
    let vm = |t: f64| 0.05 * 2.0 * PI * 1.5 * (2.0 * PI * 1.5 * t).sin();
    let mut st = net.initial_state(None, &[xm(0.0)]);
    // Energy flows and internal energies of both chambers at piston position x, velocity v.
    let flows = |st: &NetworkState, x: f64, v: f64| -> ([f64; 2], [f64; 2], [f64; 2]) {
        let (mut f, mut u, mut mag) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        for n in 0..2 {
            let side_one = n == 0;
            let vol = if side_one { a * x } else { a * (stroke - x) } + cyl.dead_volume.value;
            let dv = if side_one { a * v } else { -a * v };
            let p = net.node_pressure(st, n, &[x]);
            let t_c = net.node_temperature(st, n);
            let mdot = net.valve_flow(st, n, &[x]);
            let t_up = if mdot > 0.0 { T_WALL } else { t_c };
            let (enthalpy, heat, work) = (
                cp * t_up * mdot,
                h * (2.0 * a + PI * bore * vol / a) * (T_WALL - t_c),
                p * dv,
            );
            f[n] = enthalpy + heat - work;
            u[n] = p * vol / (KAPPA - 1.0);
            mag[n] = enthalpy.abs() + heat.abs() + work.abs();
            // The model's own account agrees with this one.
            let e = net.chamber_energy_flows(st, n, &[x], &[v]).unwrap();
            let own = e.enthalpy_in + e.heat_in - e.work_out;
            assert!(
                (own - f[n]).abs() <= 1e-9 * mag[n].max(1e-9),
                "{own} vs {}",
                f[n]
            );
        }
        (f, u, mag)
    };
    // The piston path is piecewise linear (velocity held over each 50 µs step, as the Rapier
    // coupling hands it over), and the valve voltages are held over each step, so the
    // integrand is smooth within a step: Simpson per step (start, middle, end), error ≈ 1e-12
    // of the flows.
    let dt = 5e-5;
    let (mut x, mut inflow, mut total) = (xm(0.0), [0.0; 2], [0.0; 2]);
    let u0 = flows(&st, x, vm(0.0)).1;
    for k in 0..12_000 {
        let t = k as f64 * dt;
        let v = vm(t);
        st.voltage = vec![
            3.0 * (2.0 * PI * 2.0 * t).sin(),
            -2.0 * (2.0 * PI * 2.0 * t + 0.5).sin(),
        ];
        let (f0, _, m0) = flows(&st, x, v);
        net.advance(&mut st, &[CylinderMotion { x0: x, v }], 0.5 * dt);
        let xh = x + 0.5 * dt * v;
        let (fh, _, mh) = flows(&st, xh, v);
        net.advance(&mut st, &[CylinderMotion { x0: xh, v }], 0.5 * dt);
        x += dt * v;
        let (f1, _, m1) = flows(&st, x, v);
        for n in 0..2 {
            inflow[n] += dt / 6.0 * (f0[n] + 4.0 * fh[n] + f1[n]);
            total[n] += dt / 6.0 * (m0[n] + 4.0 * mh[n] + m1[n]);
        }
    }
    let u1 = flows(&st, x, 0.0).1;
    for n in 0..2 {
        let residual = (u1[n] - u0[n]) - inflow[n];
        assert!(
            residual.abs() <= 1e-6 * total[n],
            "chamber {n}: ΔU = {} J, ∫flows = {} J, residual {residual:e} J of {} J",
            u1[n] - u0[n],
            inflow[n],
            total[n]
        );
        eprintln!(
            "chamber {n}: residual {:e} of the exchanged energy",
            residual / total[n]
        );
    }
    // The run exchanged real heat and ran through both flow directions.
    assert!(net.node_temperature(&st, 0) != T_WALL);
}

/// The shipped 5 m rig with both cylinders' chambers thermal (coefficient `h`), as URDF text.
fn thermal_rig(h: f64) -> String {
    let mut text = DEFAULT_RIG_URDF.to_string();
    for c in ["master", "slave"] {
        let tag = format!("<cylinder name=\"{c}\"");
        assert!(text.contains(&tag));
        text = text.replace(
            &tag,
            &format!("{tag} thermal=\"energy\" heat_transfer=\"{h}\""),
        );
    }
    text
}

#[test]
fn the_thermal_rig_settles_to_the_isothermal_wall_contact() {
    // In steady contact every flow has stopped and the chambers have relaxed to the wall
    // temperature (τ ≈ 0.2–1 s at h = 20 W/(m²·K)), so the held state is the isothermal one:
    // the same felt and contact force (K_s·(x_m − x_s), set by the controller) and the same
    // positions. Run 10 s (ramp in 2 s, then ≥ 8 τ of rest). Bound: 0.2 % of the force; the
    // remaining exp(−8) of the thermal transient and the steady window's mean account for it.
    let dir = std::env::temp_dir().join(format!("thermal_rig_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("thermal.urdf"), thermal_rig(20.0)).unwrap();
    let load = |rig: &str, dt: f64| {
        let text = format!(
            "rig = \"{rig}\"\nduration = 10.0\nphysics_step = {dt}\n\
             [operator]\ndrive = \"hand_position\"\n\
             profile = {{ kind = \"ramp\", to = 0.2, start = 0.2, duration = 2.0 }}\n\
             [slave]\nmode = \"obstacles\"\nobstacles = [{{ kind = \"wall\", position = 0.16 }}]\n"
        );
        Scenario::from_str(&text, "thermal.toml", &dir).unwrap()
    };
    let iso = scenario::run(&load("builtin:teleop_5m", 1e-3), |_| {}).unwrap();
    let f_iso = iso.summary.steady.f_contact_n;
    assert!(f_iso > 10.0, "the slave presses on the wall: {f_iso} N");
    for dt in [1e-3, 1.0 / 60.0] {
        let th = scenario::run(&load("thermal.urdf", dt), |_| {}).unwrap();
        assert!(th.summary.bounded, "dt {dt}: unbounded");
        let s = &th.summary.steady;
        for (what, got) in [("contact", s.f_contact_n), ("felt", s.f_hand_n)] {
            assert!(
                (got - f_iso).abs() <= 2e-3 * f_iso,
                "dt {dt}: {what} {got} N vs isothermal {f_iso} N"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn thermal_chambers_stiffen_the_fast_gas_spring_by_kappa() {
    // Linearised about rest, a closed thermal chamber (V_f = 0) has ∂Ṗ/∂x from the energy
    // equation alone: −κ·P·A_p/V for h = 0 (isentropic), the isothermal network −P·A_p/V.
    // Read both from the network's exact (dual-number) right-hand side: chamber 1 at 3 bar,
    // x = 0.1 m, moving at 1e-3 m/s. Expected exactly, to round-off (1e-9).
    use pneumatic_teleop::pneumatics::dual::Dual;
    let x = 0.1;
    for (thermal, factor) in [
        (ChamberThermal::energy(0.0), KAPPA),
        (ChamberThermal::Isothermal, 1.0),
    ] {
        let spec = closed_cylinder(thermal, 3e5);
        let cyl = spec.cylinders[0].clone();
        let net = Network::new(&spec).unwrap();
        let st = net.initial_state(None, &[x]);
        let y: Vec<Dual> = net
            .pack_state(&st)
            .iter()
            .map(|&v| Dual::new(v, 0.0))
            .collect();
        let xs = [Dual::new(x, 1.0)];
        let vs = [Dual::new(1e-3, 0.0)];
        let mut dy = vec![Dual::new(0.0, 0.0); y.len()];
        net.rhs(&y, &[], &xs, &vs, &mut dy);
        let dp_dx = net.packed_node_pressure(&y, 0, &xs).d;
        let v = volume(x, true, &cyl);
        let expect = -factor * 3e5 * cyl.area.value / v;
        // Isothermal: the pressure itself follows x (mass state). Thermal: P depends on x
        // through V_c at fixed T_c, and the temperature rate carries the rest of the κ; the
        // pressure after a small quick step δx is P + (∂P/∂x + ∂P/∂T·∂T/∂x)·δx, with
        // ∂T/∂x = Ṫ/ẋ for an isentropic path.
        let total = if factor == 1.0 {
            dp_dx
        } else {
            let t_c = net.node_temperature(&st, 0);
            let p = net.node_pressure(&st, 0, &[x]);
            dp_dx + p / t_c * (dy[y.len() - 2].v / 1e-3)
        };
        assert!(
            (total / expect - 1.0).abs() < 1e-9,
            "{factor}: {total} Pa/m vs {expect} Pa/m"
        );
        // The coupling's gas-spring stiffness is the same fast stiffness.
        let k = net.cylinder_stiffness(&st, 0, &[x]);
        let v2 = volume(x, false, &cyl);
        let k_expect = factor * cyl.area.value.powi(2) * (3e5 / v + 3e5 / v2);
        assert!(
            (k / k_expect - 1.0).abs() < 1e-9,
            "{factor}: k {k} vs {k_expect}"
        );
    }
}
