//! Sparse state matrices as band matrices: a bandwidth-reducing ordering (reverse
//! Cuthill–McKee) and the banded LU solve of `(vI − A)·x = b` with partial pivoting, for
//! frequency evaluations of models whose states form chains (distributed lines: each segment
//! couples to its neighbours only).
//!
//! # Method
//! The symmetric pattern of `A` (an edge `i–j` where `a_ij ≠ 0` or `a_ji ≠ 0`) is ordered by
//! reverse Cuthill–McKee from a pseudo-peripheral state (George & Liu, *Computer Solution of
//! Large Sparse Positive Definite Systems*, 1981, §4.3), which turns a chain of segments into a
//! band of lower width `k_l` and upper width `k_u`. `vI − A` in that order is factorised as
//! `P·L·U` by Gaussian elimination with partial pivoting inside the band (LAPACK's `zgbtf2`:
//! the row interchanges widen `U` to `k_l + k_u`), `O(n·k_l·(k_l + k_u))` per frequency
//! instead of the Hessenberg form's `O(n³)` reduction and `O(n²)` per frequency. The
//! permutation is a similarity (`PᵀAP`), so `G(v) = C·(vI − A)⁻¹·B + D` is unchanged.
//!
//! # Limitations
//! Only a win for sparse matrices: [`BandedEvaluator::new`] refuses (returns `None`) when the
//! band is wider than a quarter of the order, and [`super::lti::Lti::evaluator`] then takes
//! the Hessenberg form. Sampled models (`Φ = e^{AT}`) are dense and never banded. Accuracy is
//! that of partial pivoting (backward stable in practice, Higham 2002, §9.3); the model is
//! balanced first like the Hessenberg route.

use nalgebra::{Complex, DMatrix};

/// `vI − A` in band form, ready for one LU per frequency variable `v`.
#[derive(Clone, Debug)]
pub struct BandedEvaluator {
    /// Order.
    n: usize,
    /// Lower bandwidth of the ordered matrix.
    kl: usize,
    /// Upper bandwidth of the ordered matrix.
    ku: usize,
    /// `−A` in the new order, column-major band storage with `2·k_l + k_u + 1` rows per column
    /// (LAPACK's layout: entry `(i, j)` at row `k_l + k_u + i − j` of column `j`; the first
    /// `k_l` rows are the room the pivoting fills).
    neg_band: Vec<Complex<f64>>,
    /// Input matrix rows in the new order.
    b: DMatrix<f64>,
    /// Output matrix columns in the new order.
    c: DMatrix<f64>,
}

thread_local! {
    /// Work space of [`BandedEvaluator::eval_inputs_at`] (the band and the pivots).
    static BAND_BUFFER: std::cell::RefCell<(Vec<Complex<f64>>, Vec<usize>)> =
        const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
}

impl BandedEvaluator {
    /// The band form of the (balanced) continuous model `a`, `b`, `c`, or `None` when the
    /// ordered band is wider than `n/4` (then a dense method is cheaper).
    pub fn new(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<Self> {
        let n = a.nrows();
        if n == 0 {
            return None;
        }
        let perm = rcm_order(a);
        let mut inv = vec![0usize; n];
        for (new, &old) in perm.iter().enumerate() {
            inv[old] = new;
        }
        let (mut kl, mut ku) = (0usize, 0usize);
        for j in 0..n {
            for i in 0..n {
                if a[(i, j)] != 0.0 {
                    let (ni, nj) = (inv[i], inv[j]);
                    if ni > nj {
                        kl = kl.max(ni - nj);
                    } else {
                        ku = ku.max(nj - ni);
                    }
                }
            }
        }
        if 4 * (kl + ku + 1) > n {
            return None;
        }
        let ld = 2 * kl + ku + 1;
        let kv = kl + ku;
        let mut neg_band = vec![Complex::new(0.0, 0.0); ld * n];
        for j in 0..n {
            for i in 0..n {
                let x = a[(i, j)];
                if x != 0.0 {
                    let (ni, nj) = (inv[i], inv[j]);
                    neg_band[nj * ld + kv + ni - nj] = Complex::new(-x, 0.0);
                }
            }
        }
        let b = DMatrix::from_fn(n, b.ncols(), |i, j| b[(perm[i], j)]);
        let c = DMatrix::from_fn(c.nrows(), n, |i, j| c[(i, perm[j])]);
        Some(BandedEvaluator {
            n,
            kl,
            ku,
            neg_band,
            b,
            c,
        })
    }

    /// Lower and upper bandwidth of the ordered state matrix.
    pub fn bandwidths(&self) -> (usize, usize) {
        (self.kl, self.ku)
    }

    /// `C[out, ·]·(vI − A)⁻¹·B[·, inp]` for every `inp` of `inps` from one factorisation (NaN
    /// at a pole, where a pivot vanishes). The feed-through is the caller's.
    pub fn eval_inputs_at(&self, v: Complex<f64>, out: usize, inps: &[usize]) -> Vec<Complex<f64>> {
        match self.solve_inputs_at(v, inps) {
            None => vec![Complex::new(f64::NAN, f64::NAN); inps.len()],
            Some(xs) => xs
                .iter()
                .map(|y| {
                    y.iter()
                        .enumerate()
                        .map(|(i, yi)| yi * self.c[(out, i)])
                        .sum()
                })
                .collect(),
        }
    }

    /// Order of the model.
    pub fn order(&self) -> usize {
        self.n
    }

    /// Input matrix, rows in the band's state order.
    pub fn b(&self) -> &DMatrix<f64> {
        &self.b
    }

    /// Output matrix, columns in the band's state order.
    pub fn c(&self) -> &DMatrix<f64> {
        &self.c
    }

    /// `y = A·x` for a real `x` in the band's state order (`O(n·(k_l + k_u))`).
    pub fn mul_a(&self, x: &[f64], y: &mut [f64]) {
        let (n, kl, ku) = (self.n, self.kl, self.ku);
        let ld = 2 * kl + ku + 1;
        let kv = kl + ku;
        y.iter_mut().for_each(|v| *v = 0.0);
        for (j, &xj) in x.iter().enumerate().take(n) {
            if xj == 0.0 {
                continue;
            }
            let lo = j.saturating_sub(ku);
            for (i, yi) in y
                .iter_mut()
                .enumerate()
                .take((j + kl).min(n - 1) + 1)
                .skip(lo)
            {
                *yi -= self.neg_band[j * ld + kv + i - j].re * xj;
            }
        }
    }

    /// The whole `C·(vI − A)⁻¹·B` (outputs × inputs, feed-through the caller's) from one
    /// factorisation; `None` at a pole.
    pub fn transfer_at(&self, v: Complex<f64>) -> Option<DMatrix<Complex<f64>>> {
        let m = self.b.ncols();
        let inps: Vec<usize> = (0..m).collect();
        let x = self.solve_inputs_at(v, &inps)?;
        Some(DMatrix::from_fn(self.c.nrows(), m, |o, i| {
            x[i].iter()
                .enumerate()
                .map(|(k, xk)| xk * self.c[(o, k)])
                .sum()
        }))
    }

    /// The states `(vI − A)⁻¹·B[·, inp]` for every `inp` of `inps` (band order) from one
    /// factorisation; `None` at a pole (a pivot vanishes).
    pub fn solve_inputs_at(
        &self,
        v: Complex<f64>,
        inps: &[usize],
    ) -> Option<Vec<Vec<Complex<f64>>>> {
        BAND_BUFFER.with(|buf| {
            let mut guard = buf.borrow_mut();
            let (ab, piv) = &mut *guard;
            ab.clear();
            ab.extend_from_slice(&self.neg_band);
            piv.clear();
            piv.resize(self.n, 0);
            if !self.factor(ab, piv, v) {
                return None;
            }
            Some(
                inps.iter()
                    .map(|&inp| {
                        let mut y: Vec<Complex<f64>> = (0..self.n)
                            .map(|i| Complex::new(self.b[(i, inp)], 0.0))
                            .collect();
                        self.solve(ab, piv, &mut y);
                        y
                    })
                    .collect(),
            )
        })
    }

    /// `vI − A = P·L·U` in place (`ab` holds `−A` in band storage on entry); false if a pivot
    /// is exactly zero.
    fn factor(&self, ab: &mut [Complex<f64>], piv: &mut [usize], v: Complex<f64>) -> bool {
        let (n, kl, ku) = (self.n, self.kl, self.ku);
        let ld = 2 * kl + ku + 1;
        let kv = kl + ku;
        let cabs1 = |z: Complex<f64>| z.re.abs() + z.im.abs();
        for j in 0..n {
            ab[j * ld + kv] += v;
        }
        let mut ju = 0usize;
        for (j, pj) in piv.iter_mut().enumerate().take(n) {
            let km = kl.min(n - 1 - j);
            let col = j * ld + kv;
            let mut jp = 0;
            let mut best = cabs1(ab[col]);
            for t in 1..=km {
                let x = cabs1(ab[col + t]);
                if x > best {
                    best = x;
                    jp = t;
                }
            }
            *pj = j + jp;
            if best == 0.0 {
                return false;
            }
            ju = ju.max((j + ku + jp).min(n - 1));
            if jp != 0 {
                for c in j..=ju {
                    let base = c * ld + kv;
                    // (j, c) at kv + j − c, (j + jp, c) at kv + j + jp − c.
                    ab.swap(base + j - c, base + j + jp - c);
                }
            }
            if km > 0 {
                let inv = ab[col].inv();
                for t in 1..=km {
                    ab[col + t] *= inv;
                }
                for c in j + 1..=ju {
                    let base = c * ld + kv + j - c;
                    let u = ab[base];
                    if u == Complex::new(0.0, 0.0) {
                        continue;
                    }
                    for t in 1..=km {
                        let l = ab[col + t];
                        ab[base + t] -= l * u;
                    }
                }
            }
        }
        true
    }

    /// `y ← (P·L·U)⁻¹·y` from [`Self::factor`]'s factors.
    fn solve(&self, ab: &[Complex<f64>], piv: &[usize], y: &mut [Complex<f64>]) {
        let (n, kl, ku) = (self.n, self.kl, self.ku);
        let ld = 2 * kl + ku + 1;
        let kv = kl + ku;
        for j in 0..n {
            let km = kl.min(n - 1 - j);
            y.swap(j, piv[j]);
            let yj = y[j];
            for t in 1..=km {
                y[j + t] -= ab[j * ld + kv + t] * yj;
            }
        }
        for j in (0..n).rev() {
            y[j] /= ab[j * ld + kv];
            let yj = y[j];
            for i in j.saturating_sub(kv)..j {
                y[i] -= ab[j * ld + kv + i - j] * yj;
            }
        }
    }
}

/// Reverse Cuthill–McKee order of the symmetric pattern of `a`: `perm[new] = old`. Each
/// connected component from a pseudo-peripheral state (repeated breadth-first searches from a
/// state of the last level, least degree first), neighbours by increasing degree.
pub fn rcm_order(a: &DMatrix<f64>) -> Vec<usize> {
    let n = a.nrows();
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); n];
    for i in 0..n {
        for j in i + 1..n {
            if a[(i, j)] != 0.0 || a[(j, i)] != 0.0 {
                adj[i].push(j);
                adj[j].push(i);
            }
        }
    }
    let deg: Vec<usize> = adj.iter().map(Vec::len).collect();
    for nb in &mut adj {
        nb.sort_by_key(|&k| (deg[k], k));
    }
    let mut placed = vec![false; n];
    let mut order = Vec::with_capacity(n);
    // Breadth-first levels from `s` over the unplaced states: (the order, its last level).
    let bfs = |s: usize, placed: &[bool]| -> (Vec<usize>, Vec<usize>) {
        let mut seen = placed.to_vec();
        seen[s] = true;
        let mut out = vec![s];
        let (mut start, mut last) = (0usize, vec![s]);
        while start < out.len() {
            let end = out.len();
            for k in start..end {
                for &nb in &adj[out[k]] {
                    if !seen[nb] {
                        seen[nb] = true;
                        out.push(nb);
                    }
                }
            }
            if out.len() > end {
                last = out[end..].to_vec();
            }
            start = end;
        }
        (out, last)
    };
    while order.len() < n {
        let seed = (0..n)
            .filter(|&k| !placed[k])
            .min_by_key(|&k| (deg[k], k))
            .expect("an unplaced state remains");
        // Pseudo-peripheral: move to a least-degree state of the last level while the number
        // of levels grows (a few searches at most).
        let (mut s, mut levels) = (seed, level_count(&adj, seed, &placed));
        for _ in 0..8 {
            let (_, last) = bfs(s, &placed);
            let cand = *last
                .iter()
                .min_by_key(|&&k| (deg[k], k))
                .expect("the last level is not empty");
            let l = level_count(&adj, cand, &placed);
            if l <= levels {
                break;
            }
            (s, levels) = (cand, l);
        }
        let (comp, _) = bfs(s, &placed);
        for &k in &comp {
            placed[k] = true;
        }
        order.extend(comp);
    }
    order.reverse();
    order
}

/// Number of breadth-first levels from `s` over the states not yet `placed`.
fn level_count(adj: &[Vec<usize>], s: usize, placed: &[bool]) -> usize {
    let mut seen = placed.to_vec();
    seen[s] = true;
    let mut front = vec![s];
    let mut levels = 0;
    while !front.is_empty() {
        levels += 1;
        let mut next = Vec::new();
        for &k in &front {
            for &nb in &adj[k] {
                if !seen[nb] {
                    seen[nb] = true;
                    next.push(nb);
                }
            }
        }
        front = next;
    }
    levels
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
