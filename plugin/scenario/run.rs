//! The headless run of a scenario to its duration: the physics steps, the divergence and
//! energy monitors, the summary metrics from every step ([`SummaryAccumulator`],
//! [`VectorAccumulator`]) and the output rows, one instant per output period, handed to a
//! [`TraceSink`] as they are produced.

use super::divergence::{self, Bounds, Divergence};
use super::energy::EnergyBalance;
use super::sink::{TraceMemory, TraceSink};
use super::summary::{FaultRecord, RunInfo, Summary, SummaryAccumulator};
use super::trace::TraceRow;
use super::vector::{Axes, VectorAccumulator};
use super::{config, ChannelRun, RunResult, Scenario, ScenarioError, Simulation};
use crate::rig::build::ChannelInstance;

/// Runs `scenario` to its duration and keeps every output row in the result (its `trace`
/// fields, [`TraceMemory`]); `progress(fraction)` is called about 100 times.
pub fn run(scenario: &Scenario, progress: impl FnMut(f64)) -> Result<RunResult, ScenarioError> {
    let mut mem = TraceMemory::default();
    let mut r = run_to(scenario, &mut mem, progress)?;
    let mut traces = mem.channels.into_iter();
    r.trace = traces.next().unwrap_or_default();
    for (c, t) in r.channels.iter_mut().zip(traces) {
        c.trace = t;
    }
    Ok(r)
}

/// Runs `scenario` to its duration, handing each output instant (the state at t = 0, then
/// every `output_period`, and the step a divergence stopped the run at) to `sink` as it is
/// produced; the result's `trace` fields are empty (the rows went to `sink`). The summaries
/// are computed from every physics step, whatever the output period. An error of `sink` stops
/// the run ([`ScenarioError::Trace`]).
pub fn run_to(
    scenario: &Scenario,
    sink: &mut dyn TraceSink,
    mut progress: impl FnMut(f64),
) -> Result<RunResult, ScenarioError> {
    let cfg = &scenario.config;
    let mut sim = Simulation::new(scenario)?;
    let dt = cfg.physics_step;
    let steps = (cfg.duration / dt).round().max(1.0) as u64;
    let out_every = cfg
        .output_period
        .map(|p| ((p / dt).round() as u64).max(1))
        .unwrap_or(1);
    let m0 = sim.gas_mass();
    let channels = channels_of(&sim);
    let bounds = bounds_of(scenario, &sim, &channels);
    let mut energy = EnergyBalance::new(&mut sim);
    let start = std::time::Instant::now();
    let io = |source| ScenarioError::Trace {
        file: scenario.file.clone(),
        source,
    };
    let mut acc = Accumulators::new(dt, steps + 1, &channels);
    let mut rows = Vec::with_capacity(channels.len());
    sink.start(&channels).map_err(io)?;
    rows_of(&sim, sim.row(), &mut rows);
    acc.push(&rows);
    sink.rows(&rows).map_err(io)?;
    let tick = (steps / 100).max(1);
    let mut diverged = None;
    let mut steps_done = steps;
    for k in 1..=steps {
        let row = sim.step();
        energy.update(&sim);
        rows_of(&sim, row, &mut rows);
        acc.push(&rows);
        // The scenario's channel first, then the energy balance, then the other channels.
        let broken = divergence::check_row(&rows[0], &bounds[0])
            .or_else(|| energy.check())
            .or_else(|| {
                (1..rows.len()).find_map(|i| {
                    divergence::check_row(&rows[i], &bounds[i])
                        .map(|(q, v, b)| (format!("{q} (channel {})", channels[i].0), v, b))
                })
            });
        if let Some((quantity, value, bound)) = broken {
            diverged = Some(Divergence {
                t_s: row.t_s,
                quantity,
                value,
                bound,
                likely_cause: likely_cause(scenario),
            });
            sink.rows(&rows).map_err(io)?;
            steps_done = k;
            break;
        }
        if k % out_every == 0 {
            sink.rows(&rows).map_err(io)?;
        }
        if k % tick == 0 {
            progress(k as f64 / steps as f64);
        }
    }
    sink.finish().map_err(io)?;
    let info = RunInfo {
        scenario: scenario.file.clone(),
        physics_step_s: dt,
        steps,
        wall_time_s: start.elapsed().as_secs_f64(),
        gas_mass_drift_rel: (sim.gas_mass() - m0) / m0,
        energy: energy.report,
        p_eq_pa: sim
            .channel()
            .controller
            .map(|c| sim.system().network.controllers()[c].p_eq),
        faults: fault_records(cfg),
    };
    Ok(acc.finish(&channels, info, diverged, steps_done))
}

/// Every channel's name and joint axes, the scenario's channel first, then the rig's other
/// channels in rig order ([`Simulation::channel_rows`]).
fn channels_of(sim: &Simulation) -> Vec<(String, Axes)> {
    let axes_of =
        |ch: &ChannelInstance| (sim.system().axis(ch.master), sim.system().axis(ch.slave));
    let main = sim.channel();
    let mut v = vec![(main.name.clone(), axes_of(main))];
    v.extend(
        sim.rig
            .channels
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != sim.channel)
            .map(|(_, c)| (c.name.clone(), axes_of(c))),
    );
    v
}

/// The divergence bounds of each of `channels`.
fn bounds_of(scenario: &Scenario, sim: &Simulation, channels: &[(String, Axes)]) -> Vec<Bounds> {
    let p_max = scenario
        .circuit
        .reservoirs
        .iter()
        .map(|r| r.pressure.value)
        .fold(0.0, f64::max);
    let of = |ch: &ChannelInstance| {
        let c = &scenario.circuit.cylinders;
        Bounds {
            strokes: [c[ch.master].stroke.value, c[ch.slave].stroke.value],
            p_max,
        }
    };
    let main = of(sim.channel());
    channels
        .iter()
        .map(|(n, _)| {
            sim.rig
                .channels
                .iter()
                .find(|c| &c.name == n)
                .map_or(main, of)
        })
        .collect()
}

/// `rows` := the scenario channel's `row`, then the other channels' rows of the current state.
fn rows_of(sim: &Simulation, row: TraceRow, rows: &mut Vec<TraceRow>) {
    rows.clear();
    rows.push(row);
    sim.channel_rows(|_, r| rows.push(r));
}

/// The scenario's faults, as scheduled.
fn fault_records(cfg: &config::ScenarioConfig) -> Vec<FaultRecord> {
    cfg.faults
        .iter()
        .map(|f| {
            let (kind, target, start, end) = f.span();
            FaultRecord {
                kind: kind.into(),
                target: target.into(),
                start_s: start,
                end_s: end.is_finite().then_some(end),
            }
        })
        .collect()
}

/// Every channel's summary metrics and, for a multi-axis rig, the world vectors', updated at
/// every physics step.
struct Accumulators {
    channels: Vec<SummaryAccumulator>,
    vector: Option<VectorAccumulator>,
}

impl Accumulators {
    fn new(dt: f64, rows: u64, channels: &[(String, Axes)]) -> Self {
        Self {
            channels: channels
                .iter()
                .map(|_| SummaryAccumulator::new(dt, rows))
                .collect(),
            vector: (channels.len() > 1).then(|| VectorAccumulator::new(channels, rows)),
        }
    }

    fn push(&mut self, rows: &[TraceRow]) {
        for (a, r) in self.channels.iter_mut().zip(rows) {
            a.push(r);
        }
        if let Some(v) = &mut self.vector {
            v.push(rows);
        }
    }

    /// The run's result (traces empty): every channel's summary, the run's divergence in each.
    fn finish(
        &self,
        channels: &[(String, Axes)],
        info: RunInfo,
        diverged: Option<Divergence>,
        steps_done: u64,
    ) -> RunResult {
        let summary = |a: &SummaryAccumulator| -> Summary {
            let mut s = a.finish(info.clone());
            if diverged.is_some() {
                s.bounded = false;
                s.steps = steps_done;
            }
            s.divergence = diverged.clone();
            s
        };
        let mut main = summary(&self.channels[0]);
        main.vector = self.vector.as_ref().map(VectorAccumulator::finish);
        RunResult {
            trace: Vec::new(),
            summary: main,
            channels: channels[1..]
                .iter()
                .zip(&self.channels[1..])
                .map(|((name, axes), a)| ChannelRun {
                    name: name.clone(),
                    trace: Vec::new(),
                    summary: summary(a),
                    axes: *axes,
                })
                .collect(),
            channel: channels[0].0.clone(),
            axes: channels[0].1,
        }
    }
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
