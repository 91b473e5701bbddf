//! Accuracy per cost: how far a run at a given physics step and pneumatic sub-step is from a
//! converged run of the same scenario, against the wall-clock time it takes.
//!
//! # Method
//! The reference is the scenario at `Δt = 0.05 ms`, pneumatic RK4 sub-step 0.01 ms and 16
//! Rapier solver iterations. Each candidate `(Δt, h)` runs with Rapier's default solver
//! iterations (4). Both traces are compared at the reference's samples every 10 ms (the candidate
//! interpolated linearly in time):
//!
//! - position error `‖x_s − x_s,ref‖_rms / (max x_s,ref − min x_s,ref)` [-];
//! - force error `‖F_hand − F_hand,ref‖_rms / max |F_hand,ref|` [-].
//!
//! The cost is the candidate's wall-clock time for the whole run \[s\] (runs are sequential, one
//! thread), reported with the real-time factor.
//!
//! # Limitations
//! One machine, one run per point: wall times carry the machine's noise (a few percent). The
//! sub-step is capped at the physics step.

use super::{line_plot, LinePlot, Series};
use crate::scenario::{self, Scenario, TraceRow};
use std::fmt::Write as _;
use std::path::Path;

/// Errors (boxed: scenario, plot and I/O errors name their file).
pub type PerfError = super::ReportError;

/// One candidate run.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CostPoint {
    /// Scenario label.
    pub scenario: String,
    /// Physics step \[s\].
    pub physics_step_s: f64,
    /// Pneumatic RK4 sub-step bound \[s\] (capped at the physics step).
    pub substep_s: f64,
    /// Wall-clock time of the run \[s\].
    pub wall_s: f64,
    /// Simulated / wall-clock time [-].
    pub real_time_factor: f64,
    /// Relative RMS slave-position error against the reference [-].
    pub position_error: f64,
    /// Relative RMS felt-force error against the reference [-].
    pub force_error: f64,
    /// Whether the run stayed bounded.
    pub bounded: bool,
}

fn with_timing(base: &Scenario, dt: f64, h: f64, iterations: Option<usize>) -> Scenario {
    let mut s = base.clone();
    s.config.physics_step = dt;
    s.config.pneumatic_substep = Some(h.min(dt));
    s.config.output_period = None;
    s.config.solver_iterations = iterations;
    s
}

/// Linear interpolation of `y` in `rows` (ascending `t_s`) at `t`.
fn at(rows: &[TraceRow], t: f64, y: impl Fn(&TraceRow) -> f64) -> f64 {
    let i = rows.partition_point(|r| r.t_s < t);
    if i == 0 {
        return y(&rows[0]);
    }
    if i >= rows.len() {
        return y(&rows[rows.len() - 1]);
    }
    let (a, b) = (&rows[i - 1], &rows[i]);
    let w = (t - a.t_s) / (b.t_s - a.t_s);
    y(a) + w * (y(b) - y(a))
}

/// The reference trace sampled every 10 ms.
fn reference(base: &Scenario) -> Result<Vec<TraceRow>, PerfError> {
    let r = scenario::run(&with_timing(base, 5e-5, 1e-5, Some(16)), |_| {})?;
    let every = ((0.01 / 5e-5) as usize).max(1);
    Ok(r.trace.iter().step_by(every).copied().collect())
}

/// The `(physics step, sub-step)` candidates \[s\] of one scenario, in run order: every step
/// with every sub-step capped at it, duplicates (sub-steps capped to the same value) once.
pub fn candidates(steps: &[f64], substeps: &[f64]) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for &dt in steps {
        let mut seen: Vec<f64> = Vec::new();
        for &h in substeps {
            let h = h.min(dt);
            if seen.iter().any(|&x| (x - h).abs() < 1e-12) {
                continue;
            }
            seen.push(h);
            out.push((dt, h));
        }
    }
    out
}

/// Runs every `(step, substep)` candidate of `base` and compares it with the reference.
pub fn accuracy_per_cost(
    base: &Scenario,
    label: &str,
    steps: &[f64],
    substeps: &[f64],
) -> Result<Vec<CostPoint>, PerfError> {
    Ok(
        accuracy_per_cost_selected(base, label, &candidates(steps, substeps), &|_| true)?
            .into_iter()
            .map(|(_, p)| p)
            .collect(),
    )
}

/// [`accuracy_per_cost`] for the candidates `i` of `cands` with `keep(i)`, each with its index
/// (a shard's share; the reference run is made only when some candidate is kept, and is the
/// same deterministic run in every shard, so the points are those of an unsharded run).
pub fn accuracy_per_cost_selected(
    base: &Scenario,
    label: &str,
    cands: &[(f64, f64)],
    keep: &dyn Fn(usize) -> bool,
) -> Result<Vec<(usize, CostPoint)>, PerfError> {
    if !(0..cands.len()).any(keep) {
        return Ok(Vec::new());
    }
    let refs = reference(base)?;
    let span = |f: &dyn Fn(&TraceRow) -> f64| {
        let (lo, hi) = refs
            .iter()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        (hi - lo).max(1e-12)
    };
    let x_span = span(&|r| r.x_slave_m);
    let f_max = refs.iter().map(|r| r.f_hand_n.abs()).fold(1e-12, f64::max);
    let mut out = Vec::new();
    for (i, &(dt, h)) in cands.iter().enumerate().filter(|(i, _)| keep(*i)) {
        let sc = with_timing(base, dt, h, None);
        let r = scenario::run(&sc, |_| {})?;
        let rms = |y: &dyn Fn(&TraceRow) -> f64| {
            let s: f64 = refs
                .iter()
                .map(|q| (at(&r.trace, q.t_s, y) - y(q)).powi(2))
                .sum();
            (s / refs.len() as f64).sqrt()
        };
        out.push((
            i,
            CostPoint {
                scenario: label.to_string(),
                physics_step_s: dt,
                substep_s: h,
                wall_s: r.summary.wall_time_s,
                real_time_factor: r.summary.real_time_factor,
                position_error: rms(&|q| q.x_slave_m) / x_span,
                force_error: rms(&|q| q.f_hand_n) / f_max,
                bounded: r.summary.bounded,
            },
        ));
    }
    Ok(out)
}

/// One shard's share of an accuracy study (`accuracy --shard K/N`), written as
/// `accuracy-shard-K-of-N.toml` (TOML keeps every float exactly).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AccuracyPart {
    /// This shard `K` (0-based).
    pub shard: usize,
    /// Shards `N`.
    pub count: usize,
    /// What the shard's job read and was asked (`merge` refuses parts that differ).
    pub provenance: crate::scenario::provenance::Provenance,
    /// Candidates in the whole study.
    pub total: usize,
    /// Global candidate index `i` (`i mod N = K`) and its point.
    pub points: Vec<(usize, CostPoint)>,
}

/// The study's points in candidate order from its shards' parts: every shard `0..N` once, of one
/// study (same `N` and total), every candidate once.
pub fn assemble_accuracy(parts: &[AccuracyPart]) -> Result<Vec<CostPoint>, String> {
    let first = parts.first().ok_or("no accuracy parts")?;
    let (n, total) = (first.count, first.total);
    let mut seen = vec![false; n];
    for p in parts {
        if p.count != n || p.total != total {
            return Err(format!(
                "accuracy-shard-{}-of-{}.toml is from another study ({} candidates, {} shards; \
                 the first part says {total}, {n})",
                p.shard, p.count, p.total, p.count
            ));
        }
        if p.shard >= n || std::mem::replace(&mut seen[p.shard], true) {
            return Err(format!(
                "accuracy shard {} of {n} is there twice or out of range",
                p.shard
            ));
        }
    }
    if let Some(k) = seen.iter().position(|s| !s) {
        return Err(format!("accuracy-shard-{k}-of-{n}.toml is missing"));
    }
    let mut slots: Vec<Option<CostPoint>> = vec![None; total];
    for (i, pt) in parts.iter().flat_map(|p| p.points.iter()) {
        let slot = slots
            .get_mut(*i)
            .ok_or_else(|| format!("candidate {i} is beyond the study's {total}"))?;
        if slot.replace(pt.clone()).is_some() {
            return Err(format!("candidate {i} is in two parts"));
        }
    }
    slots
        .into_iter()
        .enumerate()
        .map(|(i, p)| p.ok_or_else(|| format!("candidate {i} is in no part")))
        .collect()
}

/// Writes `accuracy.csv`, one `accuracy_LABEL.png` per scenario (force error against wall time,
/// one curve per sub-step) into `dir`, and returns a markdown table.
pub fn write_accuracy(points: &[CostPoint], dir: &Path) -> Result<String, PerfError> {
    crate::output::create_dir(dir)?;
    let mut md = String::from(
        "| scenario | physics step [ms] | sub-step [ms] | wall [s] | real-time factor | position error | force error | bounded |\n|---|---|---|---|---|---|---|---|\n",
    );
    for p in points {
        let _ = writeln!(
            md,
            "| {} | {:.3} | {:.3} | {:.3} | {:.1} | {:.2e} | {:.2e} | {} |",
            p.scenario,
            p.physics_step_s * 1e3,
            p.substep_s * 1e3,
            p.wall_s,
            p.real_time_factor,
            p.position_error,
            p.force_error,
            p.bounded
        );
    }
    // The CSV staged, renamed once every figure is drawn.
    let mut batch = crate::output::Batch::new();
    batch.write(&dir.join("accuracy.csv"), |w| accuracy_csv(w, points))?;
    let mut labels: Vec<&str> = points.iter().map(|p| p.scenario.as_str()).collect();
    labels.dedup();
    for label in labels {
        let mut subs: Vec<f64> = points
            .iter()
            .filter(|p| p.scenario == label)
            .map(|p| p.substep_s)
            .collect();
        subs.sort_by(|a, b| a.total_cmp(b));
        subs.dedup();
        let series = subs
            .iter()
            .map(|&h| {
                let mut pts: Vec<(f64, f64)> = points
                    .iter()
                    .filter(|p| p.scenario == label && p.substep_s == h && p.bounded)
                    .map(|p| (p.wall_s, p.force_error))
                    .collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                Series::new(format!("sub-step {:.3} ms", h * 1e3), pts)
            })
            .filter(|s| s.points.len() >= 2)
            .collect();
        line_plot(
            &dir.join(format!("accuracy_{label}.png")),
            &LinePlot {
                title: format!(
                    "{label}: felt-force error vs cost (points: physics steps 0.25 ms … 1/60 s)"
                ),
                x_label: "wall-clock time of the run [s]".into(),
                y_label: "relative RMS force error".into(),
                series,
                log_x: true,
                log_y: true,
            },
            (1000, 600),
        )?;
    }
    batch.commit()?;
    Ok(md)
}

/// `accuracy.csv` of `points` (the `csv` crate; floats as `{:e}`).
fn accuracy_csv<W: std::io::Write>(w: W, points: &[CostPoint]) -> std::io::Result<()> {
    let mut w = crate::output::csv_writer(w);
    w.write_record([
        "scenario",
        "physics_step_s",
        "substep_s",
        "wall_s",
        "real_time_factor",
        "position_error",
        "force_error",
        "bounded",
    ])?;
    for p in points {
        let e = |x: f64| format!("{x:e}");
        w.write_record([
            p.scenario.clone(),
            e(p.physics_step_s),
            e(p.substep_s),
            e(p.wall_s),
            e(p.real_time_factor),
            e(p.position_error),
            e(p.force_error),
            p.bounded.to_string(),
        ])?;
    }
    w.flush()
}
