//! Transmitted impedance `Z_t/Z_e` over frequency (Lawrence 1993): measured from a multisine run
//! and predicted by the linear model.
//!
//! # Definitions (SI, +x along each cylinder axis)
//! - `Z_t(jω) = F_hand/V_m` [N·s/m]: what the operator feels at the master port;
//! - `Z_e(jω) = F_e/V_s` [N·s/m]: the environment the slave touches (`F_e` the force the end
//!   effector exerts on it, `V_s` the slave velocity). For a spring–damper–mass plate
//!   `Z_e = K_e/(jω) + b_e + jω·m_e`.
//!
//! Perfect transparency is `Z_t/Z_e = 1` (magnitude 0 dB, phase 0°).
//!
//! # Measurement
//! The operator drives a multisine (components at integer multiples of a base frequency, see
//! [`crate::scenario::config::Profile::Multisine`]). Over a window of whole base periods after
//! the transient, each signal's Fourier coefficient at each excitation frequency is
//! `Y(ω) = Σ_n y_n·e^{−jω t_n}·Δt` (the DFT line, no leakage for whole periods), and
//! `Z_t = F̂_hand/V̂_m`, `Z_e = F̂_contact/V̂_s`. Forces in the trace are step-interval values and
//! velocities are the step-end velocities of Rapier's symplectic Euler, i.e. the mean velocity
//! over the same step: both refer to the same interval, so no lag correction is applied.
//!
//! # Prediction
//! The master motion is prescribed (`X_m`, `V_m = jω·X_m`), the slave touches the linear
//! environment ([`super::zwidth::Environment`]) and the controller's loops are closed
//! ([`crate::analysis::loops`]). From the master rod's equation (paper eq. 2),
//! `F_hand = m_p·jω·V_m + β·V_m − A_p·(P_m1 − P_m2)`, so
//! `Z_t = m_p·jω + β − A_p·G_ΔP,X(jω)/(jω)` with `G_ΔP,X` the closed-loop response of the master
//! pressure difference to the master coordinate. With the sampled controller
//! (`Timing::Sampled`) the master still moves continuously between the controller's samples:
//! `G_ΔP,X` is then the sampled-data response at the fundamental,
//! [`crate::analysis::StiffnessLoop::sampled_motion_response`] (the plant's continuous response
//! to the motion, plus the continuous plant's response to the held valve command's
//! fundamental `U·(1 − e^{−jωT})/(jωT)`, with `U` from the controller closed on the sampled
//! outputs; derivation in [`crate::analysis::loops::hybrid`], docs/transparency.md). That is
//! what the DFT line of the measurement picks; the plant's ZOH equivalent, which would hold the
//! master's motion as well, overstated the felt damping (by 1.5 N·s/m on the free 5 m slave
//! at 0.25 Hz and 1 kHz: 7.25 against 5.75 N·s/m).
//!
//! # The matrix of a multi-axis rig
//! With `N` channels, `Z_t(jω)` is the `N×N` matrix of `F_hand = Z_t·V_m` (forces and master
//! velocities per channel). `N` runs, run `e` exciting channel `e`'s master, give the `N×N`
//! coefficient matrices `F̂` and `V̂` (row: channel, column: run), and
//! `Z_t = F̂·V̂⁻¹` ([`ImpedanceMatrix::from_runs`]): exact whatever the other masters do during a
//! run, as long as `V̂` is invertible. For orthogonal translations (the shipped gantries) the
//! linear model's mass matrix is diagonal and the channels share only reservoirs, so the
//! predicted `Z_t` is diagonal, each entry [`predicted_zt`] of that channel's loop with the mass
//! its axis moves (`analysis::rod_mass`).
//!
//! # Source
//! D. A. Lawrence, "Stability and transparency in bilateral teleoperation", IEEE Trans. Robot.
//! Autom. 9(5), 1993; paper eq. 2; docs/model.md.
//!
//! # Limitations
//! The prediction is linear about docs/model.md's equilibrium (persistent contact, small motion);
//! the measurement needs persistent contact over the window (a preload larger than the
//! excitation's force amplitude) and a uniform output period.

use super::environment::{environment_loop, Environment};
use crate::analysis::loops::Timing;
use crate::analysis::plant::Load;
use crate::analysis::StiffnessLoop;
use crate::scenario::TraceRow;
use nalgebra::Complex;
use std::f64::consts::PI;

/// The linear prediction of `Z_t(jω)` [N·s/m] at each of `freqs` \[Hz\] for the slave on `env`,
/// gains `kp` [V/Pa], `ks` [N/m]. NaN where the closed loop has a pole on the axis.
pub fn predicted_zt(
    template: &StiffnessLoop,
    env: &Environment,
    kp: f64,
    ks: f64,
    timing: Timing,
    freqs: &[f64],
) -> Vec<Complex<f64>> {
    let nan = Complex::new(f64::NAN, f64::NAN);
    let Some(l) = environment_loop(template, Load::Fixed, env) else {
        return vec![nan; freqs.len()];
    };
    let m = l.plant.masses[l.master];
    let beta = l.plant.network.cylinder_friction(l.master);
    let area = l.plant.network.cylinder_area(l.master);
    // The master pressure difference per unit master coordinate, G_ΔP,X.
    let dp: Vec<Complex<f64>> = match timing {
        Timing::Continuous => {
            let cl = l.closed(kp, ks, timing);
            freqs
                .iter()
                .map(|&f| {
                    // V = s·X.
                    let jw = Complex::new(0.0, 2.0 * PI * f);
                    let v = cl.freq_var(f);
                    (cl.eval_at(v, 3, 2) - cl.eval_at(v, 4, 2))
                        + (cl.eval_at(v, 3, 3) - cl.eval_at(v, 4, 3)) * jw
                })
                .collect()
        }
        // The master moves continuously between the controller's samples: the sampled-data
        // response at the fundamental (what the DFT line of a measurement picks).
        Timing::Sampled => l
            .sampled_motion_response(kp, ks, freqs)
            .iter()
            .map(|g| g[3] - g[4])
            .collect(),
    };
    freqs
        .iter()
        .zip(dp)
        .map(|(&f, dp)| {
            let jw = Complex::new(0.0, 2.0 * PI * f);
            jw * m + beta - dp * area / jw
        })
        .collect()
}

/// One excitation line of a measurement.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImpedancePoint {
    /// Frequency \[Hz\].
    pub freq_hz: f64,
    /// `Z_t = F_hand/V_m` [N·s/m] (real, imaginary).
    pub zt: (f64, f64),
    /// `Z_e = F_contact/V_s` [N·s/m] (real, imaginary).
    pub ze: (f64, f64),
    /// `|Z_t/Z_e|` \[dB\].
    pub ratio_db: f64,
    /// `arg(Z_t/Z_e)` \[deg\], in (−180, 180].
    pub ratio_phase_deg: f64,
    /// `|V̂_m|` [m/s]: excitation level of the line (a small value flags a weak line).
    pub master_velocity_amplitude: f64,
}

impl ImpedancePoint {
    /// `Z_t` as a complex number [N·s/m].
    pub fn zt(&self) -> Complex<f64> {
        Complex::new(self.zt.0, self.zt.1)
    }
    /// `Z_e` as a complex number [N·s/m].
    pub fn ze(&self) -> Complex<f64> {
        Complex::new(self.ze.0, self.ze.1)
    }
}

/// A measured `Z_t/Z_e`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImpedanceEstimate {
    /// Window start \[s\].
    pub t0_s: f64,
    /// Window end \[s\].
    pub t1_s: f64,
    /// One point per excitation frequency.
    pub points: Vec<ImpedancePoint>,
}

/// The Fourier coefficient `Σ (y_n − ȳ)·e^{−jω t_n}·Δt` of `y` over the rows in `[t0, t1)`.
fn line(rows: &[&TraceRow], y: impl Fn(&TraceRow) -> f64, freq_hz: f64, dt: f64) -> Complex<f64> {
    let n = rows.len() as f64;
    let mean = rows.iter().map(|r| y(r)).sum::<f64>() / n;
    let w = 2.0 * PI * freq_hz;
    rows.iter()
        .map(|r| Complex::from_polar((y(r) - mean) * dt, -w * r.t_s))
        .sum()
}

impl ImpedanceEstimate {
    /// Estimates `Z_t`, `Z_e` at `freqs` \[Hz\] from the rows in `[t0, t1)` \[s\], which should span
    /// whole periods of every frequency. Returns `None` with fewer than 8 rows in the window.
    pub fn from_trace(rows: &[TraceRow], t0: f64, t1: f64, freqs: &[f64]) -> Option<Self> {
        let w: Vec<&TraceRow> = rows.iter().filter(|r| r.t_s >= t0 && r.t_s < t1).collect();
        if w.len() < 8 {
            return None;
        }
        let dt = (w[w.len() - 1].t_s - w[0].t_s) / (w.len() - 1) as f64;
        let points = freqs
            .iter()
            .map(|&f| {
                let fh = line(&w, |r| r.f_hand_n, f, dt);
                let vm = line(&w, |r| r.v_master_m_s, f, dt);
                let fc = line(&w, |r| r.f_contact_n, f, dt);
                let vs = line(&w, |r| r.v_slave_m_s, f, dt);
                let zt = fh / vm;
                let ze = fc / vs;
                let r = zt / ze;
                ImpedancePoint {
                    freq_hz: f,
                    zt: (zt.re, zt.im),
                    ze: (ze.re, ze.im),
                    ratio_db: 20.0 * r.norm().log10(),
                    ratio_phase_deg: r.arg().to_degrees(),
                    master_velocity_amplitude: 2.0 * vm.norm() / (t1 - t0),
                }
            })
            .collect();
        Some(Self {
            t0_s: t0,
            t1_s: t1,
            points,
        })
    }
}

/// The transmitted impedance matrix of a multi-axis rig at one frequency (module docs).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImpedanceMatrixPoint {
    /// Frequency \[Hz\].
    pub freq_hz: f64,
    /// `Z[i][j] = ∂F_hand,i/∂V_m,j` [N·s/m] as (real, imaginary), channels in the runs' order.
    pub z: Vec<Vec<(f64, f64)>>,
}

impl ImpedanceMatrixPoint {
    /// Entry `(i, j)` as a complex number [N·s/m].
    pub fn at(&self, i: usize, j: usize) -> Complex<f64> {
        Complex::new(self.z[i][j].0, self.z[i][j].1)
    }
}

/// A measured transmitted impedance matrix.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImpedanceMatrix {
    /// One point per excitation frequency.
    pub points: Vec<ImpedanceMatrixPoint>,
}

impl ImpedanceMatrix {
    /// `Z_t = F̂·V̂⁻¹` at `freqs` \[Hz\] from `runs[e][c]`, the trace of channel `c` in run `e`
    /// (run `e` exciting channel `e`), over `[t0, t1)` \[s\] (whole periods of every frequency).
    /// `None` with fewer than 8 rows in a window, a ragged `runs`, or a singular `V̂` at some
    /// frequency.
    pub fn from_runs(runs: &[Vec<&[TraceRow]>], t0: f64, t1: f64, freqs: &[f64]) -> Option<Self> {
        let n = runs.len();
        if n == 0 || runs.iter().any(|r| r.len() != n) {
            return None;
        }
        let windows: Vec<Vec<Vec<&TraceRow>>> = runs
            .iter()
            .map(|run| {
                run.iter()
                    .map(|rows| rows.iter().filter(|r| r.t_s >= t0 && r.t_s < t1).collect())
                    .collect()
            })
            .collect();
        let w0 = &windows[0][0];
        if windows
            .iter()
            .flatten()
            .any(|w: &Vec<&TraceRow>| w.len() < 8)
        {
            return None;
        }
        let dt = (w0[w0.len() - 1].t_s - w0[0].t_s) / (w0.len() - 1) as f64;
        let mut points = Vec::with_capacity(freqs.len());
        for &f in freqs {
            let coef = |y: fn(&TraceRow) -> f64| {
                nalgebra::DMatrix::from_fn(n, n, |c, e| line(&windows[e][c], y, f, dt))
            };
            let force = coef(|r| r.f_hand_n);
            let vel = coef(|r| r.v_master_m_s);
            let z = force * vel.try_inverse()?;
            points.push(ImpedanceMatrixPoint {
                freq_hz: f,
                z: (0..n)
                    .map(|i| (0..n).map(|j| (z[(i, j)].re, z[(i, j)].im)).collect())
                    .collect(),
            });
        }
        Some(Self { points })
    }
}
