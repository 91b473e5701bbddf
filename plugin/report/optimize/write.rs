//! The optimisation's outputs: `pareto.csv` (every non-dominated design: variables SI, every
//! metric, objectives as minimised), `pareto.png`, `sensitivity.csv` (method, statistic,
//! output, variable, value), `sensitivity.png` and `report.md`, staged and renamed together
//! ([`crate::output::Batch`]; the figures are written first, each renamed when complete).

use super::figure::{pareto_png, sensitivity_png};
use super::part::Outcome;
use super::verify::{FELT_TOLERANCE, GROWTH_FLOOR_M, RATIO_TOLERANCE};
use super::{OptimizeError, RigProblem, Sense, Spec};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

/// A float for the CSV: Rust's shortest round-trip form.
fn num(v: f64) -> String {
    format!("{v:e}")
}

/// Writes every output of `outcome` into `out`; returns the report's Markdown.
pub fn write_outputs(
    spec: &Spec,
    outcome: &Outcome,
    out: &Path,
    seconds: f64,
) -> Result<String, OptimizeError> {
    let problem = RigProblem::new(spec);
    let metrics = problem.metrics().to_vec();
    let mut batch = crate::output::Batch::new();
    batch.write(&out.join("pareto.csv"), |w| {
        let mut c = crate::output::csv_writer(w);
        let mut head: Vec<String> = spec.variables.iter().map(|v| v.name.clone()).collect();
        head.extend(metrics.iter().map(|m| m.name().to_string()));
        head.extend((0..spec.objectives.len()).map(|i| format!("objective_{i}")));
        head.push("violation".into());
        c.write_record(&head)?;
        for d in &outcome.front {
            let row: Vec<String> = d
                .values
                .iter()
                .chain(&d.metrics)
                .chain(&d.objectives)
                .chain(std::iter::once(&d.violation))
                .map(|&v| num(v))
                .collect();
            c.write_record(&row)?;
        }
        c.flush()
    })?;
    let names: Vec<String> = spec.variables.iter().map(|v| v.name.clone()).collect();
    if let Some(s) = &outcome.sensitivity {
        batch.write(&out.join("sensitivity.csv"), |w| {
            let mut c = crate::output::csv_writer(w);
            c.write_record(["method", "statistic", "output", "variable", "value"])?;
            for (stat, table) in &s.statistics {
                for (o, row) in table.iter().enumerate() {
                    for (j, v) in row.iter().enumerate() {
                        c.write_record([
                            format!("{:?}", s.method).to_lowercase(),
                            stat.clone(),
                            s.outputs[o].name().to_string(),
                            names[j].clone(),
                            num(*v),
                        ])?;
                    }
                }
            }
            c.flush()
        })?;
        if let Some((stat, table)) = s.statistics.first() {
            let outs: Vec<String> = s.outputs.iter().map(|m| m.name().to_string()).collect();
            sensitivity_png(
                &out.join("sensitivity.png"),
                table,
                &outs,
                &names,
                &format!("Sensitivity ({stat}, each row scaled to its largest)"),
            )?;
        }
    }
    // No feasible design: the CSV (its header) and the report say so; there is no front to draw.
    if !outcome.front.is_empty() {
        draw_pareto(spec, outcome, &out.join("pareto.png"))?;
    }
    let md = report_markdown(spec, outcome, seconds);
    batch.write(&out.join("report.md"), |w| w.write_all(md.as_bytes()))?;
    batch.commit()?;
    Ok(md)
}

/// The objective's value as the metric reads (a maximised one un-negated).
fn shown(spec: &Spec, i: usize, v: f64) -> f64 {
    match spec.objectives[i].sense {
        Sense::Minimize => v,
        Sense::Maximize => -v,
    }
}

fn draw_pareto(spec: &Spec, outcome: &Outcome, path: &Path) -> Result<(), OptimizeError> {
    let name = |i: usize| spec.objectives[i].metric.name().to_string();
    let pts: Vec<(f64, f64, f64)> = outcome
        .front
        .iter()
        .map(|d| {
            let o = |i: usize| d.objectives.get(i).map_or(f64::NAN, |&v| shown(spec, i, v));
            let c = if spec.objectives.len() > 2 {
                o(2)
            } else {
                d.values[0]
            };
            (o(0), if spec.objectives.len() > 1 { o(1) } else { c }, c)
        })
        .collect();
    let colour = if spec.objectives.len() > 2 {
        name(2)
    } else {
        spec.variables[0].name.clone()
    };
    let y = if spec.objectives.len() > 1 {
        name(1)
    } else {
        spec.variables[0].name.clone()
    };
    let title = format!(
        "Pareto front ({}): {}",
        outcome.front.len(),
        spec.file.rsplit('/').next().unwrap_or(&spec.file)
    );
    Ok(pareto_png(path, &pts, (&name(0), &y, &colour), &title)?)
}

/// The report: the spec in words, the front, the sensitivity ranking, the verification.
pub fn report_markdown(spec: &Spec, outcome: &Outcome, seconds: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Design optimisation: {}\n", spec.file);
    let _ = writeln!(
        s,
        "Rig: `{}`, controller timing {:?}. NSGA-II: {} islands × population {} × {} \
         generations (seed {}); {} designs in the merged populations; run time {seconds:.1} s.\n",
        spec.rig_path.display(),
        spec.timing,
        outcome.islands,
        spec.search.population,
        spec.search.generations,
        spec.search.seed,
        outcome.population
    );
    let _ = writeln!(
        s,
        "## Variables\n\n| name | lower | upper | scale | base | unit |\n|---|---|---|---|---|---|"
    );
    for v in &spec.variables {
        let _ = writeln!(
            s,
            "| `{}` | {:e} | {:e} | {:?} | {:e} | {} |",
            v.name, v.lower, v.upper, v.scale, v.base, v.unit
        );
    }
    let _ = writeln!(s, "\n## Objectives and constraints\n");
    for o in &spec.objectives {
        let _ = writeln!(s, "- {:?} `{}`", o.sense, o.metric.name());
    }
    for c in &spec.constraints {
        let _ = writeln!(
            s,
            "- constraint `{}`: {} ≤ value ≤ {}",
            c.metric.name(),
            c.min.map_or("−∞".into(), |v| v.to_string()),
            c.max.map_or("+∞".into(), |v| v.to_string())
        );
    }
    front_table(&mut s, spec, outcome);
    sensitivity_section(&mut s, spec, outcome);
    verification_section(&mut s, outcome);
    s
}

fn front_table(s: &mut String, spec: &Spec, outcome: &Outcome) {
    let problem = RigProblem::new(spec);
    let _ = writeln!(
        s,
        "\n## Non-dominated designs ({})\n\nFigure: `pareto.png`; every design with all its \
         metrics: `pareto.csv`.\n",
        outcome.front.len()
    );
    if outcome.front.is_empty() {
        let _ = writeln!(
            s,
            "No design of the search is feasible: no figure. Widen the bounds or relax the \
             constraints.\n"
        );
        return;
    }
    let mut head = String::from("| # |");
    let mut rule = String::from("|---|");
    for v in &spec.variables {
        let _ = write!(head, " `{}` |", v.name);
        rule.push_str("---|");
    }
    for m in problem.metrics() {
        let _ = write!(head, " {} |", m.name());
        rule.push_str("---|");
    }
    let _ = writeln!(s, "{head}\n{rule}");
    let picks = super::part::spread(outcome.front.len(), 12);
    for i in picks {
        let d = &outcome.front[i];
        let mut row = format!("| {i} |");
        for v in &d.values {
            let _ = write!(row, " {v:.4e} |");
        }
        for v in &d.metrics {
            let _ = write!(row, " {v:.4} |");
        }
        let _ = writeln!(s, "{row}");
    }
}

fn sensitivity_section(s: &mut String, spec: &Spec, outcome: &Outcome) {
    let Some(z) = &outcome.sensitivity else {
        return;
    };
    let _ = writeln!(
        s,
        "\n## Sensitivity ({:?}, {} design points)\n\nPer output the variables by the ranking \
         statistic (`{}`, {}); full table `sensitivity.csv`, figure `sensitivity.png`.\n",
        z.method,
        z.points,
        z.statistics.first().map_or("-", |t| t.0.as_str()),
        match z.method {
            super::spec::Method::Sobol => "the share of the output's variance",
            _ => "output units per variable range in search coordinates",
        }
    );
    if let Some((_, table)) = z.statistics.first() {
        for (o, row) in table.iter().enumerate() {
            let mut order: Vec<usize> = (0..row.len()).collect();
            order.sort_by(|&a, &b| row[b].abs().total_cmp(&row[a].abs()));
            let ranked: Vec<String> = order
                .iter()
                .map(|&j| format!("`{}` {:.3e}", spec.variables[j].name, row[j]))
                .collect();
            let _ = writeln!(s, "- `{}`: {}", z.outputs[o].name(), ranked.join(" > "));
        }
    }
    if !z.dropped.is_empty() {
        let d: Vec<&str> = z.dropped.iter().map(|m| m.name()).collect();
        let _ = writeln!(
            s,
            "\nLeft out (undefined at some design point): {}",
            d.join(", ")
        );
    }
}

fn verification_section(s: &mut String, outcome: &Outcome) {
    if outcome.verifications.is_empty() {
        return;
    }
    let _ = writeln!(
        s,
        "\n## Nonlinear verification on Rapier\n\nFelt stiffness of the wall run against the \
         linear held-slave stiffness (tolerance {:.0} %), tracking amplitude ratio against \
         `|G(f)|` (tolerance {:.0} %), growth: the tracking run's residual about the sine fit, \
         first 0.25 s and last second (grows: above {:.1} mm and ten times the first, or \
         stopped by the divergence monitor).\n",
        FELT_TOLERANCE * 100.0,
        RATIO_TOLERANCE * 100.0,
        GROWTH_FLOOR_M * 1e3
    );
    let _ = writeln!(
        s,
        "| # | values | linear stable | K_t linear [N/mm] | K_felt Rapier [N/mm] | ratio linear | \
         ratio Rapier | residual early/late [mm] | grows | agrees |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    let opt = |v: Option<f64>, k: f64| v.map_or("-".into(), |x| format!("{:.4}", x * k));
    for (i, v) in &outcome.verifications {
        let vals: Vec<String> = v.values.iter().map(|x| format!("{x:.3e}")).collect();
        let _ = writeln!(
            s,
            "| {i} | {} | {} | {:.4} | {} | {} | {} | {} | {} | {} |",
            vals.join(", "),
            v.linear_stable,
            v.predicted_felt_n_per_m * 1e-3,
            opt(v.wall_felt_n_per_m, 1e-3),
            opt(v.predicted_ratio, 1.0),
            opt(v.tracking_ratio, 1.0),
            v.tracking_residual_m.map_or("-".into(), |(a, b)| format!(
                "{:.4}/{:.4}",
                a * 1e3,
                b * 1e3
            )),
            v.grows,
            v.agrees()
        );
    }
    for (_, v) in &outcome.verifications {
        for d in &v.diverged {
            let _ = writeln!(s, "\n- diverged: {d}");
        }
    }
}
