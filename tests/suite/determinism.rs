//! Determinism: the same scenario run twice gives bitwise identical traces.
//!
//! Nothing in a run may depend on anything but the scenario: no hash-map iteration order, no
//! time, no thread scheduling. Each trace value is compared by its bit pattern
//! (`f64::to_bits`), so even a difference of one ulp, or `-0.0` against `0.0`, fails.

use pneumatic_teleop::scenario::{self, Scenario, TraceRow};
use std::path::Path;

/// A shipped scenario, optionally shortened to `duration` [s].
fn scenario_file(name: &str, duration: Option<f64>) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenarios")
        .join(name);
    let text = std::fs::read_to_string(&path).unwrap();
    let text = text
        .lines()
        .map(|l| match duration {
            Some(d) if l.starts_with("duration = ") => format!("duration = {d}"),
            _ => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    Scenario::from_str(&text, &path.display().to_string(), path.parent().unwrap()).unwrap()
}

fn bits(trace: &[TraceRow]) -> Vec<[u64; 19]> {
    trace.iter().map(|r| r.values().map(f64::to_bits)).collect()
}

fn assert_bitwise_repeatable(sc: &Scenario) {
    let a = scenario::run(sc, |_| {}).unwrap().trace;
    let b = scenario::run(sc, |_| {}).unwrap().trace;
    assert_eq!(a.len(), b.len());
    assert!(a.len() > 100, "trace too short to mean anything");
    let (ba, bb) = (bits(&a), bits(&b));
    for (k, (ra, rb)) in ba.iter().zip(&bb).enumerate() {
        assert_eq!(
            ra, rb,
            "{}: row {k} differs between two runs:\n{:?}\n{:?}",
            sc.file, a[k], b[k]
        );
    }
    // The run did something: otherwise equal traces would prove little.
    let last = a.last().unwrap();
    assert!(
        last.x_master_m != a[0].x_master_m,
        "{}: master never moved",
        sc.file
    );
}

#[test]
fn default_wall_scenario_is_bitwise_repeatable() {
    // The whole 5 s: approach, contact at ≈ 0.9 s, steady push.
    assert_bitwise_repeatable(&scenario_file("wall_5m.toml", None));
}

#[test]
fn tracking_scenario_is_bitwise_repeatable() {
    // The whole 10 s: four periods of the 0.4 Hz hand motion.
    assert_bitwise_repeatable(&scenario_file("tracking_5m.toml", None));
}

#[test]
fn a_fresh_simulation_after_another_gives_the_same_trace() {
    // Two simulations alive at once, stepped alternately: no hidden shared state.
    let sc = scenario_file("wall_5m.toml", Some(0.3));
    let mut s1 = scenario::Simulation::new(&sc).unwrap();
    let mut s2 = scenario::Simulation::new(&sc).unwrap();
    for k in 0..300 {
        let (a, b) = (s1.step(), s2.step());
        assert_eq!(
            a.values().map(f64::to_bits),
            b.values().map(f64::to_bits),
            "step {k}"
        );
    }
}
