//! Where a run's output rows go as they are produced ([`TraceSink`]): kept in memory
//! ([`TraceMemory`], what [`super::run()`] returns) or written as CSV as the run goes
//! ([`CsvSink`], the CLI's `run`: memory flat whatever the run's length).
//!
//! An output instant is one [`TraceRow`] per channel, the scenario's channel first, then the
//! rig's other channels in rig order (as [`super::RunResult::channel_traces`]).

use super::trace::{TraceCsv, TraceRow};
use super::vector::{Axes, VectorCsv};
use std::io::{self, Write};

/// Receives a run's output rows as the runner produces them ([`super::run_to()`]).
pub trait TraceSink {
    /// Called once before the first row with every channel's name and joint axes, the
    /// scenario's channel first.
    fn start(&mut self, channels: &[(String, Axes)]) -> io::Result<()>;
    /// One output instant: one row per channel, in the order of [`Self::start`].
    fn rows(&mut self, rows: &[TraceRow]) -> io::Result<()>;
    /// Called once after the last row.
    fn finish(&mut self) -> io::Result<()>;
}

/// Keeps every row: `channels[c]` is channel `c`'s trace, in the order of
/// [`TraceSink::start`].
#[derive(Clone, Debug, Default)]
pub struct TraceMemory {
    /// Every channel's rows.
    pub channels: Vec<Vec<TraceRow>>,
}

impl TraceSink for TraceMemory {
    fn start(&mut self, channels: &[(String, Axes)]) -> io::Result<()> {
        self.channels = vec![Vec::new(); channels.len()];
        Ok(())
    }

    fn rows(&mut self, rows: &[TraceRow]) -> io::Result<()> {
        for (c, r) in self.channels.iter_mut().zip(rows) {
            c.push(*r);
        }
        Ok(())
    }

    fn finish(&mut self) -> io::Result<()> {
        Ok(())
    }
}

/// One of the CSV files of a run ([`CsvSink`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TraceFile<'a> {
    /// The scenario's channel's trace ([`super::trace::write_csv`]).
    Scenario,
    /// Another channel's trace, by name (multi-axis rigs).
    Channel(&'a str),
    /// The combined trace with the world vectors ([`super::vector::write_csv`]; multi-axis
    /// rigs).
    Combined,
}

/// Writes each output instant as it comes: the scenario's channel's trace, each other
/// channel's, and for a multi-axis rig the combined trace, each to the writer `open` gives
/// for its [`TraceFile`] (opened in [`TraceSink::start`], in that order). The bytes are those
/// of [`super::trace::write_csv`] and [`super::vector::write_csv`] over the same rows.
pub struct CsvSink<W: Write, F: FnMut(TraceFile) -> io::Result<W>> {
    open: F,
    traces: Vec<TraceCsv<W>>,
    combined: Option<VectorCsv<W>>,
}

impl<W: Write, F: FnMut(TraceFile) -> io::Result<W>> CsvSink<W, F> {
    /// A sink that opens its files with `open`.
    pub fn new(open: F) -> Self {
        Self {
            open,
            traces: Vec::new(),
            combined: None,
        }
    }
}

impl<W: Write, F: FnMut(TraceFile) -> io::Result<W>> TraceSink for CsvSink<W, F> {
    fn start(&mut self, channels: &[(String, Axes)]) -> io::Result<()> {
        for (i, (name, _)) in channels.iter().enumerate() {
            let file = if i == 0 {
                TraceFile::Scenario
            } else {
                TraceFile::Channel(name)
            };
            self.traces.push(TraceCsv::new((self.open)(file)?)?);
        }
        if channels.len() > 1 {
            let w = (self.open)(TraceFile::Combined)?;
            self.combined = Some(VectorCsv::new(w, channels)?);
        }
        Ok(())
    }

    fn rows(&mut self, rows: &[TraceRow]) -> io::Result<()> {
        for (t, r) in self.traces.iter_mut().zip(rows) {
            t.row(r)?;
        }
        if let Some(c) = &mut self.combined {
            c.row(rows)?;
        }
        Ok(())
    }

    fn finish(&mut self) -> io::Result<()> {
        for t in self.traces.drain(..) {
            t.finish()?;
        }
        if let Some(c) = self.combined.take() {
            c.finish()?;
        }
        Ok(())
    }
}
