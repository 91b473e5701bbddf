//! Calibration (`analysis::calibrate`): recovery of known parameters, agreement with the
//! closed-form gas-spring stiffness and its elasticity, and typed errors on bad input.
//! Expected values come from closed-form physics (docs/model.md) or from a forward evaluation at a
//! known parameter set (the fit must invert it).

use pneumatic_teleop::analysis::calibrate::{
    apply, calibrate, write_parameter_file, CalibrationError, Metric, Target,
};
use pneumatic_teleop::analysis::{self, Timing};
use pneumatic_teleop::scenario::Scenario;
use std::path::Path;

const DEAD: &str = "cylinder.*.dead_volume";
const SUPPLY: &str = "reservoir.supply.pressure";

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The shipped 5 m rig, hand-held master, free slave, with extra TOML lines.
fn rig_scenario(extra_top: &str) -> Scenario {
    let text = format!(
        "rig = \"../../urdf/teleop_5m.urdf\"\nduration = 1.0\n{extra_top}\n\
         [operator]\ndrive = \"hand_position\"\nprofile = {{ kind = \"hold\" }}\n"
    );
    Scenario::from_str(&text, "test.toml", &root().join("assets/scenarios")).expect("loads")
}

fn target(metric: Metric, value: f64) -> Target {
    Target {
        metric,
        value,
        sigma: None,
    }
}

/// Closed form of the passive (spools centred) held-slave stiffness at mid-stroke, docs/model.md:
/// each side traps master half + line + slave half, `V_side = 2·(V_d + A_p·l/2) + πD²/4·L`,
/// and `k = A_p²·P_eq·(1/V_1 + 1/V_2) = 2·A_p²·P_eq/V_side` [N/m]. Returns
/// `(A_p, P_eq, V_side without the two dead volumes)`.
fn gas_spring_terms(sc: &Scenario) -> (f64, f64, f64) {
    let l = analysis::stiffness_loop(sc).unwrap();
    let p_eq = l.plant.network.controllers()[l.controller].p_eq;
    let c = &sc.circuit.cylinders[0];
    let line = &sc.circuit.lines[0];
    let rest = c.area.value * c.stroke.value
        + std::f64::consts::PI * line.diameter.value.powi(2) / 4.0 * line.length.value;
    (c.area.value, p_eq, rest)
}

#[test]
fn recovers_a_known_dead_volume_from_its_passive_stiffness() {
    // Forward: set V* = 12 cm³ and compute the passive stiffness there; inverse: fit V_d alone
    // from 5 cm³. The metric's relative round-off is ≈ 2e-15 (module docs) and its elasticity
    // ≈ −0.12, so round-off limits the recovery to ~2e-14; the iteration stops once the
    // Gauss–Newton step is below 1e-10 in ln V, which bounds the remaining error near 1e-10
    // (observed: 2e-13). 1e-6 relative has orders of margin.
    let base = rig_scenario("");
    let v_star = 12e-6;
    let truth = apply(&base, &[(DEAD.into(), v_star)]).unwrap();
    let k_star = Metric::PassiveStiffness
        .eval(&truth, Timing::Sampled)
        .unwrap();
    let r = calibrate(
        &base,
        &[DEAD.into()],
        &[target(Metric::PassiveStiffness, k_star)],
        Timing::Sampled,
    )
    .unwrap();
    assert!(r.converged, "{}", r.to_markdown());
    assert!(!r.underdetermined);
    let p = &r.params[0];
    assert_eq!(p.initial, 5e-6);
    assert_eq!(p.unit, "m^3");
    assert_eq!(
        p.matches,
        ["cylinder.master.dead_volume", "cylinder.slave.dead_volume"]
    );
    assert!(
        (p.value / v_star - 1.0).abs() < 1e-6,
        "{} vs {v_star}",
        p.value
    );
    assert!(r.targets[0].residual.abs() < 1e-9);
    assert!((r.targets[0].before - 0.994818).abs() < 1e-6);
}

#[test]
fn fitted_dead_volume_solves_the_gas_spring_formula() {
    // k_t = 2·A_p²·P_eq/(2·V_d + A_p·l + A·L) solved for V_d; P_eq depends only on supply and
    // exhaust (eq. 17), not on V_d. The linear model equals the formula to round-off (see
    // tests/suite/linear_analysis.rs, 1e-9 bound there, ~1e-15 in fact); with elasticity ≈ −0.52 at
    // the solution (98 cm³) and the 1e-10 step test in ln V_d, the fit is within ~1e-10 of the
    // formula (observed 9e-11): 1e-6 relative holds with a wide margin.
    let base = rig_scenario("");
    let k_t = 0.5; // N/mm
    let (a, p_eq, rest) = gas_spring_terms(&base);
    let v_d = (2.0 * a * a * p_eq / (k_t * 1e3) - rest) / 2.0;
    assert!(v_d > 0.0);
    let r = calibrate(
        &base,
        &[DEAD.into()],
        &[target(Metric::PassiveStiffness, k_t)],
        Timing::Sampled,
    )
    .unwrap();
    assert!(r.converged);
    let fitted = r.params[0].value;
    assert!((fitted / v_d - 1.0).abs() < 1e-6, "{fitted} vs {v_d}");

    // Elasticity: ln k = const − ln(2·V_d + rest), so ∂ln k/∂ln V_d = −2·V_d/V_side exactly.
    // The report's value is a central difference in ln V_d with h = 1e-4: truncation error
    // h²/6·|k'''/k| ≤ 1.7e-9 (for k ∝ 1/(rest + 2e^u), |k'''/k| = |−6w³ + 6w² − w| ≤ 1 with
    // w = 2V_d/V_side ∈ (0, 1)), round-off ε_m/h ≈ 2e-15/1e-4 = 2e-11. Tolerance 1e-8.
    let v_side = 2.0 * fitted + rest;
    let closed = -2.0 * fitted / v_side;
    let reported = r.sensitivities.elasticity[0][0];
    assert!((reported - closed).abs() < 1e-8, "{reported} vs {closed}");
    assert_eq!(r.sensitivities.params, [DEAD]);
    assert_eq!(r.sensitivities.metrics, ["passive_stiffness_n_per_mm"]);
}

#[test]
fn recovers_supply_pressure_and_dead_volume_from_stiffness_and_phase_margin() {
    // A known pair (P_s = 5 bar abs, V_d = 20 cm³) gives k = 0.612 N/mm and PM = 63.4°
    // (sampled). Fitting both from the defaults (7.013 bar, 5 cm³) must return the pair. The
    // square problem is well-conditioned (cond(JᵀJ) ≈ 4e2, asserted < 1e4: the singular values
    // of J differ by < 1e2, so a residual error δr moves ln θ by ≤ ‖δr‖/s_min); with the
    // metrics' relative round-off ≤ 5e-13 and the 1e-10 step test, the recovery error is
    // ~1e-11 (observed 4e-12): 1e-6 relative is safe.
    let base = rig_scenario("");
    let truth_values = [(SUPPLY.to_string(), 5.0e5), (DEAD.to_string(), 20e-6)];
    let truth = apply(&base, &truth_values).unwrap();
    let metrics = [Metric::PassiveStiffness, Metric::PhaseMargin];
    let targets: Vec<Target> = metrics
        .iter()
        .map(|&m| target(m, m.eval(&truth, Timing::Sampled).unwrap()))
        .collect();
    let r = calibrate(
        &base,
        &[SUPPLY.into(), DEAD.into()],
        &targets,
        Timing::Sampled,
    )
    .unwrap();
    assert!(r.converged, "{}", r.to_markdown());
    assert!(r.condition_number < 1e4, "{}", r.condition_number);
    for (p, (_, v)) in r.params.iter().zip(&truth_values) {
        assert!(
            (p.value / v - 1.0).abs() < 1e-6,
            "{}: {} vs {v}",
            p.name,
            p.value
        );
    }
    // The fitted parameters really do reproduce the targets when applied independently.
    let fitted: Vec<(String, f64)> = r.params.iter().map(|p| (p.name.clone(), p.value)).collect();
    let again = apply(&base, &fitted).unwrap();
    for t in &targets {
        let v = t.metric.eval(&again, Timing::Sampled).unwrap();
        assert!((v / t.value - 1.0).abs() < 1e-9, "{}: {v}", t.metric);
    }
}

#[test]
fn fewer_targets_than_parameters_is_flagged_under_determined() {
    // One stiffness target, two parameters: any point of a curve fits; the damped iteration
    // still meets the target (residual at round-off), and the report says it is one of many.
    let base = rig_scenario("");
    let r = calibrate(
        &base,
        &[SUPPLY.into(), DEAD.into()],
        &[target(Metric::PassiveStiffness, 0.6)],
        Timing::Continuous,
    )
    .unwrap();
    assert!(r.underdetermined);
    assert!(r.condition_number.is_infinite());
    assert!(r.targets[0].residual.abs() < 1e-9, "{}", r.to_markdown());
    assert!(r.to_markdown().contains("Under-determined"));
}

#[test]
fn written_parameter_table_reproduces_the_fit_as_a_scenario() {
    // The file's [parameters] table, pasted into a scenario, must give the fitted metric: the
    // values are written in shortest round-trip form, so the match is to round-off.
    let base = rig_scenario("");
    let r = calibrate(
        &base,
        &[DEAD.into()],
        &[target(Metric::PassiveStiffness, 0.7)],
        Timing::Sampled,
    )
    .unwrap();
    let dir = std::env::temp_dir().join(format!("calibration-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("fit.toml");
    write_parameter_file(&path, &r, &base.file).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    assert!(text.contains("[parameters]"));
    assert!(text.contains("\"cylinder.*.dead_volume\" = "));
    assert!(text.contains("passive_stiffness_n_per_mm = 0.7"));
    let sc = rig_scenario(&text);
    let k = Metric::PassiveStiffness.eval(&sc, Timing::Sampled).unwrap();
    assert!((k - r.targets[0].after).abs() < 1e-12, "{k}");
    assert!((k / 0.7 - 1.0).abs() < 1e-9);
}

#[test]
fn bad_names_and_targets_are_typed_errors() {
    let base = rig_scenario("");
    let pm = [target(Metric::PhaseMargin, 75.0)];
    // Unknown parameter: the error names it (and the file).
    let e = calibrate(
        &base,
        &["cylinder.*.dead_volum".into()],
        &pm,
        Timing::Sampled,
    );
    match e {
        Err(CalibrationError::UnknownParameter { ref name, ref file }) => {
            assert_eq!(name, "cylinder.*.dead_volum");
            assert_eq!(file, "test.toml");
        }
        other => panic!("{other:?}"),
    }
    let msg = e.unwrap_err().to_string();
    assert!(
        msg.contains("cylinder.*.dead_volum") && msg.contains("test.toml"),
        "{msg}"
    );
    // Derived, not settable.
    assert!(matches!(
        calibrate(
            &base,
            &["controller.stiffness.p_eq".into()],
            &pm,
            Timing::Sampled
        ),
        Err(CalibrationError::UnknownParameter { .. })
    ));
    // Unknown metric, as a name and as a target string.
    assert!(matches!(
        Metric::parse_calibration("stiffness"),
        Err(CalibrationError::UnknownMetric { ref name, .. }) if name == "stiffness"
    ));
    // A design metric of the optimiser's list that a fit cannot aim at (a 0/1 flag, a
    // grid-quantised Z-width): known to `Metric::parse`, refused by the calibration.
    for design_only in ["stable", "z_width_n_per_mm", "tracking_error"] {
        assert!(Metric::parse(design_only).is_some());
        assert!(matches!(
            Metric::parse_calibration(design_only),
            Err(CalibrationError::UnknownMetric { .. })
        ));
    }
    assert!(matches!(
        Target::parse("stiffness_n_per_mm=0.29"),
        Err(CalibrationError::UnknownMetric { .. })
    ));
    // Non-finite targets, from text and from the API.
    assert!(matches!(
        Target::parse("phase_margin_deg=inf"),
        Err(CalibrationError::BadTarget { .. })
    ));
    for v in [f64::NAN, f64::INFINITY] {
        let e = calibrate(
            &base,
            &[DEAD.into()],
            &[target(Metric::PhaseMargin, v)],
            Timing::Sampled,
        );
        assert!(
            matches!(e, Err(CalibrationError::BadTarget { ref target, .. }) if target.contains("phase_margin_deg")),
            "{e:?}"
        );
    }
    let bad_sigma = Target {
        metric: Metric::PhaseMargin,
        value: 80.0,
        sigma: Some(0.0),
    };
    assert!(matches!(
        calibrate(&base, &[DEAD.into()], &[bad_sigma], Timing::Sampled),
        Err(CalibrationError::BadTarget { .. })
    ));
    // The same parameter twice, nothing to fit, nothing to fit to.
    assert!(matches!(
        calibrate(
            &base,
            &[DEAD.into(), "cylinder.master.dead_volume".into()],
            &pm,
            Timing::Sampled
        ),
        Err(CalibrationError::BadParameter { ref name, .. }) if name == "cylinder.master.dead_volume"
    ));
    assert!(matches!(
        calibrate(&base, &[], &pm, Timing::Sampled),
        Err(CalibrationError::Empty { .. })
    ));
    assert!(matches!(
        calibrate(&base, &[DEAD.into()], &[], Timing::Sampled),
        Err(CalibrationError::Empty { .. })
    ));
    // A value that breaks a bound is refused by `apply`, naming the parameter.
    let e = apply(&base, &[(DEAD.into(), -1e-6)]).unwrap_err();
    assert!(
        matches!(e, CalibrationError::InvalidValues { .. })
            && e.to_string().contains("dead_volume"),
        "{e}"
    );
}
