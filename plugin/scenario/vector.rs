//! A multi-axis run as world vectors and one combined trace (issue 15).
//!
//! With `a_m,c` and `a_s,c` the world axes (unit) of channel `c`'s master and slave joints, the
//! operator's felt force and the tool's contact force are the world vectors \[N\]
//! ```text
//! F_felt    = Σ_c f_hand,c · a_m,c          F_contact = Σ_c f_contact,c · a_s,c
//! e_vector  = |F_felt − F_contact| / |F_contact|     (only where |F_contact| > 0.01 N)
//! ```
//! (`f_hand`, `f_contact` as in the trace: the hand's force on the master rod and the tool's on
//! the environment, each along its joint's +axis). The steady vectors are the means over the
//! last 10 % of the rows, as the per-channel summaries (`super::summary`). The combined trace
//! has `t_s`, then every channel's trace columns with the suffix `_<channel>` (the scenario's
//! channel first, then the rig's order), then the two vectors and `e_vector`.
//!
//! Limitations: exact for Cartesian rigs whose joint axes do not turn during the run (the
//! shipped gantries); the axes are those at the start.

use super::trace::{float_field, TraceRow, TRACE_COLUMNS};
use crate::output::csv_writer;
use std::io::Write;

/// Smallest contact-force magnitude \[N\] for which `e_vector` is reported (as the per-channel
/// transparency error).
pub const MIN_CONTACT_N: f64 = 0.01;

/// World-vector metrics of a run (module docs).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VectorSummary {
    /// Channels, in the combined trace's order.
    pub channels: Vec<String>,
    /// Steady felt force, world frame \[N\].
    pub steady_felt_n: [f64; 3],
    /// Steady contact force, world frame \[N\].
    pub steady_contact_n: [f64; 3],
    /// `|F_felt − F_contact| / |F_contact|` of the steady vectors (none below 0.01 N of contact).
    pub transparency_error: Option<f64>,
    /// Largest `e_vector` over the rows in contact, after the first 10 % of the run.
    pub transparency_error_max: Option<f64>,
}

/// One channel's trace with its joint axes.
pub struct ChannelTrace<'a> {
    /// Channel name.
    pub name: &'a str,
    /// Master joint axis, world, unit.
    pub master_axis: [f64; 3],
    /// Slave joint axis, world, unit.
    pub slave_axis: [f64; 3],
    /// Its rows (all channels share the output instants).
    pub rows: &'a [TraceRow],
}

fn add(acc: &mut [f64; 3], a: [f64; 3], s: f64) {
    for i in 0..3 {
        acc[i] += a[i] * s;
    }
}

fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// Felt and contact vectors \[N\] at row `k`, and `e_vector` (NaN below [`MIN_CONTACT_N`]).
pub fn vectors_at(ch: &[ChannelTrace], k: usize) -> ([f64; 3], [f64; 3], f64) {
    let (mut felt, mut contact) = ([0.0; 3], [0.0; 3]);
    for c in ch {
        let r = &c.rows[k];
        add(&mut felt, c.master_axis, r.f_hand_n);
        add(&mut contact, c.slave_axis, r.f_contact_n);
    }
    let d = [
        felt[0] - contact[0],
        felt[1] - contact[1],
        felt[2] - contact[2],
    ];
    let m = norm(contact);
    let e = if m > MIN_CONTACT_N {
        norm(d) / m
    } else {
        f64::NAN
    };
    (felt, contact, e)
}

/// The run's [`VectorSummary`].
pub fn summarize(ch: &[ChannelTrace]) -> VectorSummary {
    let n = ch.iter().map(|c| c.rows.len()).min().unwrap_or(0);
    let mut s = VectorSummary {
        channels: ch.iter().map(|c| c.name.to_string()).collect(),
        ..Default::default()
    };
    if n == 0 {
        return s;
    }
    let tail = (n / 10).max(1);
    for k in n - tail..n {
        let (f, c, _) = vectors_at(ch, k);
        add(&mut s.steady_felt_n, f, 1.0 / tail as f64);
        add(&mut s.steady_contact_n, c, 1.0 / tail as f64);
    }
    let m = norm(s.steady_contact_n);
    if m > MIN_CONTACT_N {
        let (f, c) = (s.steady_felt_n, s.steady_contact_n);
        s.transparency_error = Some(norm([f[0] - c[0], f[1] - c[1], f[2] - c[2]]) / m);
    }
    s.transparency_error_max = (n / 10..n)
        .map(|k| vectors_at(ch, k).2)
        .filter(|e| e.is_finite())
        .fold(None, |acc: Option<f64>, e| {
            Some(acc.map_or(e, |a| a.max(e)))
        });
    s
}

/// Writes the combined trace (module docs).
pub fn write_csv<W: Write>(w: W, ch: &[ChannelTrace]) -> std::io::Result<()> {
    let mut head = vec!["t_s".to_string()];
    for c in ch {
        for col in &TRACE_COLUMNS[1..] {
            head.push(format!("{col}_{}", c.name));
        }
    }
    for v in ["f_felt", "f_contact"] {
        for a in ["x", "y", "z"] {
            head.push(format!("{v}_{a}_n"));
        }
    }
    head.push("e_vector".into());
    let mut w = csv_writer(w);
    w.write_record(&head)?;
    let n = ch.iter().map(|c| c.rows.len()).min().unwrap_or(0);
    let mut buf = String::new();
    for k in 0..n {
        w.write_field(float_field(&mut buf, ch[0].rows[k].t_s))?;
        for c in ch {
            for &x in &c.rows[k].values()[1..] {
                w.write_field(float_field(&mut buf, x))?;
            }
        }
        let (f, c, e) = vectors_at(ch, k);
        for &x in f.iter().chain(c.iter()).chain(std::iter::once(&e)) {
            w.write_field(float_field(&mut buf, x))?;
        }
        w.write_record(None::<&[u8]>)?;
    }
    w.flush()
}
