//! Contour lines of a scalar field over a rectilinear parameter grid (e.g. `(K_p, K_s)`), located
//! by bisection along the grid edges and joined into polylines by marching squares. No plotting:
//! a figure draws the [`Contour`]'s polylines and region polygons as they are.
//!
//! # Method
//! The field is known at the grid nodes (a map already evaluated there). Every node is on one
//! side of the contour: `f ≥ level` or `f < level` for a level line ([`level_contour`]), inside
//! or outside for a predicate such as "the closed loop is stable" ([`boundary_contour`]); a
//! non-finite value is undefined. On every grid edge whose two end nodes are defined and on
//! different sides, the crossing is found by [`crate::numeric::bisect`] on the edge parameter
//! `t ∈ [0, 1]` with a fixed count `n` of halvings ([`Refine::halvings`]): `n` evaluations of the
//! field per edge, a final bracket of `2⁻ⁿ` of the edge. A level line's point is the secant
//! (linear interpolation of `f − level`) inside that bracket, a predicate's is its midpoint;
//! either way it lies within `2⁻ⁿ·|edge|` of a true sign change of `f − level` (within half of
//! that for a predicate).
//!
//! A level field need not be continuous (a phase margin is undefined where no gain crossover
//! exists and jumps where a new crossover appears). The bisection tells a continuous crossing
//! from a jump: a continuous field changes across the final bracket by about `2⁻ⁿ` of its change
//! along the edge, a jump by a finite amount. An edge is refused ([`Contour::refused`]) when the
//! final bracket's change exceeds [`continuity_ratio`]`(n) = 2^(−n/2)` of the edge's, or when any
//! evaluation on it is undefined; a cell with a refused edge draws nothing, as a cell with an
//! undefined corner does, so a contour is never drawn along a jump or through an undefined gap. Where both crossed edges of a cell are jumps, the
//! jump points are joined into polylines of their own ([`Contour::jumps`]): the place where the
//! field skips over the level.
//!
//! Each cell (corners `00, 10, 11, 01`) joins its edge points (marching squares): two crossed
//! edges give one segment. A saddle cell (diagonal corners on the same side, all four edges
//! crossed) is resolved by one more evaluation at the cell centre: the two corners on the
//! centre's side are connected through it and the segments cut off the other two. Every edge
//! point is computed once and shared by its two cells, so the segments join exactly into
//! polylines ([`Contour::lines`]; closed ones end on their first point). The same cut gives, per
//! cell, the polygon of the part below the level / outside the predicate
//! ([`Contour::regions`]), which tiles that region without gaps (the shading under a boundary).
//!
//! Evaluations of the field run in parallel (rayon, cargo feature `parallel`; sequential without
//! it), so the field must be `Sync`.
//!
//! # Limitations
//! Only sign changes between grid nodes are seen: a contour that leaves and re-enters a cell
//! through one edge (two crossings on an edge, a closed curve smaller than a cell) is missed, as
//! in any grid contouring; bisection finds one of several crossings on an edge. The grid must be
//! fine enough that each cell holds at most a saddle.

use crate::numeric::{bisect, Stop};
#[cfg(feature = "parallel")]
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};

/// A point `(x, y)` in the grid's coordinates.
pub type Point = (f64, f64);

/// How the crossing on a grid edge is located.
#[derive(Clone, Copy)]
pub struct Refine<'a> {
    /// Bisection halvings per crossed edge (one field evaluation each; the point lies within
    /// `2⁻ⁿ` of the edge length of a sign change). 0: linear interpolation of the node values
    /// (a predicate: the edge midpoint), no evaluations.
    pub halvings: usize,
    /// Called with the fraction of crossed edges done (from worker threads).
    pub progress: &'a (dyn Fn(f64) + Sync),
    /// A level line's crossings are kept only where this holds (one evaluation per crossing;
    /// e.g. iso-lines of a margin only where the closed loop is stable); the others are refused
    /// as undefined. `None`: all kept.
    pub accept: Option<&'a (dyn Fn(f64, f64) -> bool + Sync)>,
}

impl Refine<'_> {
    /// `halvings` halvings per edge, no progress reporting.
    pub fn halvings(halvings: usize) -> Refine<'static> {
        Refine {
            halvings,
            progress: &|_| {},
            accept: None,
        }
    }
}

/// The largest relative change of a level field across the final bracket `(lo, hi)` of `n`
/// halvings, `|f(hi) − f(lo)| / |f(b) − f(a)|`, for the crossing to count as continuous:
/// `2^(−n/2)`. A field with a bounded slope gives about `2⁻ⁿ` times its local-to-mean slope
/// ratio, a jump a ratio of order one; the square root leaves a factor `2^(n/2)` (1024 at
/// `n = 20`) for a slope steeper at the crossing than on average along the edge.
pub fn continuity_ratio(halvings: usize) -> f64 {
    0.5f64.powf(halvings as f64 / 2.0)
}

/// Why a contour cannot be computed.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ContourError {
    /// An axis has fewer than two values, a non-finite value or is not strictly increasing.
    #[error("contour grid: {axis} {reason}")]
    Axis {
        /// `"xs"` or `"ys"`.
        axis: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The node values do not have the grid's shape.
    #[error("contour grid: node values have {rows} rows (row {row}: {len} values), expected {nx} × {ny}")]
    Shape {
        /// Rows given.
        rows: usize,
        /// The first row of the wrong length (or `rows` if the row count is wrong).
        row: usize,
        /// Its length.
        len: usize,
        /// Expected rows (`xs.len()`).
        nx: usize,
        /// Expected values per row (`ys.len()`).
        ny: usize,
    },
}

/// One contour: polylines, the region below it, and what it cost.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Contour {
    /// Polylines in the grid's coordinates, each through the edge points of consecutive cells;
    /// a closed one ends on its first point.
    pub lines: Vec<Vec<Point>>,
    /// Per cell, the polygon of the part below the level (a predicate: outside), corners in
    /// counter-clockwise order; together they tile that region of the defined cells.
    pub regions: Vec<Vec<Point>>,
    /// Where the field jumps across the level instead of crossing it (edges refused as not
    /// continuous, their final brackets' midpoints), joined cell by cell as [`Self::lines`]:
    /// a level the field skips over has these and no lines there.
    pub jumps: Vec<Vec<Point>>,
    /// Evaluations of the field (bisection steps and saddle centres; the nodes are given).
    pub evaluations: usize,
    /// Crossed edges refused as not continuous (a jump or an undefined value on the edge).
    pub refused: usize,
}

/// The contour `f = level` of `field`, whose values at the nodes `(xs[i], ys[j])` are
/// `nodes[i][j]` (non-finite: undefined). See the module doc.
///
/// # Errors
/// [`ContourError`] if the axes or the node values' shape are bad.
pub fn level_contour(
    xs: &[f64],
    ys: &[f64],
    nodes: &[Vec<f64>],
    field: &(dyn Fn(f64, f64) -> f64 + Sync),
    level: f64,
    refine: Refine,
) -> Result<Contour, ContourError> {
    check_grid(xs, ys, nodes)?;
    let side = |v: f64| (v.is_finite() && level.is_finite()).then_some(v >= level);
    let sides: Vec<Vec<Option<bool>>> = nodes
        .iter()
        .map(|r| r.iter().map(|&v| side(v)).collect())
        .collect();
    let n = refine.halvings;
    let checks = AtomicUsize::new(0);
    let locate = |(a, fa): (Point, f64), (b, fb): (Point, f64)| -> Found {
        if n == 0 {
            return Found::Crossing((level - fa) / (fb - fa));
        }
        let above = fa >= level;
        let undefined = std::cell::Cell::new(false);
        let ends = std::cell::Cell::new((fa, fb));
        let (lo, hi) = bisect(
            0.0,
            1.0,
            |t| {
                let v = field(a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
                undefined.set(undefined.get() || !v.is_finite());
                let same = v.is_finite() && (v >= level) == above;
                let (l, h) = ends.get();
                ends.set(if same { (v, h) } else { (l, v) });
                same
            },
            Stop::Halvings(n),
        );
        let (fl, fh) = ends.get();
        if undefined.get() {
            Found::Undefined
        } else if (fh - fl).abs() > continuity_ratio(n) * (fb - fa).abs() {
            Found::Jump(0.5 * (lo + hi))
        } else {
            let t = lo + (hi - lo) * ((level - fl) / (fh - fl)).clamp(0.0, 1.0);
            let p = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
            match refine.accept {
                Some(ok)
                    if !{
                        checks.fetch_add(1, Ordering::Relaxed);
                        ok(p.0, p.1)
                    } =>
                {
                    Found::Undefined
                }
                _ => Found::Crossing(t),
            }
        }
    };
    let centre = |p: Point, corners: [f64; 4]| {
        let v = if n == 0 { f64::NAN } else { field(p.0, p.1) };
        let v = if v.is_finite() {
            v
        } else {
            corners.iter().sum::<f64>() / 4.0
        };
        v >= level
    };
    let mut c = contour_with(xs, ys, &sides, nodes, &locate, &centre, n, refine.progress);
    c.evaluations += checks.load(Ordering::Relaxed);
    Ok(c)
}

/// The boundary of the region where `inside` holds, whose values at the nodes are
/// `nodes[i][j]`; [`Contour::regions`] is the outside. See the module doc.
///
/// # Errors
/// [`ContourError`] if the axes or the node values' shape are bad.
pub fn boundary_contour(
    xs: &[f64],
    ys: &[f64],
    nodes: &[Vec<bool>],
    inside: &(dyn Fn(f64, f64) -> bool + Sync),
    refine: Refine,
) -> Result<Contour, ContourError> {
    let values: Vec<Vec<f64>> = nodes
        .iter()
        .map(|r| r.iter().map(|&s| if s { 1.0 } else { 0.0 }).collect())
        .collect();
    check_grid(xs, ys, &values)?;
    let sides: Vec<Vec<Option<bool>>> = nodes
        .iter()
        .map(|r| r.iter().map(|&s| Some(s)).collect())
        .collect();
    let n = refine.halvings;
    let locate = |(a, fa): (Point, f64), (b, _): (Point, f64)| -> Found {
        let start = fa > 0.5;
        let (lo, hi) = bisect(
            0.0,
            1.0,
            |t| inside(a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)) == start,
            Stop::Halvings(n),
        );
        Found::Crossing(0.5 * (lo + hi))
    };
    let centre = |p: Point, _: [f64; 4]| n == 0 || inside(p.0, p.1);
    Ok(contour_with(
        xs,
        ys,
        &sides,
        &values,
        &locate,
        &centre,
        n,
        refine.progress,
    ))
}

/// The field sampled on the grid, `z[i][j] = field(xs[i], ys[j])`, in parallel.
pub fn sample(xs: &[f64], ys: &[f64], field: &(dyn Fn(f64, f64) -> f64 + Sync)) -> Vec<Vec<f64>> {
    #[cfg(feature = "parallel")]
    let rows = xs.par_iter();
    #[cfg(not(feature = "parallel"))]
    let rows = xs.iter();
    rows.map(|&x| ys.iter().map(|&y| field(x, y)).collect())
        .collect()
}

fn check_grid(xs: &[f64], ys: &[f64], nodes: &[Vec<f64>]) -> Result<(), ContourError> {
    for (axis, v) in [("xs", xs), ("ys", ys)] {
        let reason = if v.len() < 2 {
            Some(format!("has {} values, needs at least 2", v.len()))
        } else if let Some(k) = v.iter().position(|a| !a.is_finite()) {
            Some(format!("[{k}] = {} is not finite", v[k]))
        } else {
            v.windows(2)
                .position(|w| w[1] <= w[0])
                .map(|k| format!("is not strictly increasing at index {}", k + 1))
        };
        if let Some(reason) = reason {
            return Err(ContourError::Axis { axis, reason });
        }
    }
    let (nx, ny) = (xs.len(), ys.len());
    let bad = if nodes.len() != nx {
        Some((nodes.len(), nodes.first().map_or(0, Vec::len)))
    } else {
        nodes
            .iter()
            .position(|r| r.len() != ny)
            .map(|i| (i, nodes[i].len()))
    };
    match bad {
        Some((row, len)) => Err(ContourError::Shape {
            rows: nodes.len(),
            row,
            len,
            nx,
            ny,
        }),
        None => Ok(()),
    }
}

/// A grid edge: from node `(i, j)` along x (`dir = 0`, to `(i + 1, j)`) or y (`dir = 1`, to
/// `(i, j + 1)`).
type Edge = (usize, usize, u8);

/// What the bisection found on a crossed edge, at the edge parameter `t ∈ [0, 1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Found {
    /// A continuous crossing.
    Crossing(f64),
    /// A jump of the field across the level (the final bracket's midpoint).
    Jump(f64),
    /// An undefined value on the edge.
    Undefined,
}

/// A crossed edge's point in the grid's coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Cut {
    /// A continuous crossing.
    At(Point),
    /// A jump across the level.
    Jump(Point),
    /// Undefined on the edge.
    Undefined,
}

/// Edge locator: what lies on the edge from `(a, f(a))` to `(b, f(b))`.
type Locate<'a> = dyn Fn((Point, f64), (Point, f64)) -> Found + Sync + 'a;

/// Saddle resolver: the side of the cell centre `p` (`corners`: the corner values).
type Centre<'a> = dyn Fn(Point, [f64; 4]) -> bool + Sync + 'a;

#[expect(
    clippy::too_many_arguments,
    reason = "the shared core of the two public contour kinds, private"
)]
fn contour_with(
    xs: &[f64],
    ys: &[f64],
    sides: &[Vec<Option<bool>>],
    values: &[Vec<f64>],
    locate: &Locate,
    centre: &Centre,
    halvings: usize,
    progress: &(dyn Fn(f64) + Sync),
) -> Contour {
    let (nx, ny) = (xs.len(), ys.len());
    let node = |i: usize, j: usize| (xs[i], ys[j]);
    let end = |(i, j, d): Edge| if d == 0 { (i + 1, j) } else { (i, j + 1) };
    let crossed: Vec<Edge> = (0..nx)
        .flat_map(|i| (0..ny).flat_map(move |j| [(i, j, 0u8), (i, j, 1u8)]))
        .filter(|&e| {
            let (i2, j2) = end(e);
            i2 < nx && j2 < ny && {
                let (a, b) = (sides[e.0][e.1], sides[i2][j2]);
                a.is_some() && b.is_some() && a != b
            }
        })
        .collect();
    let done = AtomicUsize::new(0);
    let total = crossed.len().max(1) as f64;
    let cut = |&e: &Edge| {
        let (i2, j2) = end(e);
        let (a, b) = (node(e.0, e.1), node(i2, j2));
        let at = |t: f64| (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
        let c = match locate((a, values[e.0][e.1]), (b, values[i2][j2])) {
            Found::Crossing(t) => Cut::At(at(t)),
            Found::Jump(t) => Cut::Jump(at(t)),
            Found::Undefined => Cut::Undefined,
        };
        progress((done.fetch_add(1, Ordering::Relaxed) + 1) as f64 / total);
        (e, c)
    };
    #[cfg(feature = "parallel")]
    let cuts: HashMap<Edge, Cut> = crossed.par_iter().map(cut).collect();
    #[cfg(not(feature = "parallel"))]
    let cuts: HashMap<Edge, Cut> = crossed.iter().map(cut).collect();
    let refused = cuts.values().filter(|c| !matches!(c, Cut::At(_))).count();
    let cells = march::Cells {
        sides,
        values,
        cuts: &cuts,
        node: &node,
    };
    let saddles: Vec<(usize, usize)> = (0..nx.saturating_sub(1))
        .flat_map(|i| (0..ny.saturating_sub(1)).map(move |j| (i, j)))
        .filter(|&(i, j)| cells.is_saddle(i, j))
        .collect();
    let resolve = |&(i, j): &(usize, usize)| {
        let p = (0.5 * (xs[i] + xs[i + 1]), 0.5 * (ys[j] + ys[j + 1]));
        ((i, j), centre(p, cells.corner_values(i, j)))
    };
    #[cfg(feature = "parallel")]
    let centres: HashMap<(usize, usize), bool> = saddles.par_iter().map(resolve).collect();
    #[cfg(not(feature = "parallel"))]
    let centres: HashMap<(usize, usize), bool> = saddles.iter().map(resolve).collect();
    let pieces = cells.march(nx, ny, &centres);
    let evaluations = if halvings == 0 {
        0
    } else {
        crossed.len() * halvings + saddles.len()
    };
    Contour {
        lines: march::join(&pieces.segments, &|e| match cuts.get(e) {
            Some(Cut::At(p)) => Some(*p),
            _ => None,
        }),
        jumps: march::join(&pieces.jumps, &|e| match cuts.get(e) {
            Some(Cut::Jump(p)) => Some(*p),
            _ => None,
        }),
        regions: pieces.regions,
        evaluations,
        refused,
    }
}

mod march;
