//! Scenarios: TOML configuration, the headless runner, traces and summaries.

pub mod config;
pub mod error;
pub mod reference_check;
pub mod runner;
pub mod summary;
pub mod trace;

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
}

/// Runs `scenario` to its duration; `progress(fraction)` is called about 100 times.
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
    let start = std::time::Instant::now();
    let mut trace = Vec::with_capacity((steps / out_every + 2) as usize);
    trace.push(sim.row());
    let tick = (steps / 100).max(1);
    for k in 1..=steps {
        let row = sim.step();
        if k % out_every == 0 {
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
    let summary = summary::summarize(&trace, dt * out_every as f64, info);
    Ok(RunResult { trace, summary })
}
