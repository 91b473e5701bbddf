//! Scenario files: shipped ones load and run; bad ones give typed errors naming file and key;
//! the trace has exactly the documented columns.

use pneumatic_teleop::scenario::trace::write_csv;
use pneumatic_teleop::scenario::{self, Scenario, ScenarioError, TRACE_COLUMNS};
use std::path::Path;

fn dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios")
}

const BASE: &str = r#"
rig = "../../urdf/teleop_5m.urdf"
duration = 0.05
[operator]
drive = "rod_force"
profile = { kind = "ramp", to = 1.0, duration = 0.05 }
"#;

fn load(text: &str) -> Result<Scenario, ScenarioError> {
    Scenario::from_str(text, "test.toml", &dir())
}

fn invalid_key(text: &str) -> String {
    match load(text) {
        Err(ScenarioError::Invalid { file, key, .. }) => {
            assert_eq!(file, "test.toml");
            key
        }
        // Overrides that break the circuit: typed, with the circuit's error as source.
        Err(ScenarioError::Circuit { file, source }) => {
            assert_eq!(file, "test.toml");
            assert!(!source.to_string().is_empty());
            "parameters".into()
        }
        other => panic!("expected Invalid or Circuit, got {other:?}"),
    }
}

#[test]
fn every_shipped_scenario_loads() {
    let mut n = 0;
    for e in std::fs::read_dir(dir()).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            Scenario::from_file(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            n += 1;
        }
    }
    assert!(n >= 4, "expected the four shipped scenarios, found {n}");
    Scenario::default_wall().expect("embedded default scenario");
}

#[test]
fn unknown_keys_are_errors() {
    for (text, needle) in [
        (format!("{BASE}\nbogus = 1\n"), "bogus"),
        (BASE.replace("drive = \"rod_force\"", "drive = \"rod_force\"\nspeed = 2"), "speed"),
        (format!("{BASE}\n[slave]\nmode = \"free\"\nwall = 0.1\n"), "wall"),
        (format!("{BASE}\n[controller]\ngain = 1\n"), "gain"),
        (BASE.replace("duration = 0.05 }", "duration = 0.05, slope = 3 }"), "slope"),
        (format!("{BASE}\n[slave]\nmode = \"obstacles\"\nobstacles = [{{ kind = \"wall\", position = 0.2, height = 1 }}]\n"), "height"),
    ] {
        match load(&text) {
            Err(ScenarioError::Toml { file, message }) => {
                assert_eq!(file, "test.toml");
                assert!(message.contains(needle), "`{needle}` not in: {message}");
            }
            other => panic!("expected a TOML error for `{needle}`, got {other:?}"),
        }
    }
}

#[test]
fn bad_values_name_their_key() {
    assert_eq!(
        invalid_key(&BASE.replace("duration = 0.05\n", "duration = -1.0\n")),
        "duration"
    );
    assert_eq!(
        invalid_key(&BASE.replace("duration = 0.05\n", "duration = 0.05\nphysics_step = 0.0\n")),
        "physics_step"
    );
    assert_eq!(
        invalid_key(&format!("{BASE}\n[parameters]\n\"line.*.lenght\" = 3.0\n")),
        "parameters.\"line.*.lenght\""
    );
    assert_eq!(
        invalid_key(&format!(
            "{BASE}\n[parameters]\n\"line.l1.length\" = -3.0\n"
        )),
        "parameters"
    );
    assert_eq!(
        invalid_key(&format!(
            "{BASE}\n[parameters]\n\"reservoir.supply.pressure\" = 9.0e4\n"
        )),
        "parameters"
    );
    assert_eq!(
        invalid_key(&format!("{BASE}\n[parameters]\n\"hand.mass\" = 0.0\n")),
        "parameters"
    );
    assert_eq!(
        invalid_key(&BASE.replace("duration = 0.05 }", "duration = 0.0 }")),
        "operator.profile.duration"
    );
    assert_eq!(
        invalid_key(&format!("{BASE}\n[slave]\nmode = \"obstacles\"\nobstacles = [{{ kind = \"box\", position = 0.2, mass = -1.0, friction = 0.3 }}]\n")),
        "slave.obstacles[0].mass"
    );
    assert_eq!(
        invalid_key(&BASE.replace("teleop_5m.urdf\"", "teleop_5m.urdf\"\nchannel = \"y\"")),
        "channel"
    );
    // A missing rig file is a rig error naming the file.
    match load(&BASE.replace("teleop_5m.urdf", "nope.urdf")) {
        Err(ScenarioError::Rig(e)) => assert!(e.to_string().contains("nope.urdf"), "{e}"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn overrides_apply_with_wildcards_and_record_their_source() {
    let sc = load(&format!("{BASE}\n[parameters]\n\"line.*.length\" = 12.5\n")).unwrap();
    assert!(sc.circuit.lines.iter().all(|l| l.length.value == 12.5));
    let rows = sc.param_rows();
    let r = rows.iter().find(|r| r.name == "line.l2.length").unwrap();
    assert!(r.source.starts_with("scenario: test.toml"), "{}", r.source);
}

#[test]
fn trace_has_exactly_the_documented_columns() {
    let sc = load(BASE).unwrap();
    let r = scenario::run(&sc, |_| {}).unwrap();
    let mut buf = Vec::new();
    write_csv(&mut buf, &r.trace).unwrap();
    let text = String::from_utf8(buf).unwrap();
    let header = text.lines().next().unwrap();
    assert_eq!(
        header,
        "t_s,x_hand_m,x_master_m,x_slave_m,v_master_m_s,v_slave_m_s,f_hand_n,f_contact_n,p_m1_pa,p_m2_pa,p_s1_pa,p_s2_pa,mdot_l1_kg_s,mdot_l2_kg_s,spool_1,spool_2,u_1_v,u_2_v,faults_active"
    );
    assert_eq!(TRACE_COLUMNS.len(), 19);
    // 0.05 s at 1 ms: the initial row plus 50.
    assert_eq!(text.lines().count(), 1 + 51);
    for line in text.lines().skip(1) {
        assert_eq!(line.split(',').count(), 19);
    }
}

#[test]
fn multisine_profile_value_and_derivative_are_consistent() {
    // The derivative returned with the value drives the hand's velocity (B_h term); it must be
    // the time derivative of the value: central differences with h = 1e-6 s agree to
    // O(h²·y''') ≈ 1e-9 of the largest component's ω²·a, so 1e-6 relative is safe. The fade-in
    // must start from the offset with zero slope (no velocity step).
    use pneumatic_teleop::scenario::config::Profile;
    let comps: Vec<[f64; 2]> = [0.25, 0.5, 1.0, 2.0, 4.0, 8.0]
        .iter()
        .map(|&f| [f, 0.25])
        .collect();
    let p = Profile::Multisine {
        components: comps,
        offset: Some(3.0),
        start: 1.0,
        fade: 1.0,
    };
    assert!(p.check().is_ok());
    let h = 1e-6;
    let scale = 0.25 * (2.0 * std::f64::consts::PI * 8.0f64);
    for i in 0..400 {
        let t = 0.9 + i as f64 * 0.0277;
        let (_, dy) = p.eval(t, 0.0);
        let fd = (p.eval(t + h, 0.0).0 - p.eval(t - h, 0.0).0) / (2.0 * h);
        assert!(
            (dy - fd).abs() < 1e-6 * scale * 8.0,
            "t = {t}: {dy} vs {fd}"
        );
    }
    assert_eq!(p.eval(0.5, 0.0), (3.0, 0.0));
    let (y, dy) = p.eval(1.0 + 1e-9, 0.0);
    assert!((y - 3.0).abs() < 1e-9 && dy.abs() < 1e-6);
    let bad = Profile::Multisine {
        components: vec![[0.0, 1.0]],
        offset: None,
        start: 0.0,
        fade: 0.0,
    };
    assert_eq!(bad.check().unwrap_err().0, "components");
}

#[test]
fn a_controller_value_set_both_as_override_and_in_the_controller_section_is_an_error() {
    // Before, `[controller] period_s` silently won over `[parameters] "controller.*.period"`
    // (applied later); now the scenario names both and refuses.
    let text = format!(
        "{BASE}\n[controller]\nperiod_s = 0.002\n[parameters]\n\"controller.*.period\" = 0.0005\n"
    );
    let Err(err) = Scenario::from_str(&text, "twice.toml", &dir()) else {
        panic!("a value set twice must be refused");
    };
    let msg = err.to_string();
    assert!(msg.contains("twice.toml"), "{msg}");
    assert!(msg.contains("controller.period_s"), "{msg}");
    assert!(msg.contains("controller.stiffness.period"), "{msg}");
    // Either way alone is accepted.
    for extra in [
        "\n[controller]\nperiod_s = 0.002\n",
        "\n[parameters]\n\"controller.*.period\" = 0.002\n",
    ] {
        let ok = Scenario::from_str(&format!("{BASE}{extra}"), "once.toml", &dir());
        assert!(ok.is_ok(), "{extra}: {:?}", ok.err());
    }
}
