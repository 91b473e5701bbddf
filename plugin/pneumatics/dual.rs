//! Forward-mode dual numbers, so that one generic implementation of the model equations gives
//! both the f64 simulation and exact Jacobians for linearisation.
//!
//! # Definition
//! A dual number is `a + b·ε` with `ε² = 0`. Evaluating a function `f` on `x + 1·ε` gives
//! `f(x) + f'(x)·ε`: the derivative is exact to round-off (no step size, unlike finite
//! differences), for every operation implemented here: `+ − × ÷`, `sqrt`, and the branch
//! selections (`max`, `min`, `clamp`, comparisons) which act on the real part, so a derivative
//! is the one of the branch taken.
//!
//! # Source
//! Griewank & Walther, *Evaluating Derivatives*, 2nd ed., SIAM 2008, ch. 3 (forward mode).
//!
//! # Limitations
//! One direction per evaluation (a Jacobian of `n` columns needs `n` evaluations). At a branch
//! point (e.g. a spool end stop, or flow reversal exactly at `Δp = 0`) the derivative is the
//! one-sided derivative of the branch the code takes.
//!
//! # Why not the crate
//! `num-dual` 0.16.0 was measured against this type on 2026-12-18 in a scratch crate
//! (`Dual64` behind this module's [`Scalar`], on a kernel like the ones in `network/rhs.rs`:
//! an ISO 6358 valve flow with a `sqrt` and a clamp, feeding a chamber pressure rate; 2·10⁷
//! calls per run, three interleaved runs, `--release`, a counting global allocator; the
//! machine's load average was about 3 on 2 cores, from other work). Both give the same
//! derivative to the last bit. Neither allocates (0 allocations in 6·10⁷ calls each). Per
//! call: this `Dual` 26.0 / 24.4 / 26.1 ns, `Dual64` 21.9 / 22.2 / 22.3 ns, `f64`
//! 13.2 / 12.6 / 12.7 ns. So `Dual64` was about 12 % faster on this kernel. Build cost:
//! `num-dual` without default features compiled in 1.1 s (`cargo build --release -j1
//! --timings`, clean target), and `num-traits` is already in the tree. Not measured: the
//! linearisation end to end with `Dual64`.
//!
//! The type stays for now, for these reasons. Duals run only in the linearisation
//! (`analysis::plant`: one `rhs` evaluation per Jacobian column); the simulation's hot path
//! is `f64`, which does not change. The model needs this module's [`Scalar`] trait anyway
//! (the branch helpers `max_c`/`min_c`/`clamp_c` on the real part, and the `f64` impl), so
//! `num-dual` would only replace the roughly 100 lines of the type and its operator impls
//! below. If the linearisation becomes the bottleneck, `impl Scalar for num_dual::Dual64` is
//! the cheap switch, and the measured ~12 % is the gain to expect.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// A real scalar the model equations are generic over: `f64` or [`Dual`].
pub trait Scalar:
    Copy
    + std::fmt::Debug
    + PartialEq
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// A constant (zero derivative).
    fn cst(v: f64) -> Self;
    /// The real part.
    fn re(self) -> f64;
    /// Square root.
    fn sqrt(self) -> Self;
    /// The larger of `self` and the constant `c` (by real part).
    fn max_c(self, c: f64) -> Self {
        if self.re() >= c {
            self
        } else {
            Self::cst(c)
        }
    }
    /// The smaller of `self` and the constant `c` (by real part).
    fn min_c(self, c: f64) -> Self {
        if self.re() <= c {
            self
        } else {
            Self::cst(c)
        }
    }
    /// `self` clamped to `[lo, hi]` (by real part).
    fn clamp_c(self, lo: f64, hi: f64) -> Self {
        self.max_c(lo).min_c(hi)
    }
}

impl Scalar for f64 {
    #[inline]
    fn cst(v: f64) -> Self {
        v
    }
    #[inline]
    fn re(self) -> f64 {
        self
    }
    #[inline]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline]
    fn max_c(self, c: f64) -> Self {
        self.max(c)
    }
    #[inline]
    fn min_c(self, c: f64) -> Self {
        self.min(c)
    }
    /// `f64::clamp` without its `lo ≤ hi` assertion (every caller passes constant bounds in
    /// order): the same value for every input, NaN included.
    #[inline]
    fn clamp_c(self, lo: f64, hi: f64) -> Self {
        if self < lo {
            lo
        } else if self > hi {
            hi
        } else {
            self
        }
    }
}

/// A dual number `v + d·ε`: value `v` and directional derivative `d`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Dual {
    /// Value.
    pub v: f64,
    /// Derivative along the seeded direction.
    pub d: f64,
}

impl Dual {
    /// `v + d·ε`.
    pub fn new(v: f64, d: f64) -> Self {
        Self { v, d }
    }
}

impl Scalar for Dual {
    #[inline]
    fn cst(v: f64) -> Self {
        Self { v, d: 0.0 }
    }
    #[inline]
    fn re(self) -> f64 {
        self.v
    }
    #[inline]
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        // d sqrt(v) = d/(2·sqrt(v)); at v = 0 the derivative is unbounded (callers avoid it).
        Self {
            v: s,
            d: if s > 0.0 { self.d / (2.0 * s) } else { 0.0 },
        }
    }
}

impl Add for Dual {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Self::new(self.v + o.v, self.d + o.d)
    }
}
impl Sub for Dual {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        Self::new(self.v - o.v, self.d - o.d)
    }
}
impl Mul for Dual {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        Self::new(self.v * o.v, self.d * o.v + self.v * o.d)
    }
}
impl Div for Dual {
    type Output = Self;
    #[inline]
    fn div(self, o: Self) -> Self {
        Self::new(self.v / o.v, (self.d * o.v - self.v * o.d) / (o.v * o.v))
    }
}
impl Neg for Dual {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Self::new(-self.v, -self.d)
    }
}
impl Add<f64> for Dual {
    type Output = Self;
    #[inline]
    fn add(self, o: f64) -> Self {
        Self::new(self.v + o, self.d)
    }
}
impl Sub<f64> for Dual {
    type Output = Self;
    #[inline]
    fn sub(self, o: f64) -> Self {
        Self::new(self.v - o, self.d)
    }
}
impl Mul<f64> for Dual {
    type Output = Self;
    #[inline]
    fn mul(self, o: f64) -> Self {
        Self::new(self.v * o, self.d * o)
    }
}
impl Div<f64> for Dual {
    type Output = Self;
    #[inline]
    fn div(self, o: f64) -> Self {
        Self::new(self.v / o, self.d / o)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Exact rules: the derivative of a rational function with a square root, compared with its
    // closed form; agreement to a few ulps (1e-13 relative).
    #[test]
    fn derivative_of_rational_sqrt_matches_closed_form() {
        let f = |x: Dual| (x * x + 3.0).sqrt() / (x - 0.5) * 2.0;
        let x = 1.7;
        let df = |x: f64| {
            let s = (x * x + 3.0).sqrt();
            2.0 * (x / s * (x - 0.5) - s) / ((x - 0.5) * (x - 0.5))
        };
        let r = f(Dual::new(x, 1.0));
        assert!((r.d - df(x)).abs() < 1e-13 * df(x).abs());
        assert!((r.v - 2.0 * (x * x + 3.0f64).sqrt() / (x - 0.5)).abs() < 1e-14);
    }

    #[test]
    fn clamp_takes_the_branch_derivative() {
        assert_eq!(Dual::new(2.0, 1.0).clamp_c(0.0, 1.0), Dual::new(1.0, 0.0));
        assert_eq!(Dual::new(0.5, 1.0).clamp_c(0.0, 1.0), Dual::new(0.5, 1.0));
    }
}
