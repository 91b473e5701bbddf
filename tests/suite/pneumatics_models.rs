//! Physics tests of the pure pneumatic layer (`pneumatic_teleop::pneumatics`).
//!
//! Every expected value comes from a closed-form formula, a conservation law, or an independent
//! computation written out here (never from the code under test), and every tolerance says why it
//! has its size. Numbers are SI throughout; pressures are absolute.

use crate::common;

use pneumatic_teleop::pneumatics::chamber::{self, ChamberSide};
use pneumatic_teleop::pneumatics::controller::{bias_pressure, stiffness_law};
use pneumatic_teleop::pneumatics::leakage::{self, ValveImperfections};
use pneumatic_teleop::pneumatics::params::Param;
use pneumatic_teleop::pneumatics::presets::fpmc2013;
use pneumatic_teleop::pneumatics::valve::{port_mass_flow, FlowLaw};
use pneumatic_teleop::pneumatics::{
    CircuitSpec, CylinderMotion, CylinderSpec, Gas, HandParams, LineLump, LineSpec, Network,
    NodeSpec, ReservoirSpec, Source, SpoolParams, SpoolState, ValveParams,
};

/// Supply pressure of the paper circuit (6 bar gauge) [Pa].
const P_S: f64 = 701_325.0;
/// Exhaust / ambient pressure [Pa].
const P_T: f64 = 101_325.0;
/// Machine epsilon.
const EPS: f64 = f64::EPSILON;

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

// ---------------------------------------------------------------------------------------------
// Spec helpers (the component specs come from `presets`: ValveParams::fpmc2013(), …)
// ---------------------------------------------------------------------------------------------

fn node(name: &str, extra_volume: f64) -> NodeSpec {
    NodeSpec {
        name: name.into(),
        extra_volume: Param::new(extra_volume, Source::Assumption("test")),
    }
}

fn reservoir(name: &str, pressure: f64) -> ReservoirSpec {
    ReservoirSpec {
        name: name.into(),
        pressure: Param::new(pressure, Source::Assumption("test")),
    }
}

fn empty_circuit() -> CircuitSpec {
    CircuitSpec {
        gas: Gas::default(),
        reservoirs: vec![],
        nodes: vec![],
        cylinders: vec![],
        valves: vec![],
        lines: vec![],
        sensors: vec![],
        controllers: vec![],
        initial_pressure: None,
    }
}

/// The paper's one-channel rig (docs/model.md topology): nodes m1, m2, s1, s2; cross-coupled 5 m lines
/// l1 (m1 → s2) and l2 (m2 → s1) lumped at the slave end; valves v1 (port m1), v2 (port m2)
/// between 7.013 bar supply and ambient exhaust; cylinder 0 = master (m1, m2), 1 = slave
/// (s1, s2); one cascaded stiffness controller with `P_eq` solved from eq. 17.
fn paper_circuit(enabled: bool) -> CircuitSpec {
    // The preset is this circuit (CircuitSpec::fpmc2013_channel; the rig-equality test in
    // presets checks it against the shipped URDF).
    let mut c = CircuitSpec::fpmc2013_channel("master_joint", "slave_joint");
    assert_eq!(
        (
            c.reservoirs[0].pressure.value,
            c.reservoirs[1].pressure.value
        ),
        (P_S, P_T)
    );
    c.controllers[0].enabled = enabled;
    c
}

/// One cylinder whose chamber 1 is node `a` and chamber 2 node `b`; nothing else.
fn single_cylinder_circuit() -> CircuitSpec {
    CircuitSpec {
        nodes: vec![node("a", 0.0), node("b", 0.0)],
        cylinders: vec![CylinderSpec::fpmc2013("cyl", "joint", "a", "b")],
        ..empty_circuit()
    }
}

// ---------------------------------------------------------------------------------------------
// Independent ISO 6358 formula
// ---------------------------------------------------------------------------------------------

/// ISO 6358 flow function written out from the standard: 1 when choked (`r ≤ b`), else the
/// quarter ellipse `sqrt(1 − ((r − b)/(1 − b))²)`.
fn my_psi_iso(r: f64, b: f64) -> f64 {
    if r <= b {
        1.0
    } else {
        let z = (r - b) / (1.0 - b);
        (1.0 - z * z).sqrt()
    }
}

/// ISO 6358 mass flow [kg/s] from `pu` to `pd` (`pu ≥ pd`) at full opening:
/// `ṁ = C·ρ0·P_u·sqrt(T0/T)·ψ(P_d/P_u)`.
fn my_iso_flow(c: f64, b: f64, rho0: f64, t0: f64, t: f64, pu: f64, pd: f64) -> f64 {
    c * rho0 * pu * (t0 / t).sqrt() * my_psi_iso(pd / pu, b)
}

fn default_law() -> FlowLaw {
    ValveParams::fpmc2013().flow_law()
}

// ---------------------------------------------------------------------------------------------
// 1. ISO 6358 flow vs the formula
// ---------------------------------------------------------------------------------------------

#[test]
fn iso6358_flow_matches_formula_outside_laminar_region() {
    let law = default_law();
    let (c, b) = (4.5e-9, 0.3);
    assert_eq!(law.c, c);
    assert_eq!(law.b, b);
    let r_l = fpmc2013().laminar_ratio.value;
    let (rho0, t0) = (1.185, 293.15);
    // T ≠ T0 so the sqrt(T0/T) factor is exercised.
    for &t in &[293.15, 313.15] {
        for &pu in &[P_S, 3.0e5] {
            for &r in &[0.0, 0.1, 0.3 - 1e-9, 0.3 + 1e-9, 0.5, 0.8, 0.95, 0.99] {
                assert!(r < r_l, "r = {r} must be outside the laminar region");
                let pd = r * pu;
                let got = law.mass_flow(pu, pd, rho0, t0, t);
                let want = my_iso_flow(c, b, rho0, t0, t, pu, pd);
                // The code evaluates ψ as sqrt(s(2 − s)), s = (1 − r)/(1 − b), the test as
                // sqrt(1 − z²); both are the same ellipse and differ only by rounding, amplified
                // at most by 1/(1 − z²) ≈ 35 at r = 0.99: ≈ 35·few·eps ≈ 1e-14. 1e-12 leaves
                // 100× margin and still catches any formula change (a wrong b, T0/T, …).
                assert!(
                    rel(got, want) <= 1e-12,
                    "T={t} pu={pu} r={r}: got {got:e}, want {want:e}"
                );
            }
        }
    }
    // Spot value written out by hand at r = 0.5, T = T0: ψ = sqrt(1 − (0.2/0.7)²).
    let want = 4.5e-9 * 1.185 * P_S * (1.0 - (0.2f64 / 0.7).powi(2)).sqrt();
    let got = law.mass_flow(P_S, 0.5 * P_S, 1.185, 293.15, 293.15);
    assert!(rel(got, want) <= 1e-12, "{got:e} vs {want:e}");
}

// ---------------------------------------------------------------------------------------------
// 2. Choked flow
// ---------------------------------------------------------------------------------------------

#[test]
fn choked_flow_independent_of_downstream_and_proportional_to_upstream_and_opening() {
    let law = default_law();
    let (rho0, t0, t) = (1.185, 293.15, 293.15);
    let choked = 4.5e-9 * 1.185 * P_S; // C·ρ0·P_u at T = T0
    for &r in &[0.0, 0.05, 0.1, 0.2, 0.29] {
        let m = law.mass_flow(P_S, r * P_S, rho0, t0, t);
        // ψ = 1 exactly in the choked branch; the only rounding is the product C·ρ0·P_u·1
        // (3 multiplications): 4·eps.
        assert!(rel(m, choked) <= 4.0 * EPS, "r = {r}: {m:e} vs {choked:e}");
    }
    // Proportional to upstream pressure at fixed ratio r = 0.1 (choked).
    let m1 = law.mass_flow(2.0e5, 0.2e5, rho0, t0, t);
    for &k in &[1.5, 2.0, 3.5] {
        let mk = law.mass_flow(k * 2.0e5, 0.2e5, rho0, t0, t);
        // Downstream kept at 0.2e5 stays choked (r ≤ 0.1); linear in P_u up to rounding.
        assert!(rel(mk, k * m1) <= 8.0 * EPS, "k = {k}");
    }
    // Proportional to spool opening (supply → port, port at r = 0.2, choked), saturating at 1.
    let full = port_mass_flow(&law, 1.0, P_S, 0.2 * P_S, P_T, rho0, t0, t);
    assert!(rel(full, choked) <= 4.0 * EPS);
    for &x in &[0.01, 0.25, 0.5, 0.75] {
        let m = port_mass_flow(&law, x, P_S, 0.2 * P_S, P_T, rho0, t0, t);
        // One extra multiplication by x: rounding only.
        assert!(rel(m, x * full) <= 4.0 * EPS, "x = {x}");
    }
    // Beyond the stop the opening is clamped to 1.
    assert_eq!(
        port_mass_flow(&law, 1.7, P_S, 0.2 * P_S, P_T, rho0, t0, t),
        full
    );
    // Venting, choked (P_T/P_port = 0.2 < b): −|x|·C·ρ0·P_port.
    let p_port = P_T / 0.2;
    let vent = port_mass_flow(&law, -0.5, P_S, p_port, P_T, rho0, t0, t);
    assert!(rel(vent, -0.5 * 4.5e-9 * 1.185 * p_port) <= 8.0 * EPS);
}

// ---------------------------------------------------------------------------------------------
// 3. Flow reversal
// ---------------------------------------------------------------------------------------------

#[test]
fn flow_reversal_is_exactly_antisymmetric_and_ports_fill_and_vent() {
    let law = default_law();
    let (rho0, t0, t) = (1.185, 293.15, 293.15);
    let p0 = 4.0e5;
    // Pairs across all regimes: choked, subsonic, laminar, equal.
    for &dp in &[3.5e5, 2.0e5, 1.0e4, 300.0, 1.0, 1e-3, 0.0] {
        let (pa, pb) = (p0 + dp, p0);
        let fwd = law.mass_flow(pa, pb, rho0, t0, t);
        let rev = law.mass_flow(pb, pa, rho0, t0, t);
        // Swapping up/downstream must flip the sign exactly (same arithmetic, sign applied last).
        assert_eq!(fwd, -rev, "dp = {dp}");
        if dp > 0.0 {
            assert!(fwd > 0.0);
        } else {
            assert_eq!(fwd, 0.0);
        }
    }
    // x_v > 0 fills the port from supply; x_v < 0 vents it to exhaust; x_v = 0 is shut.
    let p_port = 3.0e5;
    let fill = port_mass_flow(&law, 0.4, P_S, p_port, P_T, rho0, t0, t);
    assert!(fill > 0.0);
    assert_eq!(fill, 0.4 * law.mass_flow(P_S, p_port, rho0, t0, t));
    let vent = port_mass_flow(&law, -0.4, P_S, p_port, P_T, rho0, t0, t);
    assert!(vent < 0.0);
    assert_eq!(vent, -0.4 * law.mass_flow(p_port, P_T, rho0, t0, t));
    assert_eq!(
        port_mass_flow(&law, 0.0, P_S, p_port, P_T, rho0, t0, t),
        0.0
    );
    // Port above supply with x_v > 0: flow reverses into the supply (negative).
    let back = port_mass_flow(&law, 0.4, P_S, 8.0e5, P_T, rho0, t0, t);
    assert!(back < 0.0);
    assert_eq!(back, -0.4 * law.mass_flow(8.0e5, P_S, rho0, t0, t));
}

// ---------------------------------------------------------------------------------------------
// 4. Laminar regularisation
// ---------------------------------------------------------------------------------------------

/// ψ_iso as a function of s = (1 − r)/(1 − b): sqrt(g), g = s(2 − s), and its derivatives.
fn iso_s(s: f64) -> (f64, f64, f64) {
    let g = s * (2.0 - s);
    let gp = 2.0 - 2.0 * s;
    let psi = g.sqrt();
    let d1 = gp / (2.0 * psi);
    // ψ'' = g''/(2√g) − g'²/(4 g^{3/2}), g'' = −2.
    let d2 = -1.0 / psi - gp * gp / (4.0 * g * psi);
    (psi, d1, d2)
}

/// Checks value and slope continuity of `f` (a regularised ψ in s-units) at the laminar boundary
/// `s_l`, with `d2_bound` a bound on |f''| near `s_l` on both sides, and `noise` the absolute
/// rounding error of one evaluation of `f`.
fn check_c1_at(f: &dyn Fn(f64) -> f64, s_l: f64, d2_bound: f64, noise: f64) {
    let (_, d1_iso, _) = iso_s(s_l);
    let delta = 1e-6 * s_l;
    // Value: f(s_l+δ) − f(s_l−δ) = 2δ·f'(s_l) + R with |R| ≤ δ²·max|f''| (one Taylor remainder
    // of δ²/2 per side). A jump J at s_l would add J.
    let jump = f(s_l + delta) - f(s_l - delta) - 2.0 * delta * d1_iso;
    let tol = delta * delta * d2_bound + 4.0 * noise;
    assert!(jump.abs() <= tol, "value jump {jump:e} > {tol:e}");
    // Slope: central differences centred 2δ left and 2δ right of s_l (each entirely on one side).
    // Their difference is ≤ 4δ·max|f''| (the centres are 4δ apart) plus O(δ²f''') truncation
    // and 2·noise/δ rounding. A kink would show up as an O(1) difference.
    let left = (f(s_l - delta) - f(s_l - 3.0 * delta)) / (2.0 * delta);
    let right = (f(s_l + 3.0 * delta) - f(s_l + delta)) / (2.0 * delta);
    let tol = 4.0 * delta * d2_bound * 1.5 + 4.0 * noise / delta;
    assert!(
        (left - right).abs() <= tol,
        "slope kink: left {left}, right {right}, tol {tol:e}"
    );
    // And both equal the ISO slope at s_l within the same budget.
    assert!((left - d1_iso).abs() <= tol, "left {left} vs {d1_iso}");
    assert!((right - d1_iso).abs() <= tol, "right {right} vs {d1_iso}");
}

#[test]
fn regularised_flow_is_c1_at_the_laminar_boundary() {
    let law = default_law();
    let (b, s_l) = (law.b, law.s_l);
    // s_l from the documented r_l: (1 − 0.999)/(1 − 0.3).
    assert!(rel(s_l, 0.001 / 0.7) <= 1e-12);
    let (_, _, d2_iso) = iso_s(s_l);
    // |ψ''| of the cubic a·s + c3·s³ is 6|c3|s, largest at s_l.
    let d2_bound = d2_iso.abs().max(6.0 * law.c3.abs() * s_l) * 1.01;
    // In ψ units via psi_s: rounding of a few ulps of ψ(s_l) ≈ 0.05.
    check_c1_at(&|s| law.psi_s(s), s_l, d2_bound, 1e-17);
    // In mass-flow units through the public mass_flow at fixed P_u, normalised by the choked
    // flow C·ρ0·P_u (ρ0 = T0 = T = 1): ṁ/(C·P_u) = ψ(s), P_d = P_u·(1 − s(1 − b)). Rounding of
    // P_d/P_u perturbs s by ≈ eps/(1 − b), i.e. ψ by ψ'·2e-16 ≈ 4e-15.
    let pu = P_S;
    let g = |s: f64| law.mass_flow(pu, pu * (1.0 - s * (1.0 - b)), 1.0, 1.0, 1.0) / (law.c * pu);
    check_c1_at(&g, s_l, d2_bound, 4e-15);
}

#[test]
fn regularised_flow_slope_at_zero_is_finite_equal_on_both_sides_and_documented() {
    let law = default_law();
    let (rho0, t0, t): (f64, f64, f64) = (1.185, 293.15, 303.15);
    // Documented: ∂ṁ/∂Δp|0 = C·ρ0·sqrt(T0/T)·a/(1 − b).
    let k = law.c * rho0 * (t0 / t).sqrt();
    let slope0 = k * law.a / (1.0 - law.b);
    // Independently, a and c3 solve the matching conditions of the cubic to sqrt(s(2−s)) at s_l,
    // written out here: a·s_l + c3·s_l³ = ψ(s_l), a + 3c3·s_l² = ψ'(s_l) (a ≈ 5ψ(s_l)/(4s_l)).
    // Both are rounding-level computations of the same two-by-two solve: 1e-12.
    let (psi_l, d1_l, _) = iso_s(law.s_l);
    let c3 = (d1_l - psi_l / law.s_l) / (2.0 * law.s_l * law.s_l);
    let a = psi_l / law.s_l - c3 * law.s_l * law.s_l;
    assert!(rel(law.a, a) <= 1e-12 && rel(law.c3, c3) <= 1e-12);
    assert!(slope0.is_finite() && slope0 > 0.0);
    for &p in &[1.2e5, 4.0e5, P_S] {
        // ṁ(p + Δp → p) = K·[a·Δp/(1−b) + c3·Δp³/(P_u²(1−b)³)] exactly (P_u·s = Δp/(1−b)), so a
        // one-sided difference quotient differs from slope0 by |c3|·s_h²/a ≈ 1e-10 for
        // h = 0.01 Pa, plus rounding of 1 − P_d/P_u ≈ eps/(h/p) ≈ 4e-9 relative. 1e-7 covers both.
        let h = 0.01;
        let right = (law.mass_flow(p + h, p, rho0, t0, t) - 0.0) / h;
        let left = (0.0 - law.mass_flow(p - h, p, rho0, t0, t)) / h;
        assert_eq!(law.mass_flow(p, p, rho0, t0, t), 0.0);
        assert!(
            rel(right, slope0) <= 1e-7,
            "p={p}: right {right:e} vs {slope0:e}"
        );
        assert!(
            rel(left, slope0) <= 1e-7,
            "p={p}: left {left:e} vs {slope0:e}"
        );
        // Same with the upstream pressure fixed at p instead of the downstream one.
        let right2 = law.mass_flow(p, p - h, rho0, t0, t) / h;
        assert!(rel(right2, slope0) <= 1e-7);
    }
    // Bounded: at fixed P_u, |∂ṁ/∂P_d| = K·ψ'(s)/(1 − b) ≤ K·a/(1 − b) everywhere, because ψ'
    // falls from a (cubic, c3 < 0) through ψ'(s_l) and then along the ellipse. Secant slopes over
    // a grid obey the same bound (mean value theorem). Rounding of P_d/P_u (eps/2) shifts ṁ by
    // ≈ eps·P_u·∂ṁ/∂P_d, so a secant over Δ carries ≈ 2·eps·P_u/Δ relative error: intervals
    // ≥ 0.1 Pa keep it ≤ 1e-9, so allow 1e-8.
    let pu = 4.0e5;
    let mut pd: Vec<f64> = (0..=2000).map(|i| pu * i as f64 / 2000.0).collect();
    for i in 0..200 {
        // Dense near Δp → 0 (geometric from 0.1 Pa to 1e3 Pa below P_u).
        pd.push(pu - 0.1 * 10f64.powf(4.0 * i as f64 / 200.0));
    }
    pd.sort_by(|x, y| x.partial_cmp(y).unwrap());
    pd.dedup_by(|x, y| (*x - *y).abs() < 0.1);
    let mut max_slope = 0.0f64;
    for w in pd.windows(2) {
        let s = (law.mass_flow(pu, w[0], rho0, t0, t) - law.mass_flow(pu, w[1], rho0, t0, t))
            / (w[1] - w[0]);
        assert!(s >= 0.0, "flow must fall as P_d rises");
        max_slope = max_slope.max(s);
    }
    assert!(
        max_slope <= slope0 * (1.0 + 1e-8),
        "{max_slope:e} > {slope0:e}"
    );
    // And the bound is attained near Δp = 0 (the grid reaches 0.1 Pa, where the cubic's slope
    // is below a by only |3c3|·s²/a ≈ 4e-8).
    assert!(max_slope >= slope0 * (1.0 - 1e-6));
}

#[test]
fn regularised_flow_is_monotone_in_pressure_difference() {
    let law = default_law();
    let (rho0, t0, t) = (1.185, 293.15, 293.15);
    let p_fixed = 4.0e5;
    // Δp grid from −0.9·p to +1.5·p, dense (geometric) around 0 and around the laminar boundary.
    let mut dps: Vec<f64> = (-900..=1500).map(|i| p_fixed * i as f64 / 1000.0).collect();
    for i in 0..400 {
        let d = 1e-4 * 10f64.powf(8.0 * i as f64 / 400.0);
        dps.push(d);
        dps.push(-d);
    }
    dps.sort_by(|x, y| x.partial_cmp(y).unwrap());
    dps.dedup();
    // Both parametrisations: raising p_a at fixed p_b, and lowering p_b at fixed p_a, must both
    // increase the a → b flow: strictly while the flow is not choked, and non-decreasing when it
    // is (then only the upstream pressure matters, and moving the downstream one changes nothing).
    let mut prev_a = f64::NEG_INFINITY;
    let mut prev_b = f64::NEG_INFINITY;
    let b = law.b;
    let choked = |pa: f64, pb: f64| pa.min(pb) <= b * pa.max(pb);
    for &dp in &dps {
        let (pa, pb) = (p_fixed + dp, p_fixed);
        let ma = law.mass_flow(pa, pb, rho0, t0, t);
        if choked(pa, pb) {
            assert!(ma >= prev_a, "decreasing in p_a at dp = {dp}");
        } else {
            assert!(ma > prev_a, "not increasing in p_a at dp = {dp}");
        }
        prev_a = ma;
        let (pa, pb) = (p_fixed, p_fixed - dp);
        let mb = law.mass_flow(pa, pb, rho0, t0, t);
        if choked(pa, pb) {
            assert!(mb >= prev_b, "decreasing in −p_b at dp = {dp}");
        } else {
            assert!(mb > prev_b, "not increasing in −p_b at dp = {dp}");
        }
        prev_b = mb;
    }
}

#[test]
fn regularisation_error_stays_within_documented_bound() {
    let law = default_law();
    let (b, s_l) = (law.b, law.s_l);
    let pu = P_S;
    let (rho0, t0, t) = (1.185, 293.15, 293.15);
    let choked = law.c * rho0 * pu;
    let psi_l = iso_s(s_l).0;
    // Independent small-s_l estimate of the worst error: with ψ ≈ sqrt(2s), the cubic is
    // ψ(s_l)(5t − t³)/4, t = s/s_l, so the error/ψ(s_l) is max_t sqrt(t) − (5t − t³)/4.
    let e_limit = (1..100_000)
        .map(|i| {
            let t = i as f64 / 100_000.0;
            t.sqrt() - (5.0 * t - t * t * t) / 4.0
        })
        .fold(0.0f64, f64::max);
    // ≈ 0.2011 at t ≈ 0.165 (valve.rs documents it as ≤ 0.201·ψ(s_l)).
    assert!(e_limit > 0.200 && e_limit < 0.2015, "{e_limit}");
    let mut max_err = 0.0f64;
    for i in 1..20_000 {
        let s = s_l * i as f64 / 20_000.0;
        let pd = pu * (1.0 - s * (1.0 - b));
        let got = law.mass_flow(pu, pd, rho0, t0, t);
        let want = my_iso_flow(law.c, b, rho0, t0, t, pu, pd);
        // The regularised flow stays below the ISO curve there (the ISO slope is infinite at 0).
        assert!(got <= want * (1.0 + 1e-12));
        max_err = max_err.max((want - got) / choked);
    }
    // Finite s_l shifts the limit by O(s_l) ≈ 0.1 %: allow 0.201·(1 + 2·s_l) — the documented
    // bound; the grid (step s_l/20000) resolves the maximum to far better than that.
    let bound = 0.201 * (1.0 + 2.0 * s_l) * psi_l;
    assert!(max_err <= bound, "max err {max_err:e} > {bound:e}");
    // The bound is tight (the grid really finds the worst case: within 1 % of the estimate).
    assert!(max_err >= 0.99 * e_limit * psi_l);
    // Documented consequence: at most ≈ 1.1 % of the choked flow.
    assert!(max_err <= 0.011);
    // Outside the laminar region the law is the ISO formula (to rounding, see test 1).
    let pd = pu * (1.0 - 1.5 * s_l * (1.0 - b));
    let got = law.mass_flow(pu, pd, rho0, t0, t);
    assert!(rel(got, my_iso_flow(law.c, b, rho0, t0, t, pu, pd)) <= 1e-10);
}

// ---------------------------------------------------------------------------------------------
// 5. Bias pressure P_eq (eq. 17)
// ---------------------------------------------------------------------------------------------

/// Own root of eq. 17 with the unregularised ISO formula, bisection to the last bit.
fn my_p_eq(c: f64, b: f64, ps: f64, pt: f64) -> f64 {
    let g =
        |p: f64| my_iso_flow(c, b, 1.0, 1.0, 1.0, ps, p) - my_iso_flow(c, b, 1.0, 1.0, 1.0, p, pt);
    let (mut lo, mut hi) = (pt, ps);
    assert!(g(lo) > 0.0 && g(hi) < 0.0);
    while hi - lo > 2.0 * EPS * hi {
        let mid = 0.5 * (lo + hi);
        if g(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn bias_pressure_solves_eq17() {
    let law = default_law();
    let (c, b) = (law.c, law.b);
    for &(ps, pt) in &[(P_S, P_T), (4.0e5, P_T), (10.0e5, 2.0e5)] {
        let p_eq = bias_pressure(&law, ps, pt).expect("solvable");
        assert!(pt < p_eq && p_eq < ps, "P_eq = {p_eq} outside ({pt}, {ps})");
        let fill = law.mass_flow(ps, p_eq, 1.185, 293.15, 293.15);
        let vent = law.mass_flow(p_eq, pt, 1.185, 293.15, 293.15);
        // Residual tolerance: the bisection stops at a bracket ≤ 1e-9·P, so |δP| ≤ 0.5e-9·P; the
        // residual is then |g'|·|δP| with g = fill − vent. |g'|·P/ṁ (the log-sensitivity, ≈ 2.2
        // here) is computed from the independent ISO formula, by central difference.
        let gmine = |p: f64| {
            my_iso_flow(c, b, 1.185, 293.15, 293.15, ps, p)
                - my_iso_flow(c, b, 1.185, 293.15, 293.15, p, pt)
        };
        let dg = (gmine(p_eq + 1.0) - gmine(p_eq - 1.0)) / 2.0;
        let sens = dg.abs() * p_eq / fill;
        let tol = 0.5e-9 * sens * 1.01 + 16.0 * EPS;
        assert!(
            rel(fill, vent) <= tol,
            "residual {} > {tol:e}",
            rel(fill, vent)
        );
        // Against the independent bisection: documented accuracy 1e-9 relative in P. (P_eq is
        // far from both laminar regions, so regularised and ISO flows coincide there.)
        let mine = my_p_eq(c, b, ps, pt);
        assert!(rel(p_eq, mine) <= 1e-9, "{p_eq} vs {mine}");
    }
    // Closed form for the paper's pressures: at P_eq ≈ 0.76·P_s the vent is choked
    // (P_T/P_eq < b) and the fill subsonic, so eq. 17 reads P = P_s·sqrt(1 − z²),
    // z = (P/P_s − b)/(1 − b): with ρ = P/P_s, ((1−b)² + 1)ρ² − 2bρ + b² − (1−b)² = 0.
    let q = (1.0 - b) * (1.0 - b) + 1.0;
    let rho = (b + (b * b - q * (b * b - (1.0 - b) * (1.0 - b))).sqrt()) / q;
    let closed = rho * P_S;
    assert!(
        P_T / closed < b && rho > b,
        "regime assumption of the closed form"
    );
    let p_eq = bias_pressure(&law, P_S, P_T).unwrap();
    // 1e-9: the documented bisection accuracy (plus rounding of the closed form, ~1e-16).
    assert!(rel(p_eq, closed) <= 1e-9, "{p_eq} vs closed form {closed}");
    // Degenerate inputs are refused.
    assert!(bias_pressure(&law, P_T, P_S).is_none());
    assert!(bias_pressure(&law, f64::NAN, P_T).is_none());
    assert!(bias_pressure(&law, P_S, 0.0).is_none());
}

// ---------------------------------------------------------------------------------------------
// 6. Boyle's law in a chamber
// ---------------------------------------------------------------------------------------------

#[test]
fn closed_chamber_obeys_boyle_and_keeps_dead_volume_at_end_stops() {
    let d = fpmc2013();
    let (area, vd, stroke) = (d.area.value, d.dead_volume.value, d.stroke.value);
    let net = Network::new(&single_cylinder_circuit()).unwrap();
    let x0 = 0.02;
    let p0 = 3.0e5;
    let mut state = net.initial_state(Some(p0), &[x0]);
    let m0 = state.node_mass.clone();
    // Independent volumes: V_1 = V_d + A·x, V_2 = V_d + A·(l − x), x clamped to [0, l].
    let v1 = |x: f64| vd + area * x.clamp(0.0, stroke);
    let v2 = |x: f64| vd + area * (stroke - x.clamp(0.0, stroke));
    let pv1 = p0 * v1(x0);
    let pv2 = p0 * v2(x0);
    // Sweep the piston from x0 through the +stop to 0.30 m and back through the −stop to −0.03 m,
    // 1 ms steps at ±0.05 m/s.
    let dt = 1e-3;
    let vel = 0.05;
    let mut x = x0;
    let mut p1_min = f64::INFINITY;
    let mut p1_max = 0.0f64;
    let mut legs: Vec<(f64, f64)> = vec![(vel, 0.30), (-vel, -0.03)];
    legs.reverse();
    while let Some((v, target)) = legs.pop() {
        while (target - x) * v.signum() > 1e-12 {
            net.advance(&mut state, &[CylinderMotion { x0: x, v }], dt);
            x += v * dt;
            // No valves, no lines: the mass states never change.
            assert_eq!(state.node_mass, m0);
            let p1 = net.node_pressure(&state, 0, &[x]);
            let p2 = net.node_pressure(&state, 1, &[x]);
            let (nv1, nv2) = (net.node_volume(0, &[x]), net.node_volume(1, &[x]));
            // Boyle: P·V = m·R·T. The code rounds m·RT/V and the test the product with V and
            // its own V: ≤ ~6 roundings → 8·eps.
            assert!(rel(p1 * nv1, pv1) <= 8.0 * EPS, "x={x}");
            assert!(rel(p2 * nv2, pv2) <= 8.0 * EPS, "x={x}");
            // Against the independent volumes (same few roundings).
            assert!(rel(nv1, v1(x)) <= 4.0 * EPS && rel(nv2, v2(x)) <= 4.0 * EPS);
            assert!(rel(p1, pv1 / v1(x)) <= 8.0 * EPS);
            // Never below the dead volume, whatever x.
            assert!(nv1 >= vd && nv2 >= vd);
            p1_min = p1_min.min(p1);
            p1_max = p1_max.max(p1);
        }
    }
    // The sweep really compressed and expanded the gas (the test can see a wrong law).
    assert!(p1_max / p1_min > 10.0, "{p1_min} .. {p1_max}");
    // Exactly the dead volume at and beyond the stops.
    for &xs in &[0.0, -0.01, -1.0] {
        assert_eq!(net.node_volume(0, &[xs]), vd);
        assert!(rel(net.node_volume(1, &[xs]), vd + area * stroke) <= EPS);
    }
    for &xs in &[stroke, stroke + 0.01, 1.0] {
        assert_eq!(net.node_volume(1, &[xs]), vd);
        assert!(rel(net.node_volume(0, &[xs]), vd + area * stroke) <= EPS);
    }
    // Chamber helpers: the volume rate is dV/dx·v inside, 0 when pressing into a stop.
    assert_eq!(
        chamber::volume_rate(ChamberSide::One, area, stroke, 0.1, 0.2),
        area * 0.2
    );
    assert_eq!(
        chamber::volume_rate(ChamberSide::Two, area, stroke, 0.1, 0.2),
        -area * 0.2
    );
    assert_eq!(
        chamber::volume_rate(ChamberSide::One, area, stroke, 0.0, -0.2),
        0.0
    );
    assert_eq!(
        chamber::volume_rate(ChamberSide::Two, area, stroke, stroke, 0.2),
        0.0
    );
}

// ---------------------------------------------------------------------------------------------
// 7. Steady line flow: Hagen–Poiseuille
// ---------------------------------------------------------------------------------------------

#[test]
fn steady_line_flow_gives_hagen_poiseuille_drop() {
    let d = fpmc2013();
    let gas = Gas::default();
    let rt = gas.rt();
    let mu = gas.viscosity.value;
    let (len, dia) = (d.line_length.value, d.line_diameter.value);
    // Two 100 m³ nodes: the node RC time constant (≈ 30 min) dwarfs the friction time constant
    // τ_f ≈ 0.13 s, so the pressure difference barely drifts while the line flow settles.
    let big = 100.0;
    let spec = CircuitSpec {
        nodes: vec![node("a", big), node("b", big)],
        lines: vec![LineSpec::fpmc2013("l", "a", "b").lump(LineLump::Split)],
        ..empty_circuit()
    };
    let net = Network::new(&spec).unwrap();
    let (p_mean, dp0) = (4.0e5, 100.0);
    let mut state = net.initial_state(Some(p_mean), &[]);
    let (va, vb) = (net.node_volume(0, &[]), net.node_volume(1, &[]));
    state.node_mass[0] = (p_mean + 0.5 * dp0) * va / rt;
    state.node_mass[1] = (p_mean - 0.5 * dp0) * vb / rt;
    let dp_of = |s: &pneumatic_teleop::pneumatics::NetworkState| {
        net.node_pressure(s, 0, &[]) - net.node_pressure(s, 1, &[])
    };
    // Independent constants.
    let area = std::f64::consts::PI * dia * dia / 4.0;
    let rho = p_mean / rt; // mean pressure stays p_mean: mass is conserved and V_a = V_b
    let hp = |dp: f64| dp * rho * area * dia * dia / (32.0 * mu * len);
    let tau_f = rho * dia * dia / (32.0 * mu);
    // Exact solution of the (linear, since P̄ is constant) 2-state system
    //   q' = α·D − q/τ_f,  D' = −β·q,  α = A/L,  β = R·T·(1/V_a + 1/V_b),  q(0) = 0, D(0) = D0:
    //   q(t) = α·D0·(e^{λ1 t} − e^{λ2 t})/(λ1 − λ2),  λ² + λ/τ_f + αβ = 0.
    let alpha = area / len;
    let beta = rt * (1.0 / va + 1.0 / vb);
    let disc = (1.0 / (tau_f * tau_f) - 4.0 * alpha * beta).sqrt();
    let lam2 = -0.5 * (1.0 / tau_f + disc);
    let lam1 = alpha * beta / lam2; // product of the roots; avoids cancellation
    let q_exact = |t: f64| alpha * dp0 * ((lam1 * t).exp() - (lam2 * t).exp()) / (lam1 - lam2);
    let tau_rc = -1.0 / lam1;
    assert!(tau_rc > 1e4 * tau_f);
    // Reynolds number stays laminar (model validity), Re = 4ṁ/(πDμ).
    assert!(4.0 * hp(dp0) / (std::f64::consts::PI * dia * mu) < 2300.0);

    let dt = 1e-3;
    let t_end = 3.0; // ≈ 23 τ_f
    let checks = [tau_f, 2.0 * tau_f, 3.0 * tau_f];
    let mut next_check = 0;
    let mut t = 0.0;
    while t < t_end - 1e-9 {
        let h = if next_check < checks.len() {
            (checks[next_check] - t).min(dt)
        } else {
            dt
        };
        net.advance(&mut state, &[], h);
        t += h;
        let q = state.line_flow[0];
        // Exact solution: RK4 truncation is ~(h/τ_f)^5 per sub-step (negligible); the limit is
        // rounding of the 475 kg mass states (eps·m per sub-step, ≤ 3e4 sub-steps, worst case
        // linear: 3e4·1e-13 kg·R·T/V ≈ 1e-6 Pa of D, i.e. 1e-8 relative) → 1e-7.
        assert!(
            (q - q_exact(t)).abs() <= 1e-7 * hp(dp0),
            "t={t}: {q:e} vs exact {:e}",
            q_exact(t)
        );
        if next_check < checks.len() && (t - checks[next_check]).abs() < 1e-12 {
            // Exponential approach q ≈ q_ss·(1 − e^{−t/τ_f}); the drift of D and the shift of
            // the fast eigenvalue are both O(|λ1|·(t + τ_f)) relative → allow 3× that.
            let approx = hp(dp0) * (1.0 - (-t / tau_f).exp());
            let tol = 3.0 * (t + 3.0 * tau_f) / tau_rc * hp(dp0);
            assert!((q - approx).abs() <= tol, "t={t}: {q:e} vs {approx:e}");
            // Not trivially satisfied: the flow is still far from steady.
            assert!(q < 0.96 * hp(dp0));
            next_check += 1;
        }
    }
    assert_eq!(next_check, checks.len());
    // Steady: ṁ_L = ΔP·ρ·A·D²/(32·μ·L) with the *current* ΔP. q lags the slowly decaying D by
    // τ_f, a relative excess of τ_f/τ_RC (≈ 7e-5); the transient left is e^{−t/τ_f} ≈ 1e-10.
    let q = state.line_flow[0];
    let dp = dp_of(&state);
    let tol = 2.0 * tau_f / tau_rc + (-t_end / tau_f).exp();
    assert!(
        rel(q, hp(dp)) <= tol,
        "{q:e} vs HP {:e}, tol {tol:e}",
        hp(dp)
    );
    // And the drop is the documented Poiseuille function of the flow (line.rs helper).
    let drop = pneumatic_teleop::pneumatics::line::poiseuille_drop(dia, len, q, rho, mu);
    assert!(rel(drop, dp) <= tol);
    // ΔP barely drifted: D(t) = D0·e^{−t/τ_RC} to first order.
    assert!(rel(dp, dp0 * (-t_end / tau_rc).exp()) <= 1e-4);
    // Mass moved from a to b and none was lost: conservation to rounding of 475 kg sums.
    let total0 = (p_mean + 0.5 * dp0) * va / rt + (p_mean - 0.5 * dp0) * vb / rt;
    assert!(rel(net.total_mass(&state), total0) <= 1e-13);
}

// ---------------------------------------------------------------------------------------------
// 8. Spool
// ---------------------------------------------------------------------------------------------

#[test]
fn spool_acceleration_and_voltage_clamp() {
    let sp = SpoolParams::fpmc2013();
    let (w, z, kv) = (2.0 * std::f64::consts::PI * 100.0, 0.7, 0.2);
    for &(x, v, u) in &[(0.0, 0.0, 1.0), (0.3, -20.0, 2.5), (-0.9, 150.0, -5.0)] {
        // ẍ = K_v ω² u − 2ζω ẋ − ω² x (eq. 9 solved for ẍ).
        let want = kv * w * w * u - 2.0 * z * w * v - w * w * x;
        let got = sp.acceleration(x, v, u);
        // Terms up to ≈ 4e5 cancel partially: allow rounding relative to the largest term.
        let scale = (kv * w * w * u).abs() + (2.0 * z * w * v).abs() + (w * w * x).abs();
        assert!((got - want).abs() <= 8.0 * EPS * scale, "{got} vs {want}");
    }
    // At rest at the static gain x = K_v·u the acceleration vanishes.
    assert!(sp.acceleration(kv * 3.0, 0.0, 3.0).abs() <= 8.0 * EPS * w * w);
    assert_eq!(sp.clamp_voltage(3.0), 3.0);
    assert_eq!(sp.clamp_voltage(-4.99), -4.99);
    assert_eq!(sp.clamp_voltage(10.0), 5.0);
    assert_eq!(sp.clamp_voltage(-10.0), -5.0);
    assert_eq!(sp.clamp_voltage(f64::INFINITY), 5.0);
    assert_eq!(sp.clamp_voltage(f64::NEG_INFINITY), -5.0);
    assert_eq!(sp.clamp_voltage(f64::NAN), 0.0);
    // End stops.
    let mut s = SpoolState { x: 1.2, v: 3.0 };
    s.clamp();
    assert_eq!(s, SpoolState { x: 1.0, v: 0.0 });
    let mut s = SpoolState { x: 1.2, v: -2.0 };
    s.clamp();
    assert_eq!(s, SpoolState { x: 1.0, v: -2.0 }, "inward velocity kept");
    let mut s = SpoolState { x: -1.5, v: -1.0 };
    s.clamp();
    assert_eq!(s, SpoolState { x: -1.0, v: 0.0 });
    let mut s = SpoolState { x: 0.4, v: 9.0 };
    s.clamp();
    assert_eq!(
        s,
        SpoolState { x: 0.4, v: 9.0 },
        "inside the stops: untouched"
    );
}

/// One RK4 step of the spool at held voltage `u`, then the end-stop clamp.
fn spool_step(sp: &SpoolParams, s: SpoolState, u: f64, h: f64) -> SpoolState {
    let f = |x: f64, v: f64| (v, sp.acceleration(x, v, u));
    let (k1x, k1v) = f(s.x, s.v);
    let (k2x, k2v) = f(s.x + 0.5 * h * k1x, s.v + 0.5 * h * k1v);
    let (k3x, k3v) = f(s.x + 0.5 * h * k2x, s.v + 0.5 * h * k2v);
    let (k4x, k4v) = f(s.x + h * k3x, s.v + h * k3v);
    let mut n = SpoolState {
        x: s.x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x),
        v: s.v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v),
    };
    n.clamp();
    n
}

#[test]
fn spool_saturates_without_windup() {
    let mut sp = SpoolParams::fpmc2013();
    // Gain doubled so that full voltage asks for x = K_v·u_max = 2, twice beyond the stop:
    // a wound-up spool would have to travel back from 2 before it moved.
    sp.gain.value = 0.4;
    let (w, z) = (sp.natural_frequency.value, sp.damping_ratio.value);
    let h = 1e-5;
    let mut s = SpoolState::default();
    let u_hi = sp.clamp_voltage(100.0);
    for _ in 0..5000 {
        s = spool_step(&sp, s, u_hi, h);
        assert!(s.x <= 1.0);
    }
    // Driven hard for 50 ms: sitting on the stop, at rest.
    assert_eq!(s, SpoolState { x: 1.0, v: 0.0 });
    // Reverse: the spool leaves the stop on the very first step, and follows the linear
    // second-order response from rest at x = 1 towards x_t = −2:
    //   x(t) = x_t + (1 − x_t)·e^{−ζωt}·(cos ω_d t + ζ/sqrt(1 − ζ²)·sin ω_d t), ω_d = ω·sqrt(1−ζ²).
    let u_lo = sp.clamp_voltage(-100.0);
    let x_t = sp.gain.value * u_lo;
    let wd = w * (1.0 - z * z).sqrt();
    let exact = |t: f64| {
        x_t + (1.0 - x_t)
            * (-z * w * t).exp()
            * ((wd * t).cos() + z / (1.0 - z * z).sqrt() * (wd * t).sin())
    };
    let mut t = 0.0;
    s = spool_step(&sp, s, u_lo, h);
    t += h;
    assert!(s.x < 1.0, "still stuck at the stop after reversal");
    // RK4 with ω·h = 6e-3: local error ≈ (ωh)^5/120·3 ≈ 2e-13, over ≤ 1000 steps ≤ 3e-10; 1e-8.
    let mut steps = 1;
    while s.x > -1.0 + 1e-9 && steps < 100_000 {
        assert!(
            (s.x - exact(t)).abs() <= 1e-8,
            "t={t}: {} vs {}",
            s.x,
            exact(t)
        );
        s = spool_step(&sp, s, u_lo, h);
        t += h;
        steps += 1;
    }
    // It reaches the other stop within the time the linear response predicts: first crossing of
    // −1 of the exact curve (bisected here) ± one step.
    let (mut lo, mut hi) = (0.0, 0.02);
    assert!(exact(hi) < -1.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if exact(mid) > -1.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    assert!(
        (t - lo).abs() <= 2.0 * h,
        "reached −1 at {t}, expected {lo}"
    );
}

// ---------------------------------------------------------------------------------------------
// 9. Gas mass conservation in the full circuit
// ---------------------------------------------------------------------------------------------

#[test]
fn full_circuit_conserves_gas_mass_with_valves_shut() {
    let net = Network::new(&paper_circuit(false)).unwrap();
    let stroke = net.cylinder_stroke(0);
    let xm = |t: f64| 0.5 * stroke + 0.05 * (2.0 * std::f64::consts::PI * 0.4 * t).sin();
    let xs = |t: f64| 0.5 * stroke + 0.03 * (2.0 * std::f64::consts::PI * 0.7 * t + 1.0).sin();
    let mut state = net.initial_state(None, &[xm(0.0), xs(0.0)]);
    let m0 = net.total_mass(&state);
    let dt = 1e-3;
    let mut max_q = 0.0f64;
    let mut p_range = (f64::INFINITY, 0.0f64);
    for k in 0..10_000 {
        let (t0, t1) = (k as f64 * dt, (k + 1) as f64 * dt);
        let motion = [
            CylinderMotion {
                x0: xm(t0),
                v: (xm(t1) - xm(t0)) / dt,
            },
            CylinderMotion {
                x0: xs(t0),
                v: (xs(t1) - xs(t0)) / dt,
            },
        ];
        net.advance(&mut state, &motion, dt);
        max_q = max_q.max(state.line_flow[0].abs().max(state.line_flow[1].abs()));
        let p = net.node_pressure(&state, 0, &[xm(t1), xs(t1)]);
        p_range = (p_range.0.min(p), p_range.1.max(p));
        // Valves shut: the line terms cancel pairwise, so the sum changes only by rounding of
        // ~1e5 sub-step updates of 1e-4 kg masses (eps each, ≤ 1e5·eps ≈ 2e-11 even if they all
        // added up); 1e-9 is the requirement, with ample margin.
        assert!(rel(net.total_mass(&state), m0) <= 1e-9, "step {k}");
    }
    // Disabled controller: spools stay centred exactly.
    assert!(state.spools.iter().all(|s| s.x == 0.0 && s.v == 0.0));
    // Gas really moved through the lines and was compressed (the test can fail).
    assert!(max_q > 1e-5, "max line flow {max_q:e}");
    assert!(p_range.1 - p_range.0 > 1e4, "{p_range:?}");
}

// ---------------------------------------------------------------------------------------------
// 10. Controller law
// ---------------------------------------------------------------------------------------------

#[test]
fn stiffness_law_zero_at_equilibrium_and_transmits_ks() {
    let d = fpmc2013();
    let (area, kp, ks) = (d.area.value, d.kp.value, d.ks.value);
    let p_eq = bias_pressure(&default_law(), P_S, P_T).unwrap();
    // Equilibrium: P = P_eq, x_m = x_s → u = 0 exactly.
    assert_eq!(
        stiffness_law(0.1375, 0.1375, [p_eq, p_eq], area, kp, ks, p_eq),
        [0.0, 0.0]
    );
    for &dx in &[1e-3, 0.01, -0.02] {
        let (xs, xm) = (0.12, 0.12 + dx);
        // Expected references: ΔP_ref = K_s·Δx/A_p, split ∓ΔP_ref/2 about P_eq.
        let dp_ref = ks * dx / area;
        let p_ref = [p_eq - 0.5 * dp_ref, p_eq + 0.5 * dp_ref];
        // Measured pressures equal to the references → no correction. Rounding: the code and
        // the test form P_ref with the same-size numbers (≈ 5e5 Pa), a few ulps apart; times
        // K_p: ≤ K_p·4·eps·P.
        let u = stiffness_law(xm, xs, p_ref, area, kp, ks, p_eq);
        for un in u {
            assert!(un.abs() <= kp * 4.0 * EPS * 6e5, "{u:?}");
        }
        // With P measured at P_eq, the voltages encode ΔP_ref: u_2 − u_1 = K_p·ΔP_ref, so
        // F = A_p·ΔP_ref = K_s·(x_m − x_s).
        let u = stiffness_law(xm, xs, [p_eq, p_eq], area, kp, ks, p_eq);
        let f = area * (u[1] - u[0]) / kp;
        assert!(rel(f, ks * dx) <= 1e-9, "F = {f} vs {}", ks * dx);
        // Symmetric split and the right sign: master ahead of slave (dx > 0) → raise chamber 2,
        // lower chamber 1, a force on the master towards −x (restoring).
        assert!(rel(u[0], -u[1]) <= 1e-12);
        assert_eq!(u[1] > 0.0, dx > 0.0);
        // Inner loop: ∂u_n/∂P_mn = −K_p.
        let u2 = stiffness_law(xm, xs, [p_eq + 1000.0, p_eq], area, kp, ks, p_eq);
        assert!(rel(u[0] - u2[0], kp * 1000.0) <= 1e-9);
        assert_eq!(u2[1], u[1]);
    }
}

#[test]
fn closed_loop_with_held_slave_transmits_ks() {
    // Slave held at mid-stroke, master held 10 mm ahead, controller on. At steady state nothing
    // flows: the lines carry no flow, so the valve flows must vanish, which (x_v ≠ 0 always
    // flows, P_T < P < P_s) needs x_v = 0, u = 0, P_mn = P_ref,n. The force on the master is then
    // A_p·(P_m1 − P_m2) = −A_p·ΔP_ref = −K_s·Δx, and the slave feels +K_s·Δx.
    let net = Network::new(&paper_circuit(true)).unwrap();
    let stroke = net.cylinder_stroke(0);
    let dx = 0.01;
    let x = [0.5 * stroke + dx, 0.5 * stroke];
    let motion = [
        CylinderMotion { x0: x[0], v: 0.0 },
        CylinderMotion { x0: x[1], v: 0.0 },
    ];
    let ks = net.controllers()[0].ks;
    let mut state = net.initial_state(None, &x);
    for _ in 0..6000 {
        net.advance(&mut state, &motion, 1e-3);
    }
    let f_master = net.cylinder_pressure_force(&state, 0, &x);
    let f_slave = net.cylinder_pressure_force(&state, 1, &x);
    // Tolerance: the pressure loop's rate is K_p·K_v·∂ṁ/∂x_v·R·T/V ≈ 2.9e-5·0.2·2.8e-3·8.4e4/1.3e-4
    // ≈ 10 1/s in order of magnitude (the line and spool modes are faster); even at half that
    // rate the transient left after 6 s is e^{−30} ≈ 1e-13, and the rounding in P (5e5 Pa, eps)
    // seen through A_p is ~1e-10 N. 1e-6 relative of 24 N covers both with a wide margin.
    assert!(
        rel(f_master, -ks * dx) <= 1e-6,
        "master force {f_master} vs {}",
        -ks * dx
    );
    assert!(rel(f_slave, ks * dx) <= 1e-6, "slave force {f_slave}");
    assert!(state.spools.iter().all(|s| s.x.abs() < 1e-6));
}

// ---------------------------------------------------------------------------------------------
// 11. Gas-spring stiffness
// ---------------------------------------------------------------------------------------------

#[test]
fn cylinder_stiffness_matches_finite_difference_and_closed_form() {
    let net = Network::new(&paper_circuit(false)).unwrap();
    let x = [0.1, 0.2];
    let mut state = net.initial_state(Some(4.0e5), &x);
    // Unequal pressures on every node.
    for (m, k) in state.node_mass.iter_mut().zip([1.3, 0.8, 1.1, 0.6]) {
        *m *= k;
    }
    let h = 1e-6;
    for c in 0..2 {
        let k = net.cylinder_stiffness(&state, c, &x);
        let (mut xp, mut xn) = (x, x);
        xp[c] += h;
        xn[c] -= h;
        let fd = -(net.cylinder_pressure_force(&state, c, &xp)
            - net.cylinder_pressure_force(&state, c, &xn))
            / (2.0 * h);
        // Central difference at constant mass: truncation ≈ (h·A_p/V)² ≈ 1e-10, rounding
        // ≈ eps·A_p·P/(h·K) ≈ 1e-11 → 1e-8.
        assert!(rel(k, fd) <= 1e-8, "cyl {c}: {k} vs FD {fd}");
        assert!(k > 0.0);
        // Beyond the stops neither volume changes with x: zero stiffness, and FD agrees.
        let mut xo = x;
        xo[c] = -0.01;
        assert_eq!(net.cylinder_stiffness(&state, c, &xo), 0.0);
        let (mut a, mut b) = (xo, xo);
        a[c] += h;
        b[c] -= h;
        assert_eq!(
            net.cylinder_pressure_force(&state, c, &a),
            net.cylinder_pressure_force(&state, c, &b)
        );
    }
    // Symmetric closed form: one cylinder at mid-stroke, both chambers at P: K = 2·P·A²/V with
    // V = V_d + A·l/2.
    let d = fpmc2013();
    let (area, vd, stroke) = (d.area.value, d.dead_volume.value, d.stroke.value);
    let net1 = Network::new(&single_cylinder_circuit()).unwrap();
    let p = 5.0e5;
    let xm = [0.5 * stroke];
    let s1 = net1.initial_state(Some(p), &xm);
    let v = vd + area * 0.5 * stroke;
    let want = 2.0 * p * area * area / v;
    // A few roundings in each.
    assert!(rel(net1.cylinder_stiffness(&s1, 0, &xm), want) <= 1e-13);
    // Numerically: ≈ 2·5e5·1.764e-7/6.275e-5 ≈ 2.81 N/mm.
    assert!((want - 2811.0).abs() < 2.0, "{want}");
}

// ---------------------------------------------------------------------------------------------
// 12. Hand
// ---------------------------------------------------------------------------------------------

#[test]
fn hand_force_and_static_equilibrium() {
    let hand = HandParams::fpmc2013();
    let (m, b, k) = (0.5, 5.0, 500.0);
    assert_eq!(
        (hand.mass.value, hand.damping.value, hand.stiffness.value),
        (m, b, k)
    );
    // F_hand = k_h·(x_h − x_m) + B_h·(v_h − v_m).
    let f = hand.force_on_master(0.03, 0.2, 0.01, -0.1);
    assert!(rel(f, k * 0.02 + b * 0.3) <= 4.0 * EPS);
    assert_eq!(hand.force_on_master(0.1, 0.5, 0.1, 0.5), 0.0);
    // m_h·ẍ_h = F_h − F_hand.
    let a = hand.acceleration(3.0, 0.03, 0.2, 0.01, -0.1);
    assert!(rel(a, (3.0 - (k * 0.02 + b * 0.3)) / m) <= 8.0 * EPS);

    // Force-driven, master held still: converges to x_h = F_h/k_h.
    let f_h = 5.0;
    let x_ss = f_h / k;
    let wn = (k / m).sqrt();
    let z = b / (2.0 * (k * m).sqrt());
    let wd = wn * (1.0 - z * z).sqrt();
    // From rest at 0: x(t) = x_ss·(1 − e^{−ζω t}(cos ω_d t + ζ/sqrt(1−ζ²) sin ω_d t)).
    let exact = |t: f64| {
        x_ss * (1.0
            - (-z * wn * t).exp() * ((wd * t).cos() + z / (1.0 - z * z).sqrt() * (wd * t).sin()))
    };
    let h = 1e-3;
    let (mut x, mut v) = (0.0, 0.0);
    for i in 1..=10_000 {
        (x, v) = hand.step_force_driven(f_h, x, v, 0.0, 0.0, h);
        let t = i as f64 * h;
        if i <= 1000 {
            // RK4 with ω_n·h ≈ 0.03: local error ≈ (ω_n h)^5/120 ≈ 3e-10 of x_ss, ≤ 1000 steps
            // accumulate ≤ 3e-7 → 1e-6·x_ss.
            assert!(
                (x - exact(t)).abs() <= 1e-6 * x_ss,
                "t={t}: {x} vs {}",
                exact(t)
            );
        }
    }
    // After 10 s the transient is e^{−ζω_n·10} = e^{−25} ≈ 1e-11 of x_ss: 1e-9 relative.
    assert!(rel(x, x_ss) <= 1e-9, "{x} vs {x_ss}");
    assert!(v.abs() <= 1e-9 * x_ss * wn);

    // Master moving at constant velocity: the hand settles at v_h = v_m and x_h − x_m = F_h/k_h
    // (the damper carries no force once the velocities match).
    let v_m = 0.02;
    let (mut x, mut v) = (0.0, 0.0);
    for i in 0..10_000 {
        let x_m0 = v_m * i as f64 * h;
        (x, v) = hand.step_force_driven(f_h, x, v, x_m0, v_m, h);
    }
    let x_m = v_m * 10.0;
    assert!((x - x_m - x_ss).abs() <= 1e-9 * x_ss + 1e-12, "{}", x - x_m);
    assert!((v - v_m).abs() <= 1e-9);
}

#[test]
fn default_substep_resolves_the_stiffest_chamber_mode() {
    // The stiffest mode of the network: master chamber 1 at its dead volume (x_m = 0), valve 1
    // fully open, the chamber just below supply pressure (inside the laminar region, where the
    // flow is linear in Δp with the largest slope). Closed form of its rate:
    //   λ = R·T·C·ρ_0·sqrt(T_0/T)·a/((1 − b)·V_d)
    // with `a` the laminar slope. The default RK4 sub-step must keep λ·h inside RK4's real-axis
    // stability limit (2.785) with a margin, and reproduce a run at h = 1 µs: 1e-3 of the
    // pressure change over 2 ms (the fast mode decays like e^{−λt}; RK4's amplification at
    // λ·h ≈ 1.5 is 0.27 per step vs the exact 0.22, a difference that dies out in a few steps,
    // while the slower line and spool dynamics set the change).
    let spec = paper_circuit(false);
    let net = Network::new(&spec).unwrap();
    let cyl = &spec.cylinders[0];
    let a = spec.valves[0].flow.flow_law().a;
    let g = &spec.gas;
    let lambda = g.rt()
        * spec.valves[0].flow.sonic_conductance.value
        * g.rho0.value
        * (g.t0.value / g.temperature.value).sqrt()
        * a
        / ((1.0 - spec.valves[0].flow.critical_ratio.value) * cyl.dead_volume.value);
    let h = net.h_max;
    assert!(
        lambda * h < 2.785 * 0.6,
        "λ·h = {} (λ = {lambda} 1/s)",
        lambda * h
    );
    let x = vec![0.0, 0.5 * spec.cylinders[1].stroke.value];
    let mut s0 = net.initial_state(None, &x);
    let m1 = net.cylinder_nodes(0)[0];
    let v1 = net.node_volume(m1, &x);
    s0.node_mass[m1] = P_S * (1.0 - 5e-4) * v1 / g.rt();
    let port = (0..net.num_valves())
        .find(|&i| net.valve_port(i) == m1)
        .unwrap();
    s0.spools[port].x = 1.0;
    s0.voltage[port] = 1.0 / spec.valves[0].spool.gain.value;
    let motion = vec![
        CylinderMotion { x0: 0.0, v: 0.0 },
        CylinderMotion { x0: x[1], v: 0.0 },
    ];
    let run = |h_max: f64| {
        let mut n2 = net.clone();
        n2.h_max = h_max;
        let mut s = s0.clone();
        n2.advance(&mut s, &motion, 2e-3);
        net.node_pressure(&s, m1, &x)
    };
    let (p_def, p_ref) = (run(h), run(1e-6));
    let p0 = net.node_pressure(&s0, m1, &x);
    assert!(
        (p_def - p_ref).abs() < 1e-3 * (p_ref - p0).abs(),
        "default {p_def} Pa vs reference {p_ref} Pa (start {p0} Pa)"
    );
}

// ---------------------------------------------------------------------------------------------
// Seal leakage, valve underlap and null offset (pneumatics::leakage, issue 16)
// ---------------------------------------------------------------------------------------------

/// A cylinder at rest at mid-stroke (equal chamber volumes) with the given seal gaps, and an
/// exhaust reservoir at `P_T` that sets the ambient.
fn leaky_cylinder(piston: f64, ambient: f64) -> (Network, f64) {
    let mut spec = single_cylinder_circuit();
    spec.reservoirs.push(reservoir("exhaust", P_T));
    spec.cylinders[0].leakage.piston = Param::new(piston, Source::Assumption("test"));
    spec.cylinders[0].leakage.ambient = Param::new(ambient, Source::Assumption("test"));
    let x_mid = 0.5 * spec.cylinders[0].stroke.value;
    (Network::new(&spec).unwrap(), x_mid)
}

#[test]
fn rod_seal_leak_to_ambient_follows_the_closed_form_decay() {
    // One chamber venting through a laminar gap: V·dP/dt = −C_a·(P² − P_a²)/(2μ), separable:
    // (P − P_a)/(P + P_a) = A·exp(−P_a·C_a·t/(μ·V)), A = (P_0 − P_a)/(P_0 + P_a).
    let g = Gas::default();
    let mu = g.viscosity.value;
    let (net0, x) = leaky_cylinder(0.0, 1.0);
    let v = net0.node_volume(0, &[x]);
    // C_a for a 1 s time constant 1/(P_a·C_a/(μ·V)).
    let c_a = mu * v / P_T;
    let (net, _) = leaky_cylinder(0.0, c_a);
    let p0 = 6.0e5;
    let mut state = net.initial_state(Some(p0), &[x]);
    let a = (p0 - P_T) / (p0 + P_T);
    let dt = 1e-3;
    let mut worst = 0.0f64;
    for k in 1..=5000 {
        net.advance(&mut state, &[CylinderMotion { x0: x, v: 0.0 }], dt);
        let t = k as f64 * dt;
        let e = a * (-P_T * c_a * t / (mu * v)).exp();
        let p_exact = P_T * (1.0 + e) / (1.0 - e);
        for n in 0..2 {
            worst = worst.max(rel(net.node_pressure(&state, n, &[x]), p_exact));
        }
    }
    // RK4 at 0.25 ms on a 1 s time constant: local error ~ (h/τ)⁵ ≈ 1e-18 per step; the bound
    // is set by rounding over 20 000 sub-steps (≈ 1e-12).
    assert!(worst < 1e-9, "max relative deviation {worst:e}");
}

#[test]
fn piston_seal_leak_equalises_chambers_exponentially_and_conserves_mass() {
    // Equal volumes V: P_1 + P_2 is conserved and ΔP = P_1 − P_2 obeys
    // dΔP/dt = −(C_p·(P_1 + P_2)/(μ·V))·ΔP exactly: ΔP(t) = ΔP_0·exp(−t/τ), τ = μ·V/(C_p·ΣP).
    let g = Gas::default();
    let (mu, rt) = (g.viscosity.value, g.rt());
    let (net0, x) = leaky_cylinder(1.0, 0.0);
    let v = net0.node_volume(0, &[x]);
    assert!(
        rel(net0.node_volume(1, &[x]), v) < 1e-12,
        "mid-stroke: equal volumes"
    );
    let (p1, p2) = (5.0e5, 3.0e5);
    let tau = 0.5;
    let c_p = mu * v / (tau * (p1 + p2));
    let (net, _) = leaky_cylinder(c_p, 0.0);
    let mut state = net.initial_state(Some(p2), &[x]);
    state.node_mass[0] = p1 * v / rt;
    let m_total = net.total_mass(&state);
    let dt = 1e-3;
    let mut worst = 0.0f64;
    for k in 1..=3000 {
        net.advance(&mut state, &[CylinderMotion { x0: x, v: 0.0 }], dt);
        let t = k as f64 * dt;
        let dp = net.node_pressure(&state, 0, &[x]) - net.node_pressure(&state, 1, &[x]);
        worst = worst.max((dp - (p1 - p2) * (-t / tau).exp()).abs() / (p1 - p2));
        // What leaves one chamber enters the other: the total changes by rounding only.
        assert!(rel(net.total_mass(&state), m_total) < 1e-13);
    }
    assert!(worst < 1e-9, "max deviation of ΔP {worst:e} of ΔP_0");
}

#[test]
fn underlapped_centred_spool_holds_the_eq17_pressure_and_bleeds_through_both_edges() {
    // Centred spool, underlap ε: the port settles where ε·ṁ(P_s→P) = ε·ṁ(P→P_T), the bias
    // pressure of eq. 17 whatever ε; solved here independently by bisection on the ISO formula.
    let d = fpmc2013();
    let (c, b) = (d.sonic_conductance.value, d.critical_ratio.value);
    let g = Gas::default();
    let (rho0, t0, t) = (g.rho0.value, g.t0.value, g.temperature.value);
    let fill = |p: f64| my_iso_flow(c, b, rho0, t0, t, P_S, p);
    let vent = |p: f64| my_iso_flow(c, b, rho0, t0, t, p, P_T);
    let (mut lo, mut hi) = (P_T, P_S);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if fill(mid) > vent(mid) {
            lo = mid
        } else {
            hi = mid
        }
    }
    let p_eq = 0.5 * (lo + hi);
    let eps = 0.02;
    let mut spec = single_cylinder_circuit();
    spec.reservoirs = vec![reservoir("supply", P_S), reservoir("exhaust", P_T)];
    let mut valve = pneumatic_teleop::pneumatics::ValveSpec {
        name: "v".into(),
        port: "a".into(),
        supply: "supply".into(),
        exhaust: "exhaust".into(),
        flow: ValveParams::fpmc2013(),
        spool: SpoolParams::fpmc2013(),
        imperfections: ValveImperfections::none(),
    };
    valve.imperfections.underlap = Param::new(eps, Source::Assumption("test"));
    spec.valves.push(valve);
    let net = Network::new(&spec).unwrap();
    let x = [0.5 * spec.cylinders[0].stroke.value];
    // The edges alone, at the ends of the range (one edge passes nothing there): the flow
    // into the port at P = P_T is ε·ṁ(P_s → P_T), at P = P_s it is −ε·ṁ(P_s → P_T).
    let law = ValveParams::fpmc2013().flow_law();
    let at =
        |p: f64| leakage::port_mass_flow(&law, 0.0, 0.0, eps, P_S, p, P_T, law.gain(rho0, t0, t));
    // Pure ISO 6358 (no laminar region at these ratios): the same formula, a few roundings.
    assert!(rel(at(P_T), eps * fill(P_T)) < 1e-12);
    assert!(rel(at(P_S), -eps * vent(P_S)) < 1e-12);
    // The node starts at ambient and fills through the underlap to P_eq (spool held at 0 V).
    let mut state = net.initial_state(Some(P_T), &x);
    for _ in 0..100_000 {
        net.advance(&mut state, &[CylinderMotion { x0: x[0], v: 0.0 }], 1e-3);
    }
    let p = net.node_pressure(&state, 0, &x);
    // Time constant of the fill near P_eq: (V/(R·T))/(ε·d(ṁ_vent − ṁ_fill)/dP) ≈ 3 s here;
    // 100 s is > 30 τ, so the transient left is < 1e-13 of P_eq. The 1e-9 bound covers the
    // bisections (to 1e-16 here, to 1e-9 in the code) and rounding.
    assert!(rel(p, p_eq) < 1e-9, "P = {p} Pa, P_eq = {p_eq} Pa");
    assert!(net.valve_flow(&state, 0, &x).abs() < 1e-6 * eps * fill(p_eq));
}

#[test]
fn null_offset_shifts_the_flow_null_of_a_centred_spool() {
    // x_0 > 0: a centred spool fills like the ideal valve opened to x_0 (paper eq. 8 at x_0).
    let g = Gas::default();
    let (rho0, t0, t) = (g.rho0.value, g.t0.value, g.temperature.value);
    let d = fpmc2013();
    let law = ValveParams::fpmc2013().flow_law();
    let x0 = 0.03;
    let p = 2.0e5;
    let with_offset =
        leakage::port_mass_flow(&law, 0.0, x0, 0.0, P_S, p, P_T, law.gain(rho0, t0, t));
    let expect = x0
        * my_iso_flow(
            d.sonic_conductance.value,
            d.critical_ratio.value,
            rho0,
            t0,
            t,
            P_S,
            p,
        );
    assert!(rel(with_offset, expect) < 1e-12);
    // The spool at −x_0 passes nothing.
    assert_eq!(
        leakage::port_mass_flow(&law, -x0, x0, 0.0, P_S, p, P_T, law.gain(rho0, t0, t)),
        0.0
    );
}

// ---------------------------------------------------------------------------------------------
// Segmented lines (issue 16, part 3)
// ---------------------------------------------------------------------------------------------

#[test]
fn a_segmented_line_linearises_to_the_lumped_ladder_transfer() {
    // The network's own right-hand side, linearised with dual numbers at rest (P̄ everywhere,
    // no flow), with the inlet node's mass taken as the input: P₂/P₁(jω) from
    // C·(jωI − A)⁻¹·B must equal the ladder formula of `line_exact::segmented_blocked_transfer`
    // (an independent chain-matrix computation) for N = 1, 4, 16 segments.
    use nalgebra::Complex;
    use pneumatic_teleop::pneumatics::line_exact::{segmented_blocked_transfer, LineState};
    let g = Gas::default();
    let p_bar = 5.3e5;
    for n in [1usize, 4, 16] {
        let mut spec = CircuitSpec {
            nodes: vec![node("in", 1e-6), node("out", 0.0)],
            lines: vec![LineSpec::fpmc2013("l", "in", "out")
                .length(15.0)
                .segments(n)],
            ..empty_circuit()
        };
        spec.initial_pressure = Some(p_bar);
        let net = Network::new(&spec).unwrap();
        let state = net.initial_state(Some(p_bar), &[]);
        let y0 = net.pack_state(&state);
        let jac = common::jacobian(&net, &y0);
        let l = LineState {
            diameter: 0.004,
            length: 15.0,
            p_mean: p_bar,
            rt: g.rt(),
            mu: g.viscosity.value,
            kappa: 1.4,
            prandtl: 0.71,
        };
        for f in [0.5, 2.0, 5.0, 20.0] {
            let s = Complex::new(0.0, 2.0 * std::f64::consts::PI * f);
            let p_out = common::node_pressure_transfer(&net, &jac, g.rt(), s);
            let ladder = segmented_blocked_transfer(&l, n, s);
            // Both are the same linear system written two ways: agreement to rounding of the
            // LU solve on up to 32 states (condition ≈ 1e6) — 1e-7 relative.
            assert!(
                (p_out - ladder).norm() <= 1e-7 * ladder.norm(),
                "N {n}, {f} Hz: network {p_out}, ladder {ladder}"
            );
        }
    }
}
