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
//! # A border
//! A few states can close chains into a ring: the rig's pistons join the two lines' ends, so
//! the ordered band is twice a line's. [`BandedEvaluator::new_bordered`] takes such states
//! out as a border `S` (the rest, `I`, ordered and banded alone) and solves the bordered
//! system by block elimination (Golub & Van Loan, *Matrix Computations*, 4th ed., §4.5.4):
//! with `M = vI − A = [M_II M_IS; M_SI M_SS]`, `W = M_II⁻¹·M_IS` (`s` band solves), the Schur
//! complement `Σ = M_SS − M_SI·W` (`s × s`, dense LU with partial pivoting), and per right-hand
//! side `y = M_II⁻¹·b_I`, `x_S = Σ⁻¹·(b_S − M_SI·y)`, `x_I = y − W·x_S`. The band LU costs
//! `O(n·k_l·(k_l + k_u))`, so halving the band quarters it; the border adds `s` solves. The
//! border is used only where the operation count says it pays (else the plain band). Block
//! elimination is as accurate as the solves with `M_II` and `Σ`: it is unstable only where
//! `M_II` is near singular while `M` is not — the interior with the border states held has a
//! resonance on the axis. The rig's interior (lines and chambers with the pistons held) is
//! damped by the lines' friction and the valves' flow, except for each side's trapped gas
//! mass at `v = 0`, which the pistons' columns do not excite (a piston changes volumes, not
//! masses); the solve is tested against a dense LU on the 5 m rig (1e-4 to 1e5 Hz).
//!
//! # Limitations
//! Only a win for sparse matrices: [`BandedEvaluator::new`] refuses (returns `None`) when the
//! band is wider than a quarter of the order, and [`super::lti::Lti::evaluator`] then takes
//! the Hessenberg form. Sampled models (`Φ = e^{AT}`) are dense and never banded. Accuracy is
//! that of partial pivoting (backward stable in practice, Higham 2002, §9.3); the model is
//! balanced first like the Hessenberg route.

mod rcm;

pub use rcm::rcm_order;

use nalgebra::{Complex, DMatrix};

/// `vI − A` in band form (with an optional dense border, module doc), ready for one LU per
/// frequency variable `v`. States are in the evaluator's order: the banded interior, then the
/// border.
#[derive(Clone, Debug)]
pub struct BandedEvaluator {
    /// Order.
    n: usize,
    /// Order of the banded interior (`n` minus the border).
    nb: usize,
    /// Lower bandwidth of the ordered matrix.
    kl: usize,
    /// Upper bandwidth of the ordered matrix.
    ku: usize,
    /// `−A` in the new order, column-major band storage with `2·k_l + k_u + 1` rows per column
    /// (LAPACK's layout: entry `(i, j)` at row `k_l + k_u + i − j` of column `j`; the first
    /// `k_l` rows are the room the pivoting fills).
    neg_band: Vec<Complex<f64>>,
    /// `A_IS`: the interior rows of the border columns (`n_b × s`).
    a_is: DMatrix<f64>,
    /// `A_SI`: the border rows of the interior columns (`s × n_b`).
    a_si: DMatrix<f64>,
    /// `A_SS` (`s × s`).
    a_ss: DMatrix<f64>,
    /// Input matrix rows in the new order.
    b: DMatrix<f64>,
    /// Output matrix columns in the new order.
    c: DMatrix<f64>,
}

/// The border's part of one factorisation: `W = M_II⁻¹·M_IS` (column-major, `n_b × s`) and
/// the LU of the Schur complement.
struct Border {
    w: Vec<Complex<f64>>,
    lu: nalgebra::LU<Complex<f64>, nalgebra::Dyn, nalgebra::Dyn>,
}

thread_local! {
    /// Work space of [`BandedEvaluator::eval_inputs_at`] (the band and the pivots).
    static BAND_BUFFER: std::cell::RefCell<(Vec<Complex<f64>>, Vec<usize>)> =
        const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
}

/// An ordering of the states: `order[new] = old`, the first `nb` banded with widths `kl`, `ku`,
/// the rest the border.
struct Layout {
    order: Vec<usize>,
    nb: usize,
    kl: usize,
    ku: usize,
}

impl Layout {
    /// The interior (every state not in `border`) in reverse Cuthill–McKee order, then
    /// `border`, with the interior's bandwidths.
    fn of(a: &DMatrix<f64>, border: &[usize]) -> Self {
        let n = a.nrows();
        let mut in_border = vec![false; n];
        for &k in border {
            in_border[k] = true;
        }
        let interior: Vec<usize> = (0..n).filter(|&k| !in_border[k]).collect();
        let nb = interior.len();
        let mut order: Vec<usize> = if nb == n {
            rcm_order(a)
        } else {
            let sub = DMatrix::from_fn(nb, nb, |i, j| a[(interior[i], interior[j])]);
            rcm_order(&sub).into_iter().map(|k| interior[k]).collect()
        };
        order.extend((0..n).filter(|&k| in_border[k]));
        let mut inv = vec![0usize; n];
        for (new, &old) in order.iter().enumerate() {
            inv[old] = new;
        }
        let (mut kl, mut ku) = (0usize, 0usize);
        for j in 0..n {
            for i in 0..n {
                let (ni, nj) = (inv[i], inv[j]);
                if ni < nb && nj < nb && a[(i, j)] != 0.0 {
                    if ni > nj {
                        kl = kl.max(ni - nj);
                    } else {
                        ku = ku.max(nj - ni);
                    }
                }
            }
        }
        Layout { order, nb, kl, ku }
    }

    /// Multiply-adds of one evaluation with `m` right-hand sides: the band LU, the band
    /// solves (the border's `s` and the inputs' `m`) and the border's products.
    fn cost(&self, n: usize, m: usize) -> usize {
        let s = n - self.nb;
        let (kl, ku) = (self.kl, self.ku);
        self.nb * (kl * (kl + ku) + (s + m) * (2 * kl + ku) + 2 * s * (s + m))
    }
}

impl BandedEvaluator {
    /// The band form of the (balanced) continuous model `a`, `b`, `c`, or `None` when the
    /// ordered band is wider than `n/4` (then a dense method is cheaper).
    pub fn new(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<Self> {
        Self::new_bordered(a, b, c, &[])
    }

    /// As [`Self::new`], with the states `border` (indices into `a`) taken out as a dense
    /// border when that makes an evaluation cheaper (module doc; else the plain band).
    /// Indices out of range or repeated are ignored.
    pub fn new_bordered(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        c: &DMatrix<f64>,
        border: &[usize],
    ) -> Option<Self> {
        let n = a.nrows();
        if n == 0 {
            return None;
        }
        let mut border: Vec<usize> = border.iter().copied().filter(|&k| k < n).collect();
        border.sort_unstable();
        border.dedup();
        let plain = Layout::of(a, &[]);
        let layout = if border.is_empty() || border.len() >= n / 2 {
            plain
        } else {
            let bordered = Layout::of(a, &border);
            if bordered.cost(n, b.ncols()) < plain.cost(n, b.ncols()) {
                bordered
            } else {
                plain
            }
        };
        let Layout { order, nb, kl, ku } = layout;
        if 4 * (kl + ku + 1) > nb {
            return None;
        }
        let s = n - nb;
        let ld = 2 * kl + ku + 1;
        let kv = kl + ku;
        let mut inv = vec![0usize; n];
        for (new, &old) in order.iter().enumerate() {
            inv[old] = new;
        }
        let mut neg_band = vec![Complex::new(0.0, 0.0); ld * nb];
        for j in 0..n {
            for i in 0..n {
                let x = a[(i, j)];
                let (ni, nj) = (inv[i], inv[j]);
                if x != 0.0 && ni < nb && nj < nb {
                    neg_band[nj * ld + kv + ni - nj] = Complex::new(-x, 0.0);
                }
            }
        }
        let a_is = DMatrix::from_fn(nb, s, |i, j| a[(order[i], order[nb + j])]);
        let a_si = DMatrix::from_fn(s, nb, |i, j| a[(order[nb + i], order[j])]);
        let a_ss = DMatrix::from_fn(s, s, |i, j| a[(order[nb + i], order[nb + j])]);
        let b = DMatrix::from_fn(n, b.ncols(), |i, j| b[(order[i], j)]);
        let c = DMatrix::from_fn(c.nrows(), n, |i, j| c[(i, order[j])]);
        Some(BandedEvaluator {
            n,
            nb,
            kl,
            ku,
            neg_band,
            a_is,
            a_si,
            a_ss,
            b,
            c,
        })
    }

    /// Number of border states (0: a plain band).
    pub fn border(&self) -> usize {
        self.n - self.nb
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

    /// `y = A·x` for a real `x` in the evaluator's state order (`O(n·(k_l + k_u + s))`).
    pub fn mul_a(&self, x: &[f64], y: &mut [f64]) {
        let (nb, kl, ku) = (self.nb, self.kl, self.ku);
        let ld = 2 * kl + ku + 1;
        let kv = kl + ku;
        y.iter_mut().for_each(|v| *v = 0.0);
        for (j, &xj) in x.iter().enumerate().take(nb) {
            if xj == 0.0 {
                continue;
            }
            let lo = j.saturating_sub(ku);
            for (i, yi) in y
                .iter_mut()
                .enumerate()
                .take((j + kl).min(nb - 1) + 1)
                .skip(lo)
            {
                *yi -= self.neg_band[j * ld + kv + i - j].re * xj;
            }
        }
        if self.nb < self.n {
            let (xi, xs) = x.split_at(nb);
            let (yi, ys) = y.split_at_mut(nb);
            for (k, &xk) in xs.iter().enumerate() {
                for (r, yr) in yi.iter_mut().enumerate() {
                    *yr += self.a_is[(r, k)] * xk;
                }
            }
            for (r, yr) in ys.iter_mut().enumerate() {
                let interior: f64 = xi
                    .iter()
                    .enumerate()
                    .map(|(k, xk)| self.a_si[(r, k)] * xk)
                    .sum();
                let border: f64 = xs
                    .iter()
                    .enumerate()
                    .map(|(k, xk)| self.a_ss[(r, k)] * xk)
                    .sum();
                *yr += interior + border;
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

    /// The states `(vI − A)⁻¹·B[·, inp]` for every `inp` of `inps` (the evaluator's state
    /// order) from one factorisation; `None` at a pole (a pivot vanishes).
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
            piv.resize(self.nb, 0);
            if !self.factor(ab, piv, v) {
                return None;
            }
            // One block: the border's columns −A_IS (for W) and the inputs' interior rows.
            let (nb, s) = (self.nb, self.n - self.nb);
            let k = s + inps.len();
            let mut y = vec![Complex::new(0.0, 0.0); nb * k];
            for (i, row) in y.chunks_mut(k).enumerate() {
                for (q, x) in row.iter_mut().take(s).enumerate() {
                    *x = Complex::new(-self.a_is[(i, q)], 0.0);
                }
                for (x, &inp) in row[s..].iter_mut().zip(inps) {
                    *x = Complex::new(self.b[(i, inp)], 0.0);
                }
            }
            self.solve(ab, piv, &mut y, k);
            let column =
                |r: usize| -> Vec<Complex<f64>> { (0..nb).map(|i| y[i * k + r]).collect() };
            if s == 0 {
                return Some((0..inps.len()).map(column).collect());
            }
            let w: Vec<Complex<f64>> = (0..s).flat_map(column).collect();
            let border = self.border_factor(&w, v)?;
            Some(
                inps.iter()
                    .enumerate()
                    .map(|(q, &inp)| {
                        let mut x = column(s + q);
                        x.extend((0..s).map(|i| Complex::new(self.b[(nb + i, inp)], 0.0)));
                        self.border_solve(&border, &mut x);
                        x
                    })
                    .collect(),
            )
        })
    }

    /// The border's part of a factorisation at `v` (module doc) from `W = M_II⁻¹·M_IS`
    /// (column-major, `n_b × s`): the LU of the Schur complement `Σ`, or `None` if `Σ` is
    /// singular (a pole).
    fn border_factor(&self, w: &[Complex<f64>], v: Complex<f64>) -> Option<Border> {
        let (nb, s) = (self.nb, self.n - self.nb);
        let zero = Complex::new(0.0, 0.0);
        // Σ = M_SS − M_SI·W with M_SI = −A_SI, M_SS = vI − A_SS.
        let sigma = DMatrix::from_fn(s, s, |i, j| {
            let diag = if i == j { v } else { zero };
            let coupling: Complex<f64> = w[j * nb..(j + 1) * nb]
                .iter()
                .enumerate()
                .map(|(k, wk)| wk * self.a_si[(i, k)])
                .sum();
            diag - self.a_ss[(i, j)] + coupling
        });
        let lu = sigma.lu();
        if !lu.is_invertible() {
            return None;
        }
        Some(Border { w: w.to_vec(), lu })
    }

    /// Completes the block elimination (module doc): `y` holds `M_II⁻¹·b_I` in its interior
    /// part and `b_S` in its border part on entry, `M⁻¹·b` on return.
    fn border_solve(&self, border: &Border, y: &mut [Complex<f64>]) {
        let (nb, s) = (self.nb, self.n - self.nb);
        let (yi, ys) = y.split_at_mut(nb);
        // b_S − M_SI·y = b_S + A_SI·y.
        let r = DMatrix::from_fn(s, 1, |i, _| {
            let coupling: Complex<f64> = yi
                .iter()
                .enumerate()
                .map(|(k, yk)| yk * self.a_si[(i, k)])
                .sum();
            ys[i] + coupling
        });
        let xs = border
            .lu
            .solve(&r)
            .unwrap_or_else(|| DMatrix::from_element(s, 1, Complex::new(f64::NAN, f64::NAN)));
        for (k, xk) in xs.iter().enumerate() {
            ys[k] = *xk;
            let wk = &border.w[k * nb..(k + 1) * nb];
            for (yr, wr) in yi.iter_mut().zip(wk) {
                *yr -= wr * xk;
            }
        }
    }

    /// `vI − A_II = P·L·U` in place (`ab` holds `−A_II` in band storage on entry); false if a
    /// pivot is exactly zero.
    fn factor(&self, ab: &mut [Complex<f64>], piv: &mut [usize], v: Complex<f64>) -> bool {
        let (n, kl, ku) = (self.nb, self.kl, self.ku);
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

    /// `Y ← (P·L·U)⁻¹·Y` for the `k` right-hand sides of `y` (the interior's `n_b` rows, row
    /// major: entry `(i, r)` at `i·k + r`) from [`Self::factor`]'s factors, each band column
    /// read once for all of them. A right-hand side's zero entries are skipped (exact: they
    /// would subtract zeros), so one that lives on one chain of states (a valve's input on its
    /// own line) costs only that chain's part of the band.
    fn solve(&self, ab: &[Complex<f64>], piv: &[usize], y: &mut [Complex<f64>], k: usize) {
        let (n, kl, ku) = (self.nb, self.kl, self.ku);
        let ld = 2 * kl + ku + 1;
        let kv = kl + ku;
        let zero = Complex::new(0.0, 0.0);
        for j in 0..n {
            let km = kl.min(n - 1 - j);
            if piv[j] != j {
                for r in 0..k {
                    y.swap(j * k + r, piv[j] * k + r);
                }
            }
            let col = &ab[j * ld + kv + 1..j * ld + kv + 1 + km];
            for r in 0..k {
                let yr = y[j * k + r];
                if yr == zero {
                    continue;
                }
                for (t, l) in col.iter().enumerate() {
                    y[(j + 1 + t) * k + r] -= l * yr;
                }
            }
        }
        for j in (0..n).rev() {
            let d = ab[j * ld + kv];
            let lo = j.saturating_sub(kv);
            let col = &ab[j * ld + kv + lo - j..j * ld + kv];
            for r in 0..k {
                y[j * k + r] /= d;
                let yr = y[j * k + r];
                if yr == zero {
                    continue;
                }
                for (t, u) in col.iter().enumerate() {
                    y[(lo + t) * k + r] -= u * yr;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests;
