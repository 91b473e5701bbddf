//! The geometry under a contour map, without drawing: iso-line segments by marching squares,
//! the grid's consistency checks, cell extents and the connected pieces of a set of segments.

use super::{ContourPlot, Segment};
use std::collections::HashMap;
/// Marching squares: the segments of the iso-line `z = level`, each as `(start, end)` in data
/// coordinates.
///
/// `z[i][j]` is the value at `(xs[i], ys[j])`. In every grid cell whose four corner values are
/// finite, the crossing points on the cell edges are found by linear interpolation between the
/// corner values (a corner counts as "above" when `z ≥ level`); ambiguous saddle cells are
/// resolved with the mean of the four corners. Cells touching a non-finite value contribute
/// nothing. Ragged input never panics: only the part where `xs`, `ys` and `z` are consistent is
/// used. A crossing on an edge shared by two cells is computed identically in both, so the
/// segments of one line meet exactly (bit for bit) at their endpoints.
pub fn iso_segments(
    xs: &[f64],
    ys: &[f64],
    z: &[Vec<f64>],
    level: f64,
) -> Vec<((f64, f64), (f64, f64))> {
    let mut out = Vec::new();
    if !level.is_finite() {
        return out;
    }
    // Crossing on the edge from corner `a` to corner `b` (always from the lower to the higher
    // grid index, so both cells sharing the edge get the same bits).
    let cross = |pa: (f64, f64), za: f64, pb: (f64, f64), zb: f64| {
        let t = (level - za) / (zb - za);
        (pa.0 + t * (pb.0 - pa.0), pa.1 + t * (pb.1 - pa.1))
    };
    let above = |v: f64| v >= level;
    let nx = xs.len().min(z.len());
    for i in 0..nx.saturating_sub(1) {
        let (r0, r1) = (&z[i], &z[i + 1]);
        let ny = ys.len().min(r0.len()).min(r1.len());
        for j in 0..ny.saturating_sub(1) {
            let (x0, x1, y0, y1) = (xs[i], xs[i + 1], ys[j], ys[j + 1]);
            let (z00, z10, z01, z11) = (r0[j], r1[j], r0[j + 1], r1[j + 1]);
            if ![x0, x1, y0, y1, z00, z10, z01, z11]
                .iter()
                .all(|v| v.is_finite())
            {
                continue;
            }
            let (a00, a10, a01, a11) = (above(z00), above(z10), above(z01), above(z11));
            let bottom = (a00 != a10).then(|| cross((x0, y0), z00, (x1, y0), z10));
            let right = (a10 != a11).then(|| cross((x1, y0), z10, (x1, y1), z11));
            let top = (a01 != a11).then(|| cross((x0, y1), z01, (x1, y1), z11));
            let left = (a00 != a01).then(|| cross((x0, y0), z00, (x0, y1), z01));
            match (bottom, right, top, left) {
                (Some(b), Some(r), Some(t), Some(l)) => {
                    // Saddle: corners 00 and 11 on one side, 10 and 01 on the other.
                    let centre = 0.25 * (z00 + z10 + z01 + z11);
                    if above(centre) == a00 {
                        // 00 and 11 are connected through the centre: cut off 10 and 01.
                        out.push((b, r));
                        out.push((t, l));
                    } else {
                        // 10 and 01 are connected: cut off 00 and 11.
                        out.push((b, l));
                        out.push((r, t));
                    }
                }
                edges => {
                    let mut pts = [edges.0, edges.1, edges.2, edges.3].into_iter().flatten();
                    if let (Some(p), Some(q)) = (pts.next(), pts.next()) {
                        out.push((p, q));
                    }
                }
            }
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Rendering infrastructure
// ---------------------------------------------------------------------------------------------

pub(super) fn validate_axis(name: &str, v: &[f64]) -> Result<(), String> {
    if v.len() < 2 {
        return Err(format!("{name} needs at least 2 values, got {}", v.len()));
    }
    if let Some(k) = v.iter().position(|a| !a.is_finite()) {
        return Err(format!("{name}[{k}] = {} is not finite", v[k]));
    }
    if let Some(k) = v.windows(2).position(|w| w[1] <= w[0]) {
        return Err(format!(
            "{name} is not strictly increasing at index {}",
            k + 1
        ));
    }
    Ok(())
}

pub(super) fn validate_grid(plot: &ContourPlot) -> Result<(), String> {
    validate_axis("xs", &plot.xs)?;
    validate_axis("ys", &plot.ys)?;
    let (nx, ny) = (plot.xs.len(), plot.ys.len());
    if plot.z.len() != nx {
        return Err(format!(
            "z has {} rows, expected xs.len() = {nx}",
            plot.z.len()
        ));
    }
    if let Some(i) = plot.z.iter().position(|r| r.len() != ny) {
        return Err(format!(
            "z[{i}] has {} values, expected ys.len() = {ny}",
            plot.z[i].len()
        ));
    }
    if !plot.stable.is_empty() {
        if plot.stable.len() != nx {
            return Err(format!(
                "stable has {} rows, expected xs.len() = {nx} (or none)",
                plot.stable.len()
            ));
        }
        if let Some(i) = plot.stable.iter().position(|r| r.len() != ny) {
            return Err(format!(
                "stable[{i}] has {} values, expected ys.len() = {ny}",
                plot.stable[i].len()
            ));
        }
    }
    let (x0, x1) = (plot.xs[0], plot.xs[nx - 1]);
    let (y0, y1) = (plot.ys[0], plot.ys[ny - 1]);
    if !((x1 - x0).is_finite() && (y1 - y0).is_finite()) {
        return Err("the grid extent overflows f64".into());
    }
    Ok(())
}

/// Extent of the node-centred cell of grid point `k`: halfway to the neighbours, clamped to the
/// grid.
pub(super) fn cell_extent(v: &[f64], k: usize) -> (f64, f64) {
    let lo = if k == 0 {
        v[0]
    } else {
        0.5 * (v[k - 1] + v[k])
    };
    let hi = if k + 1 == v.len() {
        v[k]
    } else {
        0.5 * (v[k] + v[k + 1])
    };
    (lo, hi)
}

/// Connected components of a set of segments (segments sharing an endpoint bit for bit).
pub(super) fn components(segs: &[Segment]) -> Vec<Vec<usize>> {
    pub(super) fn find(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let mut parent: Vec<usize> = (0..segs.len()).collect();
    let mut seen: HashMap<(u64, u64), usize> = HashMap::new();
    for (i, (a, b)) in segs.iter().enumerate() {
        for p in [a, b] {
            let key = (p.0.to_bits(), p.1.to_bits());
            match seen.get(&key) {
                Some(&j) => {
                    let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
                    parent[ri] = rj;
                }
                None => {
                    seen.insert(key, i);
                }
            }
        }
    }
    let mut groups: HashMap<usize, Vec<usize>> = HashMap::new();
    for i in 0..segs.len() {
        let r = find(&mut parent, i);
        groups.entry(r).or_default().push(i);
    }
    let mut out: Vec<Vec<usize>> = groups.into_values().collect();
    out.sort_by_key(|g| g[0]);
    out
}
