//! Marching squares over located edge points: per cell its segments (as pairs of crossed edges)
//! and the polygon of its part below the level, and the segments joined into polylines (see the
//! [parent module](super)).

use super::{Cut, Edge, Point};
use std::collections::HashMap;

/// The grid's node sides, values and located edge points.
pub(super) struct Cells<'a> {
    /// Side of each node (`None`: undefined).
    pub(super) sides: &'a [Vec<Option<bool>>],
    /// Value of each node (for a saddle's fallback).
    pub(super) values: &'a [Vec<f64>],
    /// What lies on each crossed edge.
    pub(super) cuts: &'a HashMap<Edge, Cut>,
    /// The coordinates of node `(i, j)`.
    pub(super) node: &'a (dyn Fn(usize, usize) -> Point + Sync),
}

/// The corners of cell `(i, j)` counter-clockwise from `(i, j)`.
fn corners(i: usize, j: usize) -> [(usize, usize); 4] {
    [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)]
}

/// The edges of cell `(i, j)`: edge `k` runs between corners `k` and `k + 1`.
fn edges(i: usize, j: usize) -> [Edge; 4] {
    [(i, j, 0), (i + 1, j, 1), (i, j + 1, 0), (i, j, 1)]
}

/// Cells' segments (pairs of crossed edges), polygons below the level and jump segments.
#[derive(Default)]
pub(super) struct Pieces {
    /// Segments of the contour, as the two crossed edges they join.
    pub(super) segments: Vec<(Edge, Edge)>,
    /// Polygons below the level.
    pub(super) regions: Vec<Vec<Point>>,
    /// Segments joining two jump edges of a cell.
    pub(super) jumps: Vec<(Edge, Edge)>,
}

impl Cells<'_> {
    fn corner_sides(&self, i: usize, j: usize) -> Option<[bool; 4]> {
        let c = corners(i, j);
        Some([
            self.sides[c[0].0][c[0].1]?,
            self.sides[c[1].0][c[1].1]?,
            self.sides[c[2].0][c[2].1]?,
            self.sides[c[3].0][c[3].1]?,
        ])
    }

    /// The values at the corners of cell `(i, j)`.
    pub(super) fn corner_values(&self, i: usize, j: usize) -> [f64; 4] {
        corners(i, j).map(|(a, b)| self.values[a][b])
    }

    fn cut(&self, e: Edge) -> Option<Point> {
        match self.cuts.get(&e) {
            Some(Cut::At(p)) => Some(*p),
            _ => None,
        }
    }

    fn is_jump(&self, e: Edge) -> bool {
        matches!(self.cuts.get(&e), Some(Cut::Jump(_)))
    }

    /// Whether cell `(i, j)` is a saddle whose four edge points are all located (the only cells
    /// whose centre is evaluated).
    pub(super) fn is_saddle(&self, i: usize, j: usize) -> bool {
        self.corner_sides(i, j)
            .is_some_and(|s| s[0] == s[2] && s[1] == s[3] && s[0] != s[1])
            && edges(i, j).iter().all(|&e| self.cut(e).is_some())
    }

    /// The segments and polygons of every cell, in cell order (`centres`: the side of each
    /// saddle cell's centre).
    pub(super) fn march(
        &self,
        nx: usize,
        ny: usize,
        centres: &HashMap<(usize, usize), bool>,
    ) -> Pieces {
        let mut out = Pieces::default();
        for i in 0..nx.saturating_sub(1) {
            for j in 0..ny.saturating_sub(1) {
                self.cell(i, j, centres.get(&(i, j)).copied(), &mut out);
            }
        }
        out
    }

    /// One cell's pieces into `out`: none if a corner is undefined or a crossed edge refused
    /// (a jump segment if both its crossed edges are jumps).
    fn cell(&self, i: usize, j: usize, centre: Option<bool>, out: &mut Pieces) -> Option<()> {
        let s = self.corner_sides(i, j)?;
        let es = edges(i, j);
        let crossed: Vec<usize> = (0..4).filter(|&k| s[k] != s[(k + 1) % 4]).collect();
        if let [a, b] = crossed[..] {
            if self.is_jump(es[a]) && self.is_jump(es[b]) {
                out.jumps.push((es[a], es[b]));
                return None;
            }
        }
        let mut cut = [None; 4];
        for &k in &crossed {
            cut[k] = Some(self.cut(es[k])?);
        }
        let corner = |k: usize| {
            let (a, b) = corners(i, j)[k];
            (self.node)(a, b)
        };
        // The cell's boundary counter-clockwise: corners below the level and edge points.
        let ring = || {
            (0..4).flat_map(move |k| {
                let c = (!s[k]).then(|| corner(k));
                [c, cut[k]].into_iter().flatten()
            })
        };
        match crossed.len() {
            0 => {
                if !s[0] {
                    out.regions.push(ring().collect());
                }
            }
            2 => {
                out.segments.push((es[crossed[0]], es[crossed[1]]));
                out.regions.push(ring().collect());
            }
            _ => {
                // Saddle: the two corners on the centre's side are connected through it.
                let c = centre?;
                let segs = if c == s[0] {
                    vec![(es[0], es[1]), (es[2], es[3])]
                } else {
                    vec![(es[3], es[0]), (es[1], es[2])]
                };
                if c {
                    // The corners below are cut off, each with its two edge points.
                    for k in (0..4).filter(|&k| !s[k]) {
                        out.regions
                            .push(vec![cut[(k + 3) % 4]?, corner(k), cut[k]?]);
                    }
                } else {
                    out.regions.push(ring().collect());
                }
                out.segments.extend(segs);
            }
        }
        Some(())
    }
}

/// The segments (pairs of crossed edges) joined into polylines through the shared edges' points:
/// open lines from their free ends first, then the closed ones; in the segments' order, so the
/// result does not depend on hashing.
pub(super) fn join(
    segments: &[(Edge, Edge)],
    point: &dyn Fn(&Edge) -> Option<Point>,
) -> Vec<Vec<Point>> {
    let mut at: HashMap<Edge, Vec<usize>> = HashMap::new();
    for (k, &(a, b)) in segments.iter().enumerate() {
        at.entry(a).or_default().push(k);
        at.entry(b).or_default().push(k);
    }
    let mut used = vec![false; segments.len()];
    let mut lines = Vec::new();
    let walk = |start: Edge, first: usize, used: &mut Vec<bool>| {
        let mut line: Vec<Point> = point(&start).into_iter().collect();
        let (mut edge, mut seg) = (start, first);
        loop {
            used[seg] = true;
            let (a, b) = segments[seg];
            edge = if a == edge { b } else { a };
            line.extend(point(&edge));
            match at[&edge].iter().find(|&&s| !used[s]) {
                Some(&s) => seg = s,
                None => break,
            }
        }
        line
    };
    for k in 0..segments.len() {
        for e in [segments[k].0, segments[k].1] {
            if !used[k] && at[&e].len() == 1 {
                lines.push(walk(e, k, &mut used));
            }
        }
    }
    for k in 0..segments.len() {
        if !used[k] {
            lines.push(walk(segments[k].0, k, &mut used));
        }
    }
    lines
}
