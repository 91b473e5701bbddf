//! The experiment column of reproduction.md (issue 16): which of the imperfections the paper
//! names — seal friction, valve null offset, cylinder leakage — explain its *measured* figures
//! (2 mm mean tracking error in motion, 0.6 mm at rest, 0.23 N/mm open-loop stiffness), each
//! identified from one figure and then checked against the others by simulation.

use super::{scenario, ParamSet, ReproError, Scenario, Timing, HELD, TRACKING};
use crate::analysis::calibrate::{self, Metric, Target};
use crate::numeric::{try_bisect, Stop};
use std::fmt::Write;

/// The paper's measured figures (§6, results): mean tracking error in motion \[m\], error at
/// rest \[m\], open-loop stiffness [N/m].
pub const MEASURED: (f64, f64, f64) = (2e-3, 0.6e-3, 230.0);

/// One candidate parameter set and what the rig does with it.
#[derive(Clone, Debug, Default)]
pub struct ExperimentRow {
    /// What the set adds to the base.
    pub label: String,
    /// The whole set (base included).
    pub params: ParamSet,
    /// Mean |x_m − x_s| of the 25 mm / 0.4 Hz tracking run \[m\].
    pub tracking: f64,
    /// |x_m − x_s| at rest after a 12.5 mm move \[m\].
    pub rest: f64,
    /// Open-loop stiffness, held slave, simulated [N/m].
    pub passive: f64,
}

/// The identified values and the rows.
#[derive(Clone, Debug, Default)]
pub struct Experiment {
    /// The base set: the supply pressure fitted to 0.23 N/mm.
    pub base: ParamSet,
    /// Seal friction `F_c` on both cylinders that gives 2 mm tracking with the documented hand
    /// \[N\] (NaN: none in 0.2–5 N does).
    pub coulomb: f64,
    /// Slave seal friction `F_c` that gives 2 mm tracking with a firm grip (`k_h` = 5 kN/m) \[N\].
    pub coulomb_firm: f64,
    /// The largest mean tracking error any slave friction can give with the documented hand:
    /// a stuck slave, `(2/π)·A·k_h/(k_h + K_s)` for the 12.5 mm amplitude `A` \[m\].
    pub stuck_cap: f64,
    /// Null-offset difference `x_0,1 − x_0,2` that gives 0.6 mm at rest (closed form) \[-\].
    pub offset: f64,
    /// The null-offset difference that, with the firm-grip slave friction, gives 0.6 mm at
    /// rest in total \[-\] (NaN if none in `[0, offset]` does).
    pub offset_with_friction: f64,
    /// Slave piston-seal gap coefficient that gives 0.6 mm at rest \[m³\] (NaN if none does).
    pub leak: f64,
    /// Candidate sets, base first.
    pub rows: Vec<ExperimentRow>,
}

fn friction(fc: f64) -> [(String, f64); 2] {
    // No Stribeck peak: the paper gives no break-away figure, so F_b = F_c.
    [
        ("cylinder.*.coulomb_friction".into(), fc),
        ("cylinder.*.breakaway_friction".into(), fc),
    ]
}

/// A firm grip on the master handle [N/m] (the documented hand is 500 N/m).
const FIRM_GRIP: f64 = 5000.0;

fn slave_friction_firm_grip(fc: f64) -> [(String, f64); 3] {
    [
        ("cylinder.slave.coulomb_friction".into(), fc),
        ("cylinder.slave.breakaway_friction".into(), fc),
        ("hand.stiffness".into(), FIRM_GRIP),
    ]
}

fn with(base: &ParamSet, extra: &[(String, f64)]) -> ParamSet {
    let mut p = base.clone();
    for (k, v) in extra {
        p.insert(k.clone(), *v);
    }
    p
}

fn run(
    name: &str,
    top: &str,
    body: &str,
    params: &ParamSet,
) -> Result<scenario::Summary, ReproError> {
    Ok(scenario::run(&scenario(name, top, body, params, &[])?, |_| {})?.summary)
}

/// Mean |x_m − x_s| of the 25 mm / 0.4 Hz tracking run \[m\] (NaN if it left its bounds).
fn tracking(params: &ParamSet) -> Result<f64, ReproError> {
    let t = run("experiment-tracking", "duration = 10.0", TRACKING, params)?;
    Ok(if t.bounded {
        t.tracking_error_mean_abs_m
    } else {
        f64::NAN
    })
}

/// |x_m − x_s| at rest after a 12.5 mm move \[m\].
fn rest(params: &ParamSet) -> Result<f64, ReproError> {
    let r = run(
        "experiment-rest",
        "duration = 4.0",
        "[operator]\ndrive = \"hand_position\"\n\
         profile = { kind = \"ramp\", to = 0.15, start = 0.2, duration = 1.0 }\n\
         [slave]\nmode = \"free\"\n",
        params,
    )?;
    Ok(r.steady.error_m.abs())
}

/// Simulates the three measured figures for `params`.
fn measure(label: &str, params: &ParamSet) -> Result<ExperimentRow, ReproError> {
    let passive = run(
        "experiment-passive",
        "duration = 4.0",
        &format!("[controller]\nenabled = false\n{HELD}"),
        params,
    )?;
    Ok(ExperimentRow {
        label: label.into(),
        params: params.clone(),
        tracking: tracking(params)?,
        rest: rest(params)?,
        passive: passive.steady_stiffness_n_per_m.unwrap_or(f64::NAN),
    })
}

/// Bisection on a monotone `f` between `lo` and `hi` for `f(x) = target` (`rel` relative
/// tolerance on x); NaN when the target is outside `[f(lo), f(hi)]`.
fn solve(
    mut f: impl FnMut(f64) -> Result<f64, ReproError>,
    target: f64,
    (lo, hi): (f64, f64),
    rel: f64,
) -> Result<f64, ReproError> {
    let (flo, fhi) = (f(lo)?, f(hi)?);
    // Not bracketed (or a NaN end): no solution in the interval.
    let bracketed = (flo - target) * (fhi - target) <= 0.0;
    if !bracketed {
        return Ok(f64::NAN);
    }
    let rising = fhi > flo;
    // At most 2000 halvings: far beyond the 53 that exhaust an f64 bracket.
    let stop = Stop::Relative { rel, max: 2000 };
    let holds = |x| -> Result<bool, ReproError> { Ok((f(x)? < target) == rising) };
    let (lo, hi) = try_bisect(lo, hi, holds, stop)?;
    Ok(0.5 * (lo + hi))
}

/// Identifies each imperfection from one measured figure and simulates every candidate set.
#[expect(
    clippy::too_many_lines,
    reason = "the identification experiment's steps in order, each a few lines with its own figure"
)]
pub fn identify(progress: &mut dyn FnMut(&str)) -> Result<Experiment, ReproError> {
    progress("experiment: supply pressure for 0.23 N/mm");
    let wall = Scenario::default_wall()?;
    let fit = calibrate::calibrate(
        &wall,
        &["reservoir.supply.pressure".to_string()],
        &[Target {
            metric: Metric::PassiveStiffness,
            value: MEASURED.2 * 1e-3,
            sigma: None,
        }],
        Timing::Sampled,
    )?;
    let base: ParamSet = fit
        .params
        .iter()
        .map(|p| (p.name.clone(), p.value))
        .collect();
    let mut e = Experiment {
        base: base.clone(),
        ..Default::default()
    };
    e.rows
        .push(measure("base (supply fitted to 0.23 N/mm)", &base)?);
    // The base's resolved parameters (gains, hand, valve, area), read once.
    let base_sc = scenario("experiment-base", "duration = 1.0", TRACKING, &base, &[])?;

    // Seal friction: the tracking error grows with F_c (≈ F_c/K_s); 0.2–5 N brackets 2 mm.
    progress("experiment: seal friction for 2 mm tracking");
    e.coulomb = solve(
        |fc| tracking(&with(&base, &friction(fc))),
        MEASURED.0,
        (0.2, 5.0),
        2e-3,
    )?;
    if e.coulomb.is_finite() {
        let p = with(&base, &friction(e.coulomb));
        e.rows.push(measure(
            &format!("seal friction F_c = {:.2} N (both cylinders)", e.coulomb),
            &p,
        )?);
    }
    // With the documented hand a stuck slave caps the error: the master then moves only as far
    // as the hand spring yields against K_s.
    let (kh, ks) = (
        base_sc.hand.stiffness.value,
        base_sc.circuit.controllers[0].ks.value,
    );
    e.stuck_cap = 2.0 / std::f64::consts::PI * 0.0125 * kh / (kh + ks);
    progress("experiment: slave seal friction for 2 mm tracking, firm grip");
    e.coulomb_firm = solve(
        |fc| tracking(&with(&base, &slave_friction_firm_grip(fc))),
        MEASURED.0,
        (0.5, 20.0),
        2e-3,
    )?;
    if e.coulomb_firm.is_finite() {
        e.rows.push(measure(
            &format!(
                "slave seal friction F_c = {:.2} N, firm grip k_h = {:.0} kN/m",
                e.coulomb_firm,
                FIRM_GRIP * 1e-3
            ),
            &with(&base, &slave_friction_firm_grip(e.coulomb_firm)),
        )?);
    }
    // Null offset: e_rest = A_p·(x_0,1 − x_0,2)/(K_s·K_v·K_p) (docs/model.md), split ±.
    progress("experiment: valve null offset for 0.6 mm at rest");
    let (c, v, cy) = (
        &base_sc.circuit.controllers[0],
        &base_sc.circuit.valves[0],
        &base_sc.circuit.cylinders[0],
    );
    e.offset = MEASURED.1 * c.ks.value * v.spool.gain.value * c.kp.value / cy.area.value;
    let offset = [
        ("valve.v1.null_offset".to_string(), 0.5 * e.offset),
        ("valve.v2.null_offset".to_string(), -0.5 * e.offset),
    ];
    e.rows.push(measure(
        &format!(
            "valve null offsets ±{:.2} % (x_0,1 − x_0,2 = {:.3})",
            50.0 * e.offset,
            e.offset
        ),
        &with(&base, &offset),
    )?);
    // Leakage across the slave piston: at rest the valves must keep feeding it, which takes a
    // pressure error; bisection on the gap coefficient (1e-17 … 1e-12 m³).
    progress("experiment: slave piston leakage for 0.6 mm at rest");
    let leak = |c: f64| [("cylinder.slave.piston_leakage".to_string(), c)];
    e.leak = solve(
        |lc| rest(&with(&base, &leak(lc))),
        MEASURED.1,
        (1e-17, 1e-12),
        2e-3,
    )?;
    if e.leak.is_finite() {
        e.rows.push(measure(
            &format!("slave piston leakage C_p = {:.2e} m³", e.leak),
            &with(&base, &leak(e.leak)),
        )?);
    }
    if e.coulomb_firm.is_finite() {
        progress("experiment: friction and offset together");
        let both = |dx: f64| {
            let mut p = slave_friction_firm_grip(e.coulomb_firm).to_vec();
            p.push(("valve.v1.null_offset".to_string(), 0.5 * dx));
            p.push(("valve.v2.null_offset".to_string(), -0.5 * dx));
            p
        };
        e.rows.push(measure(
            "slave seal friction (firm grip) and the null offsets above",
            &with(&base, &both(e.offset)),
        )?);
        // The offset refitted with the friction present, for 0.6 mm at rest in total.
        e.offset_with_friction = solve(
            |dx| rest(&with(&base, &both(dx))),
            MEASURED.1,
            (0.0, e.offset),
            2e-3,
        )?;
        if e.offset_with_friction.is_finite() {
            e.rows.push(measure(
                &format!(
                    "slave seal friction (firm grip) and null offsets refitted together \
                     (x_0,1 − x_0,2 = {:.4})",
                    e.offset_with_friction
                ),
                &with(&base, &both(e.offset_with_friction)),
            )?);
        }
    }
    Ok(e)
}

/// Whether `got` is within 20 % of `want` (the bound for a claimed figure).
fn within(got: f64, want: f64) -> bool {
    got.is_finite() && (got - want).abs() <= 0.2 * want
}

/// The experiment section of reproduction.md.
pub fn experiment_markdown(e: &Experiment) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\n## The experiment's numbers\n\n\
         The paper's *measured* figures are {} mm mean tracking error in motion (25 mm at \
         0.4 Hz), {} mm at rest and {} N/mm open-loop stiffness; its simulation gives a third of \
         the first and zero for the second, and it names the cause: Coulomb friction (motion), \
         cylinder leakage and an incorrect valve offset (rest). Each imperfection \
         (docs/model.md §4) is identified from one figure on a base whose supply pressure is \
         fitted to 0.23 N/mm, then every set is simulated for all three \
         (`pneumatic-teleop reproduce`). ✓ marks a figure within 20 % of the measurement.\n",
        MEASURED.0 * 1e3,
        MEASURED.1 * 1e3,
        MEASURED.2 * 1e-3
    );
    let _ = writeln!(
        s,
        "| set | tracking mean abs [mm] | error at rest [mm] | open-loop [N/mm] |\n|---|---|---|---|"
    );
    let _ = writeln!(
        s,
        "| paper, measured | {:.1} | {:.1} | {:.2} |",
        MEASURED.0 * 1e3,
        MEASURED.1 * 1e3,
        MEASURED.2 * 1e-3
    );
    let mark = |ok: bool| if ok { " ✓" } else { "" };
    for r in &e.rows {
        let _ = writeln!(
            s,
            "| {} | {:.3}{} | {:.3}{} | {:.3}{} |",
            r.label,
            r.tracking * 1e3,
            mark(within(r.tracking, MEASURED.0)),
            r.rest * 1e3,
            mark(within(r.rest, MEASURED.1)),
            r.passive * 1e-3,
            mark(within(r.passive, MEASURED.2)),
        );
    }
    let explains = |r: &ExperimentRow| {
        within(r.tracking, MEASURED.0)
            && within(r.rest, MEASURED.1)
            && within(r.passive, MEASURED.2)
    };
    let all: Vec<&str> = e
        .rows
        .iter()
        .filter(|r| explains(r))
        .map(|r| r.label.as_str())
        .collect();
    let _ = writeln!(
        s,
        "\nIdentified: seal friction on both cylinders with the documented hand (k_h = 500 N/m): \
         {} N for 2 mm in motion — a stuck slave caps the mean error at \
         (2/π)·A·k_h/(k_h + K_s) = {:.2} mm, because the operator's hand then only yields \
         against K_s; slave seal friction with a firm grip (k_h = 5 kN/m): {} N; null-offset \
         difference {} for 0.6 mm at rest (closed form `A_p·Δx_0/(K_s·K_v·K_p)`); slave piston \
         leakage {} m³ for 0.6 mm at rest (at rest the proportional pressure loop feeds a leak \
         with almost no pressure error, so leakage moves the rest error little).\n\n\
         A null offset also lowers the open-loop figure: with the controller off the spools \
         centre, and an offset spool keeps filling one side and venting the other, so the \
         trapped-gas stiffness is measured about a shifted pressure pair (a valve that closes \
         tight when switched off would not). The refitted friction-plus-offset set explains \
         motion and rest; its open-loop figure is what the offsets leave of it.\n\n\
         All three figures together within 20 %: {}.\n",
        fmt_or_none(e.coulomb, 2),
        e.stuck_cap * 1e3,
        fmt_or_none(e.coulomb_firm, 2),
        fmt_or_none(e.offset, 4),
        if e.leak.is_finite() {
            format!("{:.2e}", e.leak)
        } else {
            "— (no gap up to 1e-12 m³ gives it)".into()
        },
        if all.is_empty() {
            "none of the sets".to_string()
        } else {
            all.join("; ")
        }
    );
    s
}

fn fmt_or_none(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        "— (not reachable in the bracket)".into()
    }
}
