//! Unit tests of the parent module.

use super::clip::clip_segment;
use super::iso::components;
use super::style::PALETTE;
use super::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// A fresh path in the system temp dir (removed by [`TempPng`]'s drop).
struct TempPng(PathBuf);

impl TempPng {
    fn new(name: &str) -> Self {
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        TempPng(std::env::temp_dir().join(format!(
            "pneumatic_teleop_report_{}_{n}_{name}.png",
            std::process::id()
        )))
    }
}

impl Drop for TempPng {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// Decodes the PNG, checks its size, and returns the number of non-white pixels and whether
/// a pixel close to `color` exists.
fn inspect(path: &Path, size: (u32, u32), color: RGBColor) -> (usize, bool) {
    let bytes = std::fs::read(path).expect("PNG written");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    let mut reader = png::Decoder::new(std::io::Cursor::new(&bytes))
        .read_info()
        .expect("PNG header decodes");
    let mut rgb = vec![0; reader.output_buffer_size()];
    let frame = reader.next_frame(&mut rgb).expect("PNG decodes");
    assert_eq!((frame.width, frame.height), size);
    assert_eq!(
        (frame.color_type, frame.bit_depth),
        (png::ColorType::Rgb, png::BitDepth::Eight)
    );
    let pixels: Vec<[u8; 3]> = rgb[..frame.buffer_size()]
        .chunks_exact(3)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    let near = |p: &[u8; 3]| {
        p.iter()
            .zip([color.0, color.1, color.2])
            .all(|(&a, b)| (i32::from(a) - i32::from(b)).abs() <= 8)
    };
    let ink = pixels.iter().filter(|p| **p != [255, 255, 255]).count();
    (ink, pixels.iter().any(near))
}

fn linear_grid(n: usize, lo: f64, hi: f64) -> Vec<f64> {
    (0..n)
        .map(|k| lo + (hi - lo) * k as f64 / (n - 1) as f64)
        .collect()
}

fn field<T>(xs: &[f64], ys: &[f64], f: impl Fn(f64, f64) -> T) -> Vec<Vec<T>> {
    xs.iter()
        .map(|&x| ys.iter().map(|&y| f(x, y)).collect())
        .collect()
}

#[test]
fn iso_segments_of_a_linear_field_lie_on_the_line() {
    // Non-uniform grid, so that the test does not rely on symmetric spacing.
    let xs: Vec<f64> = (0..15).map(|k| (k as f64 * 0.1).powf(1.3)).collect();
    let ys: Vec<f64> = (0..11).map(|k| -0.5 + 0.13 * k as f64).collect();
    let z = field(&xs, &ys, |x, y| x + y);
    for level in [0.0, 0.731, 1.5, 2.2] {
        let segs = iso_segments(&xs, &ys, &z, level);
        assert!(!segs.is_empty(), "level {level}");
        for (a, b) in segs {
            for p in [a, b] {
                assert!(
                    (p.0 + p.1 - level).abs() <= 1e-12,
                    "{p:?} off x + y = {level}"
                );
                assert!(p.0 >= xs[0] && p.0 <= xs[14] && p.1 >= ys[0] && p.1 <= ys[10]);
            }
        }
    }
    // Outside the range of z there is no iso-line.
    let zmax = xs[14] + ys[10];
    assert!(iso_segments(&xs, &ys, &z, zmax + 0.01).is_empty());
    assert!(iso_segments(&xs, &ys, &z, xs[0] + ys[0] - 0.01).is_empty());
    assert!(iso_segments(&xs, &ys, &z, f64::NAN).is_empty());
}

#[test]
fn iso_segments_of_a_paraboloid_approximate_the_circle() {
    // z = x² + y², level r². Along a cell edge z is a parabola with second derivative 2, so
    // its linear interpolant over an edge of length h overestimates z by
    // (x − x_a)(x_b − x) ≤ h²/4. At an interpolated crossing p the interpolant is `r²`, hence
    // r² − |p|² ∈ [0, h²/4] and r − |p| ∈ [0, h²/(4r)]: the endpoints lie on or just inside
    // the circle, by at most h²/(4r) (≈ 9e-4 here).
    let h = 0.05;
    let xs = linear_grid(41, -1.0, 1.0);
    let ys = linear_grid(41, -1.0, 1.0);
    let z = field(&xs, &ys, |x, y| x * x + y * y);
    let r: f64 = 0.7;
    let tol = h * h / (4.0 * r);
    let segs = iso_segments(&xs, &ys, &z, r * r);
    assert!(segs.len() > 40);
    let mut perimeter = 0.0;
    for (a, b) in &segs {
        for p in [a, b] {
            let rho = p.0.hypot(p.1);
            assert!(
                r - rho >= -1e-12 && r - rho <= tol,
                "|p| = {rho}, r = {r}, tol = {tol}"
            );
        }
        perimeter += (b.0 - a.0).hypot(b.1 - a.1);
    }
    // The segments form one closed inscribed polygon.
    assert!((perimeter - 2.0 * std::f64::consts::PI * r).abs() < 0.01 * r);
    assert_eq!(components(&segs).len(), 1);
}

#[test]
fn iso_segments_resolve_saddles_and_skip_undefined_cells() {
    let xs = [0.0, 1.0];
    let ys = [0.0, 1.0];
    // Corners 00 and 11 high, 10 and 01 low; centre mean 0.5 ≥ 0.5: 00–11 connected.
    let z = vec![vec![1.0, 0.0], vec![0.0, 1.0]];
    let segs = iso_segments(&xs, &ys, &z, 0.5);
    assert_eq!(segs.len(), 2);
    let expected = [((0.5, 0.0), (1.0, 0.5)), ((0.5, 1.0), (0.0, 0.5))];
    assert_eq!(segs, expected);
    // A NaN corner removes the cell; ragged rows do not panic.
    let z = vec![vec![1.0, f64::NAN], vec![0.0, 1.0]];
    assert!(iso_segments(&xs, &ys, &z, 0.5).is_empty());
    let ragged = vec![vec![1.0, 0.0], vec![0.0]];
    assert!(iso_segments(&xs, &ys, &ragged, 0.5).is_empty());
    assert!(iso_segments(&xs, &[], &z, 0.5).is_empty());
}

fn sample_plot() -> LinePlot {
    let t = linear_grid(200, 0.0, 2.0);
    LinePlot {
        title: "Positions".into(),
        x_label: "t [s]".into(),
        y_label: "x [mm]".into(),
        series: vec![
            Series::new(
                "master",
                t.iter().map(|&t| (t, 10.0 * (3.0 * t).sin())).collect(),
            ),
            Series::dashed(
                "slave",
                t.iter()
                    .map(|&t| (t, 9.0 * (3.0 * t - 0.3).sin()))
                    .collect(),
            ),
        ],
        ..Default::default()
    }
}

#[test]
fn line_plot_writes_a_decodable_png() {
    let out = TempPng::new("line");
    line_plot(&out.0, &sample_plot(), (900, 600)).unwrap();
    let (ink, has_blue) = inspect(&out.0, (900, 600), PALETTE[0]);
    assert!(ink > 5_000, "only {ink} non-white pixels");
    assert!(has_blue, "first series colour not found");
}

#[test]
fn panels_write_a_decodable_png_with_log_axes() {
    let out = TempPng::new("bode");
    let w: Vec<f64> = (0..300)
        .map(|k| 10f64.powf(-1.0 + 4.0 * k as f64 / 299.0))
        .collect();
    let mag = LinePlot {
        title: "Bode".into(),
        x_label: String::new(),
        y_label: "|G| [dB]".into(),
        series: vec![Series::new(
            "G",
            w.iter()
                .map(|&w| (w, -20.0 * (1.0 + w * w / 100.0).sqrt().log10()))
                .collect(),
        )],
        log_x: true,
        ..Default::default()
    };
    let phase = LinePlot {
        title: String::new(),
        x_label: "ω [rad/s]".into(),
        y_label: "∠G [°]".into(),
        series: vec![Series::new(
            "G",
            w.iter()
                .map(|&w| (w, -(w / 10.0).atan().to_degrees()))
                .collect(),
        )],
        log_x: true,
        ..Default::default()
    };
    let gain = LinePlot {
        y_label: "|G|".into(),
        series: vec![Series::new(
            "",
            w.iter().map(|&w| (w, 1.0 / (1.0 + w))).collect(),
        )],
        log_x: true,
        log_y: true,
        ..Default::default()
    };
    panels(&out.0, &[mag, phase, gain], (900, 900)).unwrap();
    let (ink, has_blue) = inspect(&out.0, (900, 900), PALETTE[0]);
    assert!(ink > 5_000 && has_blue);
}

fn sample_contour() -> ContourPlot {
    let xs = linear_grid(61, 0.0, 3.0);
    let ys = linear_grid(41, 0.0, 2.0);
    // A margin-like field that decreases with the product and is undefined near zero.
    let z = field(&xs, &ys, |x, y| {
        if x + y < 0.15 {
            f64::NAN
        } else {
            90.0 - 25.0 * x * y
        }
    });
    let stable = field(&xs, &ys, |x, y| x * y < 2.5);
    ContourPlot {
        title: "Phase margin".into(),
        x_label: "K_p [N/m]".into(),
        y_label: "K_s [-]".into(),
        xs,
        ys,
        z,
        levels: vec![30.0, 45.0, 60.0],
        level_unit: "°".into(),
        stable,
        marker: Some((1.0, 0.8, "nominal".into())),
        extra: vec![Series::dashed(
            "K_p·K_s = 1",
            (1..100)
                .map(|k| k as f64 * 0.05)
                .map(|x| (x, 1.0 / x))
                .collect(),
        )],
        located: None,
    }
}

#[test]
fn contour_plot_writes_a_decodable_png() {
    let out = TempPng::new("contour");
    contour_plot(&out.0, &sample_contour(), (900, 600)).unwrap();
    let (ink, has_shade) = inspect(&out.0, (900, 600), UNSTABLE_FILL);
    assert!(ink > 5_000 && has_shade);
}

#[test]
fn bad_data_gives_errors_not_panics() {
    let out = TempPng::new("nan");
    // NaN and inf inside a series: skipped, the plot is written.
    let mut plot = sample_plot();
    plot.series[0].points[50] = (f64::NAN, 1.0);
    plot.series[0].points[51] = (1.0, f64::INFINITY);
    plot.series[1].points = vec![(f64::NAN, f64::NAN)];
    line_plot(&out.0, &plot, (900, 600)).unwrap();
    // All points NaN, or no series at all: an error naming the file.
    plot.series[0].points = vec![(f64::NAN, 0.0); 3];
    let err = line_plot(&out.0, &plot, (900, 600)).unwrap_err();
    assert!(matches!(err, PlotError::NoData { .. }), "{err}");
    assert!(err.to_string().contains(&*out.0.to_string_lossy()));
    assert!(matches!(
        line_plot(&out.0, &LinePlot::default(), (900, 600)),
        Err(PlotError::NoData { .. })
    ));
    assert!(matches!(
        panels(&out.0, &[], (900, 600)),
        Err(PlotError::NoData { .. })
    ));
    // Only non-positive values on a log axis.
    let log = LinePlot {
        series: vec![Series::new("", vec![(0.0, 1.0), (-1.0, 2.0)])],
        log_x: true,
        ..Default::default()
    };
    assert!(matches!(
        line_plot(&out.0, &log, (900, 600)),
        Err(PlotError::NoData { .. })
    ));
    // A single point and a constant series: degenerate ranges are widened.
    let single = LinePlot {
        series: vec![Series::new("one", vec![(1.0, 5.0)])],
        ..Default::default()
    };
    line_plot(&out.0, &single, (900, 600)).unwrap();
    // Overflowing ranges, bad sizes, unwritable paths.
    let huge = LinePlot {
        series: vec![Series::new("", vec![(0.0, -1e308), (1.0, 1e308)])],
        ..Default::default()
    };
    assert!(matches!(
        line_plot(&out.0, &huge, (900, 600)),
        Err(PlotError::InvalidData { .. })
    ));
    assert!(matches!(
        line_plot(&out.0, &sample_plot(), (0, 600)),
        Err(PlotError::InvalidSize { .. })
    ));
    let missing = std::env::temp_dir()
        .join("pneumatic_teleop_no_such_dir_4711")
        .join("x.png");
    let err = line_plot(&missing, &sample_plot(), (900, 600)).unwrap_err();
    assert!(matches!(err, PlotError::Write { .. }), "{err}");
    assert!(err.to_string().contains("no_such_dir_4711"));

    // Contour: an all-NaN field is an empty but valid map; a bad grid is an error.
    let mut c = sample_contour();
    c.z = field(&c.xs, &c.ys, |_, _| f64::NAN);
    c.marker = Some((f64::NAN, 1.0, "lost".into()));
    c.extra[0].points.push((f64::INFINITY, 0.5));
    contour_plot(&out.0, &c, (900, 600)).unwrap();
    c.z.pop();
    assert!(matches!(
        contour_plot(&out.0, &c, (900, 600)),
        Err(PlotError::InvalidData { .. })
    ));
    let mut c = sample_contour();
    c.xs[3] = c.xs[2];
    assert!(matches!(
        contour_plot(&out.0, &c, (900, 600)),
        Err(PlotError::InvalidData { .. })
    ));
}

#[test]
fn tick_labels_are_compact() {
    assert_eq!(fmt_tick(0.30000000000000004, 1.0), "0.3");
    assert_eq!(fmt_tick(5.551115123125783e-17, 1.0), "0");
    assert_eq!(fmt_tick(100_010.0, 20.0), "100010");
    assert_eq!(fmt_tick(2e6, 1e7), "2e6");
    assert_eq!(fmt_tick(1.2e6, 1e6), "1.2e6");
    assert_eq!(fmt_num(0.001), "0.001");
    assert_eq!(fmt_num(1e-4), "1e-4");
    assert_eq!(fmt_num(60.0), "60");
}

#[test]
fn clipping_keeps_the_inside_part() {
    let r = (0.0, 0.0, 1.0, 1.0);
    assert_eq!(
        clip_segment((-1.0, 0.5), (2.0, 0.5), r),
        Some(((0.0, 0.5), (1.0, 0.5)))
    );
    assert_eq!(clip_segment((2.0, 2.0), (3.0, 3.0), r), None);
    let runs = clip_polyline(&[(0.5, 0.5), (0.6, 0.6), (2.0, 0.6), (0.7, 0.7)], r);
    assert_eq!(runs.len(), 2);
    assert_eq!(runs[0], vec![(0.5, 0.5), (0.6, 0.6), (1.0, 0.6)]);
}
