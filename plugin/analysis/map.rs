//! The phase-margin map over the controller gains (paper Fig. 7), computed in parallel.
//!
//! For every `K_p` of the grid the inner loops are closed once and `H(f)` is evaluated once on
//! the frequency grid; every `K_s` then only rescales it (`L = −(K_s/A_p)·H`), refines its
//! crossings and checks the closed-loop poles. Rows of `K_p` run in parallel (rayon, cargo feature
//! `parallel`, on by default; sequential without it).

use super::loops::{StiffnessLoop, Timing};
use nalgebra::Complex;
#[cfg(feature = "parallel")]
use rayon::prelude::*;

/// One grid point of the map.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct MapPoint {
    /// Inner gain [V/Pa].
    pub kp: f64,
    /// Outer gain [N/m].
    pub ks: f64,
    /// Phase margin \[deg\] (NaN if no gain crossover).
    pub phase_margin_deg: f64,
    /// Gain margin \[dB\] (+∞ if no phase crossover).
    pub gain_margin_db: f64,
    /// Gain crossover frequency \[Hz\].
    pub crossover_hz: f64,
    /// Whether the closed loop is stable.
    pub closed_loop_stable: bool,
}

/// The phase margin \[deg\] of every point of `map` where the closed loop is stable, NaN where it
/// is not (a margin there says nothing about robustness): the field the contour plots draw.
pub fn stable_margin_grid(map: &[Vec<MapPoint>]) -> Vec<Vec<f64>> {
    map.iter()
        .map(|row| {
            row.iter()
                .map(|p| {
                    if p.closed_loop_stable {
                        p.phase_margin_deg
                    } else {
                        f64::NAN
                    }
                })
                .collect()
        })
        .collect()
}

/// `n` values evenly spaced from `lo` to `hi` (one value `lo` when `n = 1`).
pub fn linspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    match n {
        0 => Vec::new(),
        1 => vec![lo],
        _ => (0..n)
            .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
            .collect(),
    }
}

/// The map over `kps` [V/Pa] × `kss` [N/m]; result rows follow `kps`, columns `kss`.
/// `progress` is called with the fraction done (from worker threads).
pub fn phase_margin_map(
    l: &StiffnessLoop,
    kps: &[f64],
    kss: &[f64],
    timing: Timing,
    progress: &(dyn Fn(f64) + Sync),
) -> Vec<Vec<MapPoint>> {
    let freqs = l.default_grid(timing);
    let done = std::sync::atomic::AtomicUsize::new(0);
    #[cfg(feature = "parallel")]
    let rows = kps.par_iter();
    #[cfg(not(feature = "parallel"))]
    let rows = kps.iter();
    rows.map(|&kp| {
        let inner = l.inner(kp, timing);
        let h: Vec<Complex<f64>> = freqs.iter().map(|&f| l.h(&inner, f)).collect();
        let row = kss
            .iter()
            .map(|&ks| {
                let a = l.analyse_with(&inner, &h, kp, ks, &freqs);
                MapPoint {
                    kp,
                    ks,
                    phase_margin_deg: a.margins.phase_margin_deg,
                    gain_margin_db: a.margins.gain_margin_db,
                    crossover_hz: a.margins.crossover_hz,
                    closed_loop_stable: a.closed_loop_stable,
                }
            })
            .collect();
        let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress(d as f64 / kps.len().max(1) as f64);
        row
    })
    .collect()
}
