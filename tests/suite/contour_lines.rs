//! Contours located on grid edges (`analysis::contour`): on fields with known contours (a
//! hyperbola, a circle, a saddle, a jump) and on the 5 m rig's stability map, where the boundary
//! points must carry a closed-loop pole on the imaginary axis and the iso-line points the
//! level's phase margin (each checked by an independent eigenvalue decomposition or analysis).

use pneumatic_teleop::analysis::contour::{
    boundary_contour, level_contour, Contour, Point, Refine,
};
use pneumatic_teleop::analysis::map::{linspace, map_contours, phase_margin_map};
use pneumatic_teleop::analysis::{self, Timing};
use pneumatic_teleop::scenario::Scenario;
use std::path::Path;

/// Halvings of the analytic tests: points within 2⁻²⁰ of an edge of a sign change.
const N: usize = 20;

fn grid(nx: usize, ny: usize) -> (Vec<f64>, Vec<f64>) {
    (linspace(0.5, 6.0, nx), linspace(0.2, 6.0, ny))
}

fn nodes(xs: &[f64], ys: &[f64], f: impl Fn(f64, f64) -> f64) -> Vec<Vec<f64>> {
    xs.iter()
        .map(|&x| ys.iter().map(|&y| f(x, y)).collect())
        .collect()
}

/// Every consecutive pair of points of `line` lies in one cell (no gap): their distance is at
/// most a cell's diagonal.
fn connected(line: &[Point], hx: f64, hy: f64) -> bool {
    line.windows(2)
        .all(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1) <= hx.hypot(hy) * (1.0 + 1e-12))
}

#[test]
fn a_hyperbola_is_one_connected_polyline_on_the_exact_curve() {
    // f = x·y, level 6: the hyperbola y = 6/x crosses the grid from its top edge to its right
    // edge, one open line. Each point lies within 2⁻ᴺ·h of an exact sign change along its edge
    // (the secant inside the final bracket only makes it closer), so |x·y − 6|/|∇(x·y)| ≤ 2⁻ᴺ·h
    // to first order; the bound allows twice that.
    let (xs, ys) = grid(12, 10);
    let (hx, hy) = (xs[1] - xs[0], ys[1] - ys[0]);
    let f = |x: f64, y: f64| x * y;
    let c = level_contour(&xs, &ys, &nodes(&xs, &ys, f), &f, 6.0, Refine::halvings(N)).unwrap();
    assert_eq!(c.lines.len(), 1, "one line: {:?}", c.lines.len());
    assert_eq!(c.refused, 0);
    let line = &c.lines[0];
    assert!(line.len() > 10 && connected(line, hx, hy));
    let tol = 2.0 * 0.5f64.powi(N as i32) * hx.max(hy);
    for &(x, y) in line {
        let dist = (x * y - 6.0).abs() / x.hypot(y);
        assert!(dist <= tol, "({x}, {y}): {dist:e} > {tol:e}");
    }
    // It ends on the grid's border (top and right), not inside.
    let on_border = |p: &Point| (p.1 - 6.0).abs() < 1e-12 || (p.0 - 6.0).abs() < 1e-12;
    assert!(on_border(&line[0]) && on_border(line.last().unwrap()));
    // Cost: N evaluations per crossed edge, one point per crossed edge.
    assert_eq!(c.evaluations, N * line.len());
}

#[test]
fn a_circle_is_one_closed_polyline_and_its_regions_tile_the_disc() {
    // f = (x − 3)² + (y − 3)², level 2²: a closed line of radius 2 within 2⁻ᴺ·h of the circle
    // (|√f − 2| ≤ 2·2⁻ᴺ·h, the factor 2 as above). The regions below the level are the polygon
    // inscribed in the circle through those points: its area falls short of π·r² by the
    // circular segments, each at most (2/3)·chord·sagitta with chord ≤ √2·h and sagitta ≤
    // chord²/(8r), in all at most π·h²/3 (perimeter 2πr).
    let (xs, ys) = (linspace(0.5, 5.5, 21), linspace(0.5, 5.5, 17));
    let (hx, hy) = (xs[1] - xs[0], ys[1] - ys[0]);
    let f = |x: f64, y: f64| (x - 3.0).powi(2) + (y - 3.0).powi(2);
    let c = level_contour(&xs, &ys, &nodes(&xs, &ys, f), &f, 4.0, Refine::halvings(N)).unwrap();
    assert_eq!(c.lines.len(), 1);
    let line = &c.lines[0];
    assert_eq!(line.first(), line.last(), "closed");
    assert!(connected(line, hx, hy));
    let tol = 2.0 * 0.5f64.powi(N as i32) * hx.max(hy);
    for &(x, y) in line {
        let d = ((x - 3.0).hypot(y - 3.0) - 2.0).abs();
        assert!(d <= tol, "({x}, {y}): {d:e}");
    }
    let area: f64 = c.regions.iter().map(|p| shoelace(p)).sum();
    let exact = std::f64::consts::PI * 4.0;
    let h = hx.max(hy);
    assert!(
        area < exact && exact - area <= std::f64::consts::PI * h * h / 3.0,
        "area {area} vs {exact}"
    );
}

/// Signed area of a polygon (counter-clockwise positive).
fn shoelace(p: &[Point]) -> f64 {
    let n = p.len();
    0.5 * (0..n)
        .map(|k| p[k].0 * p[(k + 1) % n].1 - p[(k + 1) % n].0 * p[k].1)
        .sum::<f64>()
}

#[test]
fn a_saddle_cell_is_resolved_by_its_centre() {
    // f = x·y on the one cell [−1, 1]²: corners 00 and 11 at +1, 10 and 01 at −1, f(0, 0) = 0.
    // Level 0.25: the centre is below, so the corners below (10, 01) are connected and the two
    // lines are the branches x·y = 0.25 in the first and third quadrants; level −0.25: the
    // centre is above, the branches of the second and fourth. One extra evaluation (the centre)
    // each; points on the branch within 2⁻ᴺ·h·|∇f| (h = 2, |∇f| ≤ √2 on the cell edges).
    let (xs, ys) = (vec![-1.0, 1.0], vec![-1.0, 1.0]);
    let f = |x: f64, y: f64| x * y;
    let z = nodes(&xs, &ys, f);
    for (level, sign) in [(0.25, 1.0), (-0.25, -1.0)] {
        let c = level_contour(&xs, &ys, &z, &f, level, Refine::halvings(N)).unwrap();
        assert_eq!(c.lines.len(), 2, "level {level}");
        assert_eq!(c.evaluations, 4 * N + 1);
        let tol = 2.0 * 0.5f64.powi(N as i32) * 2.0 * 2f64.sqrt();
        let mut quadrants: Vec<(bool, bool)> = Vec::new();
        for line in &c.lines {
            assert_eq!(line.len(), 2);
            for &(x, y) in line {
                assert!((x * y - level).abs() <= tol, "level {level}: ({x}, {y})");
                assert!(x * y * sign > 0.0);
            }
            quadrants.push((line[0].0 > 0.0, line[0].1 > 0.0));
        }
        assert_ne!(quadrants[0], quadrants[1], "one line per branch");
        // The regions below the level: both cut-off corners (centre above) or the band between
        // the branches (centre below); either way their area is the cell's minus the two
        // corner pieces, the same for both levels by symmetry of f under x → −x.
        let below: f64 = c.regions.iter().map(|p| shoelace(p)).sum();
        assert!(below > 0.0 && below < 4.0);
    }
}

#[test]
fn a_jump_past_the_level_is_refused_and_located_apart() {
    // f = y − 2 ± 1 (−1 below y = 2 + 0.1·x, +1 above): f jumps from about −1 to +1 across that
    // line and never takes the value 0 there. The level 0 must give no line (every crossed
    // edge refused as a jump) and a jump line within 2⁻ᴺ of a cell of y = 2 + 0.1·x.
    let (xs, ys) = grid(9, 8);
    let hy = ys[1] - ys[0];
    let jump = |x: f64| 2.0 + 0.1 * x;
    let f = |x: f64, y: f64| {
        let d = y - jump(x);
        0.01 * d + if d > 0.0 { 1.0 } else { -1.0 }
    };
    let c: Contour =
        level_contour(&xs, &ys, &nodes(&xs, &ys, f), &f, 0.0, Refine::halvings(N)).unwrap();
    assert!(c.lines.is_empty());
    assert_eq!(c.jumps.len(), 1);
    assert_eq!(c.refused, c.jumps[0].len());
    // On a K_s edge the bracket is 2⁻ᴺ·hy; on a K_p edge the line's slope 0.1 turns a bracket of
    // 2⁻ᴺ·hx into 0.1·2⁻ᴺ·hx in y (hx < hy·1.3 here), both below 2⁻ᴺ·hy·1.3.
    for &(x, y) in &c.jumps[0] {
        assert!((y - jump(x)).abs() <= 1.3 * 0.5f64.powi(N as i32) * hy);
    }
    // The same field without the jump (0.01·d alone) crosses 0 on that line continuously.
    let g = |x: f64, y: f64| 0.01 * (y - jump(x));
    let c = level_contour(&xs, &ys, &nodes(&xs, &ys, g), &g, 0.0, Refine::halvings(N)).unwrap();
    assert_eq!((c.lines.len(), c.refused, c.jumps.len()), (1, 0, 0));
}

#[test]
fn a_predicate_boundary_and_bad_grids() {
    // The disc x² + y² < 9 as a predicate: its boundary within 2⁻⁽ᴺ⁺¹⁾·h of the circle r = 3
    // (the bracket's midpoint), the regions outside it.
    let (xs, ys) = grid(12, 12);
    let h = (xs[1] - xs[0]).max(ys[1] - ys[0]);
    let inside = |x: f64, y: f64| x * x + y * y < 9.0;
    let z: Vec<Vec<bool>> = xs
        .iter()
        .map(|&x| ys.iter().map(|&y| inside(x, y)).collect())
        .collect();
    let c = boundary_contour(&xs, &ys, &z, &inside, Refine::halvings(N)).unwrap();
    assert_eq!(c.lines.len(), 1);
    for &(x, y) in &c.lines[0] {
        assert!((x.hypot(y) - 3.0).abs() <= 0.5f64.powi(N as i32 + 1) * h * 1.01);
    }
    // Ragged or non-increasing grids are typed errors naming the axis or the shape.
    let e = boundary_contour(&xs, &ys, &z[1..], &inside, Refine::halvings(N)).unwrap_err();
    assert!(e.to_string().contains("node values"), "{e}");
    let e = boundary_contour(&[1.0, 1.0], &ys, &z, &inside, Refine::halvings(N)).unwrap_err();
    assert!(e.to_string().contains("xs"), "{e}");
}

fn rig() -> analysis::StiffnessLoop {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = "rig = \"../../urdf/teleop_5m.urdf\"\nduration = 1.0\n\n\
                [operator]\ndrive = \"hand_position\"\nprofile = { kind = \"hold\" }\n";
    let sc = Scenario::from_str(text, "test.toml", &root.join("assets/scenarios")).unwrap();
    analysis::stiffness_loop(&sc).unwrap()
}

/// The largest real part of the closed loop's poles [1/s] and their largest modulus.
fn max_re(l: &analysis::StiffnessLoop, kp: f64, ks: f64) -> (f64, f64) {
    let poles = l.closed(kp, ks, Timing::Continuous).poles();
    poles.iter().fold((f64::NEG_INFINITY, 0.0), |(re, m), p| {
        (re.max(p.re), f64::max(m, p.norm()))
    })
}

#[test]
fn the_rigs_boundary_carries_a_pole_on_the_axis_and_iso_points_their_margin() {
    let l = rig();
    let kps: Vec<f64> = linspace(0.5, 6.0, 8).iter().map(|v| v * 1e-5).collect();
    let kss: Vec<f64> = linspace(0.2, 6.0, 8).iter().map(|v| v * 1e3).collect();
    let (hkp, hks) = (kps[1] - kps[0], kss[1] - kss[0]);
    let map = phase_margin_map(&l, &kps, &kss, Timing::Continuous, &|_| {});
    let levels = [20.0, 40.0, 70.0, 80.0];
    let c = map_contours(&l, &map, Timing::Continuous, &levels, N, &|_| {}).unwrap();
    // Boundary: each point is within 2⁻⁽ᴺ⁺¹⁾ of a cell (along its edge, K_p or K_s) of a gain
    // where the largest real part changes sign, so |max Re λ| ≤ |∂/∂K_p|·δ_p + |∂/∂K_s|·δ_s
    // (the slopes by central differences over 10⁻⁴ of a cell; doubled), plus the stability
    // test's own margin 10⁻⁹·max|λ| and the eigenvalue solver's round-off n·ε·‖A‖_F (backward
    // stable QR: a perturbation of ε·‖A‖ per entry; here ≈ 1e-5 /s, against poles up to
    // 600 /s — a relative ks change of 10⁻¹² moves the computed Re λ by ~3e-6 /s).
    let points: Vec<Point> = c.boundary.lines.iter().flatten().copied().collect();
    assert!(points.len() >= 5, "{} boundary points", points.len());
    let delta = 0.5f64.powi(N as i32 + 1);
    for &(kp, ks) in &points {
        let (re, scale) = max_re(&l, kp, ks);
        let slope = |dp: f64, ds: f64| {
            (max_re(&l, kp + dp, ks + ds).0 - max_re(&l, kp - dp, ks - ds).0) / 2e-4
        };
        let (sp, ss) = (slope(1e-4 * hkp, 0.0), slope(0.0, 1e-4 * hks));
        let a = l.closed(kp, ks, Timing::Continuous).a;
        let eig = f64::EPSILON * a.norm() * a.nrows() as f64;
        let bound = 2.0 * (sp.abs() * delta + ss.abs() * delta) + 1e-9 * scale + eig;
        assert!(
            re.abs() <= bound,
            "({kp:e}, {ks}): max Re λ = {re:e}, bound {bound:e} (slopes {sp:e}, {ss:e} per cell)"
        );
    }
    // On this rig the margin never takes 20° or 40°: where the 15 Hz resonance of |L| rises
    // through 1 a new gain crossover appears and the margin jumps from about 66° to below −30°
    // (just inside the boundary). So those levels have no line, only jumps; across each jump
    // point (10⁻⁴ of a cell either side, diagonally, well beyond its 2⁻ᴺ bracket) a fresh
    // analysis sees the margin above 60° on one side and below 0° on the other.
    let freqs = l.default_grid(Timing::Continuous);
    let pm = |kp: f64, ks: f64| {
        l.analyse(kp, ks, Timing::Continuous, &freqs)
            .margins
            .phase_margin_deg
    };
    for (level, contour) in &c.iso[..2] {
        assert!(contour.lines.is_empty(), "{level}°: a line");
        let jumps: Vec<Point> = contour.jumps.iter().flatten().copied().collect();
        assert!(jumps.len() >= 5, "{level}°: {} jump points", jumps.len());
        for &(kp, ks) in &jumps {
            let (lo, hi) = (
                pm(kp - 1e-4 * hkp, ks - 1e-4 * hks),
                pm(kp + 1e-4 * hkp, ks + 1e-4 * hks),
            );
            assert!(lo > 60.0 && hi < 0.0, "{level}°: {lo}° → {hi}°");
        }
    }
    // The 70° and 80° lines exist: at each point a fresh analysis gives the level. The point is
    // within 2⁻ᴺ of a cell of the crossing and the margin changes by at most 100° over a cell
    // here, so |PM − level| ≤ 100°·2⁻²⁰ ≈ 1e-4°; 1e-3° leaves room for the margins' own
    // crossover refinement.
    for (level, contour) in &c.iso[2..] {
        let points: Vec<Point> = contour.lines.iter().flatten().copied().collect();
        assert!(points.len() >= 5, "{level}°: {} points", points.len());
        for &(kp, ks) in &points {
            let got = pm(kp, ks);
            assert!(
                (got - level).abs() <= 1e-3,
                "{level}° at ({kp:e}, {ks}): {got}°"
            );
            assert!(l.closed(kp, ks, Timing::Continuous).is_stable(1e-9));
        }
    }
}
