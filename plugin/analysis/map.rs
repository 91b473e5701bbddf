//! The phase-margin map over the controller gains (paper Fig. 7), computed in parallel.
//!
//! For every `K_p` of the grid the inner loops are closed once and `H(f)` is evaluated once on
//! the frequency grid; every `K_s` then only rescales it (`L = −(K_s/A_p)·H`), refines its
//! crossings and checks the closed-loop poles. Rows of `K_p` run in parallel (rayon, cargo feature
//! `parallel`, on by default; sequential without it).
//!
//! [`map_contours`] then locates the map's stability boundary and phase-margin iso-lines on the
//! grid edges ([`super::contour`]): the boundary by bisection of "the closed loop is stable" (one
//! eigenvalue decomposition of the closed loop per step, [`STABILITY_TOL`]), the iso-lines by
//! bisection of the phase margin with its continuity checked. The phase margin (the smallest
//! over the gain crossovers, [`super::margins`]) is continuous only while the set of crossovers
//! does not change: where a resonance of `|L|` rises through 1 a new crossover appears and the
//! margin jumps (on the 5 m rig from about 66° to below −30°, at the 15 Hz resonance, just
//! inside the stability boundary). Those edges are refused as jumps and drawn as such, not as
//! iso-lines; an iso-line point is also kept only where the closed loop is stable.

use super::contour::{boundary_contour, level_contour, Contour, ContourError, Refine};
use super::crossing;
use super::loops::{StiffnessLoop, Timing, STABILITY_TOL};
use nalgebra::Complex;
#[cfg(feature = "parallel")]
use rayon::prelude::*;
use std::collections::HashMap;

/// One grid point of the map.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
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

/// How many points of `map` have a stable closed loop.
pub fn stable_count(map: &[Vec<MapPoint>]) -> usize {
    map.iter()
        .flatten()
        .filter(|p| p.closed_loop_stable)
        .count()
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
        // Per row: one Hessenberg reduction, H on the grid (in parallel), the gains where a
        // closed-loop pole crosses the boundary, and two eigenvalue decompositions to anchor and
        // check the count (analysis::crossing); per point only the margins' rescaling.
        let ev = inner.evaluator();
        let h = ev.freq_responses(&freqs, 0, 0);
        let gains: Vec<f64> = kss.iter().map(|ks| ks / l.area).collect();
        let stable = crossing::stable_along(
            &ev,
            &freqs,
            &h,
            &gains,
            &|k| l.close_outer(&inner, k * l.area),
            STABILITY_TOL,
        );
        // H(f) memoised over the row: the unwrap and phase-crossover refinements ask for the
        // same frequencies at every K_s (the phase of −k·H does not depend on k > 0).
        let memo = std::cell::RefCell::new(std::collections::HashMap::<u64, Complex<f64>>::new());
        let h_at = |f: f64| {
            if let Some(&z) = memo.borrow().get(&f.to_bits()) {
                return z;
            }
            let z = ev.freq_response(f, 0, 0);
            memo.borrow_mut().insert(f.to_bits(), z);
            z
        };
        let row = kss
            .iter()
            .zip(stable.stable)
            .map(|(&ks, closed_loop_stable)| {
                let margins = l.margins_of(&h_at, &h, ks, &freqs);
                MapPoint {
                    kp,
                    ks,
                    phase_margin_deg: margins.phase_margin_deg,
                    gain_margin_db: margins.gain_margin_db,
                    crossover_hz: margins.crossover_hz,
                    closed_loop_stable,
                }
            })
            .collect();
        let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress(d as f64 / kps.len().max(1) as f64);
        row
    })
    .collect()
}

/// The rows of a map one shard computed (`stability --shard K/N`: the rows `i` of the `K_p` grid
/// with `i mod N = K`), with what [`assemble_map`] and the figure need. Written as TOML, which
/// keeps NaN and ±∞ and prints every float so that it reads back to the same bits.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MapPart {
    /// This shard, `0..count`.
    pub shard: usize,
    /// Number of shards.
    pub count: usize,
    /// What the shard's job read and was asked (`merge` refuses parts that differ).
    pub provenance: crate::scenario::provenance::Provenance,
    /// The whole `K_p` grid [V/Pa].
    pub kps: Vec<f64>,
    /// The whole `K_s` grid [N/m].
    pub kss: Vec<f64>,
    /// The controller's own `(K_p [V/Pa], K_s [N/m])`, marked on the figure.
    pub operating_point: (f64, f64),
    /// Rig or scenario the map is of.
    pub source: String,
    /// Whether the controller is sampled (else continuous).
    pub sampled: bool,
    /// This shard's rows with their index in the `K_p` grid.
    pub rows: Vec<(usize, Vec<MapPoint>)>,
}

/// The indices of the `K_p` rows of shard `shard` of `count`.
pub fn shard_rows(n_rows: usize, shard: usize, count: usize) -> Vec<usize> {
    (0..n_rows).filter(|i| i % count.max(1) == shard).collect()
}

/// The whole map from its shards' parts: all from one map (same grids, operating point, source,
/// timing, shard count), every shard `0..N` exactly once, every row present. The rows are the
/// ones an unsharded [`phase_margin_map`] computes (each row depends on its `K_p` only).
pub fn assemble_map(parts: &[MapPart]) -> Result<Vec<Vec<MapPoint>>, String> {
    let first = parts.first().ok_or("no map parts")?;
    let n = first.count;
    let mut seen = vec![false; n];
    let mut rows: Vec<Option<Vec<MapPoint>>> = vec![None; first.kps.len()];
    for p in parts {
        let same = p.count == n
            && p.kps.len() == first.kps.len()
            && p.kps
                .iter()
                .zip(&first.kps)
                .all(|(a, b)| a.to_bits() == b.to_bits())
            && p.kss
                .iter()
                .map(|v| v.to_bits())
                .eq(first.kss.iter().map(|v| v.to_bits()))
            && p.source == first.source
            && p.sampled == first.sampled;
        if !same {
            return Err(format!(
                "shard {}/{} is from another map (grids, rig, timing or shard count differ)",
                p.shard, p.count
            ));
        }
        if p.shard >= n || std::mem::replace(&mut seen[p.shard], true) {
            return Err(format!(
                "shard {}/{n} is there twice or out of range",
                p.shard
            ));
        }
        for (i, row) in &p.rows {
            if let Some(slot) = rows.get_mut(*i) {
                *slot = Some(row.clone());
            }
        }
    }
    if let Some(k) = seen.iter().position(|s| !s) {
        return Err(format!("shard {k}/{n} is missing"));
    }
    rows.into_iter()
        .enumerate()
        .map(|(i, r)| r.ok_or_else(|| format!("no shard holds K_p row {i}")))
        .collect()
}

/// The phase-margin levels of the map figure \[deg\].
pub const MAP_LEVELS_DEG: [f64; 6] = [20.0, 40.0, 60.0, 70.0, 80.0, 85.0];

/// Bisection halvings per crossed grid edge of [`map_contours`] (the `stability` command's and
/// the reproduction's): the points lie within `2⁻²⁰` of a cell of the located crossing, far
/// below a pixel, at 20 evaluations per crossed edge.
pub const MAP_HALVINGS: usize = 20;

/// The stability boundary and the phase-margin iso-lines of a map, located on its grid edges
/// (coordinates `(K_p [V/Pa], K_s [N/m])`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MapContours {
    /// Where a closed-loop pole crosses the stability boundary; its regions are the unstable
    /// part of the map.
    pub boundary: Contour,
    /// Per level \[deg\], the phase margin's iso-line where the closed loop is stable (and where
    /// the margin jumps past the level).
    pub iso: Vec<(f64, Contour)>,
}

impl MapContours {
    /// Evaluations of the closed loop the refinement took (besides the map's own).
    pub fn evaluations(&self) -> usize {
        self.boundary.evaluations + self.iso.iter().map(|(_, c)| c.evaluations).sum::<usize>()
    }
}

/// Values on a map's grid, rows along `K_p`.
type Grid = Vec<Vec<f64>>;

/// The grid and the node fields of `map`: `K_p`, `K_s`, stability, phase margin (undefined only
/// without a gain crossover: unstable nodes keep theirs, so that a margin falling through a
/// level just before the boundary is still bracketed).
fn map_nodes(map: &[Vec<MapPoint>]) -> (Vec<f64>, Vec<f64>, Vec<Vec<bool>>, Grid) {
    let kps = map.iter().filter_map(|r| r.first()).map(|p| p.kp).collect();
    let kss = map
        .first()
        .map(|r| r.iter().map(|p| p.ks).collect())
        .unwrap_or_default();
    let stable = map
        .iter()
        .map(|r| r.iter().map(|p| p.closed_loop_stable).collect())
        .collect();
    let pm = map
        .iter()
        .map(|r| r.iter().map(|p| p.phase_margin_deg).collect())
        .collect();
    (kps, kss, stable, pm)
}

/// The boundary and the `levels` \[deg\] iso-lines of `map` (from [`phase_margin_map`] of `l`
/// with `timing`), each crossed edge bisected `halvings` times (0: linear interpolation of the
/// node values, no evaluations; what `merge` draws without the rig). `progress` gets the
/// fraction done.
///
/// # Errors
/// [`ContourError`] if `map` is not a grid (rows of different lengths, non-increasing gains).
pub fn map_contours(
    l: &StiffnessLoop,
    map: &[Vec<MapPoint>],
    timing: Timing,
    levels: &[f64],
    halvings: usize,
    progress: &(dyn Fn(f64) + Sync),
) -> Result<MapContours, ContourError> {
    let freqs = l.default_grid(timing);
    let is_stable = |kp: f64, ks: f64| l.closed(kp, ks, timing).is_stable(STABILITY_TOL);
    // Memoised: the levels a margin jumps past bisect the same edge through the same points,
    // and an edge along K_s keeps its row's inner loop and H.
    type Row = std::sync::Arc<(super::lti::FreqEvaluator, Vec<Complex<f64>>)>;
    let rows = std::sync::Mutex::new(HashMap::<u64, Row>::new());
    let memo = std::sync::Mutex::new(HashMap::<(u64, u64), f64>::new());
    let margin = |kp: f64, ks: f64| {
        let key = (kp.to_bits(), ks.to_bits());
        if let Some(v) = memo.lock().ok().and_then(|m| m.get(&key).copied()) {
            return v;
        }
        let cached = rows.lock().ok().and_then(|r| r.get(&key.0).cloned());
        let row = cached.unwrap_or_else(|| {
            let ev = l.inner(kp, timing).evaluator();
            let h = ev.freq_responses(&freqs, 0, 0);
            let row: Row = std::sync::Arc::new((ev, h));
            if let Ok(mut r) = rows.lock() {
                r.insert(key.0, row.clone());
            }
            row
        });
        let v = l.margins_with(&row.0, &row.1, ks, &freqs).phase_margin_deg;
        if let Ok(mut m) = memo.lock() {
            m.insert(key, v);
        }
        v
    };
    contours_with(map, levels, halvings, (&is_stable, &margin), progress)
}

/// [`map_contours`] without the loop: linear interpolation of the grid's node values (`merge`
/// has the shards' grids, not the rig).
///
/// # Errors
/// As [`map_contours`].
pub fn map_contours_unrefined(
    map: &[Vec<MapPoint>],
    levels: &[f64],
) -> Result<MapContours, ContourError> {
    let never = |_: f64, _: f64| f64::NAN;
    contours_with(map, levels, 0, (&|_, _| false, &never), &|_| {})
}

/// The stability field and the margin field.
type Fields<'a> = (
    &'a (dyn Fn(f64, f64) -> bool + Sync),
    &'a (dyn Fn(f64, f64) -> f64 + Sync),
);

fn contours_with(
    map: &[Vec<MapPoint>],
    levels: &[f64],
    halvings: usize,
    (is_stable, margin): Fields,
    progress: &(dyn Fn(f64) + Sync),
) -> Result<MapContours, ContourError> {
    let (kps, kss, stable, pm) = map_nodes(map);
    let parts = (levels.len() + 1) as f64;
    let stage = |k: usize| move |f: f64| progress((k as f64 + f) / parts);
    let first = stage(0);
    let boundary = boundary_contour(
        &kps,
        &kss,
        &stable,
        is_stable,
        Refine {
            halvings,
            progress: &first,
            accept: None,
        },
    )?;
    let iso = levels
        .iter()
        .enumerate()
        .map(|(k, &level)| {
            let report = stage(k + 1);
            let refine = Refine {
                halvings,
                progress: &report,
                accept: (halvings > 0).then_some(is_stable),
            };
            // Without refinement, the map's own rule: margins only at stable nodes.
            let nodes = if halvings == 0 {
                stable_margin_grid(map)
            } else {
                pm.clone()
            };
            level_contour(&kps, &kss, &nodes, margin, level, refine).map(|c| (level, c))
        })
        .collect::<Result<_, _>>()?;
    Ok(MapContours { boundary, iso })
}
