//! The numeric gate: every number that reaches Rapier (which computes in `f32`, `Real = f32`)
//! passes one of these functions where it enters — the rig loader (`<origin>`, `<axis>`,
//! `<limit>`, masses, inertias, shape sizes), the scenario check (obstacle positions, sizes,
//! masses, mesh scale, offset and vertices, drive profiles, hand paths) and the overrides (the
//! hand's stiffness bound, `pneumatics::hand`). Each returns the violated bound in words; the
//! caller wraps it in its typed error naming the file and the key.
//!
//! # Why these bounds
//! - **Representable with margin** ([`MAX_MAGNITUDE`] = 1e30): `f32::MAX` ≈ 3.4e38; a value
//!   near it overflows to infinity as soon as Rapier multiplies it by anything above one
//!   (a mass by g, a stiffness by a displacement, a squared length in an inertia). 1e30 keeps
//!   eight decades for such products; every physical quantity of a rig is far below it.
//! - **The world's reach** ([`REACH`] = 1000 m, every position coordinate): an `f32` has a 24-bit
//!   significand, so its spacing at `|x|` is at most `|x|·2⁻²³`: 6.1e-5 m at 1 km (and 9.8e-4
//!   m at 10 km). Rapier's contacts work at the scale of its allowed penetration
//!   (`normalized_allowed_linear_error` = 1 mm at the default length unit of 1 m) and its
//!   prediction distance (2 mm), and the rig's strokes are 0.275 m resolved in
//!   micrometres. At 1 km a position is still resolved to 6 % of the allowed penetration;
//!   at 10 km the spacing equals it and contacts jitter by a whole tolerance. Beyond reach an
//!   obstacle is not "far away" but lost (at 1e39 m it is infinite in `f32`: the wall vanished
//!   and the slave passed through it).
//! - **Sizes** ([`MIN_SIZE`] = 0.1 mm to [`REACH`]): a box half-extent, radius or thickness
//!   below 0.1 mm is under a tenth of the allowed penetration: the contact solver cannot keep
//!   anything out of it (the tool tunnels through).
//! - **Masses** ([`MIN_MASS`] = 1 mg to [`MAX_MASS`] = 1e6 kg): Rapier stores inverse masses
//!   and forms `m·g`; the range keeps both, and mass ratios with the rig's 0.2 kg pistons,
//!   within seven decades, where its solver still converges.
//! - **Forces** ([`MAX_FORCE`] = 1e8 N): the largest force the rig can meet is a supply of
//!   [`MAX_PRESSURE`](crate::pneumatics::params::MAX_PRESSURE) = 1e8 Pa on a piston of 1 m²;
//!   a drive force (or a spring's `k·x`) above that is a typo, and `F·dt/m` stays far inside
//!   `f32` (1e8 N · 1 ms / 1 mg = 1e11 m/s, still finite).
//! - **Products Rapier forms**: a hand of stiffness `k_h` ≤
//!   [`MAX_HAND_STIFFNESS`] pulling over twice the
//!   reach gives at most `k_h·2·REACH` = 5e4 N/m · 2 km = 1e8 N = [`MAX_FORCE`]; the heaviest
//!   body weighs `m·g` ≤ 1e6 kg · 9.81 m/s² ≈ 1e7 N. Both are asserted at compile time.
//!
//! - **Angles** ([`MAX_ANGLE`] = 4π rad = 720°, every URDF `rpy` and obstacle yaw): an `f32`
//!   angle `θ` is resolved to `|θ|·2⁻²³`, 1.5e-6 rad at 4π — a lateral error of 1.5 µm at
//!   1 m lever and 1.5 mm (the allowed penetration) at the world's full [`REACH`]. Two turns
//!   either way admit both conventions (`[0, 2π)` and `(−π, π]`) and any unwrapped angle a
//!   person writes; an angle of 1e30 rad has no digit of its fraction of a turn left (its
//!   `f32` spacing is 1e23 rad), so the orientation Rapier sees is arbitrary.
//! - **Friction coefficients** ([`MAX_FRICTION`] = 10, every obstacle's `friction`): no
//!   engineering material pair exceeds μ ≈ 2–3 (clean metals in vacuum, rubber on rough
//!   ground); 10 leaves a factor of three for special surfaces (adhesive, interlocking), and
//!   `μ·F_n` ≤ 10·[`MAX_FORCE`] stays far inside `f32`.
//!
//! Gravity is not an input (−9.81 m/s² along z, fixed in code), so it needs no gate.
//!
//! Degenerate geometry ([`triangles`]): a mesh whose every triangle has zero area (in the
//! `f32` coordinates Rapier will see) is no surface at all, and is refused.

use crate::pneumatics::hand::MAX_HAND_STIFFNESS;
use crate::pneumatics::params::Bound;

/// Largest magnitude of any number that reaches Rapier (see the module doc).
pub const MAX_MAGNITUDE: f64 = 1e30;

/// Largest position coordinate \[m\] (see the module doc: the `f32` spacing at 1 km is 6.1e-5 m).
pub const REACH: f64 = 1e3;

/// Smallest size (half-extent, radius, thickness) of a solid \[m\].
pub const MIN_SIZE: f64 = 1e-4;

/// Smallest mass of a body \[kg\].
pub const MIN_MASS: f64 = 1e-6;

/// Largest mass of a body \[kg\].
pub const MAX_MASS: f64 = 1e6;

/// Largest force magnitude \[N\] of a drive, a disturbance or a product Rapier forms.
pub const MAX_FORCE: f64 = 1e8;

/// Largest angle magnitude \[rad\] (4π: two turns either way; see the module doc).
pub const MAX_ANGLE: f64 = 4.0 * std::f64::consts::PI;

/// Largest friction coefficient \[-\] (see the module doc: no engineering pair exceeds ~3).
pub const MAX_FRICTION: f64 = 10.0;

// The products: the hand's pull over twice the reach, and the heaviest body's weight.
const _: () = assert!(MAX_HAND_STIFFNESS * 2.0 * REACH <= MAX_FORCE);
const _: () = assert!(MAX_MASS * 9.81 <= MAX_FORCE);

/// The bound in words if `v` violates `b`.
fn within(v: f64, b: Bound, what: &str) -> Result<(), String> {
    if b.admits(v) {
        Ok(())
    } else {
        Err(format!("{v} {what} must be {}", b.describe()))
    }
}

/// Any number handed to Rapier: finite and `|v|` ≤ [`MAX_MAGNITUDE`].
pub fn scalar(v: f64) -> Result<(), String> {
    within(
        v,
        Bound::Closed(-MAX_MAGNITUDE, MAX_MAGNITUDE),
        "(Rapier computes in f32)",
    )
}

/// A strictly positive factor (a mesh scale, a density): in `(0, MAX_MAGNITUDE]`.
pub fn positive(v: f64) -> Result<(), String> {
    within(
        v,
        Bound::PositiveAtMost(MAX_MAGNITUDE),
        "(Rapier computes in f32)",
    )
}

/// A position coordinate \[m\]: within the world's reach, `|x|` ≤ [`REACH`].
pub fn position(x: f64) -> Result<(), String> {
    within(
        x,
        Bound::Closed(-REACH, REACH),
        "m (the world's reach in f32)",
    )
}

/// A size of a solid \[m\] (half-extent, radius, thickness): in `[MIN_SIZE, REACH]`.
pub fn size(x: f64) -> Result<(), String> {
    within(x, Bound::Closed(MIN_SIZE, REACH), "m (a solid's size)")
}

/// A body's mass \[kg\]: in `[MIN_MASS, MAX_MASS]`.
pub fn mass(m: f64) -> Result<(), String> {
    within(m, Bound::Closed(MIN_MASS, MAX_MASS), "kg (a body's mass)")
}

/// A force \[N\]: `|f|` ≤ [`MAX_FORCE`].
pub fn force(f: f64) -> Result<(), String> {
    within(f, Bound::Closed(-MAX_FORCE, MAX_FORCE), "N (a force)")
}

/// An angle \[rad\]: `|θ|` ≤ [`MAX_ANGLE`] (the `f32` spacing at 4π is 1.5e-6 rad).
pub fn angle(theta: f64) -> Result<(), String> {
    within(
        theta,
        Bound::Closed(-MAX_ANGLE, MAX_ANGLE),
        "rad (an angle: two turns either way keep it resolved in f32)",
    )
}

/// An angle in degrees (an obstacle's `yaw_deg`): `|θ|` ≤ [`MAX_ANGLE`] = 720°.
pub fn angle_deg(theta: f64) -> Result<(), String> {
    within(
        theta,
        Bound::Closed(-MAX_ANGLE.to_degrees(), MAX_ANGLE.to_degrees()),
        "deg (an angle: two turns either way keep it resolved in f32)",
    )
}

/// A friction coefficient \[-\]: in `[0, MAX_FRICTION]`.
pub fn friction(mu: f64) -> Result<(), String> {
    within(
        mu,
        Bound::Closed(0.0, MAX_FRICTION),
        "(a friction coefficient: no engineering pair exceeds ~3)",
    )
}

/// A principal-axis entry of an inertia tensor \[kg·m²\] (`ixx`, `iyy`, `izz`): in
/// `[0, MAX_MAGNITUDE]` (products of inertia, any sign, go through [`scalar`]).
pub fn inertia(i: f64) -> Result<(), String> {
    within(
        i,
        Bound::Closed(0.0, MAX_MAGNITUDE),
        "kg*m^2 (a moment of inertia)",
    )
}

/// Every vertex coordinate of a mesh, as Rapier will see it (after scale and offset),
/// within [`REACH`]: the first offending vertex index and coordinate.
pub fn vertices(points: &[[f64; 3]]) -> Result<(), String> {
    for (i, p) in points.iter().enumerate() {
        for (j, c) in p.iter().enumerate() {
            position(*c).map_err(|m| format!("vertex {} coordinate {j}: {m}", i + 1))?;
        }
    }
    Ok(())
}

/// A triangle mesh is a surface: at least one triangle has a non-zero area in `f32`, as
/// Rapier stores and computes it (vertices rounded to `f32`, the cross product of two edges in
/// `f32`: a triangle of 1e-30 m edges has an area that underflows to 0). `points` are world
/// positions \[m\]; every index of `tris` must be in range.
pub fn triangles(points: &[[f64; 3]], tris: &[[u32; 3]]) -> Result<(), String> {
    let f = |i: u32| points[i as usize].map(|c| c as f32);
    let any_area = tris.iter().any(|t| {
        let (a, b, c) = (f(t[0]), f(t[1]), f(t[2]));
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        n.iter().any(|x| *x != 0.0)
    });
    if any_area {
        Ok(())
    } else {
        Err(format!(
            "all {} triangles are degenerate (zero area): the mesh is no surface",
            tris.len()
        ))
    }
}
