//! [`FreqEvaluator`]: a model prepared for many frequency evaluations — the direct solve for
//! small models, the band LU for sparse continuous ones ([`crate::analysis::banded`]), else the
//! Hessenberg form (`O(n²)` per frequency after one `O(n³)` reduction).

use super::{BandedEvaluator, Domain, Lti};
use nalgebra::{Complex, DMatrix};

/// An [`Lti`] prepared for repeated frequency evaluation ([`Lti::evaluator`]).
#[derive(Clone, Debug)]
pub enum FreqEvaluator {
    /// Small models: the direct solve of [`Lti::eval_at`].
    Direct(Lti),
    /// Balanced model in Hessenberg coordinates.
    Hessenberg {
        /// Upper Hessenberg state matrix.
        h: DMatrix<f64>,
        /// `−H` row-major as complex numbers (each evaluation copies its band and adds `v` on
        /// the diagonal).
        neg_h_rows: Vec<Complex<f64>>,
        /// Input matrix in those coordinates.
        b: DMatrix<f64>,
        /// Output matrix in those coordinates.
        c: DMatrix<f64>,
        /// Feed-through.
        d: DMatrix<f64>,
        /// Continuous or sampled.
        domain: Domain,
    },
    /// Balanced sparse model reordered into a band (continuous time only).
    Banded {
        /// The band form of `vI − A` with its `B` and `C`.
        banded: Box<BandedEvaluator>,
        /// Feed-through.
        d: DMatrix<f64>,
        /// Continuous.
        domain: Domain,
    },
}

impl FreqEvaluator {
    /// `G(v)[out, inp]` at the frequency variable `v` (as [`Lti::eval_at`]; NaN at a pole).
    pub fn eval_at(&self, v: Complex<f64>, out: usize, inp: usize) -> Complex<f64> {
        self.eval_inputs_at(v, out, &[inp])[0]
    }

    /// `G(v)[out, inp]` for every `inp` of `inps`, from one factorisation of `vI − H` (the
    /// elimination is shared; each further input costs one O(n²) substitution).
    pub fn eval_inputs_at(&self, v: Complex<f64>, out: usize, inps: &[usize]) -> Vec<Complex<f64>> {
        let (h, b, c, d) = match self {
            FreqEvaluator::Direct(g) => {
                return inps.iter().map(|&i| g.eval_at(v, out, i)).collect();
            }
            FreqEvaluator::Banded { banded, d, .. } => {
                return banded
                    .eval_inputs_at(v, out, inps)
                    .into_iter()
                    .zip(inps)
                    .map(|(g, &i)| g + d[(out, i)])
                    .collect();
            }
            FreqEvaluator::Hessenberg {
                h,
                neg_h_rows,
                b,
                c,
                d,
                ..
            } => ((h, neg_h_rows), b, c, d),
        };
        let (h, neg_h) = h;
        let n = h.nrows();
        if n == 0 {
            return inps
                .iter()
                .map(|&i| Complex::new(d[(out, i)], 0.0))
                .collect();
        }
        EVAL_BUFFER.with(|buf| {
            let mut m = buf.borrow_mut();
            if m.len() < n * n {
                m.resize(n * n, Complex::new(0.0, 0.0));
            }
            hessenberg_solve(&mut m[..n * n], neg_h, n, v, b, c, d, &[out], inps)
        })
    }

    /// The whole transfer matrix `G(v)` (outputs × inputs) from one factorisation (NaN
    /// entries at a pole).
    pub fn eval_matrix_at(&self, v: Complex<f64>) -> DMatrix<Complex<f64>> {
        match self {
            FreqEvaluator::Direct(g) => {
                DMatrix::from_fn(g.c.nrows(), g.b.ncols(), |o, i| g.eval_at(v, o, i))
            }
            FreqEvaluator::Banded { banded, d, .. } => match banded.transfer_at(v) {
                None => {
                    DMatrix::from_element(d.nrows(), d.ncols(), Complex::new(f64::NAN, f64::NAN))
                }
                Some(g) => g + d.map(|x| Complex::new(x, 0.0)),
            },
            FreqEvaluator::Hessenberg {
                h,
                neg_h_rows,
                b,
                c,
                d,
                ..
            } => {
                let (p, m_in) = (d.nrows(), d.ncols());
                let n = h.nrows();
                if n == 0 {
                    return d.map(|x| Complex::new(x, 0.0));
                }
                let outs: Vec<usize> = (0..p).collect();
                let inps: Vec<usize> = (0..m_in).collect();
                let g = EVAL_BUFFER.with(|buf| {
                    let mut m = buf.borrow_mut();
                    if m.len() < n * n {
                        m.resize(n * n, Complex::new(0.0, 0.0));
                    }
                    hessenberg_solve(&mut m[..n * n], neg_h_rows, n, v, b, c, d, &outs, &inps)
                });
                DMatrix::from_fn(p, m_in, |o, i| g[i * p + o])
            }
        }
    }

    /// The frequency variable for `freq_hz` \[Hz\]: `jω` or `e^{jωT}`.
    pub fn freq_var(&self, freq_hz: f64) -> Complex<f64> {
        let domain = match self {
            FreqEvaluator::Direct(g) => g.domain,
            FreqEvaluator::Hessenberg { domain, .. } | FreqEvaluator::Banded { domain, .. } => {
                *domain
            }
        };
        let w = 2.0 * std::f64::consts::PI * freq_hz;
        match domain {
            Domain::Continuous => Complex::new(0.0, w),
            Domain::Sampled(t) => Complex::from_polar(1.0, w * t),
        }
    }

    /// `G(f)[out, inp]` at `freq_hz` \[Hz\] (as [`Lti::freq_response`]).
    pub fn freq_response(&self, freq_hz: f64, out: usize, inp: usize) -> Complex<f64> {
        self.eval_at(self.freq_var(freq_hz), out, inp)
    }

    /// `G(f)[out, inp]` at every frequency of `freqs` \[Hz\], in parallel (rayon, feature
    /// `parallel`; sequential without it).
    pub fn freq_responses(&self, freqs: &[f64], out: usize, inp: usize) -> Vec<Complex<f64>> {
        #[cfg(feature = "parallel")]
        {
            use rayon::prelude::*;
            freqs
                .par_iter()
                .map(|&f| self.freq_response(f, out, inp))
                .collect()
        }
        #[cfg(not(feature = "parallel"))]
        {
            freqs
                .iter()
                .map(|&f| self.freq_response(f, out, inp))
                .collect()
        }
    }
}

thread_local! {
    /// Work space of [`FreqEvaluator::eval_inputs_at`]: `n²` complex numbers reused between
    /// evaluations (allocating and zeroing them was a third of an evaluation at 800 states).
    static EVAL_BUFFER: std::cell::RefCell<Vec<Complex<f64>>> =
        const { std::cell::RefCell::new(Vec::new()) };
}

/// `G(v)[out, inp]` for each of `inps` by the Hessenberg solve of `(vI − H)·y = b` in `m`
/// (`n²` work space; only the band at and above the sub-diagonal is written and read).
#[allow(clippy::too_many_arguments)]
fn hessenberg_solve(
    m: &mut [Complex<f64>],
    neg_h: &[Complex<f64>],
    n: usize,
    v: Complex<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    d: &DMatrix<f64>,
    outs: &[usize],
    inps: &[usize],
) -> Vec<Complex<f64>> {
    let nan = Complex::new(f64::NAN, f64::NAN);
    // |re| + |im|, the pivot size LAPACK's izamax compares (no square root).
    let cabs1 = |z: Complex<f64>| z.re.abs() + z.im.abs();
    // Row i of vI − H, read from −H (columns from j, the diagonal with v added).
    let orig = |i: usize, j: usize| {
        let x = neg_h[i * n + j];
        if i == j {
            x + v
        } else {
            x
        }
    };
    for (j, x) in m[..n].iter_mut().enumerate() {
        *x = orig(0, j);
    }
    let mut ys: Vec<Vec<Complex<f64>>> = inps
        .iter()
        .map(|&inp| (0..n).map(|i| Complex::new(b[(i, inp)], 0.0)).collect())
        .collect();
    // Gaussian elimination with partial pivoting between adjacent rows: H is upper Hessenberg,
    // so each column has one sub-diagonal entry to eliminate. Row k + 1 is read from −H in the
    // same pass that eliminates it (no separate copy of the matrix).
    for k in 0..n - 1 {
        let (upper, lower) = m.split_at_mut((k + 1) * n);
        let row_k = &mut upper[k * n..k * n + n];
        let row_k1 = &mut lower[..n];
        let sub = orig(k + 1, k);
        if cabs1(sub) > cabs1(row_k[k]) {
            // Swap: the new row k is the original row k + 1; the new row k + 1 is the old row
            // k minus f times it.
            let f = row_k[k] / sub;
            let src = &neg_h[(k + 1) * n..(k + 2) * n];
            // The diagonal entry (k + 1, k + 1) carries v.
            let (dk, dt) = (src[k + 1] + v, row_k[k + 1]);
            for ((o, t), r1) in src[k..]
                .iter()
                .zip(row_k[k..].iter_mut())
                .zip(row_k1[k..].iter_mut())
            {
                let old = *t;
                *t = *o;
                *r1 = old - f * o;
            }
            row_k[k + 1] = dk;
            row_k1[k + 1] = dt - f * dk;
            for y in &mut ys {
                y.swap(k, k + 1);
                let t = y[k];
                y[k + 1] -= f * t;
            }
        } else {
            let piv = row_k[k];
            let f = if cabs1(piv) == 0.0 {
                Complex::new(0.0, 0.0)
            } else {
                sub / piv
            };
            let src = &neg_h[(k + 1) * n..(k + 2) * n];
            for ((o, t), r1) in src[k..]
                .iter()
                .zip(row_k[k..].iter())
                .zip(row_k1[k..].iter_mut())
            {
                *r1 = o - f * t;
            }
            row_k1[k + 1] += v;
            for y in &mut ys {
                let t = y[k];
                y[k + 1] -= f * t;
            }
        }
    }
    let mut g = Vec::with_capacity(inps.len() * outs.len());
    for (y, &inp) in ys.iter_mut().zip(inps) {
        let mut singular = false;
        for k in (0..n).rev() {
            let row = &m[k * n..k * n + n];
            let mut s = y[k];
            for j in k + 1..n {
                s -= row[j] * y[j];
            }
            let piv = row[k];
            if cabs1(piv) == 0.0 {
                singular = true;
                break;
            }
            y[k] = s / piv;
        }
        for &out in outs {
            if singular {
                g.push(nan);
                continue;
            }
            let mut s = Complex::new(d[(out, inp)], 0.0);
            for (i, yi) in y.iter().enumerate() {
                s += Complex::new(c[(out, i)], 0.0) * yi;
            }
            g.push(s);
        }
    }
    g
}
