//! The sampled controller's response to a continuous master motion: the sampled-data (hybrid)
//! frequency response at the fundamental.
//!
//! # Why not the ZOH model
//! With the master's motion prescribed, only the controller is discrete (sensors read at
//! `t_k = kT`, valve voltages held over `[t_k, t_k + T)`); the master piston moves continuously
//! between samples and compresses the chambers continuously. The plant's ZOH equivalent
//! ([`super::super::lti::Lti::zoh`]) holds *every* input, so fed with the master coordinate it
//! describes a master that moves in steps (and its velocity input would be the backward
//! difference of the held samples). That error is not small: it delays the gas spring's
//! response to the master by half a sample, which the operator feels as damping — on the
//! 5 m rig with the slave free, 7.25 instead of 5.75 N·s/m at 0.25 Hz. Every response to the
//! master's motion of a sampled loop is therefore computed here; the ZOH model stays what the
//! loop's margins and poles are read from (the loop from `ΔP_ref` to `x_m − x_s` is inside the
//! controller, and the closed-loop poles do not depend on how an exogenous input enters).
//!
//! # Derivation
//! Continuous plant `ẋ = A·x + B_u·u(t) + B_w·w(t)`, `y = C·x + D_u·u + D_w·w`, with `u` the two
//! valve voltages (held), `w = [X, V]` the master coordinate and velocity, `y = [P_m1, P_m2,
//! x_m, x_s]` the controller's sensors. Master motion `X(t) = X·e^{jωt}`, `V = jω·X`, so
//! `w(t) = W·e^{jωt}`, `W = [1, jω]·X`. Write `x = x_p + x_r` with `x_p(t) = (jωI − A)⁻¹·B_w·W·e^{jωt}`
//! the particular solution for `w` (it exists when `jω` is no eigenvalue of `A`; `A` need not
//! be stable). Then:
//!
//! 1. **Samples.** `x_p` is a pure exponential, so its samples are exactly
//!    `G_yw(jω)·W·e^{jωkT}` (`G_yw = C·(jωI − A)⁻¹·B_w + D_w`; no aliasing). The rest `x_r` sees
//!    only the held `u`, so its samples obey the ZOH recursion exactly, `x_r,k+1 = Φ·x_r,k +
//!    Γ·u_k` (`Φ = e^{AT}`, `Γ = ∫₀ᵀ e^{Aτ}dτ·B_u`). With the closed loop stable, in steady state
//!    `u_k = U·e^{jωkT}` and `y_k = Y_d·e^{jωkT}`,
//!    `Y_d = G_yw(jω)·W + G_d,yu(z)·U`, `G_d,yu(z) = C·(zI − Φ)⁻¹·Γ + D_u` at `z = e^{jωT}`.
//! 2. **Controller.** The cascade is static on the samples: `u = K_y·y` with, per valve `n`
//!    (`s = [−½, +½]`, `k = K_s/A_p`), `u_n = K_p·(s_n·k·(x_m − x_s) − P_mn)`. So
//!    `(I − K_y·G_d,yu(z))·U = K_y·G_yw(jω)·W` (2 × 2; singular: a closed-loop pole on the unit
//!    circle, NaN).
//! 3. **Continuous outputs.** The held command `u(kT + τ) = U·e^{jωkT}` is `e^{jωt}` times a
//!    `T`-periodic function: lines at `ω + 2πn/T`, the one at `ω` (the fundamental) of amplitude
//!    `U·(1 − e^{−jωT})/(jωT)`. The plant is LTI, so the output's line at `ω` comes from the
//!    input's line at `ω` only: `Y_c = G_yw(jω)·W + G_yu(jω)·(1 − e^{−jωT})/(jωT)·U`, with
//!    `G_yu(jω) = C·(jωI − A)⁻¹·B_u + D_u` the *continuous* plant. The other lines (at
//!    `ω ± 2π/T`, …) are what a lock-in at `ω` (or the DFT line of [`crate::transparency::impedance`])
//!    rejects.
//!
//! As `T → 0`, `z → 1 + jωT`, `G_d,yu(z) → G_yu(jω)` and the hold's factor → 1: the continuous
//! loop's response. Outputs are given per unit master coordinate `X`, in [`super::StiffnessLoop::inner`]'s
//! order `[x_m − x_s, x_m, x_s, P_m1, P_m2]`.
//!
//! # Test
//! `tests/suite/linear_analysis.rs` simulates the sampled-data loop in the time domain (the
//! continuous plant propagated exactly over each period by the matrix exponential of the
//! plant augmented with the master's harmonic oscillator, the controller sampled and held)
//! and locks in on the felt force.
//!
//! # Limitations
//! Linear about the operating point, no computation delay (as the simulation), fundamental
//! only (the sidebands at `ω ± 2π/T` are not reported), `ω` below the Nyquist frequency.

use super::{LoopIo, StiffnessLoop, Timing};
use crate::analysis::lti::FreqEvaluator;
use nalgebra::{Complex, Matrix2, Vector2};
use std::f64::consts::PI;

/// Fundamentals of `[x_m − x_s, x_m, x_s \[m\], P_m1, P_m2 \[Pa\]]` per unit master coordinate
/// `X` \[m\] at one frequency (`[m/m, m/m, m/m, Pa/m, Pa/m]`).
pub type MotionResponse = [Complex<f64>; 5];

impl StiffnessLoop {
    /// The sampled controller's (`Timing::Sampled`) closed-loop response to a continuous
    /// master motion `X·e^{jωt}` at each of `freqs` \[Hz\] (below Nyquist), gains `kp` [V/Pa],
    /// `ks` [N/m]: the fundamentals of the continuous outputs (module docs). The master must
    /// be prescribed ([`crate::analysis::Load::Fixed`]); otherwise, and at a closed-loop pole on the
    /// unit circle, NaN.
    pub fn sampled_motion_response(&self, kp: f64, ks: f64, freqs: &[f64]) -> Vec<MotionResponse> {
        let nan = [Complex::new(f64::NAN, f64::NAN); 5];
        let io = self.model_io();
        if io.motion.is_none() {
            return vec![nan; freqs.len()];
        }
        // Both evaluators are independent of the gains: one O(n³) preparation each.
        let (ev_c, ev_d) = crate::analysis::join(
            || self.model().evaluator(),
            || self.base(Timing::Sampled).evaluator(),
        );
        let at = |&f: &f64| self.hybrid_at(&ev_c, &ev_d, &io, kp, ks, f);
        #[cfg(feature = "parallel")]
        {
            use rayon::prelude::*;
            freqs.par_iter().map(at).collect()
        }
        #[cfg(not(feature = "parallel"))]
        {
            freqs.iter().map(at).collect()
        }
    }

    /// [`Self::sampled_motion_response`] at `f` \[Hz\] from the continuous model's evaluator
    /// `ev_c` and its ZOH's `ev_d`, the loop's signals at `io` (prescribed master).
    fn hybrid_at(
        &self,
        ev_c: &FreqEvaluator,
        ev_d: &FreqEvaluator,
        io: &LoopIo,
        kp: f64,
        ks: f64,
        f: f64,
    ) -> MotionResponse {
        let m = io.motion.unwrap_or(0);
        let w = 2.0 * PI * f;
        let t = self.period;
        let jw = Complex::new(0.0, w);
        let one = Complex::new(1.0, 0.0);
        let gc = ev_c.eval_matrix_at(jw);
        let gd = ev_d.eval_matrix_at(Complex::from_polar(1.0, w * t));
        // Sensors y = [P_m1, P_m2, x_m, x_s]; valves u = [u_1, u_2].
        let rows = [io.p[0], io.p[1], io.xm, io.xs];
        let gyw: [Complex<f64>; 4] = rows.map(|r| gc[(r, m)] + jw * gc[(r, m + 1)]);
        let gyu_c = |i: usize, j: usize| gc[(rows[i], io.valves[j])];
        let gyu_d = |i: usize, j: usize| gd[(rows[i], io.valves[j])];
        // u_n = K_p·(s_n·k·(x_m − x_s) − P_mn): row n of K_y.
        let k = ks / self.area;
        let signs = [-0.5, 0.5];
        let ky = |n: usize, i: usize| -> f64 {
            match i {
                0 | 1 if i == n => -kp,
                0 | 1 => 0.0,
                2 => kp * signs[n] * k,
                _ => -kp * signs[n] * k,
            }
        };
        let mut lhs = Matrix2::<Complex<f64>>::identity();
        let mut rhs = Vector2::<Complex<f64>>::zeros();
        for n in 0..2 {
            for (i, gi) in gyw.iter().enumerate() {
                let kni = Complex::new(ky(n, i), 0.0);
                rhs[n] += kni * gi;
                for j in 0..2 {
                    lhs[(n, j)] -= kni * gyu_d(i, j);
                }
            }
        }
        let Some(u) = lhs.lu().solve(&rhs) else {
            return [Complex::new(f64::NAN, f64::NAN); 5];
        };
        // The held command's fundamental.
        let hold = (one - Complex::from_polar(1.0, -w * t)) / (jw * t);
        let y: [Complex<f64>; 4] =
            std::array::from_fn(|i| gyw[i] + (gyu_c(i, 0) * u[0] + gyu_c(i, 1) * u[1]) * hold);
        [y[2] - y[3], y[2], y[3], y[0], y[1]]
    }
}
