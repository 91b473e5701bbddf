//! Reduction of large sparse continuous models by rational Krylov projection, so that the
//! steps that need a dense model — the zero-order hold `Φ = e^{AT}`, eigenvalues, the
//! Hessenberg form — run on a few hundred states instead of thousands (rigs with long
//! distributed lines), with the reduced model's error measured and bounded.
//!
//! # Method
//! One-sided (Galerkin) rational Krylov projection (Grimme, *Krylov Projection Methods for
//! Model Reduction*, 1997; Antoulas, *Approximation of Large-Scale Dynamical Systems*, 2005,
//! §11): with an orthonormal real basis `V` (n × r) of
//! `span{B, A·B, Re (σ_k I − A)⁻¹B, Im (σ_k I − A)⁻¹B}`, the reduced model
//! `A_r = VᵀAV, B_r = VᵀB, C_r = CV, D_r = D` interpolates the transfer matrix at every shift
//! and its conjugate, `G_r(σ_k) = G(σ_k)`, and matches the first two Markov parameters `CB`,
//! `CAB` (the response at high frequency, where `G − G_r` then falls as `1/s³`). The shifts
//! `σ_k = j·2π·f_k` are chosen greedily from a check grid: log-spaced over
//! `[CHECK_F_LO_HZ, f_hi]` ([`CHECK_PER_DECADE`] per decade) and refined where the full
//! model's response turns faster than [`MAX_PHASE_STEP`] or changes magnitude by more than
//! [`MAX_GAIN_STEP`] between neighbours (a line's transit delay winds the phase). One shift per
//! decade to start, then each round the frequencies where the reduced model is worst (local
//! maxima of the error, up to [`SHIFTS_PER_ROUND`]) until the error is under the tolerance on
//! the whole grid; then the frequency of every lightly damped reduced pole is added to the
//! checks (a spurious narrow resonance between grid points peaks there) and the rounds go on
//! until no such frequency is new. Every solve is the band LU of [`super::banded`]
//! (`O(n·k²)`), the projection `O(n·r·(k + r))`: no `O(n³)` step.
//!
//! # The error, exactly
//! `ε = max over the check grid f of max over (output, input) of |G_r − G|(j2πf) / g(f)`, with
//! `g(f) = max(|G(j2πf)|, RELATIVE_FLOOR·g_max)` for that entry, `g_max` its largest magnitude
//! on the grid (entries that vanish on the whole grid are skipped): the relative error of each
//! entry at each frequency, down to a thousandth of its peak. The check grid holds the
//! interpolated frequencies (error zero by construction), the rest of the refined grid and the
//! reduced poles' frequencies; the reduction is accepted only with `ε ≤ tol`, and
//! [`ReductionInfo`] reports `ε`.
//!
//! # Why it serves the loop analysis
//! - *Feedback*: `(σI − A − B·K·C)⁻¹B = (σI − A)⁻¹B·(I − K·G(σ))⁻¹`, so the Krylov space of
//!   the open loop is that of every output-feedback closed loop, and projecting the plant then
//!   closing the loops equals projecting the closed loop: the interpolation holds for the inner
//!   and outer loops at any gains.
//! - *Sampling*: the ZOH equivalent is
//!   `G_d(e^{sT}) = (1 − e^{−sT})/T · Σ_k G(s_k)/s_k`, `s_k = s + j2πk/T`: the response at every
//!   frequency folds into the band. Its error is bounded by the grid's `ε` for `|s_k| ≤ 2π·f_hi`
//!   and by a tail falling as `Σ 1/|s_k|⁴` beyond (matched `CB`, `CAB`), with `f_hi = 100/T`.
//!   Measured (test `a_reduced_chain_matches_…`): a 600-state chain's ZOH response through the
//!   reduced model within `10·ε` of the dense ZOH of the full one, up to Nyquist.
//!
//! # Limitations
//! Only sparse models whose band LU exists ([`BandedEvaluator::new`]); `None` otherwise, and
//! the caller keeps the full model. A Galerkin projection does not guarantee stability: a
//! reduced model with a pole in the open right half-plane (beyond the relative margin
//! [`super::loops::STABILITY_TOL`]) is refused. Only `G` is matched: the reduced model's
//! poles are Ritz values, and one of a mode that carries little of `G` can sit far from the
//! full model's pole (measured on the 5 m rig: a weakly observable 350 Hz line mode 15 % off, a
//! real pole at −9.2 1/s off by 1e-4 of its magnitude); the margins, the stability count (the
//! Nyquist criterion sees `G` only, and both models' open loops are stable) and the bandwidth do
//! not feel it. Between check points the error is not measured; the refined grid and the
//! checks at the reduced poles' frequencies leave it within `10·ε` on the chain test (its
//! 300 modes, damped by ζ ≥ 0.06, behind a 0.1 s transit delay).

use super::banded::BandedEvaluator;
use super::lti::{log_grid, Domain, Lti};
use nalgebra::{Complex, DMatrix};

/// Models of this order and above are reduced before dense analysis steps: below it the dense
/// route (ZOH, Hessenberg, eigenvalues; `O(n³)`) costs seconds at most and is exact.
pub const REDUCE_MIN_ORDER: usize = 1000;
/// The accepted error `ε` (module doc): a relative error of 1e-5 in the loop gain moves its
/// phase by at most 1e-5 rad (6e-4°) and its magnitude by 1e-4 dB, far below the 0.01° and
/// 0.05 dB the margins are stated to. (Round-off floors the error near 2e-6 on the 15 m rig:
/// the further shifts' solutions lie in the span to 1e-10 and add nothing.)
pub const REDUCTION_TOL: f64 = 1e-5;
/// Below this fraction of an entry's largest magnitude on the grid, its error is measured
/// against that fraction instead of its own value (entries through zero, deep notches).
pub const RELATIVE_FLOOR: f64 = 1e-3;
/// Lowest check frequency \[Hz\] (the analysis grids start at 1 mHz).
pub const CHECK_F_LO_HZ: f64 = 1e-4;
/// Check frequencies per decade.
pub const CHECK_PER_DECADE: usize = 24;
/// Largest phase change of an entry of `G` between neighbouring check frequencies \[rad\]
/// (20°) before the grid is refined there.
pub const MAX_PHASE_STEP: f64 = 0.35;
/// Largest magnitude ratio of an entry of `G` between neighbouring check frequencies \[-\].
pub const MAX_GAIN_STEP: f64 = 1.5;
/// Most refinements of the check grid (each halves the spacing where it is too coarse).
pub const MAX_REFINEMENTS: usize = 6;
/// A new basis vector whose part outside the span is below this fraction of its norm adds
/// nothing but round-off and is dropped.
pub const ORTHO_DROP: f64 = 1e-13;
/// Reduced poles with a damping ratio `−Re λ/|λ|` below this have their frequency `Im λ/2π`
/// checked against the full model (a narrow resonance between grid points would peak there).
pub const MAX_CHECKED_DAMPING: f64 = 0.5;
/// Most shifts added per round.
pub const SHIFTS_PER_ROUND: usize = 6;

/// What a reduction did, for reports.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ReductionInfo {
    /// Order of the full model.
    pub full_order: usize,
    /// Order of the reduced model.
    pub order: usize,
    /// Interpolation frequencies used (each contributes up to `2·m` basis vectors) \[-\].
    pub shifts: usize,
    /// The error `ε` over the check grid (module doc) \[-\].
    pub max_rel_error: f64,
    /// Check frequencies \[-\].
    pub check_points: usize,
    /// Check grid's lowest frequency \[Hz\].
    pub f_lo_hz: f64,
    /// Check grid's highest frequency \[Hz\].
    pub f_hi_hz: f64,
}

/// A reduced model and what the reduction did.
#[derive(Clone, Debug)]
pub struct Reduction {
    /// The reduced continuous model: the inputs [`Self::ports`]`.inputs` and outputs
    /// `.outputs` of the full model, in that order, and `r` states (not physical ones).
    pub lti: Lti,
    /// Which of the full model's inputs and outputs the reduced model has.
    pub ports: Ports,
    /// Orders, error and grid.
    pub info: ReductionInfo,
}

/// A selection of a model's inputs and outputs by index, in the order the selected model has
/// them.
#[derive(Clone, Debug, PartialEq)]
pub struct Ports {
    /// Indices of the full model's inputs kept.
    pub inputs: Vec<usize>,
    /// Indices of the full model's outputs kept.
    pub outputs: Vec<usize>,
}

impl Ports {
    /// Every input and output of a model with `m` inputs and `p` outputs.
    pub fn all(m: usize, p: usize) -> Self {
        Self {
            inputs: (0..m).collect(),
            outputs: (0..p).collect(),
        }
    }

    /// The model `lti` with only these inputs and outputs (`B`'s columns, `C`'s rows and
    /// `D`'s entries selected; the states unchanged).
    pub fn select(&self, lti: &Lti) -> Lti {
        Lti {
            a: lti.a.clone(),
            b: lti.b.select_columns(&self.inputs),
            c: lti.c.select_rows(&self.outputs),
            d: lti
                .d
                .select_rows(&self.outputs)
                .select_columns(&self.inputs),
            domain: lti.domain,
        }
    }
}

/// An orthonormal basis with `A` applied to each vector (for the projection).
struct Basis {
    v: Vec<Vec<f64>>,
    av: Vec<Vec<f64>>,
    /// `A_r[i][j] = v_iᵀ·A·v_j`, grown as vectors are added.
    ar: Vec<Vec<f64>>,
}

impl Basis {
    /// The basis of `B` and `A·B` (so that the Markov parameters `CB`, `CAB` are matched).
    fn markov(band: &BandedEvaluator) -> Self {
        let mut basis = Basis {
            v: Vec::new(),
            av: Vec::new(),
            ar: Vec::new(),
        };
        for bi in band.b().column_iter() {
            let bi: Vec<f64> = bi.iter().copied().collect();
            let mut abi = vec![0.0; bi.len()];
            band.mul_a(&bi, &mut abi);
            basis.push(band, bi);
            basis.push(band, abi);
        }
        basis
    }

    /// Orthogonalises `x` against the basis (classical Gram–Schmidt twice) and adds it unless
    /// it is (numerically) in the span already.
    fn push(&mut self, band: &BandedEvaluator, mut x: Vec<f64>) {
        let norm0 = norm(&x);
        if !norm0.is_finite() || norm0 == 0.0 {
            return;
        }
        for _ in 0..2 {
            for q in &self.v {
                let d = dot(q, &x);
                x.iter_mut().zip(q).for_each(|(xi, qi)| *xi -= d * qi);
            }
        }
        let nx = norm(&x);
        if nx <= ORTHO_DROP * norm0 {
            return;
        }
        x.iter_mut().for_each(|xi| *xi /= nx);
        let mut ax = vec![0.0; x.len()];
        band.mul_a(&x, &mut ax);
        let k = self.v.len();
        for (i, row) in self.ar.iter_mut().enumerate() {
            row.push(dot(&self.v[i], &ax));
        }
        let mut last: Vec<f64> = self.av.iter().map(|avj| dot(&x, avj)).collect();
        last.push(dot(&x, &ax));
        debug_assert_eq!(last.len(), k + 1);
        self.ar.push(last);
        self.v.push(x);
        self.av.push(ax);
    }

    /// The projected model (continuous, feed-through `d`).
    fn project(&self, band: &BandedEvaluator, d: &DMatrix<f64>) -> Lti {
        let r = self.v.len();
        let (b, c) = (band.b(), band.c());
        let a = DMatrix::from_fn(r, r, |i, j| self.ar[i][j]);
        let br = DMatrix::from_fn(r, b.ncols(), |i, j| {
            self.v[i]
                .iter()
                .enumerate()
                .map(|(k, vk)| vk * b[(k, j)])
                .sum()
        });
        let cr = DMatrix::from_fn(c.nrows(), r, |i, j| {
            self.v[j]
                .iter()
                .enumerate()
                .map(|(k, vk)| c[(i, k)] * vk)
                .sum()
        });
        Lti {
            a,
            b: br,
            c: cr,
            d: d.clone(),
            domain: Domain::Continuous,
        }
    }
}

/// `aᵀb`, summed in four interleaved partial sums (which the compiler vectorises; a single
/// running sum is a serial chain of additions).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// `G(j2πf)` of the full model (all outputs × all inputs, without `D`) at each of `freqs`, or
/// `None` if one of them is a pole.
fn full_responses(band: &BandedEvaluator, freqs: &[f64]) -> Option<Vec<DMatrix<Complex<f64>>>> {
    let one = |&f: &f64| band.transfer_at(jw(f));
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        freqs.par_iter().map(one).collect()
    }
    #[cfg(not(feature = "parallel"))]
    freqs.iter().map(one).collect()
}

fn jw(f: f64) -> Complex<f64> {
    Complex::new(0.0, 2.0 * std::f64::consts::PI * f)
}

/// The reduced model of the continuous model `lti`, checked on `[CHECK_F_LO_HZ, f_hi]` to the
/// relative error `tol` (module doc), or `None` (not sparse, a grid point on a pole, the error
/// not reached with fewer than `n/2` states, or an unstable reduced model).
pub fn reduce(lti: &Lti, f_hi: f64, tol: f64) -> Option<Reduction> {
    reduce_ports(
        lti,
        Ports::all(lti.b.ncols(), lti.c.nrows()),
        &[],
        f_hi,
        tol,
    )
}

/// [`reduce`] for the inputs and outputs `ports` of `lti` only: the Krylov space is spanned
/// from those inputs' columns and the error checked on those entries, and the reduced model
/// has only those ports (a loop that reads a few of a plant's ports gets a smaller model for
/// the same accuracy on what it reads). The states `border` (the rig's pistons, which close
/// its lines into a ring) are offered to the band solve as a border
/// ([`BandedEvaluator::new_bordered`]).
pub fn reduce_ports(
    lti: &Lti,
    ports: Ports,
    border: &[usize],
    f_hi: f64,
    tol: f64,
) -> Option<Reduction> {
    if lti.domain != Domain::Continuous || f_hi <= CHECK_F_LO_HZ {
        return None;
    }
    let all = ports.inputs.len() == lti.b.ncols() && ports.outputs.len() == lti.c.nrows();
    let selected;
    let lti = if all {
        lti
    } else {
        selected = ports.select(lti);
        &selected
    };
    let (a, b, c) = lti.balanced();
    let band = BandedEvaluator::new_bordered(&a, &b, &c, border)?;
    let n = band.order();
    let m = b.ncols();
    let coarse = log_grid(CHECK_F_LO_HZ, f_hi, CHECK_PER_DECADE);
    let (grid, full) = resolved_grid(&band, coarse.clone())?;
    let mut checks = Checks {
        chosen: vec![false; grid.len()],
        err: vec![f64::INFINITY; grid.len()],
        grid,
        full,
    };
    let mut basis = Basis::markov(&band);
    // One shift per decade of the coarse grid to start (its points stay in the refined one).
    let mut new: Vec<usize> = coarse
        .iter()
        .step_by(CHECK_PER_DECADE)
        .chain(coarse.last())
        .filter_map(|f| checks.grid.iter().position(|g| g == f))
        .collect();
    let inputs: Vec<usize> = (0..m).collect();
    let mut last_order = basis.v.len();
    loop {
        new.sort_unstable();
        new.dedup();
        let states: Vec<_> = new
            .iter()
            .map(|&k| band.solve_inputs_at(jw(checks.grid[k]), &inputs))
            .collect::<Option<_>>()?;
        for (&k, xs) in new.iter().zip(states) {
            checks.chosen[k] = true;
            for x in xs {
                basis.push(&band, x.iter().map(|z| z.re).collect());
                basis.push(&band, x.iter().map(|z| z.im).collect());
            }
        }
        if 2 * basis.v.len() > n {
            return None;
        }
        // Nothing new in the span: the error is at its round-off floor.
        let stalled = !new.is_empty() && basis.v.len() == last_order;
        last_order = basis.v.len();
        let red = basis.project(&band, &lti.d);
        // Where the error was far below the tolerance it is not evaluated again until the
        // grid looks under the tolerance; then the whole grid is evaluated once more (a
        // projection on a larger space can move the error anywhere).
        checks.update_errors(&red, &lti.d, false, tol);
        let mut worst = checks.worst();
        if worst <= tol {
            checks.update_errors(&red, &lti.d, true, tol);
            worst = checks.worst();
        }
        let err = &checks.err;
        if !worst.is_finite() || (stalled && worst > tol) {
            return None;
        }
        if worst > tol {
            new = worst_unchosen(err, &checks.chosen, tol);
            if new.is_empty() {
                return None;
            }
            continue;
        }
        // Under the tolerance on the grid. A Ritz value near the axis between two check points
        // would put a narrow resonance there that the grid does not see: check each lightly
        // damped reduced pole's own frequency too, and go on if any was new.
        let at_poles = unchecked_pole_frequencies(&red, &checks, f_hi)?;
        if at_poles.is_empty() {
            let info = ReductionInfo {
                full_order: n,
                order: red.order(),
                shifts: checks.chosen.iter().filter(|&&c| c).count(),
                max_rel_error: worst,
                check_points: checks.grid.len(),
                f_lo_hz: CHECK_F_LO_HZ,
                f_hi_hz: f_hi,
            };
            return Some(Reduction {
                lti: red,
                ports,
                info,
            });
        }
        let g = full_responses(&band, &at_poles)?;
        checks.insert(at_poles, g);
        new = Vec::new();
    }
}

/// The frequencies `Im λ/2π` of the lightly damped poles `λ` of `red` that are not check
/// frequencies yet, or `None` if `red` has a pole in the right half-plane.
fn unchecked_pole_frequencies(red: &Lti, checks: &Checks, f_hi: f64) -> Option<Vec<f64>> {
    let poles = red.poles();
    let rho = poles.iter().map(|p| p.norm()).fold(0.0, f64::max);
    if poles
        .iter()
        .any(|p| p.re > super::loops::STABILITY_TOL * rho.max(1.0))
    {
        return None;
    }
    Some(
        poles
            .iter()
            .filter(|p| p.im > 0.0 && -p.re < MAX_CHECKED_DAMPING * p.norm())
            .map(|p| p.im / (2.0 * std::f64::consts::PI))
            .filter(|&f| (CHECK_F_LO_HZ..=f_hi).contains(&f))
            .filter(|&f| !checks.has_near(f))
            .collect(),
    )
}

/// The check frequencies, the full model's `G` at each, which are interpolated and the
/// reduced model's last error `ε` there.
struct Checks {
    grid: Vec<f64>,
    full: Vec<DMatrix<Complex<f64>>>,
    chosen: Vec<bool>,
    err: Vec<f64>,
}

impl Checks {
    /// Whether a check frequency lies within 1e-3 (relative) of `f`.
    fn has_near(&self, f: f64) -> bool {
        let k = self.grid.partition_point(|&g| g < f);
        [k.wrapping_sub(1), k]
            .iter()
            .filter_map(|&i| self.grid.get(i))
            .any(|&g| (g / f - 1.0).abs() < 1e-3)
    }

    /// Adds check frequencies (not interpolated) with their responses, keeping the order.
    fn insert(&mut self, freqs: Vec<f64>, g: Vec<DMatrix<Complex<f64>>>) {
        let old = std::mem::take(&mut self.grid)
            .into_iter()
            .zip(std::mem::take(&mut self.full))
            .zip(
                std::mem::take(&mut self.chosen)
                    .into_iter()
                    .zip(std::mem::take(&mut self.err)),
            );
        let mut all: Vec<_> = old
            .chain(
                freqs
                    .into_iter()
                    .zip(g)
                    .map(|p| (p, (false, f64::INFINITY))),
            )
            .collect();
        all.sort_by(|a, b| a.0 .0.total_cmp(&b.0 .0));
        for ((f, g), (c, e)) in all {
            self.grid.push(f);
            self.full.push(g);
            self.chosen.push(c);
            self.err.push(e);
        }
    }

    /// The largest error on the grid.
    fn worst(&self) -> f64 {
        self.err.iter().copied().fold(0.0, f64::max)
    }

    /// The error `ε` (module doc) of `red` at every check frequency (`all`) or where the last
    /// one was above a hundredth of `tol`.
    fn update_errors(&mut self, red: &Lti, d: &DMatrix<f64>, all: bool, tol: f64) {
        let idx: Vec<usize> = (0..self.grid.len())
            .filter(|&k| all || self.err[k] > 1e-2 * tol)
            .collect();
        let e = errors(red, self, d, &idx);
        for (k, e) in idx.into_iter().zip(e) {
            self.err[k] = e;
        }
    }
}

/// The coarse grid refined (geometric midpoints, up to [`MAX_REFINEMENTS`] times) until no
/// entry of the full model's `G` turns by more than [`MAX_PHASE_STEP`] or changes magnitude by
/// more than a factor [`MAX_GAIN_STEP`] between neighbours (entries under [`RELATIVE_FLOOR`] of
/// their peak at both ends are not looked at): the grid then resolves the response — a transit
/// delay `τ` winds the phase by `2π·f·τ` — and the full model's `G` on it.
#[expect(clippy::type_complexity, reason = "the grid and its responses, paired")]
fn resolved_grid(
    band: &BandedEvaluator,
    mut grid: Vec<f64>,
) -> Option<(Vec<f64>, Vec<DMatrix<Complex<f64>>>)> {
    let mut full = full_responses(band, &grid)?;
    for _ in 0..MAX_REFINEMENTS {
        let peaks: Vec<f64> = (0..full[0].len())
            .map(|e| full.iter().map(|g| g[e].norm()).fold(0.0, f64::max))
            .collect();
        let coarse = |k: usize| {
            let (g0, g1) = (&full[k], &full[k + 1]);
            (0..g0.len()).any(|e| {
                let floor = RELATIVE_FLOOR * peaks[e];
                if g0[e].norm() <= floor && g1[e].norm() <= floor {
                    return false;
                }
                let r = g1[e] / g0[e];
                r.arg().abs() > MAX_PHASE_STEP || r.norm().ln().abs() > MAX_GAIN_STEP.ln()
            })
        };
        let mids: Vec<f64> = (0..grid.len() - 1)
            .filter(|&k| coarse(k))
            .map(|k| (grid[k] * grid[k + 1]).sqrt())
            .collect();
        if mids.is_empty() {
            break;
        }
        let at_mids = full_responses(band, &mids)?;
        let mut merged: Vec<(f64, DMatrix<Complex<f64>>)> = grid
            .into_iter()
            .zip(full)
            .chain(mids.into_iter().zip(at_mids))
            .collect();
        merged.sort_by(|a, b| a.0.total_cmp(&b.0));
        (grid, full) = merged.into_iter().unzip();
    }
    Some((grid, full))
}

/// The error `ε` at the check frequencies `idx` (module doc).
fn errors(red: &Lti, checks: &Checks, d: &DMatrix<f64>, idx: &[usize]) -> Vec<f64> {
    let ev = red.evaluator();
    let full = &checks.full;
    let (p, m) = (d.nrows(), d.ncols());
    let peaks = DMatrix::from_fn(p, m, |o, i| {
        full.iter().map(|g| g[(o, i)].norm()).fold(0.0, f64::max)
    });
    let one = |&k: &usize| -> f64 {
        let g = &full[k];
        let gr = ev.eval_matrix_at(jw(checks.grid[k]));
        let mut e = 0.0f64;
        for o in 0..p {
            for i in 0..m {
                if peaks[(o, i)] > 0.0 {
                    let scale = g[(o, i)].norm().max(RELATIVE_FLOOR * peaks[(o, i)]);
                    let diff = (gr[(o, i)] - d[(o, i)] - g[(o, i)]).norm() / scale;
                    e = e.max(if diff.is_nan() { f64::INFINITY } else { diff });
                }
            }
        }
        e
    };
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        idx.par_iter().map(one).collect()
    }
    #[cfg(not(feature = "parallel"))]
    idx.iter().map(one).collect()
}

/// Up to [`SHIFTS_PER_ROUND`] grid indices at the largest local maxima of `err` above `tol`
/// that are not interpolated yet.
fn worst_unchosen(err: &[f64], chosen: &[bool], tol: f64) -> Vec<usize> {
    let k = err.len();
    let mut peaks: Vec<usize> = (0..k)
        .filter(|&i| {
            !chosen[i]
                && err[i] > tol
                && (i == 0 || err[i] >= err[i - 1])
                && (i + 1 == k || err[i] >= err[i + 1])
        })
        .collect();
    peaks.sort_by(|&a, &b| err[b].total_cmp(&err[a]));
    peaks.truncate(SHIFTS_PER_ROUND);
    if peaks.is_empty() {
        // Every local maximum is interpolated already: take the worst unchosen point.
        if let Some(i) = (0..k)
            .filter(|&i| !chosen[i] && err[i] > tol)
            .max_by(|&a, &b| err[a].total_cmp(&err[b]))
        {
            peaks.push(i);
        }
    }
    peaks
}
