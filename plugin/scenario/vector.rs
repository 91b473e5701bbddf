//! A multi-axis run as world vectors and one combined trace (issue 15).
//!
//! With `a_m,c` and `a_s,c` the world axes (unit) of channel `c`'s master and slave joints, the
//! operator's felt force and the tool's contact force are the world vectors \[N\]
//! ```text
//! F_felt    = Σ_c f_hand,c · a_m,c          F_contact = Σ_c f_contact,c · a_s,c
//! e_vector  = |F_felt − F_contact| / |F_contact|     (only where |F_contact| > 0.01 N)
//! ```
//! (`f_hand`, `f_contact` as in the trace: the hand's force on the master rod and the tool's on
//! the environment, each along its joint's +axis). The metrics are computed from every physics
//! step as the run goes ([`VectorAccumulator`]), whatever the output period: the steady vectors
//! are the means over the rows of the last 10 % of the scheduled run, as the per-channel
//! summaries (`super::summary`, which also says what a run that stopped early gets), and
//! `transparency_error_max` is over every row after the first 10 %. The combined trace
//! has `t_s`, then every channel's trace columns with the suffix `_<channel>` (the scenario's
//! channel first, then the rig's order), then the two vectors and `e_vector`.
//!
//! Limitations: exact for Cartesian rigs whose joint axes do not turn during the run (the
//! shipped gantries); the axes are those at the start.

use super::summary::steady_window;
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
    /// Largest `e_vector` over the physics steps in contact, after the first 10 % of the run.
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

/// A channel's joint axes `(master, slave)`, world, unit.
pub type Axes = ([f64; 3], [f64; 3]);

fn add(acc: &mut [f64; 3], a: [f64; 3], s: f64) {
    for i in 0..3 {
        acc[i] += a[i] * s;
    }
}

fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// Felt and contact vectors \[N\] of one instant, from each channel's axes and row, and
/// `e_vector` (NaN below [`MIN_CONTACT_N`]).
pub fn vectors<'r>(
    rows: impl IntoIterator<Item = (Axes, &'r TraceRow)>,
) -> ([f64; 3], [f64; 3], f64) {
    let (mut felt, mut contact) = ([0.0; 3], [0.0; 3]);
    for ((master_axis, slave_axis), r) in rows {
        add(&mut felt, master_axis, r.f_hand_n);
        add(&mut contact, slave_axis, r.f_contact_n);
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

/// Felt and contact vectors \[N\] at row `k`, and `e_vector` (NaN below [`MIN_CONTACT_N`]).
pub fn vectors_at(ch: &[ChannelTrace], k: usize) -> ([f64; 3], [f64; 3], f64) {
    vectors(
        ch.iter()
            .map(|c| ((c.master_axis, c.slave_axis), &c.rows[k])),
    )
}

/// The world-vector metrics (module docs), updated with every row as the run goes.
#[derive(Clone, Debug)]
pub struct VectorAccumulator {
    s: VectorSummary,
    axes: Vec<Axes>,
    /// Index of the first row of the steady window and its scheduled length.
    window: (u64, u64),
    /// First row of `transparency_error_max`.
    max_from: u64,
    /// Rows seen, and of them in the steady window.
    rows: u64,
    steady_rows: u64,
    /// Vectors of the last row.
    last: ([f64; 3], [f64; 3]),
}

impl VectorAccumulator {
    /// An empty accumulator for `channels` (name and axes, in the combined trace's order) and a
    /// run scheduled for `rows` rows (t = 0 and every physics step).
    pub fn new(channels: &[(String, Axes)], rows: u64) -> Self {
        Self {
            s: VectorSummary {
                channels: channels.iter().map(|c| c.0.clone()).collect(),
                ..Default::default()
            },
            axes: channels.iter().map(|c| c.1).collect(),
            window: steady_window(rows),
            max_from: rows / 10,
            rows: 0,
            steady_rows: 0,
            last: ([0.0; 3], [0.0; 3]),
        }
    }

    /// Adds the next instant: one row per channel, in the order of [`Self::new`].
    pub fn push(&mut self, rows: &[TraceRow]) {
        let (f, c, e) = vectors(self.axes.iter().copied().zip(rows));
        if self.rows >= self.window.0 {
            // Each term scaled by the window's length as it comes (the order of the sum fixed).
            let w = 1.0 / self.window.1 as f64;
            add(&mut self.s.steady_felt_n, f, w);
            add(&mut self.s.steady_contact_n, c, w);
            self.steady_rows += 1;
        }
        if self.rows >= self.max_from && e.is_finite() {
            let m = &mut self.s.transparency_error_max;
            *m = Some(m.map_or(e, |a| a.max(e)));
        }
        self.last = (f, c);
        self.rows += 1;
    }

    /// The run's [`VectorSummary`].
    pub fn finish(&self) -> VectorSummary {
        let mut s = self.s.clone();
        if self.rows == 0 {
            return s;
        }
        if self.steady_rows == 0 {
            // Stopped before the steady window: the last row's vectors.
            (s.steady_felt_n, s.steady_contact_n) = self.last;
        } else if self.steady_rows < self.window.1 {
            // Stopped inside it: the mean of its rows so far.
            let k = self.window.1 as f64 / self.steady_rows as f64;
            for v in [&mut s.steady_felt_n, &mut s.steady_contact_n] {
                v.iter_mut().for_each(|x| *x *= k);
            }
        }
        let m = norm(s.steady_contact_n);
        if m > MIN_CONTACT_N {
            let (f, c) = (s.steady_felt_n, s.steady_contact_n);
            s.transparency_error = Some(norm([f[0] - c[0], f[1] - c[1], f[2] - c[2]]) / m);
        }
        s
    }
}

/// Each channel's name and axes.
fn named(ch: &[ChannelTrace]) -> Vec<(String, Axes)> {
    ch.iter()
        .map(|c| (c.name.to_string(), (c.master_axis, c.slave_axis)))
        .collect()
}

/// Calls `f` with each instant's rows (one per channel), while the channels have rows.
fn each_instant<E>(
    ch: &[ChannelTrace],
    mut f: impl FnMut(&[TraceRow]) -> Result<(), E>,
) -> Result<(), E> {
    let n = ch.iter().map(|c| c.rows.len()).min().unwrap_or(0);
    let mut rows = Vec::with_capacity(ch.len());
    for k in 0..n {
        rows.clear();
        rows.extend(ch.iter().map(|c| c.rows[k]));
        f(&rows)?;
    }
    Ok(())
}

/// The run's [`VectorSummary`] from its rows at every physics step: [`VectorAccumulator`] over
/// `ch`'s rows.
pub fn summarize(ch: &[ChannelTrace]) -> VectorSummary {
    let n = ch.iter().map(|c| c.rows.len()).min().unwrap_or(0);
    let mut acc = VectorAccumulator::new(&named(ch), n as u64);
    let _: Result<(), ()> = each_instant(ch, |rows| {
        acc.push(rows);
        Ok(())
    });
    acc.finish()
}

/// The combined trace (module docs) written row by row as the run goes (the `csv` crate; each
/// float formatted into one reused buffer).
pub struct VectorCsv<W: Write> {
    w: csv::Writer<W>,
    axes: Vec<Axes>,
    buf: Vec<u8>,
}

impl<W: Write> VectorCsv<W> {
    /// Writes the header for `channels` (name and axes, the scenario's channel first).
    pub fn new(w: W, channels: &[(String, Axes)]) -> std::io::Result<Self> {
        let mut head = vec!["t_s".to_string()];
        for (name, _) in channels {
            for col in &TRACE_COLUMNS[1..] {
                head.push(format!("{col}_{name}"));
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
        let axes = channels.iter().map(|c| c.1).collect();
        Ok(Self {
            w,
            axes,
            buf: Vec::new(),
        })
    }

    /// Writes one instant: one row per channel, in the order of [`Self::new`].
    pub fn row(&mut self, rows: &[TraceRow]) -> std::io::Result<()> {
        let (w, buf) = (&mut self.w, &mut self.buf);
        w.write_field(float_field(buf, rows[0].t_s))?;
        for r in rows {
            for &x in &r.values()[1..] {
                w.write_field(float_field(buf, x))?;
            }
        }
        let (f, c, e) = vectors(self.axes.iter().copied().zip(rows));
        for &x in f.iter().chain(c.iter()).chain(std::iter::once(&e)) {
            w.write_field(float_field(buf, x))?;
        }
        w.write_record(None::<&[u8]>)?;
        Ok(())
    }

    /// Flushes and returns the writer.
    pub fn finish(self) -> std::io::Result<W> {
        self.w.into_inner().map_err(|e| e.into_error())
    }
}

/// Writes the combined trace (module docs).
pub fn write_csv<W: Write>(w: W, ch: &[ChannelTrace]) -> std::io::Result<()> {
    let mut out = VectorCsv::new(w, &named(ch))?;
    each_instant(ch, |rows| out.row(rows))?;
    out.finish().map(drop)
}
