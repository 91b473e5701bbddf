//! One hand trajectory in world space for a multi-axis rig (`[hand_path]`, issue 15).
//!
//! The operator holds one handle; its displacement from where it starts, `d(t)` \[m\] in world
//! coordinates, moves every channel's master hand at once. With `a_c` the world axis (unit) of
//! channel `c`'s master joint and `x_c0` its starting coordinate \[m\], channel `c`'s hand
//! position is
//! ```text
//! x_h,c(t) = x_c0 + a_c·d(t),     ẋ_h,c(t) = a_c·ḋ(t)
//! ```
//! which places the handle exactly at `start + d(t)` when the master axes are mutually
//! orthogonal (a Cartesian master, like the shipped gantries); the runner refuses non-orthogonal
//! axes with a typed error (a general master needs its inverse kinematics). The component of
//! `d` along no master axis is not felt.
//!
//! Paths (`kind`):
//! - `line`: `d` goes linearly from 0 to `to` \[m\] over `[start, start + duration]` \[s\];
//! - `circle`: the handle runs on the circle through its start point with centre
//!   `start + centre` \[m\], in the plane normal to `normal` (default +z, right-handed), at
//!   `frequency` \[Hz\], from `start` \[s\] for `turns` turns (default: to the end of the run):
//!   `d(t) = c − R_n(ω·(t − start))·c`, `c` the centre offset with its component along `n`
//!   removed;
//! - `table`: `points = [[t, dx, dy, dz], …]` \[s, m\], piecewise linear, strictly increasing
//!   `t`, constant outside.

use crate::rig::gate;
use serde::Deserialize;

/// A world-space hand path (module docs). Displacements \[m\], times \[s\], frequency \[Hz\].
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum HandPath {
    /// Straight line from the start point to `start point + to`.
    Line {
        /// Displacement at the end of the line \[m\].
        to: [f64; 3],
        /// Start time \[s\].
        #[serde(default)]
        start: f64,
        /// Duration \[s\] (> 0).
        duration: f64,
    },
    /// Circle through the start point.
    Circle {
        /// Centre relative to the start point \[m\] (its part along `normal` is ignored).
        centre: [f64; 3],
        /// Normal of the circle's plane (default `[0, 0, 1]`); the motion is right-handed
        /// about it.
        normal: Option<[f64; 3]>,
        /// Revolutions per second \[Hz\] (> 0).
        frequency: f64,
        /// Start time \[s\].
        #[serde(default)]
        start: f64,
        /// Number of turns (> 0; default: until the run ends).
        turns: Option<f64>,
    },
    /// Piecewise-linear table of `[t, dx, dy, dz]` points.
    Table {
        /// The points \[s, m, m, m\].
        points: Vec<[f64; 4]>,
    },
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

fn unit(a: [f64; 3]) -> [f64; 3] {
    let n = dot(a, a).sqrt();
    scale(a, 1.0 / n)
}

impl HandPath {
    /// Displacement \[m\] and velocity [m/s] at `t` \[s\] (module docs).
    pub fn eval(&self, t: f64) -> ([f64; 3], [f64; 3]) {
        match self {
            HandPath::Line {
                to,
                start,
                duration,
            } => {
                if t <= *start {
                    ([0.0; 3], [0.0; 3])
                } else if t >= start + duration {
                    (*to, [0.0; 3])
                } else {
                    let s = (t - start) / duration;
                    (scale(*to, s), scale(*to, 1.0 / duration))
                }
            }
            HandPath::Circle {
                centre,
                normal,
                frequency,
                start,
                turns,
            } => {
                let n = unit(normal.unwrap_or([0.0, 0.0, 1.0]));
                let cn = dot(*centre, n);
                let c = [
                    centre[0] - cn * n[0],
                    centre[1] - cn * n[1],
                    centre[2] - cn * n[2],
                ];
                let w = 2.0 * std::f64::consts::PI * frequency;
                let end = turns.map_or(f64::INFINITY, |k| start + k / frequency);
                let (tau, moving) = if t <= *start {
                    (0.0, false)
                } else if t >= end {
                    (end - start, false)
                } else {
                    (t - start, true)
                };
                // r(θ) = −c rotated by θ about n (Rodrigues; −c ⟂ n): cos θ·(−c) + sin θ·n×(−c).
                let (s, co) = (w * tau).sin_cos();
                let nc = cross(n, c);
                let r = [
                    -co * c[0] - s * nc[0],
                    -co * c[1] - s * nc[1],
                    -co * c[2] - s * nc[2],
                ];
                let d = [c[0] + r[0], c[1] + r[1], c[2] + r[2]];
                let v = if moving {
                    [
                        w * (s * c[0] - co * nc[0]),
                        w * (s * c[1] - co * nc[1]),
                        w * (s * c[2] - co * nc[2]),
                    ]
                } else {
                    [0.0; 3]
                };
                (d, v)
            }
            HandPath::Table { points } => {
                let Some(first) = points.first() else {
                    return ([0.0; 3], [0.0; 3]);
                };
                let at = |p: &[f64; 4]| [p[1], p[2], p[3]];
                if t <= first[0] {
                    return (at(first), [0.0; 3]);
                }
                for w in points.windows(2) {
                    let (p, q) = (&w[0], &w[1]);
                    if t <= q[0] {
                        let k = 1.0 / (q[0] - p[0]);
                        let v = [(q[1] - p[1]) * k, (q[2] - p[2]) * k, (q[3] - p[3]) * k];
                        let dt = t - p[0];
                        return ([p[1] + v[0] * dt, p[2] + v[1] * dt, p[3] + v[2] * dt], v);
                    }
                }
                (at(&points[points.len() - 1]), [0.0; 3])
            }
        }
    }

    /// The hand coordinate \[m\] and rate [m/s] of a channel whose master axis is `axis` (unit,
    /// world) and starting coordinate `x0` \[m\]: `x0 + a·d(t)`, `a·ḋ(t)`.
    pub fn along(&self, axis: [f64; 3], x0: f64, t: f64) -> (f64, f64) {
        let (d, v) = self.eval(t);
        (x0 + dot(axis, d), dot(axis, v))
    }

    /// Checks finiteness, positions within the world's reach ([`gate::position`]), durations,
    /// frequency, normal and table ordering; returns the
    /// offending field and why.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        let finite3 = |name: &'static str, v: &[f64]| {
            if v.iter().all(|x| x.is_finite()) {
                Ok(())
            } else {
                Err((name, format!("{v:?} is not finite")))
            }
        };
        // Displacements of the hand [m]: within the world's reach (the numeric gate).
        let pos3 = |name: &'static str, v: &[f64]| {
            v.iter()
                .try_for_each(|x| gate::position(*x))
                .map_err(|m| (name, m))
        };
        let positive = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err((name, format!("{v} must be finite and > 0")))
            }
        };
        match self {
            HandPath::Line {
                to,
                start,
                duration,
            } => {
                pos3("to", to)?;
                finite3("start", &[*start])?;
                positive("duration", *duration)
            }
            HandPath::Circle {
                centre,
                normal,
                frequency,
                start,
                turns,
            } => {
                pos3("centre", centre)?;
                finite3("start", &[*start])?;
                positive("frequency", *frequency)?;
                if let Some(k) = turns {
                    positive("turns", *k)?;
                }
                let n = normal.unwrap_or([0.0, 0.0, 1.0]);
                finite3("normal", &n)?;
                if dot(n, n).sqrt() < 1e-9 {
                    return Err(("normal", "has zero length".into()));
                }
                let nu = unit(n);
                let cn = dot(*centre, nu);
                if dot(*centre, *centre) - cn * cn < 1e-18 {
                    return Err((
                        "centre",
                        "lies on the normal through the start point: the radius is zero".into(),
                    ));
                }
                Ok(())
            }
            HandPath::Table { points } => {
                if points.is_empty() {
                    return Err(("points", "table has no points".into()));
                }
                for p in points {
                    finite3("points", &p[..1])?;
                    pos3("points", &p[1..])?;
                }
                for w in points.windows(2) {
                    if w[1][0] <= w[0][0] {
                        return Err(("points", format!("times not increasing at t = {}", w[1][0])));
                    }
                }
                Ok(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_circle_starts_at_the_start_point_keeps_its_radius_and_its_velocity_is_the_derivative() {
        let p = HandPath::Circle {
            centre: [0.01, 0.0, 0.004],
            normal: None,
            frequency: 0.5,
            start: 0.2,
            turns: Some(1.0),
        };
        assert_eq!(p.eval(0.0), ([0.0; 3], [0.0; 3]));
        let (d0, _) = p.eval(0.2);
        assert!(d0.iter().all(|x| x.abs() < 1e-15), "{d0:?}");
        // Inside the one turn [0.2 s, 2.2 s) (at its ends the velocity jumps).
        for k in 0..50 {
            let t = 0.2 + 2.0 * (k as f64 + 0.5) / 50.0;
            let (d, v) = p.eval(t);
            // On the circle of radius 10 mm about (0.01, 0, ·), in the z = 0 plane.
            let r = ((d[0] - 0.01).powi(2) + d[1].powi(2)).sqrt();
            assert!((r - 0.01).abs() < 1e-15 && d[2] == 0.0, "{d:?}");
            // Speed ω·r, and the central difference of d (error ≈ ω³·r·h²/6 ≈ 3e-11).
            let h = 1e-6;
            let (a, b) = (p.eval(t - h).0, p.eval(t + h).0);
            for i in 0..3 {
                assert!(
                    ((b[i] - a[i]) / (2.0 * h) - v[i]).abs() < 1e-8,
                    "{t}: {v:?}"
                );
            }
        }
        // Counter-clockwise about +z: the start point sits at −c = (−r, 0) from the centre, so a
        // quarter turn later it sits at (0, −r) from it, d = c + (0, −r) = (r, −r).
        let (d, _) = p.eval(0.2 + 0.5);
        assert!(
            (d[0] - 0.01).abs() < 1e-12 && (d[1] + 0.01).abs() < 1e-12,
            "{d:?}"
        );
        // After its one turn it is back at the start and at rest.
        let (d, v) = p.eval(5.0);
        assert!(
            d.iter().all(|x| x.abs() < 1e-12) && v == [0.0; 3],
            "{d:?} {v:?}"
        );
    }

    #[test]
    fn line_and_table_interpolate_and_hold() {
        let l = HandPath::Line {
            to: [0.02, -0.01, 0.0],
            start: 1.0,
            duration: 2.0,
        };
        assert_eq!(l.eval(2.0), ([0.01, -0.005, 0.0], [0.01, -0.005, 0.0]));
        assert_eq!(l.eval(9.0).0, [0.02, -0.01, 0.0]);
        let t = HandPath::Table {
            points: vec![
                [0.0, 0.0, 0.0, 0.0],
                [1.0, 0.01, 0.02, 0.0],
                [3.0, 0.01, 0.0, 0.0],
            ],
        };
        assert_eq!(t.eval(0.5), ([0.005, 0.01, 0.0], [0.01, 0.02, 0.0]));
        assert_eq!(t.eval(2.0), ([0.01, 0.01, 0.0], [0.0, -0.01, 0.0]));
        assert_eq!(t.eval(4.0), ([0.01, 0.0, 0.0], [0.0; 3]));
        assert_eq!(t.along([0.0, 1.0, 0.0], 0.1, 0.5), (0.11, 0.02));
    }

    #[test]
    fn bad_paths_name_their_field() {
        let bad = [
            (
                HandPath::Line {
                    to: [0.0; 3],
                    start: 0.0,
                    duration: 0.0,
                },
                "duration",
            ),
            (
                HandPath::Circle {
                    centre: [0.0, 0.0, 0.01],
                    normal: None,
                    frequency: 1.0,
                    start: 0.0,
                    turns: None,
                },
                "centre",
            ),
            (
                HandPath::Circle {
                    centre: [0.01, 0.0, 0.0],
                    normal: Some([0.0; 3]),
                    frequency: 1.0,
                    start: 0.0,
                    turns: None,
                },
                "normal",
            ),
            (
                HandPath::Table {
                    points: vec![[1.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]],
                },
                "points",
            ),
        ];
        for (p, field) in bad {
            assert_eq!(p.check().unwrap_err().0, field, "{p:?}");
        }
    }
}
