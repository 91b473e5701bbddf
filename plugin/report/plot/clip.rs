//! Clipping of polylines to a rectangle (data or pixel coordinates): the visible runs of a
//! curve and the length of a pixel polyline inside a box (where a legend hides least).

/// Length (pixels) of the part of a pixel polyline inside rectangle `r = (x0, y0, x1, y1)`;
/// a single point inside counts as 10 px.
pub(super) fn polyline_length_inside(run: &[(i32, i32)], r: (f64, f64, f64, f64)) -> f64 {
    let to_f = |p: (i32, i32)| (f64::from(p.0), f64::from(p.1));
    if let [p] = run {
        let (x, y) = to_f(*p);
        return if x >= r.0 && x <= r.2 && y >= r.1 && y <= r.3 {
            10.0
        } else {
            0.0
        };
    }
    run.windows(2)
        .filter_map(|w| clip_segment(to_f(w[0]), to_f(w[1]), r))
        .map(|(a, b)| (b.0 - a.0).hypot(b.1 - a.1))
        .sum()
}

/// Liang–Barsky clipping of segment `a`–`b` to the rectangle `(x0, y0, x1, y1)`.
pub(super) fn clip_segment(
    a: (f64, f64),
    b: (f64, f64),
    (x0, y0, x1, y1): (f64, f64, f64, f64),
) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - x0),
        (dx, x1 - a.0),
        (-dy, a.1 - y0),
        (dy, y1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    (t0 <= t1).then_some((
        (a.0 + t0 * dx, a.1 + t0 * dy),
        (a.0 + t1 * dx, a.1 + t1 * dy),
    ))
}

/// Clips a data polyline to a rectangle, also breaking it at non-finite points; returns the
/// visible runs.
pub(super) fn clip_polyline(
    points: &[(f64, f64)],
    r: (f64, f64, f64, f64),
) -> Vec<Vec<(f64, f64)>> {
    let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    let finite = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    for w in points.windows(2) {
        let clipped = if finite(&w[0]) && finite(&w[1]) {
            clip_segment(w[0], w[1], r)
        } else {
            None
        };
        match clipped {
            Some((a, b)) => {
                if current.last() != Some(&a) {
                    if current.len() > 1 {
                        runs.push(std::mem::take(&mut current));
                    }
                    current.clear();
                    current.push(a);
                }
                current.push(b);
            }
            None => {
                if current.len() > 1 {
                    runs.push(std::mem::take(&mut current));
                }
                current.clear();
            }
        }
    }
    if current.len() > 1 {
        runs.push(current);
    }
    runs
}
