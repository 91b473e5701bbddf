//! Numerical building blocks shared by every layer (no physics, no Rapier): the classical
//! fourth-order Runge–Kutta step on caller-owned buffers and bisection on a predicate.
//!
//! # Rk4
//! `y(t + h) ≈ y + h/6·(k₁ + 2k₂ + 2k₃ + k₄)` with `k₁ = f(t, y)`, `k₂ = f(t + h/2, y + h/2·k₁)`,
//! `k₃ = f(t + h/2, y + h/2·k₂)`, `k₄ = f(t + h, y + h·k₃)` (Hairer, Nørsett & Wanner,
//! *Solving ODEs I*, §II.1, Table 1.2): local error `O(h⁵)`, global `O(h⁴)`. The stage index is
//! passed to `f` so that a caller can integrate side quantities with the same weights
//! ([`RK4_WEIGHTS`]). The buffers are sized once; a step does not allocate.
//!
//! # Bisection
//! [`bisect`] halves a bracket `[lo, hi]` of a predicate that holds at `lo` and fails at `hi`
//! (a monotone crossing) until a [`Stop`] rule: a fixed count of halvings (the bracket shrinks
//! by `2⁻ⁿ`) or a relative width. [`try_bisect`] takes a fallible predicate.
//!
//! # Limitations
//! RK4 is explicit: stable only for `h·|λ|` inside its region (≈ 2.8 on the real axis); stiff
//! problems need a smaller step. Bisection finds one crossing of a predicate that changes once in
//! the bracket; with several changes it returns one of them.

/// The RK4 weights of the stages, `[1, 2, 2, 1]/6`.
pub const RK4_WEIGHTS: [f64; 4] = [1.0 / 6.0, 2.0 / 6.0, 2.0 / 6.0, 1.0 / 6.0];

/// Stage buffers of an RK4 step for a state of fixed length.
#[derive(Clone, Debug, Default)]
pub struct Rk4 {
    /// Stage derivatives `k₁ … k₄`.
    pub k: [Vec<f64>; 4],
    /// The stage state `y + c·h·k`.
    tmp: Vec<f64>,
}

impl Rk4 {
    /// Buffers for states of length `n`.
    pub fn new(n: usize) -> Self {
        Self {
            k: [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            tmp: vec![0.0; n],
        }
    }

    /// Resizes the buffers to states of length `n` (no allocation when they are large enough).
    pub fn resize(&mut self, n: usize) {
        for k in &mut self.k {
            k.resize(n, 0.0);
        }
        self.tmp.resize(n, 0.0);
    }

    /// One step of `h` from time `t`: `f(stage, t_stage, y_stage, dy)` writes the derivative
    /// of stage `0..4` into `dy`; `y` is advanced in place.
    pub fn step(
        &mut self,
        y: &mut [f64],
        t: f64,
        h: f64,
        mut f: impl FnMut(usize, f64, &[f64], &mut [f64]),
    ) {
        let n = y.len();
        let Rk4 { k, tmp } = self;
        let [k1, k2, k3, k4] = k;
        // Slices of exactly `n`, so the loops below carry no bounds checks.
        let (k1, k2, k3, k4, tmp) = (
            &mut k1[..n],
            &mut k2[..n],
            &mut k3[..n],
            &mut k4[..n],
            &mut tmp[..n],
        );
        let (half, sixth) = (0.5 * h, h / 6.0);
        f(0, t, y, k1);
        for ((s, &yi), &ki) in tmp.iter_mut().zip(y.iter()).zip(k1.iter()) {
            *s = yi + half * ki;
        }
        f(1, t + half, tmp, k2);
        for ((s, &yi), &ki) in tmp.iter_mut().zip(y.iter()).zip(k2.iter()) {
            *s = yi + half * ki;
        }
        f(2, t + half, tmp, k3);
        for ((s, &yi), &ki) in tmp.iter_mut().zip(y.iter()).zip(k3.iter()) {
            *s = yi + h * ki;
        }
        f(3, t + h, tmp, k4);
        for (i, yi) in y.iter_mut().enumerate() {
            *yi += sixth * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
}

/// When [`bisect`] stops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Stop {
    /// After exactly this many halvings.
    Halvings(usize),
    /// When `hi − lo ≤ rel·|hi|`, or after `max` halvings.
    Relative {
        /// Relative width of the bracket.
        rel: f64,
        /// Largest number of halvings.
        max: usize,
    },
}

/// The final bracket `(lo, hi)` of the crossing of `holds` (true at `lo`, false at `hi`), each
/// halving keeping the half where it changes.
pub fn bisect(lo: f64, hi: f64, mut holds: impl FnMut(f64) -> bool, stop: Stop) -> (f64, f64) {
    match try_bisect(
        lo,
        hi,
        |x| Ok::<bool, std::convert::Infallible>(holds(x)),
        stop,
    ) {
        Ok(b) => b,
        Err(e) => match e {},
    }
}

/// [`bisect`] with a fallible predicate: the first error ends it.
pub fn try_bisect<E>(
    mut lo: f64,
    mut hi: f64,
    mut holds: impl FnMut(f64) -> Result<bool, E>,
    stop: Stop,
) -> Result<(f64, f64), E> {
    let (rel, max) = match stop {
        Stop::Halvings(n) => (-1.0, n),
        Stop::Relative { rel, max } => (rel, max),
    };
    for _ in 0..max {
        if hi - lo <= rel * hi.abs() {
            break;
        }
        let mid = 0.5 * (lo + hi);
        if holds(mid)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_integrates_a_quartic_exactly() {
        // y' = 4t³ has y = t⁴: RK4 (Simpson's rule for a right-hand side in t alone) is exact
        // for polynomials of degree ≤ 3 in the derivative, so one step from 0 to h gives h⁴ to
        // rounding.
        let mut rk = Rk4::new(1);
        let mut y = [0.0];
        rk.step(&mut y, 0.0, 0.5, |_, t, _, dy| dy[0] = 4.0 * t * t * t);
        assert!((y[0] - 0.0625).abs() < 1e-16);
    }

    #[test]
    fn rk4_global_error_is_fourth_order() {
        // y' = −y from 1 over [0, 1]: halving h divides the error at t = 1 by 2⁴ = 16 (within
        // 5 % at these steps, where the next term is O(h) smaller).
        let err = |n: usize| {
            let mut rk = Rk4::new(1);
            let mut y = [1.0];
            let h = 1.0 / n as f64;
            for s in 0..n {
                rk.step(&mut y, s as f64 * h, h, |_, _, y, dy| dy[0] = -y[0]);
            }
            (y[0] - (-1.0f64).exp()).abs()
        };
        let ratio = err(10) / err(20);
        assert!((ratio / 16.0 - 1.0).abs() < 0.05, "{ratio}");
    }

    #[test]
    fn bisection_brackets_the_square_root_of_two() {
        let (lo, hi) = bisect(1.0, 2.0, |x| x * x < 2.0, Stop::Halvings(50));
        assert!(lo <= 2f64.sqrt() && 2f64.sqrt() <= hi && hi - lo <= 2f64.powi(-50));
        let (lo, hi) = bisect(
            1.0,
            2.0,
            |x| x * x < 2.0,
            Stop::Relative {
                rel: 1e-9,
                max: 200,
            },
        );
        assert!(lo <= 2f64.sqrt() && 2f64.sqrt() <= hi && hi - lo <= 1e-9 * hi);
        let r: Result<_, &str> = try_bisect(1.0, 2.0, |_| Err("no"), Stop::Halvings(3));
        assert_eq!(r, Err("no"));
    }
}
