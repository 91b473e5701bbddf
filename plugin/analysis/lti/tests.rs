//! Unit tests of the parent module.

use super::*;

/// A single-input single-output model from row-major `A` (`n×n`), `B`, `C`; `D = 0`.
pub(crate) fn siso(a: &[f64], b: &[f64], c: &[f64], n: usize, domain: Domain) -> Lti {
    Lti {
        a: DMatrix::from_row_slice(n, n, a),
        b: DMatrix::from_row_slice(n, 1, b),
        c: DMatrix::from_row_slice(1, n, c),
        d: DMatrix::zeros(1, 1),
        domain,
    }
}

// ZOH of a/(s + a): Φ = e^{−aT}, Γ = 1 − e^{−aT} exactly (FPW §4.3.3).
/// Uniform numbers in [−0.5, 0.5) from a fixed 64-bit LCG (Knuth's MMIX constants).
fn lcg(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

/// `ev` against the direct solve of `g` at a few frequencies and input/output pairs, to
/// `1e-10` of the response's size (floor 1).
fn assert_evaluator_matches(g: &Lti, ev: &FreqEvaluator) {
    for f in [0.01, 0.3, 7.0, 40.0] {
        for (o, i) in [(0, 0), (2, 1), (1, 0)] {
            let (x, y) = (g.freq_response(f, o, i), ev.freq_response(f, o, i));
            assert!(
                (x - y).norm() < 1e-10 * x.norm().max(1.0),
                "{f} Hz: {x} vs {y}"
            );
        }
    }
}

#[test]
fn the_hessenberg_evaluator_equals_the_direct_solve() {
    // A dense, non-symmetric 80-state MIMO model (entries from a fixed LCG) whose states are
    // scaled by 1e-4 … 1e4 (as the rig's masses, flows and positions are), both domains:
    // the balanced Hessenberg path and the direct LU solve the same system, so they agree
    // to rounding amplified by the condition of jωI − A (≈ 1e3 here): 1e-10.
    let mut rnd = lcg(12345);
    let n = 80;
    assert!(n > DIRECT_EVAL_MAX_ORDER);
    let sc = |i: usize| 10f64.powi((i % 9) as i32 - 4);
    let a0 = DMatrix::from_fn(n, n, |i, j| rnd() - if i == j { 8.0 } else { 0.0 });
    let a = DMatrix::from_fn(n, n, |i, j| a0[(i, j)] * sc(j) / sc(i));
    let b = DMatrix::from_fn(n, 2, |i, _| rnd() / sc(i));
    let c = DMatrix::from_fn(3, n, |_, j| rnd() * sc(j));
    let d = DMatrix::from_fn(3, 2, |_, _| rnd());
    for domain in [Domain::Continuous, Domain::Sampled(0.01)] {
        let g = Lti {
            a: a.clone(),
            b: b.clone(),
            c: c.clone(),
            d: d.clone(),
            domain,
        };
        let ev = g.evaluator();
        assert!(matches!(ev, FreqEvaluator::Hessenberg { .. }));
        assert_evaluator_matches(&g, &ev);
    }
}

#[test]
fn the_banded_evaluator_equals_the_direct_solve() {
    // A 150-state chain of three-state cells (each coupled to its neighbours, the last to
    // the first: a closed loop), entries from a fixed LCG, states scaled by 1e-4 … 1e4:
    // sparse, so the evaluator bands it; the direct LU solves the same system, so they
    // agree to rounding amplified by the condition of jωI − A: 1e-10 as the Hessenberg test.
    let mut rnd = lcg(777);
    let (cells, w) = (50, 3);
    let n = cells * w;
    let sc = |i: usize| 10f64.powi((i % 9) as i32 - 4);
    let mut a0 = DMatrix::<f64>::zeros(n, n);
    for k in 0..cells {
        for i in 0..w {
            for j in 0..w {
                a0[(k * w + i, k * w + j)] = rnd() - if i == j { 4.0 } else { 0.0 };
            }
            let nb = ((k + 1) % cells) * w + i;
            a0[(k * w + i, nb)] = rnd();
            a0[(nb, k * w + i)] = rnd();
        }
    }
    let a = DMatrix::from_fn(n, n, |i, j| a0[(i, j)] * sc(j) / sc(i));
    let b = DMatrix::from_fn(n, 2, |i, _| rnd() / sc(i));
    let c = DMatrix::from_fn(3, n, |_, j| rnd() * sc(j));
    let d = DMatrix::from_fn(3, 2, |_, _| rnd());
    let g = Lti {
        a,
        b,
        c,
        d,
        domain: Domain::Continuous,
    };
    let ev = g.evaluator();
    assert!(matches!(ev, FreqEvaluator::Banded { .. }));
    assert_evaluator_matches(&g, &ev);
}

#[test]
fn zoh_of_first_order_lag_is_exact() {
    let (a, t) = (30.0, 1e-3);
    let sys = siso(&[-a], &[a], &[1.0], 1, Domain::Continuous).zoh(t);
    assert!((sys.a[(0, 0)] - (-a * t).exp()).abs() < 1e-15);
    assert!((sys.b[(0, 0)] - (1.0 - (-a * t).exp())).abs() < 1e-15);
    assert_eq!(sys.domain, Domain::Sampled(t));
    // DC gain is preserved by ZOH.
    assert!((sys.dc_gain(0, 0) - 1.0).abs() < 1e-12);
}

// A pure integrator K/s sampled by ZOH is K·T/(z − 1); with unit feedback the pole is at
// 1 − K·T: stable iff K·T < 2.
#[test]
fn sampled_integrator_stability_boundary_is_kt_equal_two() {
    let t = 1e-3;
    for (k, stable) in [(1900.0, true), (2100.0, false)] {
        let d = siso(&[0.0], &[k], &[1.0], 1, Domain::Continuous).zoh(t);
        let cl = Lti {
            a: &d.a - &d.b * &d.c,
            ..d.clone()
        };
        assert_eq!(cl.is_stable(1e-12), stable, "K = {k}");
    }
}
