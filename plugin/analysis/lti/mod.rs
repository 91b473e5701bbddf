//! Linear time-invariant systems: state space in continuous or sampled time, frequency response,
//! zero-order-hold discretisation, poles, and stability margins (no Rapier, no rig).
//!
//! # Definitions
//! Continuous: `ẋ = A·x + B·u`, `y = C·x + D·u`, `G(s) = C·(sI − A)⁻¹·B + D`, evaluated at
//! `s = jω`; stable iff every eigenvalue of `A` has `Re λ < 0`.
//! Sampled at period `T`: `x_{k+1} = Φ·x_k + Γ·u_k`, `G(z) = C·(zI − Φ)⁻¹·Γ + D` at
//! `z = e^{jωT}` (`0 < ω < π/T`); stable iff every `|λ(Φ)| < 1`.
//! Zero-order hold (input held over each period): `Φ = e^{AT}`, `Γ = ∫₀ᵀ e^{Aτ}dτ·B`, both read
//! from one exponential of the augmented matrix `[[A, B], [0, 0]]·T` (Van Loan 1978).
//!
//! Stability margins of a loop gain: [`super::margins`].
//!
//! # Source
//! Franklin, Powell & Emami-Naeini, *Feedback Control of Dynamic Systems*, §6.4 (margins);
//! Franklin, Powell & Workman, *Digital Control of Dynamic Systems*, §4.3 (ZOH equivalent);
//! C. Van Loan, "Computing integrals involving the matrix exponential", IEEE TAC 23 (1978).
//!
//! # Limitations
//! Margins come from a sampled frequency grid: a crossing between two grid points whose `|L|`
//! (or phase) goes out and back within one grid cell is missed; the default grid has 80 points
//! per decade. Margins describe the loop only where the closed loop is stable — check
//! [`Lti::is_stable`] of the closed loop, which is what the map reports.

use super::banded::BandedEvaluator;
pub use super::margins::{
    margins, margins_from_samples, phase_change, unwrap_phase, unwrap_phase_refined, Margins,
};
pub use eval::FreqEvaluator;
use nalgebra::{Complex, DMatrix};

/// Time domain of an [`Lti`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Domain {
    /// Continuous time.
    Continuous,
    /// Sampled with period `T` \[s\].
    Sampled(f64),
}

/// A multi-input multi-output state-space model.
#[derive(Clone, Debug, PartialEq)]
pub struct Lti {
    /// State matrix (`A`, or `Φ` when sampled).
    pub a: DMatrix<f64>,
    /// Input matrix (`B`, or `Γ`).
    pub b: DMatrix<f64>,
    /// Output matrix.
    pub c: DMatrix<f64>,
    /// Feed-through.
    pub d: DMatrix<f64>,
    /// Continuous or sampled.
    pub domain: Domain,
}

/// One point of a frequency response.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodePoint {
    /// Frequency \[Hz\].
    pub freq_hz: f64,
    /// Magnitude \[dB\].
    pub mag_db: f64,
    /// Phase \[deg\], unwrapped from the lowest frequency.
    pub phase_deg: f64,
}

/// Largest order evaluated by the direct LU solve ([`Lti::eval_at`]); above it,
/// [`Lti::evaluator`] reduces to Hessenberg form once.
pub const DIRECT_EVAL_MAX_ORDER: usize = 64;

/// How many of `poles` (of a model in `domain`) are not strictly stable with the relative
/// margin `tol` of [`Lti::is_stable`]: continuous `Re s ≥ −tol·max(1, max|s|)`, sampled
/// `|z| ≥ 1 − tol`. One eigenvalue decomposition gives both the poles and their stability.
pub fn unstable_count(poles: &[Complex<f64>], domain: Domain, tol: f64) -> usize {
    match domain {
        Domain::Continuous => {
            let scale = poles.iter().map(|z| z.norm()).fold(1.0, f64::max);
            poles.iter().filter(|z| z.re >= -tol * scale).count()
        }
        Domain::Sampled(_) => poles.iter().filter(|z| z.norm() >= 1.0 - tol).count(),
    }
}

/// A logarithmic frequency grid \[Hz\] from `f_lo` to `f_hi` with `per_decade` points per decade.
pub fn log_grid(f_lo: f64, f_hi: f64, per_decade: usize) -> Vec<f64> {
    let (a, b) = (f_lo.log10(), f_hi.log10());
    let n = (((b - a) * per_decade as f64).ceil() as usize).max(2);
    (0..=n)
        .map(|i| 10f64.powf(a + (b - a) * i as f64 / n as f64))
        .collect()
}

impl Lti {
    /// Number of states.
    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    /// Eigenvalues of the state matrix (continuous: `s`-plane poles; sampled: `z`-plane).
    pub fn poles(&self) -> Vec<Complex<f64>> {
        if self.order() == 0 {
            return Vec::new();
        }
        if let Domain::Sampled(_) = self.domain {
            // Sampled models of stiff plants have their eigenvalues z = e^{λT} clustered near
            // 1, where the QR iteration converges slowly (minutes for a few hundred states).
            // The Cayley transform W = (Φ − I)·(Φ + I)⁻¹ maps them to w = (z − 1)/(z + 1)
            // ≈ λT/2, well separated again; z = (1 + w)/(1 − w). (Φ + I singular means a pole
            // at z = −1 exactly: then the direct route.)
            let n = self.order();
            let id = DMatrix::<f64>::identity(n, n);
            if let Some(inv) = (&self.a + &id).try_inverse() {
                let w = (&self.a - &id) * inv;
                let one = Complex::new(1.0, 0.0);
                return w
                    .complex_eigenvalues()
                    .iter()
                    .map(|&w| (one + w) / (one - w))
                    .collect();
            }
        }
        self.a
            .clone()
            .complex_eigenvalues()
            .iter()
            .copied()
            .collect()
    }

    /// Whether every pole is strictly stable (`Re s < 0`, or `|z| < 1`), with a relative margin
    /// `tol` (e.g. 1e-9) so that round-off on a marginal pole does not count as stable.
    pub fn is_stable(&self, tol: f64) -> bool {
        unstable_count(&self.poles(), self.domain, tol) == 0
    }

    /// The frequency variable for `freq_hz`: `jω` or `e^{jωT}`.
    pub fn freq_var(&self, freq_hz: f64) -> Complex<f64> {
        let w = 2.0 * std::f64::consts::PI * freq_hz;
        match self.domain {
            Domain::Continuous => Complex::new(0.0, w),
            Domain::Sampled(t) => Complex::from_polar(1.0, w * t),
        }
    }

    /// The highest meaningful frequency \[Hz\]: Nyquist `1/(2T)` when sampled, else +∞.
    pub fn nyquist_hz(&self) -> f64 {
        match self.domain {
            Domain::Continuous => f64::INFINITY,
            Domain::Sampled(t) => 0.5 / t,
        }
    }

    /// Response `G(v)[out, inp]` at the frequency variable `v` (see [`Self::freq_var`]).
    /// Returns NaN at a pole.
    pub fn eval_at(&self, v: Complex<f64>, out: usize, inp: usize) -> Complex<f64> {
        let n = self.order();
        let d = Complex::new(self.d[(out, inp)], 0.0);
        if n == 0 {
            return d;
        }
        let m = DMatrix::from_fn(n, n, |i, j| {
            let diag = if i == j { v } else { Complex::new(0.0, 0.0) };
            diag - Complex::new(self.a[(i, j)], 0.0)
        });
        let rhs = DMatrix::from_fn(n, 1, |i, _| Complex::new(self.b[(i, inp)], 0.0));
        match m.lu().solve(&rhs) {
            Some(x) => {
                let mut s = d;
                for i in 0..n {
                    s += Complex::new(self.c[(out, i)], 0.0) * x[(i, 0)];
                }
                s
            }
            None => Complex::new(f64::NAN, f64::NAN),
        }
    }

    /// A precomputed form for many frequency evaluations. A sparse continuous model whose
    /// states form chains (distributed lines) is reordered into a narrow band once
    /// ([`BandedEvaluator`]: `O(n·k²)` per frequency, no `O(n³)` step); otherwise the state
    /// matrix is reduced once to upper Hessenberg form `A = Q·H·Qᵀ` (O(n³)), after which each
    /// evaluation is one O(n²) Hessenberg solve instead of an O(n³) LU.
    pub fn evaluator(&self) -> FreqEvaluator {
        let n = self.order();
        if n <= DIRECT_EVAL_MAX_ORDER {
            return FreqEvaluator::Direct(self.clone());
        }
        let (a, b, c) = self.balanced();
        if self.domain == Domain::Continuous {
            if let Some(banded) = BandedEvaluator::new(&a, &b, &c) {
                return FreqEvaluator::Banded {
                    banded: Box::new(banded),
                    d: self.d.clone(),
                    domain: self.domain,
                };
            }
        }
        let (q, h) = a.hessenberg().unpack();
        let neg_h_rows = (0..n * n)
            .map(|k| Complex::new(-h[(k / n, k % n)], 0.0))
            .collect();
        FreqEvaluator::Hessenberg {
            b: q.transpose() * b,
            c: c * &q,
            h,
            neg_h_rows,
            d: self.d.clone(),
            domain: self.domain,
        }
    }

    /// The model balanced by a diagonal similarity `D⁻¹·A·D`, `D⁻¹·B`, `C·D` (powers of two;
    /// `G` unchanged): Parlett & Reinsch, as LAPACK's `gebal` without permutations.
    pub fn balanced(&self) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let n = self.order();
        // Balance first (Parlett & Reinsch: powers-of-two diagonal scaling until rows and
        // columns have comparable norms): the rig's states span masses of 1e-5 kg to positions
        // and pressures, and an orthogonal reduction of the unbalanced matrix loses the small
        // components' relative accuracy. D⁻¹·A·D, D⁻¹·B, C·D leave G unchanged.
        // The off-diagonal nonzeros by column and by row (ascending index: the sums below add
        // in the order a dense sweep would, and zeros change no sum), with every entry's current
        // value `a_ij·s_j/s_i` exact (the scales are powers of two): O(nnz) per sweep instead
        // of a strided O(n²) — the distributed lines' matrices are 99 % zeros.
        let mut cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
        let mut rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
        for (j, col) in self.a.column_iter().enumerate() {
            for (i, &x) in col.iter().enumerate() {
                if i != j && x != 0.0 {
                    cols[j].push((i, x));
                    rows[i].push((j, x));
                }
            }
        }
        let mut scale = vec![1.0f64; n];
        for _ in 0..100 {
            let mut done = true;
            for i in 0..n {
                let c: f64 = cols[i]
                    .iter()
                    .map(|&(j, x)| (x * scale[i] / scale[j]).abs())
                    .sum();
                let r: f64 = rows[i]
                    .iter()
                    .map(|&(j, x)| (x * scale[j] / scale[i]).abs())
                    .sum();
                if c == 0.0 || r == 0.0 {
                    continue;
                }
                // Radix-2 steps until c·f and r/f are within a factor 2 (c·f² tracked as cf2).
                let (s0, mut f, mut cf2) = (c + r, 1.0f64, c);
                while cf2 < r / 2.0 {
                    f *= 2.0;
                    cf2 *= 4.0;
                }
                while cf2 >= r * 2.0 {
                    f /= 2.0;
                    cf2 /= 4.0;
                }
                if (cf2 + r) / f < 0.95 * s0 {
                    done = false;
                    scale[i] *= f;
                }
            }
            if done {
                break;
            }
        }
        let a = DMatrix::from_fn(n, n, |i, j| self.a[(i, j)] * scale[j] / scale[i]);
        let b = DMatrix::from_fn(n, self.b.ncols(), |i, j| self.b[(i, j)] / scale[i]);
        let c = DMatrix::from_fn(self.c.nrows(), n, |i, j| self.c[(i, j)] * scale[j]);
        (a, b, c)
    }

    /// Frequency response `G(f)[out, inp]` at `freq_hz` \[Hz\].
    pub fn freq_response(&self, freq_hz: f64, out: usize, inp: usize) -> Complex<f64> {
        self.eval_at(self.freq_var(freq_hz), out, inp)
    }

    /// Bode data at `freqs` \[Hz\] (ascending), phase unwrapped from the first frequency.
    pub fn bode(&self, freqs: &[f64], out: usize, inp: usize) -> Vec<BodePoint> {
        let ev = self.evaluator();
        let g = ev.freq_responses(freqs, out, inp);
        let ph = unwrap_phase_refined(&|f| ev.freq_response(f, out, inp), freqs, &g);
        freqs
            .iter()
            .zip(&g)
            .zip(ph)
            .map(|((&f, z), p)| BodePoint {
                freq_hz: f,
                mag_db: 20.0 * z.norm().log10(),
                phase_deg: p,
            })
            .collect()
    }

    /// Steady-state (DC) gain `G(0)[out, inp]` (`G(z = 1)` when sampled).
    pub fn dc_gain(&self, out: usize, inp: usize) -> f64 {
        let v = match self.domain {
            Domain::Continuous => Complex::new(0.0, 0.0),
            Domain::Sampled(_) => Complex::new(1.0, 0.0),
        };
        self.eval_at(v, out, inp).re
    }

    /// Zero-order-hold equivalent with period `t` \[s\] of a continuous model (Van Loan).
    /// A sampled model is returned unchanged.
    pub fn zoh(&self, t: f64) -> Lti {
        if let Domain::Sampled(_) = self.domain {
            return self.clone();
        }
        let n = self.order();
        let m = self.b.ncols();
        let mut big = DMatrix::zeros(n + m, n + m);
        big.view_mut((0, 0), (n, n)).copy_from(&(&self.a * t));
        big.view_mut((0, n), (n, m)).copy_from(&(&self.b * t));
        let e = big.exp();
        Lti {
            a: e.view((0, 0), (n, n)).into_owned(),
            b: e.view((0, n), (n, m)).into_owned(),
            c: self.c.clone(),
            d: self.d.clone(),
            domain: Domain::Sampled(t),
        }
    }

    /// Response to inputs held over each period `dt` \[s\] (exact for a sampled model with
    /// `dt = T`; a continuous model is discretised by ZOH at `dt` first), from `x0`. Returns the
    /// outputs after each of the `inputs.len()` periods.
    pub fn simulate(&self, x0: &[f64], inputs: &[Vec<f64>], dt: f64) -> Vec<Vec<f64>> {
        let d = match self.domain {
            Domain::Continuous => self.zoh(dt),
            Domain::Sampled(_) => self.clone(),
        };
        let mut x = nalgebra::DVector::from_column_slice(x0);
        let mut out = Vec::with_capacity(inputs.len());
        for u in inputs {
            let uv = nalgebra::DVector::from_column_slice(u);
            x = &d.a * &x + &d.b * &uv;
            let y = &d.c * &x + &d.d * &uv;
            out.push(y.iter().copied().collect());
        }
        out
    }
}

mod eval;
#[cfg(test)]
pub(crate) mod tests;
