//! The coupling-accuracy table of `docs/coupling.md` (issue 12): Rapier runs against the
//! Rapier-free reference for each coupling scheme, joint kind, physics step and drive.
//!
//! Error figure ([`crate::scenario::reference_check`]): the largest absolute deviation over the
//! whole run (start transient included), at every physics step, divided by half the
//! reference's peak-to-peak. Orders are the least-squares slopes of `log e` against `log Δt`
//! over the 2, 1 and 0.5 ms rows.

use crate::scenario::{compare_with_reference, ReferenceComparison, Scenario, ScenarioError};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

/// One drive of the table.
#[derive(Clone, Debug, PartialEq)]
pub struct CouplingCase {
    /// Short label.
    pub name: &'static str,
    /// The `[operator]` table's body (TOML).
    pub operator: String,
    /// Run length \[s\].
    pub duration: f64,
}

/// The drives measured: hand-position tracking over 5–40 mm and 0.2–2 Hz, the force-driven
/// hand, and a small-signal force step on the master with the hand holding.
pub fn cases() -> Vec<CouplingCase> {
    let sine = |a: f64, f: f64| {
        format!(
            "drive = \"hand_position\"\nprofile = {{ kind = \"sine\", amplitude = {a}, \
             frequency = {f} }}"
        )
    };
    vec![
        CouplingCase {
            name: "track 5 mm 2 Hz",
            operator: sine(0.005, 2.0),
            duration: 2.0,
        },
        CouplingCase {
            name: "track 18 mm 0.7 Hz",
            operator: sine(0.018, 0.7),
            duration: 3.0,
        },
        CouplingCase {
            name: "track 20 mm 0.4 Hz",
            operator: sine(0.02, 0.4),
            duration: 5.0,
        },
        CouplingCase {
            name: "track 40 mm 0.2 Hz",
            operator: sine(0.04, 0.2),
            duration: 5.0,
        },
        CouplingCase {
            name: "hand force 3 N 1.5 Hz",
            operator: "drive = \"hand_force\"\nprofile = { kind = \"sine\", amplitude = 3.0, \
                       frequency = 1.5 }"
                .into(),
            duration: 3.0,
        },
        CouplingCase {
            name: "step 0.2 N, hand holding",
            operator: "drive = \"hand_position\"\nprofile = { kind = \"hold\" }\n\
                       disturbance = { kind = \"step\", from = 0.0, to = 0.2, at = 0.1 }"
                .into(),
            duration: 1.5,
        },
    ]
}

/// One measured row.
#[derive(Clone, Debug, PartialEq)]
pub struct CouplingRow {
    /// Scheme (`predicted`, `semi_implicit`).
    pub scheme: &'static str,
    /// Joint kind (`impulse`, `multibody`).
    pub joints: &'static str,
    /// Drive label.
    pub case: &'static str,
    /// Physics step \[s\].
    pub dt: f64,
    /// The comparison.
    pub result: ReferenceComparison,
}

/// The physics steps of the table \[s\]: 1/60, 4, 2, 1, 0.5 ms.
pub const STEPS: [f64; 5] = [1.0 / 60.0, 4e-3, 2e-3, 1e-3, 5e-4];

/// Runs every scheme × joint kind × case × step (in parallel), the reference at 20 µs.
pub fn measure() -> Result<Vec<CouplingRow>, ScenarioError> {
    let mut jobs = Vec::new();
    for scheme in ["predicted", "semi_implicit"] {
        for joints in ["impulse", "multibody"] {
            for case in cases() {
                for dt in STEPS {
                    jobs.push((scheme, joints, case.clone(), dt));
                }
            }
        }
    }
    jobs.par_iter()
        .map(|(scheme, joints, case, dt)| {
            let text = format!(
                "rig = \"builtin:teleop_5m\"\nduration = {}\nphysics_step = {dt}\n\
                 joints = \"{joints}\"\ncoupling = \"{scheme}\"\n[operator]\n{}\n\
                 [slave]\nmode = \"free\"\n",
                case.duration, case.operator
            );
            let sc = Scenario::from_str(&text, "coupling_table.toml", Path::new("."))?;
            Ok(CouplingRow {
                scheme,
                joints,
                case: case.name,
                dt: *dt,
                result: compare_with_reference(&sc, 2e-5, 1e6)?,
            })
        })
        .collect()
}

/// Rapier's sub-steps per physics step (`num_solver_iterations`) of the solver table.
pub const SOLVER_ITERATIONS: [usize; 4] = [1, 2, 4, 8];

/// One row of the solver table: a drive at the 1 ms step with `iterations` sub-steps.
#[derive(Clone, Debug)]
pub struct IterationRow {
    /// Joint kind (`impulse`, `multibody`).
    pub joints: &'static str,
    /// Drive label.
    pub case: &'static str,
    /// `num_solver_iterations`.
    pub iterations: usize,
    /// The comparison.
    pub result: ReferenceComparison,
}

/// The accuracy cost of fewer Rapier sub-steps: every drive of [`cases`] at the 1 ms step with
/// the predicted scheme, for each joint kind and each of [`SOLVER_ITERATIONS`], against the
/// reference at 20 µs (in parallel).
pub fn measure_iterations() -> Result<Vec<IterationRow>, ScenarioError> {
    let mut jobs = Vec::new();
    for joints in ["impulse", "multibody"] {
        for case in cases() {
            for n in SOLVER_ITERATIONS {
                jobs.push((joints, case.clone(), n));
            }
        }
    }
    jobs.par_iter()
        .map(|(joints, case, n)| {
            let text = format!(
                "rig = \"builtin:teleop_5m\"\nduration = {}\nphysics_step = 0.001\n\
                 solver_iterations = {n}\njoints = \"{joints}\"\n[operator]\n{}\n\
                 [slave]\nmode = \"free\"\n",
                case.duration, case.operator
            );
            let sc = Scenario::from_str(&text, "solver_table.toml", Path::new("."))?;
            Ok(IterationRow {
                joints,
                case: case.name,
                iterations: *n,
                result: compare_with_reference(&sc, 2e-5, 1e6)?,
            })
        })
        .collect()
}

/// The solver table as markdown: a column per sub-step count, each cell
/// `master / slave / felt` in % of the amplitude (as [`markdown`]).
pub fn iterations_markdown(rows: &[IterationRow]) -> String {
    let mut s = String::new();
    for joints in ["impulse", "multibody"] {
        let _ = writeln!(
            s,
            "\n**predicted, {joints} joints, 1 ms** — max error in % of the amplitude, master / \
             slave / felt force, by Rapier sub-steps per step\n"
        );
        let _ = write!(s, "| drive |");
        for n in SOLVER_ITERATIONS {
            let _ = write!(s, " n = {n} |");
        }
        let _ = writeln!(s);
        let _ = write!(s, "|---|");
        for _ in SOLVER_ITERATIONS {
            let _ = write!(s, "---|");
        }
        let _ = writeln!(s);
        for case in cases() {
            let _ = write!(s, "| {} |", case.name);
            for n in SOLVER_ITERATIONS {
                let r = rows
                    .iter()
                    .find(|r| r.joints == joints && r.case == case.name && r.iterations == n);
                s.push_str(&cell(r.map(|r| &r.result)));
            }
            let _ = writeln!(s);
        }
    }
    s
}

fn order(rows: &[&CouplingRow], f: impl Fn(&ReferenceComparison) -> f64) -> f64 {
    let e = |dt: f64| {
        rows.iter()
            .find(|r| (r.dt - dt).abs() < 1e-12)
            .map_or(f64::NAN, |r| f(&r.result))
    };
    (e(2e-3) / e(5e-4)).log2() / 2.0
}

/// The rows as markdown: one table per scheme and joint kind, a column per step, each cell
/// `master / slave / felt` in % of the amplitude, and the observed orders.
pub fn markdown(rows: &[CouplingRow]) -> String {
    let mut s = String::new();
    for scheme in ["predicted", "semi_implicit"] {
        for joints in ["impulse", "multibody"] {
            let _ = writeln!(
                s,
                "\n**{scheme}, {joints} joints** — max error in % of the amplitude, \
                 master / slave / felt force; order from 2, 1, 0.5 ms\n"
            );
            let _ = write!(s, "| drive |");
            for dt in STEPS {
                let _ = write!(s, " {} |", step_label(dt));
            }
            let _ = writeln!(s, " order m / s / felt |");
            let _ = write!(s, "|---|");
            for _ in STEPS {
                let _ = write!(s, "---|");
            }
            let _ = writeln!(s, "---|");
            for case in cases() {
                let mine: Vec<&CouplingRow> = rows
                    .iter()
                    .filter(|r| r.scheme == scheme && r.joints == joints && r.case == case.name)
                    .collect();
                let _ = write!(s, "| {} |", case.name);
                for dt in STEPS {
                    let r = mine.iter().find(|r| (r.dt - dt).abs() < 1e-12);
                    s.push_str(&cell(r.map(|r| &r.result)));
                }
                let _ = writeln!(
                    s,
                    " {:.2} / {:.2} / {:.2} |",
                    order(&mine, |c| c.master.relative()),
                    order(&mine, |c| c.slave.relative()),
                    order(&mine, |c| c.felt.relative())
                );
            }
        }
    }
    s
}

/// One table cell: ` master / slave / felt |` in % of the amplitude, or ` – |`.
fn cell(r: Option<&ReferenceComparison>) -> String {
    match r {
        Some(c) => format!(
            " {} / {} / {} |",
            pct(c.master.relative()),
            pct(c.slave.relative()),
            pct(c.felt.relative())
        ),
        None => " – |".into(),
    }
}

fn step_label(dt: f64) -> String {
    if (dt - 1.0 / 60.0).abs() < 1e-9 {
        "1/60 s".into()
    } else {
        format!("{} ms", dt * 1e3)
    }
}

fn pct(x: f64) -> String {
    if !x.is_finite() {
        "∞".into()
    } else if x >= 10.0 {
        ">1000".into()
    } else if x >= 0.1 {
        format!("{:.1}", 100.0 * x)
    } else if x >= 0.001 {
        format!("{:.2}", 100.0 * x)
    } else {
        format!("{:.4}", 100.0 * x)
    }
}
