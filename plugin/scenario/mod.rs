//! Scenarios: TOML configuration, the headless runner, traces and summaries.

pub mod config;
pub mod divergence;
pub mod energy;
pub mod error;
pub mod operator;
pub mod path;
pub mod provenance;
pub mod reference_check;
pub mod runner;
pub mod summary;
pub mod trace;
pub mod vector;

pub use config::ScenarioConfig;
pub use error::ScenarioError;
pub use reference_check::{compare_with_reference, ErrorFigure, ReferenceComparison};
pub use runner::{Scenario, Simulation};
pub use summary::Summary;
pub use trace::{TraceRow, TRACE_COLUMNS};

/// Result of a complete run.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// Rows at the output period.
    pub trace: Vec<TraceRow>,
    /// Metrics.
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
    /// Rows at the output period.
    pub trace: Vec<TraceRow>,
    /// Metrics.
    pub summary: Summary,
    /// World axes `(master, slave)` of the channel's joints (unit).
    pub axes: ([f64; 3], [f64; 3]),
}

/// Runs `scenario` to its duration; `progress(fraction)` is called about 100 times.
#[expect(
    clippy::too_many_lines,
    reason = "the run loop: step, trace, monitors, summary in the order they happen"
)]
pub fn run(scenario: &Scenario, mut progress: impl FnMut(f64)) -> Result<RunResult, ScenarioError> {
    let cfg = &scenario.config;
    let mut sim = Simulation::new(scenario)?;
    let dt = cfg.physics_step;
    let steps = (cfg.duration / dt).round().max(1.0) as u64;
    let out_every = cfg
        .output_period
        .map(|p| ((p / dt).round() as u64).max(1))
        .unwrap_or(1);
    let m0 = sim.gas_mass();
    let axes_of = |ch: &crate::rig::build::ChannelInstance| {
        (sim.system().axis(ch.master), sim.system().axis(ch.slave))
    };
    let axes = axes_of(sim.channel());
    let channel_axes: Vec<_> = sim
        .rig
        .channels
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != sim.channel)
        .map(|(_, c)| axes_of(c))
        .collect();
    let channel_name = sim.channel().name.clone();
    let mut energy = energy::EnergyBalance::new(&mut sim);
    let start = std::time::Instant::now();
    let mut trace = Vec::with_capacity((steps / out_every + 2) as usize);
    trace.push(sim.row());
    let names = sim.other_channels();
    let mut traces: Vec<Vec<TraceRow>> = names
        .iter()
        .map(|_| Vec::with_capacity((steps / out_every + 2) as usize))
        .collect();
    sim.channel_rows(|k, r| traces[k].push(r));
    let tick = (steps / 100).max(1);
    let p_max = scenario
        .circuit
        .reservoirs
        .iter()
        .map(|r| r.pressure.value)
        .fold(0.0, f64::max);
    let bounds_of = |ch: &crate::rig::build::ChannelInstance| {
        let c = &scenario.circuit.cylinders;
        divergence::Bounds {
            strokes: [c[ch.master].stroke.value, c[ch.slave].stroke.value],
            p_max,
        }
    };
    let bounds = bounds_of(sim.channel());
    let channel_bounds: Vec<divergence::Bounds> = names
        .iter()
        .map(|n| {
            let ch = sim.rig.channels.iter().find(|c| &c.name == n);
            ch.map_or(bounds, bounds_of)
        })
        .collect();
    let mut diverged = None;
    let mut steps_done = steps;
    for k in 1..=steps {
        let row = sim.step();
        energy.update(&sim);
        let mut broken = divergence::check_row(&row, &bounds).or_else(|| energy.check());
        let keep = k % out_every == 0;
        sim.channel_rows(|i, r| {
            if broken.is_none() {
                broken = divergence::check_row(&r, &channel_bounds[i])
                    .map(|(q, v, b)| (format!("{q} (channel {})", names[i]), v, b));
            }
            if keep || broken.is_some() {
                traces[i].push(r);
            }
        });
        if let Some((quantity, value, bound)) = broken {
            diverged = Some(divergence::Divergence {
                t_s: row.t_s,
                quantity,
                value,
                bound,
                likely_cause: likely_cause(scenario),
            });
            trace.push(row);
            steps_done = k;
            break;
        }
        if keep {
            trace.push(row);
        }
        if k % tick == 0 {
            progress(k as f64 / steps as f64);
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let info = summary::RunInfo {
        scenario: scenario.file.clone(),
        physics_step_s: dt,
        steps,
        wall_time_s: wall,
        gas_mass_drift_rel: (sim.gas_mass() - m0) / m0,
        energy: energy.report,
        p_eq_pa: sim
            .channel()
            .controller
            .map(|c| sim.system().network.controllers()[c].p_eq),
        faults: cfg
            .faults
            .iter()
            .map(|f| {
                let (kind, target, start, end) = f.span();
                summary::FaultRecord {
                    kind: kind.into(),
                    target: target.into(),
                    start_s: start,
                    end_s: end.is_finite().then_some(end),
                }
            })
            .collect(),
    };
    let finish = |trace: &[TraceRow], info: summary::RunInfo| {
        let mut summary = summary::summarize(trace, dt * out_every as f64, info);
        if diverged.is_some() {
            summary.bounded = false;
            summary.steps = steps_done;
        }
        summary.divergence = diverged.clone();
        summary
    };
    let channels = names
        .into_iter()
        .zip(traces)
        .zip(channel_axes)
        .map(|((name, trace), axes)| ChannelRun {
            summary: finish(&trace, info.clone()),
            name,
            trace,
            axes,
        })
        .collect();
    let summary = finish(&trace, info);
    let mut r = RunResult {
        trace,
        summary,
        channels,
        channel: channel_name,
        axes,
    };
    if !r.channels.is_empty() {
        r.summary.vector = Some(vector::summarize(&r.channel_traces()));
    }
    Ok(r)
}

/// The likeliest cause of a divergence of `scenario`, in words.
fn likely_cause(scenario: &Scenario) -> String {
    let cfg = &scenario.config;
    if cfg.allow_unstable_step {
        format!(
            "physics_step {} s was allowed above the rig's stable step (allow_unstable_step)",
            cfg.physics_step
        )
    } else if cfg.coupling == config::CouplingChoice::Explicit {
        "the explicit coupling scheme is only conditionally stable (docs/coupling.md)".into()
    } else {
        "a load or obstacle beyond what the rig can hold (check the drive's size and the \
         obstacles), or a rig parameter far from the fpmc2013 set"
            .into()
    }
}
