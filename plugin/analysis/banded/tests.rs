//! The band ordering and solve against dense references.

use super::BandedEvaluator;
use nalgebra::{Complex, DMatrix};

/// A chain of `m` two-state segments (a ladder), its states shuffled so that the band is
/// hidden, with a feedback term from the last segment to the first (a closed loop).
fn shuffled_ladder(m: usize) -> DMatrix<f64> {
    let n = 2 * m;
    let mut a = DMatrix::<f64>::zeros(n, n);
    for k in 0..m {
        let (p, q) = (2 * k, 2 * k + 1);
        a[(p, p)] = -0.1 - 0.01 * k as f64;
        a[(p, q)] = -3.0;
        a[(q, p)] = 2.0 + 0.1 * k as f64;
        a[(q, q)] = -0.5;
        if k + 1 < m {
            a[(q, p + 2)] = -1.5;
            a[(p + 2, q)] = 1.0;
        }
    }
    a[(0, n - 1)] = 0.7;
    // A fixed scrambling permutation (multiplicative, n even and 7 coprime to n for the
    // sizes used).
    let sigma: Vec<usize> = (0..n).map(|i| (7 * i + 3) % n).collect();
    DMatrix::from_fn(n, n, |i, j| a[(sigma[i], sigma[j])])
}

#[test]
fn rcm_recovers_a_narrow_band_from_a_shuffled_chain() {
    let a = shuffled_ladder(60);
    let b = DMatrix::from_element(120, 1, 1.0);
    let c = DMatrix::from_element(1, 120, 1.0);
    let ev = BandedEvaluator::new(&a, &b, &c).expect("banded");
    let (kl, ku) = ev.bandwidths();
    // A chain with one chord from its last segment to its first folds in two: each level
    // of the search holds at most one segment from each end, 2 states each, so both
    // widths are at most 2·2 + 1.
    assert!(kl <= 5 && ku <= 5, "bandwidths {kl}, {ku}");
}

#[test]
fn the_banded_solve_equals_the_dense_solve() {
    let a = shuffled_ladder(60);
    let n = a.nrows();
    let b = DMatrix::from_fn(n, 2, |i, j| ((i * 5 + j * 3) % 7) as f64 - 3.0);
    let c = DMatrix::from_fn(1, n, |_, j| ((j * 11) % 5) as f64 - 2.0);
    let ev = BandedEvaluator::new(&a, &b, &c).expect("banded");
    for &w in &[0.0, 0.3, 1.7, 25.0] {
        let v = Complex::new(1e-3, w);
        let m = DMatrix::from_fn(n, n, |i, j| {
            let d = if i == j { v } else { Complex::new(0.0, 0.0) };
            d - Complex::new(a[(i, j)], 0.0)
        });
        let got = ev.eval_inputs_at(v, 0, &[0, 1]);
        for (inp, g) in got.iter().enumerate() {
            let rhs = DMatrix::from_fn(n, 1, |i, _| Complex::new(b[(i, inp)], 0.0));
            let x = m.clone().lu().solve(&rhs).expect("regular");
            let want: Complex<f64> = (0..n).map(|i| x[(i, 0)] * c[(0, i)]).sum();
            // Both are backward-stable solves of a well-conditioned 120-state system:
            // they agree to a few hundred ulps of the result's size.
            assert!(
                (g - want).norm() <= 1e-11 * want.norm().max(1.0),
                "w = {w}: {g} vs {want}"
            );
        }
    }
}

#[test]
fn a_dense_matrix_is_refused() {
    let a = DMatrix::from_fn(40, 40, |i, j| 1.0 / (1.0 + i as f64 + j as f64));
    let b = DMatrix::from_element(40, 1, 1.0);
    let c = DMatrix::from_element(1, 40, 1.0);
    assert!(BandedEvaluator::new(&a, &b, &c).is_none());
}

/// Two chains of `m` segments of `q` states each (every state coupled to its own segment and
/// the next), joined at both ends through two extra states (the last two): a ring, as the
/// rig's pistons join its two lines. Strictly diagonally dominant, so well conditioned.
fn two_chains_in_a_ring(m: usize, q: usize) -> DMatrix<f64> {
    let nc = m * q;
    let n = 2 * nc + 2;
    let mut a = DMatrix::<f64>::zeros(n, n);
    let w = |i: usize, j: usize| 0.1 + ((i * 7 + j * 13) % 11) as f64 / 11.0;
    for chain in 0..2 {
        let s = |k: usize, r: usize| chain * nc + k * q + r;
        for k in 0..m {
            for r in 0..q {
                for t in 0..q {
                    if r != t {
                        a[(s(k, r), s(k, t))] = w(s(k, r), s(k, t));
                    }
                    if k + 1 < m {
                        a[(s(k, r), s(k + 1, t))] = -w(s(k, r), s(k + 1, t));
                        a[(s(k + 1, t), s(k, r))] = w(s(k + 1, t), s(k, r));
                    }
                }
            }
        }
        // The joints: state n − 2 with both chains' first segments, n − 1 with their last.
        for r in 0..q {
            for (b, k) in [(n - 2, 0), (n - 1, m - 1)] {
                a[(b, s(k, r))] = w(b, s(k, r));
                a[(s(k, r), b)] = -w(s(k, r), b);
            }
        }
    }
    for i in 0..n {
        let off: f64 = (0..n).filter(|&j| j != i).map(|j| a[(i, j)].abs()).sum();
        a[(i, i)] = -1.0 - off;
    }
    a
}

#[test]
fn a_border_that_opens_the_ring_halves_the_band_and_solves_as_the_dense_lu() {
    let (m, q) = (30, 4);
    let a = two_chains_in_a_ring(m, q);
    let n = a.nrows();
    let border = [n - 2, n - 1];
    let b = DMatrix::from_fn(n, 3, |i, j| ((i * 5 + j * 3) % 7) as f64 - 3.0);
    let c = DMatrix::from_fn(2, n, |o, j| ((j * 11 + o) % 5) as f64 - 2.0);
    let plain = BandedEvaluator::new(&a, &b, &c).expect("banded");
    let bordered = BandedEvaluator::new_bordered(&a, &b, &c, &border).expect("banded");
    assert_eq!(
        bordered.border(),
        2,
        "the border pays: {:?}",
        plain.bandwidths()
    );
    let (pl, pu) = plain.bandwidths();
    let (bl, bu) = bordered.bandwidths();
    // Without the joints each chain orders to widths ≤ 2q − 1 (a state reaches its own and
    // the next segment); the ring interleaves the two chains, each level of the ordering
    // holding a segment of each: the band LU's work k_l·(k_l + k_u) more than doubles.
    assert!(bl < 2 * q && bu < 2 * q, "bordered {bl}, {bu}");
    assert!(
        pl * (pl + pu) > 2 * bl * (bl + bu),
        "plain {pl}, {pu} vs bordered {bl}, {bu}"
    );
    for &w in &[0.0, 0.3, 1.7, 25.0] {
        let v = Complex::new(1e-3, w);
        let m = DMatrix::from_fn(n, n, |i, j| {
            let d = if i == j { v } else { Complex::new(0.0, 0.0) };
            d - Complex::new(a[(i, j)], 0.0)
        });
        let want = {
            let bc = b.map(|x| Complex::new(x, 0.0));
            let x = m.lu().solve(&bc).expect("regular");
            c.map(|x| Complex::new(x, 0.0)) * x
        };
        for ev in [&plain, &bordered] {
            let got = ev.transfer_at(v).expect("not a pole");
            // Backward-stable solves (partial pivoting in the band, then in the 2 × 2 Schur
            // complement) of a well-conditioned 120-state system agree to a few hundred ulps.
            let err = (&got - &want).norm() / want.norm();
            assert!(err <= 1e-11, "w = {w}, border {}: {err:.2e}", ev.border());
        }
    }
}
