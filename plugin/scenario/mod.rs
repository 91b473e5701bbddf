//! Scenarios: TOML configuration, the headless runner, traces and summaries.

pub mod config;
pub mod divergence;
pub mod energy;
pub mod error;
mod exp_format;
pub mod operator;
pub mod path;
pub mod provenance;
pub mod reference_check;
mod run;
pub mod runner;
pub mod sink;
pub mod summary;
pub mod trace;
pub mod vector;

pub use config::ScenarioConfig;
pub use error::ScenarioError;
pub use reference_check::{compare_with_reference, ErrorFigure, ReferenceComparison};
pub use run::{run, run_to};
pub use runner::{Scenario, Simulation};
pub use sink::{CsvSink, TraceFile, TraceMemory, TraceSink};
pub use summary::Summary;
pub use trace::{TraceRow, TRACE_COLUMNS};

/// Result of a complete run.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// Rows at the output period ([`run()`]; empty from [`run_to()`], whose sink had them).
    pub trace: Vec<TraceRow>,
    /// Metrics, from every physics step.
    pub summary: Summary,
    /// The rig's other channels (multi-axis rigs; empty for one channel), in rig order.
    pub channels: Vec<ChannelRun>,
    /// The scenario's channel.
    pub channel: String,
    /// World axes `(master, slave)` (unit) of the scenario's channel; each [`ChannelRun`] has
    /// its own.
    pub axes: ([f64; 3], [f64; 3]),
}

impl RunResult {
    /// Every channel's trace with its axes, the scenario's channel first
    /// ([`vector::write_csv`], [`vector::summarize`]).
    pub fn channel_traces(&self) -> Vec<vector::ChannelTrace<'_>> {
        let name = self.channel.as_str();
        let mut v = vec![vector::ChannelTrace {
            name,
            master_axis: self.axes.0,
            slave_axis: self.axes.1,
            rows: &self.trace,
        }];
        v.extend(self.channels.iter().map(|c| vector::ChannelTrace {
            name: &c.name,
            master_axis: c.axes.0,
            slave_axis: c.axes.1,
            rows: &c.trace,
        }));
        v
    }
}

/// Trace and metrics of one of the rig's other channels (the same columns and metrics as the
/// scenario's channel; its `divergence` is the run's).
#[derive(Clone, Debug)]
pub struct ChannelRun {
    /// Channel name.
    pub name: String,
    /// Rows at the output period ([`run()`]; empty from [`run_to()`]).
    pub trace: Vec<TraceRow>,
    /// Metrics, from every physics step.
    pub summary: Summary,
    /// World axes `(master, slave)` of the channel's joints (unit).
    pub axes: ([f64; 3], [f64; 3]),
}
