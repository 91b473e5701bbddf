//! Design optimisation (issue 28): the spec's typed errors, NSGA-II's front against a
//! brute-force grid on a two-variable rig problem, Morris sensitivities against finite
//! differences and the calibration elasticities, the nonlinear verification, shard + merge.

use pneumatic_teleop::analysis::calibrate::{calibrate, Metric as CalMetric, Target};
use pneumatic_teleop::analysis::Timing;
use pneumatic_teleop::optimize::{morris_design, morris_from_values, Problem};
use pneumatic_teleop::report::optimize::part::{assemble, run_shard, OptimizePart};
use pneumatic_teleop::report::optimize::verify::{verify_design, FELT_TOLERANCE, RATIO_TOLERANCE};
use pneumatic_teleop::report::optimize::{RigProblem, Spec, SpecError};
use pneumatic_teleop::report::shard::{check_one_job, parse_part, part_text, ShardError};
use pneumatic_teleop::scenario::provenance::Provenance;
use pneumatic_teleop::scenario::Scenario;
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A spec over `K_p` [V/Pa] and `K_s` [N/m] of the 5 m rig with `rest` appended.
fn spec(variables: &str, rest: &str) -> Result<Spec, SpecError> {
    let text = format!("rig = \"urdf/teleop_5m.urdf\"\n{variables}\n{rest}");
    Spec::from_str(&text, "test.toml", root())
}

const GAINS: &str = r#"
[[variable]]
name = "controller.stiffness.kp"
lower = 1e-5
upper = 6e-5
[[variable]]
name = "controller.stiffness.ks"
lower = 500.0
upper = 8000.0
"#;

const TRADE_OFF: &str = r#"
[[objective]]
metric = "closed_loop_stiffness_n_per_mm"
sense = "maximize"
[[objective]]
metric = "phase_margin_deg"
sense = "maximize"
[[constraint]]
metric = "stable"
min = 1.0
"#;

fn key_of(e: &SpecError) -> String {
    match e {
        SpecError::UnknownParameter { key, .. }
        | SpecError::UnknownMetric { key, .. }
        | SpecError::Bounds { key, .. }
        | SpecError::Value { key, .. }
        | SpecError::Scenario { key, .. } => key.clone(),
        SpecError::Read { message, .. } => message.clone(),
    }
}

/// Bad specs: `(variables, the rest, the key the error must name)`.
fn bad_cases() -> Vec<(String, String, &'static str)> {
    let var = |name: &str, lo: &str, hi: &str, extra: &str| {
        format!("[[variable]]\nname = \"{name}\"\nlower = {lo}\nupper = {hi}\n{extra}")
    };
    let kp = |lo: &str, hi: &str| var("controller.stiffness.kp", lo, hi, "");
    vec![
        (
            var("cylinder.*.aera", "1e-4", "1e-3", ""),
            TRADE_OFF.into(),
            "variable[0].name",
        ),
        (kp("3e-5", "2e-5"), TRADE_OFF.into(), "variable[0].upper"),
        (kp("3e-5", "3e-5"), TRADE_OFF.into(), "variable[0].upper"),
        (kp("nan", "3e-5"), TRADE_OFF.into(), "variable[0].lower"),
        // Above the controller table's bound MAX_KP = 1 V/Pa.
        (kp("1e-5", "2.0"), TRADE_OFF.into(), "variable[0].upper"),
        (kp("-1e-5", "3e-5"), TRADE_OFF.into(), "variable[0].lower"),
        (
            var("controller.stiffness.kp", "0.0", "3e-5", "scale = \"log\""),
            TRADE_OFF.into(),
            "variable[0].lower",
        ),
        (
            var(
                "controller.stiffness.kp",
                "1e-5",
                "3e-5",
                "scale = \"cubic\"",
            ),
            TRADE_OFF.into(),
            "variable[0].scale",
        ),
        (
            kp("1e-5", "3e-5"),
            "[[objective]]\nmetric = \"stifness\"\nsense = \"maximize\"".into(),
            "objective[0].metric",
        ),
        (
            kp("1e-5", "3e-5"),
            "[[objective]]\nmetric = \"stable\"\nsense = \"up\"".into(),
            "objective[0].sense",
        ),
        (
            kp("1e-5", "3e-5"),
            format!("{TRADE_OFF}[[constraint]]\nmetric = \"margin\"\nmin = 1.0"),
            "constraint[1].metric",
        ),
        (
            kp("1e-5", "3e-5"),
            format!("{TRADE_OFF}[[constraint]]\nmetric = \"stable\""),
            "constraint[1].min",
        ),
        (
            kp("1e-5", "3e-5"),
            format!("{TRADE_OFF}[[constraint]]\nmetric = \"stable\"\nmin = 2.0\nmax = 1.0"),
            "constraint[1].max",
        ),
        (
            kp("1e-5", "3e-5"),
            format!("{TRADE_OFF}[search]\npopulation = 7"),
            "search.population",
        ),
        (
            kp("1e-5", "3e-5"),
            format!("{TRADE_OFF}[sensitivity]\nlevels = 3"),
            "sensitivity.levels",
        ),
        (
            kp("1e-5", "3e-5"),
            format!("{TRADE_OFF}[metrics]\nenvironments_n_per_m = [100.0, -1.0]"),
            "metrics.environments_n_per_m[1]",
        ),
        (
            kp("1e-5", "3e-5"),
            format!("{TRADE_OFF}[verify]\ncount = 2\nwall = \"nope.toml\""),
            "verify.wall",
        ),
        (
            kp("1e-5", "3e-5"),
            format!("{TRADE_OFF}[search]\npopulaton = 8"),
            "populaton",
        ),
        (String::new(), TRADE_OFF.into(), "variable"),
        (kp("1e-5", "3e-5"), String::new(), "objective"),
    ]
}

#[test]
fn every_bad_spec_gets_its_typed_error_naming_the_key() {
    let cases = bad_cases();
    for (vars, rest, key) in &cases {
        let e = spec(vars, rest).expect_err(key);
        assert!(key_of(&e).contains(key), "{key}: got {e}");
        assert!(e.to_string().contains("test.toml"), "{e}");
    }
    // The kinds: an unknown parameter and an unknown metric are their own variants.
    assert!(matches!(
        spec(&cases[0].0, &cases[0].1),
        Err(SpecError::UnknownParameter { .. })
    ));
    assert!(matches!(
        spec(&cases[8].0, &cases[8].1),
        Err(SpecError::UnknownMetric { .. })
    ));
    assert!(matches!(
        spec(&cases[1].0, &cases[1].1),
        Err(SpecError::Bounds { .. })
    ));
    let e = Spec::from_str("rig = \"urdf/none.urdf\"\n", "test.toml", root()).unwrap_err();
    assert!(
        matches!(e, SpecError::Scenario { ref key, .. } if key == "rig"),
        "{e}"
    );
}

/// `a` weakly dominates `b` up to `eps` (minimisation, per objective).
fn covers(a: &[f64], b: &[f64], eps: &[f64]) -> bool {
    a.iter().zip(b).zip(eps).all(|((x, y), e)| *x <= *y + *e)
}

#[test]
fn two_variable_front_matches_a_brute_force_grid() {
    let s = spec(GAINS, &format!("{TRADE_OFF}[search]\npopulation = 24\ngenerations = 20\n[sensitivity]\nmethod = \"none\"")).unwrap();
    let problem = RigProblem::new(&s);
    // Brute force: 21 × 21 grid over the box, its feasible non-dominated set.
    let n = 21;
    let b = problem.bounds().clone();
    let grid: Vec<Vec<f64>> = (0..n * n)
        .map(|k| {
            let (i, j) = (k / n, k % n);
            let t = |q: usize, v: usize| {
                b.lower[v] + (b.upper[v] - b.lower[v]) * q as f64 / (n - 1) as f64
            };
            vec![t(i, 0), t(j, 1)]
        })
        .collect();
    use rayon::prelude::*;
    let evals: Vec<_> = grid.par_iter().map(|x| problem.evaluate(x)).collect();
    let feasible: Vec<&Vec<f64>> = evals
        .iter()
        .filter(|e| e.violation == 0.0)
        .map(|e| &e.objectives)
        .collect();
    let grid_front: Vec<Vec<f64>> = feasible
        .iter()
        .filter(|p| {
            !feasible
                .iter()
                .any(|q| covers(q, p, &[0.0, 0.0]) && q != *p)
        })
        .map(|p| p.to_vec())
        .collect();
    assert!(grid_front.len() >= 5, "grid front of {}", grid_front.len());
    let part = run_shard(&s, 0, 1, Provenance::new("test"), &|_| {}).unwrap();
    let out = assemble(&s, &[part], false).unwrap();
    let front: Vec<Vec<f64>> = out.front.iter().map(|d| d.objectives.clone()).collect();
    // Objective scales: the grid front's ranges. The grid's own resolution: a step of 1/20 of
    // the box moves the stiffness (it is K_s) by 5 % of the box and the margin by a few
    // degrees, so both directions are checked to 1.5 grid steps, 7.5 % of the front's ranges.
    let range = |k: usize| {
        let v: Vec<f64> = grid_front.iter().map(|p| p[k]).collect();
        v.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - v.iter().cloned().fold(f64::INFINITY, f64::min)
    };
    let eps = [0.075 * range(0), 0.075 * range(1)];
    for p in &front {
        // No grid point beats an NSGA-II point by more than the grid's resolution.
        let beaten = grid_front
            .iter()
            .any(|g| g.iter().zip(p).zip(&eps).all(|((a, b), e)| *a < *b - *e));
        assert!(
            !beaten,
            "NSGA-II point {p:?} is dominated by the grid front"
        );
    }
    for g in &grid_front {
        assert!(
            front.iter().any(|p| covers(p, g, &eps)),
            "grid front point {g:?} not covered"
        );
    }
    // Hypervolume against a common reference (the grid front's worst corner + 10 %).
    let refp = [
        grid_front
            .iter()
            .map(|p| p[0])
            .fold(f64::NEG_INFINITY, f64::max)
            + 0.1 * range(0),
        grid_front
            .iter()
            .map(|p| p[1])
            .fold(f64::NEG_INFINITY, f64::max)
            + 0.1 * range(1),
    ];
    let hv_grid = pneumatic_teleop::optimize::hypervolume(&grid_front, &refp);
    let hv = pneumatic_teleop::optimize::hypervolume(&front, &refp);
    // The NSGA-II front is continuous where the grid's is a staircase: it may exceed the grid's
    // hypervolume; it must not fall more than 2 % below it.
    eprintln!(
        "front {} points, grid front {}, hypervolume {hv} against the grid's {hv_grid}",
        front.len(),
        grid_front.len()
    );
    assert!(
        hv >= 0.98 * hv_grid,
        "hypervolume {hv} against the grid's {hv_grid}"
    );
}

#[test]
fn morris_matches_finite_differences_and_calibration_elasticities() {
    // K_s over ±4 % about the paper's 2.4 N/mm, K_p fixed: the closed-loop stiffness is close
    // to linear there.
    let vars = "[[variable]]\nname = \"controller.stiffness.ks\"\nlower = 2304.0\nupper = 2496.0\n";
    let s = spec(vars, "[[objective]]\nmetric = \"closed_loop_stiffness_n_per_mm\"\nsense = \"maximize\"\n[[objective]]\nmetric = \"phase_margin_deg\"\nsense = \"maximize\"").unwrap();
    let p = RigProblem::new(&s);
    let design = morris_design(p.bounds(), 6, 4, 3).unwrap();
    let values: Vec<Vec<f64>> = design
        .iter()
        .map(|x| p.metric_values(&p.values(x)))
        .collect();
    let m = morris_from_values(p.bounds(), &design, &values).unwrap();
    // Central difference at the centre, step 1 N/m (relative 4e-4: truncation ~1e-7,
    // round-off ~1e-12/4e-4 of the metric, calibrate's analysis of the step).
    let f = |ks: f64| p.metric_values(&[ks]);
    let (hi, lo) = (f(2401.0), f(2399.0));
    let range = 192.0;
    let base = pneumatic_teleop::scenario::Scenario::from_rig_or_scenario_file(
        &root().join("urdf/teleop_5m.urdf"),
    )
    .unwrap();
    let targets: Vec<Target> = [CalMetric::ClosedLoopStiffness, CalMetric::PhaseMargin]
        .iter()
        .map(|&metric| Target {
            metric,
            value: metric.eval(&base, Timing::Sampled).unwrap(),
            sigma: None,
        })
        .collect();
    let cal = calibrate(
        &base,
        &["controller.stiffness.ks".to_string()],
        &targets,
        Timing::Sampled,
    )
    .unwrap();
    let centre = f(2400.0);
    for o in 0..2 {
        let fd = (hi[o] - lo[o]) / 2.0 * range;
        // Morris' effect is a difference over Δ = 2/3 of the range: over ±4 % of K_s the
        // curvature moves it from the centre's derivative by under 3 % (the relative second
        // derivative of these metrics in K_s is O(1/K_s)).
        assert!(
            (m.mu[o][0] - fd).abs() <= 0.03 * fd.abs(),
            "output {o}: mu {} fd {fd}",
            m.mu[o][0]
        );
        // Calibration's elasticity ∂ln m/∂ln θ at 2400 N/m, times m/θ·range.
        let e = cal.sensitivities.elasticity[o][0] * centre[o] / 2400.0 * range;
        eprintln!(
            "output {o}: Morris mu {} sigma {}, FD {fd}, calibration {e}",
            m.mu[o][0], m.sigma[o][0]
        );
        // Both are differences of one model at the centre: to the FD's step (1e-4 relative).
        assert!(
            (e - fd).abs() <= 1e-3 * fd.abs(),
            "output {o}: calibration {e} fd {fd}"
        );
    }
}

fn scenario(name: &str) -> Scenario {
    Scenario::from_file(&root().join("assets/scenarios").join(name)).unwrap()
}

#[test]
fn rapier_verification_agrees_with_the_linear_model_and_an_unstable_design_grows() {
    let base = pneumatic_teleop::scenario::Scenario::from_rig_or_scenario_file(
        &root().join("urdf/teleop_5m.urdf"),
    )
    .unwrap();
    let names = [
        "controller.stiffness.kp".to_string(),
        "controller.stiffness.ks".to_string(),
    ];
    let (wall, tracking) = (scenario("wall_5m.toml"), scenario("tracking_5m.toml"));
    let v = verify_design(
        &names,
        &[2.9e-5, 2400.0],
        &base,
        Timing::Sampled,
        [Some(&wall), Some(&tracking), None],
    )
    .unwrap();
    assert!(v.linear_stable);
    let felt = v.wall_felt_n_per_m.unwrap();
    assert!(
        (felt - v.predicted_felt_n_per_m).abs() <= FELT_TOLERANCE * v.predicted_felt_n_per_m,
        "{v:?}"
    );
    let (r, rp) = (v.tracking_ratio.unwrap(), v.predicted_ratio.unwrap());
    assert!((r - rp).abs() <= RATIO_TOLERANCE * rp, "{v:?}");
    // Measured: 5e-7 and 4e-5 apart at these gains (the runs reach their steady state and
    // sinusoidal regime); the test holds them to 0.1 %, well inside the stated tolerances.
    assert!((felt - v.predicted_felt_n_per_m).abs() <= 1e-3 * v.predicted_felt_n_per_m);
    assert!((r - rp).abs() <= 1e-3 * rp);
    eprintln!("stable: {v:?}");
    assert!(!v.grows && v.agrees(), "{v:?}");
    // K_s = 20 N/mm: gain margin about −6 dB at 2.9 V/bar (the stability map), unstable.
    let u = verify_design(
        &names,
        &[2.9e-5, 20_000.0],
        &base,
        Timing::Sampled,
        [None, Some(&tracking), None],
    )
    .unwrap();
    assert!(!u.linear_stable, "{u:?}");
    eprintln!("unstable: {u:?}");
    assert!(u.grows && u.agrees(), "{u:?}");
}

#[test]
fn shards_merge_to_the_single_run_where_defined() {
    let rest = format!("{TRADE_OFF}[search]\npopulation = 8\ngenerations = 3\n[sensitivity]\nmethod = \"morris\"\ntrajectories = 4");
    let s = spec(GAINS, &rest).unwrap();
    let prov = Provenance::new("test");
    let single = run_shard(&s, 0, 1, prov.clone(), &|_| {}).unwrap();
    let whole = assemble(&s, std::slice::from_ref(&single), false).unwrap();
    let parts: Vec<OptimizePart> = (0..2)
        .map(|k| {
            let p = run_shard(&s, k, 2, prov.clone(), &|_| {}).unwrap();
            // Through the part file's text, as merge reads it.
            let name = format!("optimize-shard-{k}-of-2.toml");
            parse_part::<OptimizePart>(&part_text(&p).unwrap(), &name).unwrap()
        })
        .collect();
    let names = vec!["a".to_string(), "b".to_string()];
    check_one_job(&parts, &names, "dir").unwrap();
    let merged = assemble(&s, &parts, false).unwrap();
    // The sensitivity design split by index: bit for bit the single run's.
    assert_eq!(merged.sensitivity, whole.sensitivity);
    // Island 0 is the single run's search: its front is covered by the merged one.
    for d in &whole.front {
        assert!(merged
            .front
            .iter()
            .any(|m| covers(&m.objectives, &d.objectives, &[0.0, 0.0])));
    }
    // A part of another job is refused, naming the field.
    let mut other = parts.clone();
    other[1].provenance = Provenance::new("other");
    let e = check_one_job(&other, &names, "dir").unwrap_err();
    assert!(
        matches!(e, ShardError::Mismatch { ref field, .. } if field.contains("provenance")),
        "{e}"
    );
}
