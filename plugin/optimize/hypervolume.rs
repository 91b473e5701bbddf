//! The exact hypervolume indicator (Zitzler & Thiele 1998; Zitzler, Deb & Thiele 2000): the
//! Lebesgue measure of the region dominated by a set of points (minimisation) and bounded by a
//! reference point `r`, `HV = λ(⋃ₚ [p₁, r₁] × … × [p_d, r_d])`.
//!
//! Points not strictly better than `r` in every objective are dropped first (their box is
//! empty). In 2-D, after sorting by `f₁` ascending, a sweep adds one horizontal strip per point
//! that lowers the running minimum of `f₂`: `HV = Σ (r₁ − f₁ᵢ)·(y_prev − f₂ᵢ)`, `O(n log n)`.
//! In `d ≥ 3` dimensions, the hypervolume by slicing objectives (HSO; While, Hingston, Barone &
//! Huband, IEEE TEC 10(1), 2006): sorted by the last objective ascending, the slab between the
//! `k`-th and `(k+1)`-th values (the last slab up to `r_d`) has the `(d−1)`-dimensional
//! hypervolume of the first `k+1` points as its cross-section; `O(n² log n)` in 3-D.
//!
//! Dominated and duplicate points add nothing (their boxes are inside others'); the order of
//! the points does not matter (up to the rounding of the sums: the sweep order is a sort).
//!
//! # Limitations
//! Exponential in `d` (HSO is `O(n^{d−1})`): exact and fast for 2 and 3 objectives, usable for
//! 4 or 5 with small fronts. Non-finite coordinates are the caller's to avoid (a NaN point is
//! dropped by the strict comparison).

/// The hypervolume of `front` with respect to `reference` (module doc); 0 for an empty front.
/// Each point has `reference.len()` objectives (extra coordinates are ignored, a short point is
/// dropped).
pub fn hypervolume(front: &[Vec<f64>], reference: &[f64]) -> f64 {
    let d = reference.len();
    let inside: Vec<&[f64]> = front
        .iter()
        .filter(|p| p.len() >= d && p.iter().zip(reference).all(|(a, r)| a < r))
        .map(|p| &p[..d])
        .collect();
    if d == 0 || inside.is_empty() {
        return 0.0;
    }
    hso(inside, reference)
}

/// HSO on points that all strictly dominate `reference`.
fn hso(mut points: Vec<&[f64]>, reference: &[f64]) -> f64 {
    let d = reference.len();
    match d {
        1 => points
            .iter()
            .map(|p| reference[0] - p[0])
            .fold(0.0, f64::max),
        2 => {
            points.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
            let mut y = reference[1];
            let mut area = 0.0;
            for p in points {
                if p[1] < y {
                    area += (reference[0] - p[0]) * (y - p[1]);
                    y = p[1];
                }
            }
            area
        }
        _ => {
            let last = d - 1;
            points.sort_by(|a, b| a[last].total_cmp(&b[last]));
            let mut volume = 0.0;
            for k in 0..points.len() {
                let top = points.get(k + 1).map_or(reference[last], |p| p[last]);
                let height = top - points[k][last];
                if height > 0.0 {
                    let slice: Vec<&[f64]> = points[..=k].iter().map(|p| &p[..last]).collect();
                    volume += height * hso(slice, &reference[..last]);
                }
            }
            volume
        }
    }
}

#[cfg(test)]
mod tests {
    use super::hypervolume;

    /// One point (0.5, 0.25) against (1, 1): the box 0.5 × 0.75.
    #[test]
    fn one_box() {
        assert_eq!(hypervolume(&[vec![0.5, 0.25]], &[1.0, 1.0]), 0.375);
        assert_eq!(hypervolume(&[vec![1.0, 0.25]], &[1.0, 1.0]), 0.0);
        assert_eq!(hypervolume(&[], &[1.0, 1.0]), 0.0);
    }
}
