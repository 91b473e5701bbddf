//! Hostile input corpus: a table of bad rigs and scenarios, each of which must give a typed
//! error naming the file and the element/key/attribute at fault, never a panic, an abort or a
//! hang. Each case runs in its own thread under `catch_unwind` with a time limit, so that one
//! bad case is reported as a failing row of the table instead of crashing the test binary.
//!
//! Regression tests for the bugs this corpus found are at the end, named after the bug.

use pneumatic_teleop::pneumatics::params::{MAX_LINE_LENGTH, MAX_PRESSURE, MIN_STROKE};
use pneumatic_teleop::rig::{load_rig_str, RigError, DEFAULT_RIG_URDF, MAX_DEPTH};
use pneumatic_teleop::scenario::runner::DEFAULT_SCENARIO_TOML;
use pneumatic_teleop::scenario::{Scenario, ScenarioError};
use std::path::Path;
use std::sync::mpsc;
use std::time::Duration;

/// File label of every rig case.
const RIG_LABEL: &str = "hostile.urdf";
/// File label of every scenario case.
const SCENARIO_LABEL: &str = "hostile.toml";
/// Time allowed per case. A rig or scenario loads in milliseconds (debug build); 10 s only
/// triggers on a hang or a super-linear blow-up (e.g. 100 000 nesting levels).
const CASE_TIMEOUT: Duration = Duration::from_secs(10);

/// What is being loaded.
#[derive(Clone, Copy, Debug)]
enum Kind {
    /// `load_rig_str(text, RIG_LABEL)`.
    Rig,
    /// `Scenario::from_str(text, SCENARIO_LABEL, ".")`.
    Scenario,
}

/// The input text of a case.
#[derive(Clone, Copy)]
enum Input {
    /// Literal text.
    Text(&'static str),
    /// The shipped default rig with the first occurrence of `.0` replaced by `.1`.
    RigEdit(&'static str, &'static str),
    /// The default wall scenario (rig `builtin:teleop_5m`) with `.0` replaced by `.1`.
    ScenarioEdit(&'static str, &'static str),
    /// Generated text (large inputs).
    Gen(fn() -> String),
}

/// The expected error variant.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Variant {
    /// `RigError::Xml`.
    Xml,
    /// `RigError::TooDeep`.
    TooDeep,
    /// `RigError::Invalid`, with element kind and attribute checked exactly.
    Invalid,
    /// `ScenarioError::Toml`.
    Toml,
    /// `ScenarioError::Invalid`, with the key checked exactly.
    Key,
}

/// One row of the corpus.
struct Case {
    /// Case name (reported on failure).
    name: &'static str,
    kind: Kind,
    input: Input,
    expect: Variant,
    /// Rig `Invalid`/`TooDeep`: the element kind; scenario `Key`: the dotted key; otherwise a
    /// substring the message must contain.
    element: &'static str,
    /// Rig `Invalid`: the attribute; otherwise a further substring of the message ("" = none).
    field: &'static str,
}

const fn rig(
    name: &'static str,
    input: Input,
    expect: Variant,
    element: &'static str,
    field: &'static str,
) -> Case {
    Case {
        name,
        kind: Kind::Rig,
        input,
        expect,
        element,
        field,
    }
}

const fn scn(
    name: &'static str,
    input: Input,
    expect: Variant,
    element: &'static str,
    field: &'static str,
) -> Case {
    Case {
        name,
        kind: Kind::Scenario,
        input,
        expect,
        element,
        field,
    }
}

use Input::{Gen, RigEdit as RE, ScenarioEdit as SE, Text};
use Variant::{Invalid, Key, Toml, TooDeep, Xml};

fn deep_xml() -> String {
    // 100 000 levels: a recursive parser would need ~100 000 stack frames.
    format!("<robot name=\"r\">{}", "<a>".repeat(100_000))
}
fn deep_toml_arrays() -> String {
    format!(
        "{}\nx = {}1{}\n",
        base_scenario(),
        "[".repeat(100_000),
        "]".repeat(100_000)
    )
}
fn deep_toml_tables() -> String {
    format!(
        "{}\nx = {}{}\n",
        base_scenario(),
        "{a=".repeat(100_000),
        "}".repeat(100_000)
    )
}
fn deep_toml_dotted_key() -> String {
    format!("{}\n{}a = 1\n", base_scenario(), "a.".repeat(100_000))
}
fn deep_toml_table_header() -> String {
    format!("{}\n[{}a]\n", base_scenario(), "a.".repeat(100_000))
}
fn huge_digits_mass() -> String {
    // 400 digits: parses as +inf in f64.
    let digits = format!("1{}", "0".repeat(400));
    DEFAULT_RIG_URDF.replacen(
        "<mass value=\"0.2\"/>",
        &format!("<mass value=\"{digits}\"/>"),
        1,
    )
}
fn many_links() -> String {
    // 20 000 links in a chain (parent of link i+1 is link i): a recursive tree walk would
    // overflow; the loader's cycle check is iterative.
    let n = 20_000;
    let mut s = String::from("<robot name=\"long\">");
    for i in 0..n {
        s.push_str(&format!("<link name=\"l{i}\"/>"));
    }
    for i in 1..n {
        s.push_str(&format!(
            "<joint name=\"j{i}\" type=\"fixed\"><parent link=\"l{}\"/><child link=\"l{i}\"/></joint>",
            i - 1
        ));
    }
    // Close the chain into a cycle: l0's parent is the last link.
    s.push_str(&format!(
        "<joint name=\"jc\" type=\"fixed\"><parent link=\"l{}\"/><child link=\"l0\"/></joint></robot>",
        n - 1
    ));
    s
}

/// Anchor in the default rig before which extra joints are inserted.
const CIRCUIT_COMMENT: &str = "  <!--\n    Pneumatic network";

const CASES: &[Case] = &[
    // ---- XML level ------------------------------------------------------------------------
    rig("empty_document", Text(""), Xml, RIG_LABEL, ""),
    rig("not_xml", Text("hello"), Xml, RIG_LABEL, ""),
    rig("unclosed_element", Text("<robot name=\"r\"><link name=\"a\"></robot>"), Xml, RIG_LABEL, "link"),
    rig("truncated_default_rig", Gen(|| DEFAULT_RIG_URDF[..DEFAULT_RIG_URDF.len() / 2].to_string()), Xml, RIG_LABEL, ""),
    rig("dtd_entity_expansion", Text("<!DOCTYPE r [<!ENTITY a \"aaaaaaaaaa\"><!ENTITY b \"&a;&a;&a;&a;\">]><robot name=\"&b;\"/>"), Xml, RIG_LABEL, ""),
    rig("xml_100k_levels_deep", Gen(deep_xml), TooDeep, "a", ""),
    rig("root_is_not_robot", Text("<urdf name=\"x\"/>"), Invalid, "robot", "root"),
    rig("robot_without_name", Text("<robot><link name=\"a\"/></robot>"), Invalid, "robot", "name"),
    // ---- URDF values ----------------------------------------------------------------------
    rig("nan_in_origin", RE("<origin xyz=\"-0.3375 0.25 0.3\"", "<origin xyz=\"NaN 0.25 0.3\""), Invalid, "joint", "xyz"),
    rig("inf_in_rpy", RE("<origin xyz=\"-0.3375 0.25 0.3\" rpy=\"0 0 0\"", "<origin xyz=\"-0.3375 0.25 0.3\" rpy=\"0 inf 0\""), Invalid, "joint", "rpy"),
    rig("bad_token_in_axis", RE("<axis xyz=\"1 0 0\"/>", "<axis xyz=\"1 0 x\"/>"), Invalid, "joint", "xyz"),
    rig("two_numbers_in_origin", RE("<origin xyz=\"-0.3375 0.25 0.3\"", "<origin xyz=\"-0.3375 0.25\""), Invalid, "joint", "xyz"),
    rig("four_numbers_in_axis", RE("<axis xyz=\"1 0 0\"/>", "<axis xyz=\"1 0 0 0\"/>"), Invalid, "joint", "xyz"),
    rig("comma_separated_axis", RE("<axis xyz=\"1 0 0\"/>", "<axis xyz=\"1,0,0\"/>"), Invalid, "joint", "xyz"),
    rig("zero_axis", RE("<axis xyz=\"1 0 0\"/>", "<axis xyz=\"0 0 0\"/>"), Invalid, "joint", "xyz"),
    rig("subnormal_axis", RE("<axis xyz=\"1 0 0\"/>", "<axis xyz=\"1e-300 0 0\"/>"), Invalid, "joint", "xyz"),
    rig("zero_mass", RE("<mass value=\"0.2\"/>", "<mass value=\"0\"/>"), Invalid, "link", "value"),
    rig("negative_mass", RE("<mass value=\"0.2\"/>", "<mass value=\"-0.2\"/>"), Invalid, "link", "value"),
    rig("inf_mass", RE("<mass value=\"0.2\"/>", "<mass value=\"inf\"/>"), Invalid, "link", "value"),
    rig("mass_of_400_digits", Gen(huge_digits_mass), Invalid, "link", "value"),
    rig("mass_of_1e40_kg", RE("<mass value=\"0.2\"/>", "<mass value=\"1e40\"/>"), Invalid, "link", "value"),
    rig("origin_of_1e39_m", RE("<origin xyz=\"-0.3375 0.25 0.3\"", "<origin xyz=\"1e39 0.25 0.3\""), Invalid, "joint", "xyz"),
    rig("negative_inertia", RE("ixx=\"6.25e-4\"", "ixx=\"-1\""), Invalid, "link", "ixx"),
    rig("negative_box_size", RE("size=\"0.40 0.05 0.05\"", "size=\"0.40 -0.05 0.05\""), Invalid, "link", "size"),
    rig("missing_limits", RE("<limit lower=\"0\" upper=\"0.275\" effort=\"100\" velocity=\"2\"/>", ""), Invalid, "joint", "limit"),
    rig("inverted_limits", RE("lower=\"0\" upper=\"0.275\"", "lower=\"0.275\" upper=\"0\""), Invalid, "joint", "upper"),
    rig("equal_limits_minus_zero", RE("lower=\"0\" upper=\"0.275\"", "lower=\"-0\" upper=\"0\""), Invalid, "joint", "upper"),
    rig("missing_lower_limit", RE("lower=\"0\" upper=\"0.275\"", "upper=\"0.275\""), Invalid, "joint", "lower"),
    rig("missing_limit_velocity", RE("effort=\"100\" velocity=\"2\"", "effort=\"100\""), Invalid, "joint", "velocity"),
    rig("unknown_joint_type", RE("type=\"prismatic\"", "type=\"sliding\""), Invalid, "joint", "type"),
    rig("cylinder_on_revolute_joint", RE("type=\"prismatic\"", "type=\"revolute\""), Invalid, "cylinder", "joint"),
    rig("cylinder_on_unknown_joint", RE("joint=\"master_slide\"", "joint=\"nope\""), Invalid, "cylinder", "joint"),
    rig("quaternion_origin", RE("<origin xyz=\"-0.3375 0.25 0.3\" rpy=\"0 0 0\"", "<origin xyz=\"-0.3375 0.25 0.3\" quat_xyzw=\"0 0 0 1\""), Invalid, "joint", "quat_xyzw"),
    // ---- URDF structure -------------------------------------------------------------------
    rig("duplicate_link", RE("<link name=\"slave_rod\">", "<link name=\"master_rod\">"), Invalid, "link", "name"),
    rig("duplicate_joint", RE("<joint name=\"slave_slide\"", "<joint name=\"master_slide\""), Invalid, "joint", "name"),
    rig("missing_child_link", RE("<child link=\"master_barrel\"/>", "<child link=\"ghost\"/>"), Invalid, "joint", "child"),
    rig("missing_parent_link", RE("<parent link=\"world\"/>", "<parent link=\"ghost\"/>"), Invalid, "joint", "parent"),
    rig("joint_without_child", RE("<child link=\"master_barrel\"/>", ""), Invalid, "joint", "child"),
    rig("link_is_its_own_parent", RE("<parent link=\"world\"/>", "<parent link=\"master_barrel\"/>"), Invalid, "joint", "child"),
    rig("cycle_through_world", RE(CIRCUIT_COMMENT, "  <joint name=\"back\" type=\"fixed\"><parent link=\"master_rod\"/><child link=\"world\"/></joint>\n  <!--\n    Pneumatic network"), Invalid, "joint", "parent"),
    rig("link_with_two_parents", RE(CIRCUIT_COMMENT, "  <joint name=\"again\" type=\"fixed\"><parent link=\"world\"/><child link=\"master_rod\"/></joint>\n  <!--\n    Pneumatic network"), Invalid, "joint", "child"),
    rig("cycle_of_20000_links", Gen(many_links), Invalid, "joint", "parent"),
    // ---- <pneumatic_circuit> --------------------------------------------------------------
    rig("supply_of_1e12_pa", RE("<reservoir name=\"supply\" pressure=\"701325\"/>", "<reservoir name=\"supply\" pressure=\"1e12\"/>"), Invalid, "reservoir", "pressure"),
    rig("negative_supply", RE("<reservoir name=\"supply\" pressure=\"701325\"/>", "<reservoir name=\"supply\" pressure=\"-7e5\"/>"), Invalid, "reservoir", "pressure"),
    rig("supply_below_exhaust", RE("<reservoir name=\"supply\" pressure=\"701325\"/>", "<reservoir name=\"supply\" pressure=\"5e4\"/>"), Invalid, "valve", "supply"),
    rig("stroke_of_1_um", RE("lower=\"0\" upper=\"0.275\"", "lower=\"0\" upper=\"0.000001\""), Invalid, "cylinder", "stroke"),
    rig("stroke_attribute_disagrees", RE("joint=\"master_slide\"", "joint=\"master_slide\" stroke=\"0.3\""), Invalid, "cylinder", "stroke"),
    rig("line_of_1e6_m", RE("length=\"5\"", "length=\"1e6\""), Invalid, "line", "length"),
    rig("line_of_zero_diameter", RE("length=\"5\"", "length=\"5\" diameter=\"0\""), Invalid, "line", "diameter"),
    rig("negative_dead_volume", RE("joint=\"master_slide\"", "joint=\"master_slide\" dead_volume=\"-1e-6\""), Invalid, "cylinder", "dead_volume"),
    rig("zero_piston_area", RE("joint=\"master_slide\"", "joint=\"master_slide\" area=\"0\""), Invalid, "cylinder", "area"),
    rig("nan_gas_temperature", RE("<gas temperature=\"293.15\"/>", "<gas temperature=\"NaN\"/>"), Invalid, "gas", "temperature"),
    rig("critical_ratio_above_one", RE("<valve name=\"v1\" port=\"m1\"", "<valve name=\"v1\" critical_ratio=\"1.5\" port=\"m1\""), Invalid, "valve", "critical_ratio"),
    rig("initial_pressure_of_1e12_pa", RE("<node name=\"m1\"/>", "<initial_pressure value=\"1e12\"/><node name=\"m1\"/>"), Invalid, "initial_pressure", "value"),
    rig("p_eq_of_1e12_pa", RE("valve2=\"v2\"", "valve2=\"v2\" p_eq=\"1e12\""), Invalid, "controller", "p_eq"),
    rig("unknown_circuit_element", RE("<node name=\"m1\"/>", "<nod name=\"m1\"/>"), Invalid, "pneumatic_circuit", "nod"),
    rig("unknown_node_attribute", RE("<node name=\"m1\"/>", "<node name=\"m1\" volume=\"1\"/>"), Invalid, "node", "volume"),
    rig("duplicate_node", RE("<node name=\"m2\"/>", "<node name=\"m1\"/>"), Invalid, "node", "name"),
    rig("line_to_unknown_node", RE("to=\"s2\"", "to=\"s9\""), Invalid, "line", "to"),
    rig("controller_unknown_valve", RE("valve2=\"v2\"", "valve2=\"v9\""), Invalid, "controller", "valve2"),
    rig("channel_unknown_end_effector", RE("end_effector=\"slave_rod\"", "end_effector=\"nowhere\""), Invalid, "channel", "end_effector"),
    rig("nested_pneumatic_circuit", RE("<link name=\"world\"/>", "<link name=\"world\"><pneumatic_circuit/></link>"), Invalid, "pneumatic_circuit", "parent"),
    // ---- scenario TOML --------------------------------------------------------------------
    scn("toml_truncated_value", SE("duration = 5.0", "duration = "), Toml, "duration", ""),
    scn("toml_not_toml", Text("<robot/>"), Toml, SCENARIO_LABEL, ""),
    scn("toml_100k_nested_arrays", Gen(deep_toml_arrays), Toml, SCENARIO_LABEL, ""),
    scn("toml_100k_nested_inline_tables", Gen(deep_toml_tables), Toml, SCENARIO_LABEL, ""),
    scn("toml_100k_dotted_key", Gen(deep_toml_dotted_key), Toml, SCENARIO_LABEL, ""),
    scn("toml_100k_table_header", Gen(deep_toml_table_header), Toml, SCENARIO_LABEL, ""),
    scn("unknown_top_level_key", SE("duration = 5.0", "duration = 5.0\nbogus = 1"), Toml, "bogus", ""),
    scn("unknown_operator_key", SE("drive = \"hand_position\"", "drive = \"hand_position\"\nspeed = 2"), Toml, "speed", ""),
    scn("unknown_drive", SE("drive = \"hand_position\"", "drive = \"telepathy\""), Toml, "telepathy", ""),
    scn("wrong_type_duration", SE("duration = 5.0", "duration = \"five\""), Toml, "duration", ""),
    scn("duplicate_key", SE("duration = 5.0", "duration = 5.0\nduration = 6.0"), Toml, "duration", ""),
    scn("nan_duration", SE("duration = 5.0", "duration = nan"), Key, "duration", ""),
    scn("negative_duration", SE("duration = 5.0", "duration = -5.0"), Key, "duration", ""),
    scn("absurd_duration", SE("duration = 5.0", "duration = 1e300"), Key, "duration", ""),
    scn("inf_physics_step", SE("physics_step = 0.001", "physics_step = inf"), Key, "physics_step", ""),
    scn("zero_physics_step", SE("physics_step = 0.001", "physics_step = 0.0"), Key, "physics_step", ""),
    scn("negative_output_period", SE("output_period = 0.001", "output_period = -0.001"), Key, "output_period", ""),
    scn("pneumatic_substep_of_1e-300_s", SE("duration = 5.0", "duration = 5.0\npneumatic_substep = 1e-300"), Key, "pneumatic_substep", ""),
    scn("nan_contact_frequency", SE("duration = 5.0", "duration = 5.0\ncontact_frequency = nan"), Key, "contact_frequency", ""),
    scn("zero_solver_iterations", SE("duration = 5.0", "duration = 5.0\nsolver_iterations = 0"), Key, "solver_iterations", ""),
    scn("negative_solver_iterations", SE("duration = 5.0", "duration = 5.0\nsolver_iterations = -1"), Toml, "solver_iterations", ""),
    scn("zero_ramp_duration", SE("duration = 2.0 }", "duration = 0.0 }"), Key, "operator.profile.duration", ""),
    scn("nan_ramp_target", SE("to = 0.2", "to = nan"), Key, "operator.profile.to", ""),
    scn("table_times_not_increasing", SE("profile = { kind = \"ramp\", to = 0.2, start = 0.2, duration = 2.0 }", "profile = { kind = \"table\", points = [[0.0, 0.1], [0.0, 0.2]] }"), Key, "operator.profile.points", ""),
    scn("multisine_zero_frequency", SE("profile = { kind = \"ramp\", to = 0.2, start = 0.2, duration = 2.0 }", "profile = { kind = \"multisine\", components = [[0.0, 0.01]] }"), Key, "operator.profile.components", ""),
    scn("unknown_parameter", SE("[operator]", "[parameters]\n\"line.*.lenght\" = 3.0\n[operator]"), Key, "parameters.\"line.*.lenght\"", ""),
    scn("supply_of_1e12_pa_override", SE("[operator]", "[parameters]\n\"reservoir.supply.pressure\" = 1e12\n[operator]"), Key, "parameters", "reservoir.supply.pressure"),
    scn("stroke_of_1_um_override", SE("[operator]", "[parameters]\n\"cylinder.*.stroke\" = 1e-6\n[operator]"), Key, "parameters", "stroke"),
    scn("line_of_1e6_m_override", SE("[operator]", "[parameters]\n\"line.*.length\" = 1e6\n[operator]"), Key, "parameters", "length"),
    scn("nan_parameter", SE("[operator]", "[parameters]\n\"line.*.length\" = nan\n[operator]"), Key, "parameters", "line.l1.length"),
    scn("string_parameter", SE("[operator]", "[parameters]\n\"line.*.length\" = \"long\"\n[operator]"), Toml, "line.*.length", ""),
    scn("wildcard_sets_everything_to_one", SE("[operator]", "[parameters]\n\"*.*.*\" = 1.0\n[operator]"), Key, "parameters", "out of bounds"),
    scn("nested_parameter_table", SE("[operator]", "[parameters.line]\nl1 = 3.0\n[operator]"), Toml, "parameters", ""),
    scn("zero_hand_mass", SE("[operator]", "[parameters]\n\"hand.mass\" = 0.0\n[operator]"), Key, "parameters", "hand.mass"),
    scn("negative_box_mass", SE("obstacles = [{ kind = \"wall\", position = 0.16 }]", "obstacles = [{ kind = \"box\", position = 0.16, mass = -1.0, friction = 0.3 }]"), Key, "slave.obstacles[0].mass", ""),
    scn("nan_wall_position", SE("position = 0.16", "position = nan"), Key, "slave.obstacles[0].position", ""),
    scn("obstacles_in_free_mode", SE("mode = \"obstacles\"", "mode = \"free\""), Key, "slave.obstacles", ""),
    scn("unknown_builtin_rig", SE("rig = \"builtin:teleop_5m\"", "rig = \"builtin:teleop_99m\""), Key, "rig", ""),
    scn("unknown_channel", SE("duration = 5.0", "duration = 5.0\nchannel = \"y\""), Key, "channel", ""),
    scn("inf_switch_off_time", SE("[operator]", "[controller]\nswitch_off_at_s = inf\n[operator]"), Key, "controller.switch_off_at_s", ""),
    scn("initial_master_of_1e12_m", SE("duration = 5.0", "duration = 5.0\ninitial_master = 1e12"), Key, "initial_master", ""),
    scn("initial_slave_below_stroke", SE("duration = 5.0", "duration = 5.0\ninitial_slave = -0.01"), Key, "initial_slave", ""),
];

/// The default wall scenario on the embedded rig.
fn base_scenario() -> String {
    let s = DEFAULT_SCENARIO_TOML.replace(
        "rig = \"../../urdf/teleop_5m.urdf\"",
        "rig = \"builtin:teleop_5m\"",
    );
    assert!(
        s.contains("builtin:teleop_5m"),
        "test bug: rig line not found"
    );
    s
}

fn text_of(case: &Case) -> String {
    match case.input {
        Input::Text(t) => t.to_string(),
        Input::Gen(f) => f(),
        Input::RigEdit(from, to) => {
            assert!(
                DEFAULT_RIG_URDF.contains(from),
                "test bug: `{from}` not in the default rig"
            );
            DEFAULT_RIG_URDF.replacen(from, to, 1)
        }
        Input::ScenarioEdit(from, to) => {
            let base = base_scenario();
            assert!(
                base.contains(from),
                "test bug: `{from}` not in the scenario"
            );
            base.replacen(from, to, 1)
        }
    }
}

/// The outcome of loading: the error's variant, its Display and its element/key and attribute.
enum Outcome {
    Accepted,
    Error {
        variant: Variant,
        shown: String,
        element: Option<String>,
        attribute: Option<String>,
    },
}

fn classify_rig(e: &RigError) -> Outcome {
    let variant = match e {
        RigError::Xml { .. } => Variant::Xml,
        RigError::TooDeep { .. } => Variant::TooDeep,
        RigError::Invalid { .. } | RigError::Circuit { .. } => Variant::Invalid,
        RigError::Io { .. } => return err_outcome(Variant::Toml, e.to_string(), None, None),
    };
    err_outcome(
        variant,
        e.to_string(),
        e.element().map(str::to_string),
        e.attribute().map(str::to_string),
    )
}

fn err_outcome(
    variant: Variant,
    shown: String,
    element: Option<String>,
    attribute: Option<String>,
) -> Outcome {
    Outcome::Error {
        variant,
        shown,
        element,
        attribute,
    }
}

fn load(kind: Kind, text: &str) -> Outcome {
    match kind {
        Kind::Rig => match load_rig_str(text, RIG_LABEL) {
            Ok(_) => Outcome::Accepted,
            Err(e) => classify_rig(&e),
        },
        Kind::Scenario => match Scenario::from_str(text, SCENARIO_LABEL, Path::new(".")) {
            Ok(_) => Outcome::Accepted,
            Err(ScenarioError::Toml { .. }) => Outcome::Error {
                variant: Variant::Toml,
                shown: load_display(text),
                element: None,
                attribute: None,
            },
            Err(e @ ScenarioError::Invalid { .. }) => {
                let ScenarioError::Invalid { key, .. } = &e else {
                    unreachable!()
                };
                Outcome::Error {
                    variant: Variant::Key,
                    element: Some(key.clone()),
                    attribute: None,
                    shown: e.to_string(),
                }
            }
            // The circuit after the scenario's overrides: reported under the key `parameters`,
            // the circuit's own error (dotted parameter name included) as its source.
            Err(e @ ScenarioError::Circuit { .. }) => Outcome::Error {
                variant: Variant::Key,
                element: Some("parameters".into()),
                attribute: None,
                shown: e.to_string(),
            },
            Err(e @ ScenarioError::Reference { .. }) => {
                err_outcome(Variant::Key, e.to_string(), None, None)
            }
            Err(ScenarioError::Rig(e)) => classify_rig(&e),
            Err(e @ ScenarioError::Io { .. }) => {
                err_outcome(Variant::Xml, e.to_string(), None, None)
            }
            // Only a run writes a trace; loading never gives this one.
            Err(e @ ScenarioError::Trace { .. }) => unreachable!("loading wrote a trace: {e}"),
        },
    }
}

fn load_display(text: &str) -> String {
    match Scenario::from_str(text, SCENARIO_LABEL, Path::new(".")) {
        Err(e) => e.to_string(),
        Ok(_) => String::new(),
    }
}

/// Runs one case in a thread under `catch_unwind` and a timeout; `Err` describes a failure.
fn run_case(case: &'static Case) -> Result<(), String> {
    let (tx, rx) = mpsc::channel();
    std::thread::Builder::new()
        .name(case.name.to_string())
        .spawn(move || {
            let r = std::panic::catch_unwind(|| {
                let text = text_of(case);
                load(case.kind, &text)
            });
            let _ = tx.send(r);
        })
        .map_err(|e| format!("cannot spawn: {e}"))?;
    let outcome = match rx.recv_timeout(CASE_TIMEOUT) {
        Ok(Ok(o)) => o,
        Ok(Err(p)) => {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            return Err(format!("PANICKED: {msg}"));
        }
        Err(mpsc::RecvTimeoutError::Timeout) => {
            return Err(format!("HUNG: no answer within {CASE_TIMEOUT:?}"))
        }
        Err(mpsc::RecvTimeoutError::Disconnected) => return Err("thread died".into()),
    };
    let Outcome::Error {
        variant,
        shown,
        element,
        attribute,
    } = outcome
    else {
        return Err("ACCEPTED: the input loaded without an error".into());
    };
    let label = match case.kind {
        Kind::Rig => RIG_LABEL,
        Kind::Scenario => SCENARIO_LABEL,
    };
    let mut problems = Vec::new();
    if variant != case.expect {
        problems.push(format!("variant {variant:?}, expected {:?}", case.expect));
    }
    if !shown.contains(label) {
        problems.push(format!("does not name the file `{label}`"));
    }
    match case.expect {
        Variant::Invalid => {
            if element.as_deref() != Some(case.element) {
                problems.push(format!("element {element:?}, expected `{}`", case.element));
            }
            if attribute.as_deref() != Some(case.field) {
                problems.push(format!(
                    "attribute {attribute:?}, expected `{}`",
                    case.field
                ));
            }
        }
        Variant::TooDeep => {
            if element.as_deref() != Some(case.element) {
                problems.push(format!("element {element:?}, expected `{}`", case.element));
            }
        }
        Variant::Key => {
            if element.as_deref() != Some(case.element) {
                problems.push(format!("key {element:?}, expected `{}`", case.element));
            }
        }
        Variant::Xml | Variant::Toml => {}
    }
    for needle in [case.element, case.field] {
        if !needle.is_empty() && !shown.contains(needle) {
            problems.push(format!("message does not contain `{needle}`"));
        }
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(format!("{} — error was: {shown}", problems.join("; ")))
    }
}

#[test]
fn every_hostile_input_gives_a_typed_error_naming_file_and_field() {
    assert!(CASES.len() >= 40, "the corpus has {} cases", CASES.len());
    let mut names = std::collections::HashSet::new();
    for c in CASES {
        assert!(names.insert(c.name), "duplicate case name {}", c.name);
    }
    let failures: Vec<String> = CASES
        .iter()
        .filter_map(|c| {
            run_case(c)
                .err()
                .map(|e| format!("{:?} {}: {e}", c.kind, c.name))
        })
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {} hostile inputs failed:\n{}",
        failures.len(),
        CASES.len(),
        failures.join("\n")
    );
}

#[test]
fn the_unedited_bases_load() {
    // Guards the table: every edit starts from inputs that are valid.
    load_rig_str(DEFAULT_RIG_URDF, RIG_LABEL).expect("default rig");
    Scenario::from_str(&base_scenario(), SCENARIO_LABEL, Path::new(".")).expect("base scenario");
    // The depth guard is the loader's, not the corpus's: MAX_DEPTH levels still load as XML.
    let ok = format!(
        "<robot name=\"r\">{}{}<link name=\"a\"/></robot>",
        "<x>".repeat(MAX_DEPTH - 2),
        "</x>".repeat(MAX_DEPTH - 2)
    );
    load_rig_str(&ok, RIG_LABEL).expect("nesting at the limit");
}

/// Where [`the_corpus_is_exported_for_the_python_tests`] writes the corpus: the target
/// folder's `tmp/hostile_corpus.json` (`python/tests/test_hostile.py` reads it there).
const CORPUS_JSON: &str = "hostile_corpus.json";

/// The corpus as JSON, every input text generated: `[{name, kind, text, expect, element,
/// field, label}]`, `kind` `rig`/`scenario`, `expect` the [`Variant`]'s name. The Python tests
/// load each text through the Python API and check the exception's class and fields against
/// the same expectations (issue 29: one corpus, two front ends).
#[test]
fn the_corpus_is_exported_for_the_python_tests() {
    let cases: Vec<serde_json::Value> = CASES
        .iter()
        .map(|c| {
            serde_json::json!({
                "name": c.name,
                "kind": match c.kind { Kind::Rig => "rig", Kind::Scenario => "scenario" },
                "label": match c.kind { Kind::Rig => RIG_LABEL, Kind::Scenario => SCENARIO_LABEL },
                "text": text_of(c),
                "expect": format!("{:?}", c.expect),
                "element": c.element,
                "field": c.field,
            })
        })
        .collect();
    let path = Path::new(env!("CARGO_TARGET_TMPDIR")).join(CORPUS_JSON);
    let text = serde_json::to_string(&cases).expect("corpus JSON");
    std::fs::write(&path, &text).expect("corpus written");
    // Read back: every case, in table order, with its text unchanged.
    let back: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(&path).expect("corpus read")).expect("JSON");
    assert_eq!(back.len(), CASES.len());
    for (b, c) in back.iter().zip(CASES) {
        assert_eq!(b["name"], c.name);
        assert_eq!(b["text"].as_str(), Some(text_of(c).as_str()), "{}", c.name);
    }
}

// ---- regression tests, one per bug found ------------------------------------------------------

fn rig_error(text: &str) -> RigError {
    load_rig_str(text, RIG_LABEL).expect_err("must be refused")
}

fn scenario_key(text: &str) -> (String, String) {
    match Scenario::from_str(text, SCENARIO_LABEL, Path::new(".")) {
        Err(e @ ScenarioError::Invalid { .. }) => {
            let shown = e.to_string();
            let ScenarioError::Invalid { key, .. } = e else {
                unreachable!()
            };
            (key, shown)
        }
        // Overrides that break the circuit: typed, reported under the key `parameters`.
        Err(e @ ScenarioError::Circuit { .. }) => ("parameters".into(), e.to_string()),
        other => panic!("expected ScenarioError::Invalid or ::Circuit, got {other:?}"),
    }
}

#[test]
fn supply_of_1e12_pa_was_accepted() {
    // 1e12 Pa (10 million bar) loaded and simulated; the ceiling is MAX_PRESSURE = 1e8 Pa.
    for p in ["1e12", "1.0000001e8"] {
        let e = rig_error(&DEFAULT_RIG_URDF.replacen(
            "<reservoir name=\"supply\" pressure=\"701325\"/>",
            &format!("<reservoir name=\"supply\" pressure=\"{p}\"/>"),
            1,
        ));
        assert_eq!(e.element(), Some("reservoir"), "{e}");
        assert_eq!(e.name(), Some("supply"), "{e}");
        assert_eq!(e.attribute(), Some("pressure"), "{e}");
    }
    // The ceiling itself is admitted (the bound is closed at 1e8 Pa).
    let at = DEFAULT_RIG_URDF.replacen(
        "<reservoir name=\"supply\" pressure=\"701325\"/>",
        &format!("<reservoir name=\"supply\" pressure=\"{MAX_PRESSURE}\"/>"),
        1,
    );
    load_rig_str(&at, RIG_LABEL).expect("1e8 Pa is the largest accepted supply");
    let (key, shown) = scenario_key(&base_scenario().replacen(
        "[operator]",
        "[parameters]\n\"reservoir.supply.pressure\" = 1e12\n[operator]",
        1,
    ));
    assert_eq!(key, "parameters");
    assert!(shown.contains("reservoir.supply.pressure"), "{shown}");
}

#[test]
fn stroke_of_1_um_was_accepted() {
    // Joint limits 1 µm apart gave a 1 µm cylinder; MIN_STROKE = 1 mm.
    let e = rig_error(&DEFAULT_RIG_URDF.replacen(
        "lower=\"0\" upper=\"0.275\"",
        "lower=\"0\" upper=\"0.000001\"",
        1,
    ));
    assert_eq!(
        (e.element(), e.name(), e.attribute()),
        (Some("cylinder"), Some("master"), Some("stroke")),
        "{e}"
    );
    let ok = DEFAULT_RIG_URDF.replacen(
        "lower=\"0\" upper=\"0.275\"",
        &format!("lower=\"0\" upper=\"{MIN_STROKE}\""),
        1,
    );
    load_rig_str(&ok, RIG_LABEL).expect("a 1 mm stroke is accepted");
}

#[test]
fn line_of_1e6_m_was_accepted() {
    let e = rig_error(&DEFAULT_RIG_URDF.replacen("length=\"5\"", "length=\"1e6\"", 1));
    assert_eq!(
        (e.element(), e.name(), e.attribute()),
        (Some("line"), Some("l1"), Some("length")),
        "{e}"
    );
    let ok = DEFAULT_RIG_URDF.replacen("length=\"5\"", &format!("length=\"{MAX_LINE_LENGTH}\""), 1);
    load_rig_str(&ok, RIG_LABEL).expect("1000 m is the longest accepted line");
}

#[test]
fn initial_pressure_of_1e12_pa_was_accepted() {
    let e = rig_error(&DEFAULT_RIG_URDF.replacen(
        "<node name=\"m1\"/>",
        "<initial_pressure value=\"1e12\"/><node name=\"m1\"/>",
        1,
    ));
    assert_eq!(
        (e.element(), e.attribute()),
        (Some("initial_pressure"), Some("value")),
        "{e}"
    );
}

#[test]
fn initial_master_outside_the_stroke_named_the_rig_not_the_scenario_key() {
    // Before: Scenario::from_str accepted `initial_master = 1e12`, and only building the
    // simulation failed, with a rig error naming the rig file and "cylinder initial position".
    for (key, value) in [
        ("initial_master", "1e12"),
        ("initial_slave", "-0.01"),
        ("initial_master", "nan"),
        ("initial_slave", "0.2750001"),
    ] {
        let (k, shown) = scenario_key(&base_scenario().replacen(
            "duration = 5.0",
            &format!("duration = 5.0\n{key} = {value}"),
            1,
        ));
        assert_eq!(k, key, "{shown}");
        assert!(shown.contains(SCENARIO_LABEL), "{shown}");
    }
    // The ends of the stroke themselves are fine.
    for value in ["0.0", "0.275"] {
        Scenario::from_str(
            &base_scenario().replacen(
                "duration = 5.0",
                &format!("duration = 5.0\ninitial_slave = {value}"),
                1,
            ),
            SCENARIO_LABEL,
            Path::new("."),
        )
        .expect("end of stroke");
    }
}

/// Loads the default rig edited by `from → to` into the default wall scenario (through a file,
/// as a user would) and steps it `steps` times; returns whether every rig body stayed finite.
fn simulate_edited_rig(from: &str, to: &str, steps: usize) -> Result<bool, String> {
    use pneumatic_teleop::scenario::Simulation;
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/hostile");
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    let name = format!("rig_{}.urdf", std::process::id());
    std::fs::write(dir.join(&name), DEFAULT_RIG_URDF.replacen(from, to, 1))
        .map_err(|e| e.to_string())?;
    let text = base_scenario().replacen(
        "rig = \"builtin:teleop_5m\"",
        &format!("rig = \"{name}\""),
        1,
    );
    let sc = Scenario::from_str(&text, SCENARIO_LABEL, &dir).map_err(|e| e.to_string())?;
    let mut sim = Simulation::new(&sc).map_err(|e| e.to_string())?;
    for _ in 0..steps {
        sim.step();
    }
    let finite = sim
        .world
        .bodies
        .iter()
        .all(|(_, b)| b.translation().is_finite() && b.linvel().is_finite());
    Ok(finite)
}

#[test]
fn link_mass_of_1e40_kg_was_accepted_as_infinite_in_rapier() {
    // 1e40 is a finite f64, so it passed `mass > 0 and finite`, but Rapier computes in f32
    // (largest 3.4e38): the rod's mass became +inf and the rig silently behaved as locked.
    // Numbers outside the f32 range are refused now, naming the element and attribute.
    let e =
        rig_error(&DEFAULT_RIG_URDF.replacen("<mass value=\"0.2\"/>", "<mass value=\"1e40\"/>", 1));
    assert_eq!(
        (e.element(), e.attribute()),
        (Some("link"), Some("value")),
        "{e}"
    );
    let e = rig_error(&DEFAULT_RIG_URDF.replacen(
        "size=\"0.40 0.05 0.05\"",
        "size=\"1e39 0.05 0.05\"",
        1,
    ));
    assert_eq!(
        (e.element(), e.attribute()),
        (Some("link"), Some("size")),
        "{e}"
    );
    // What the bound protects: a large but representable mass still simulates finitely.
    assert_eq!(
        simulate_edited_rig("<mass value=\"0.2\"/>", "<mass value=\"2.0\"/>", 20),
        Ok(true)
    );
}

#[test]
fn p_eq_of_1e12_pa_was_accepted() {
    // The controller's bias pressure had only a `> 0` bound; it shares MAX_PRESSURE now.
    let e =
        rig_error(&DEFAULT_RIG_URDF.replacen("valve2=\"v2\"", "valve2=\"v2\" p_eq=\"1e12\"", 1));
    assert_eq!(
        (e.element(), e.name(), e.attribute()),
        (Some("controller"), Some("stiffness"), Some("p_eq")),
        "{e}"
    );
}

#[test]
fn pneumatic_substep_of_1e_300_s_hung_the_runner() {
    // `pneumatic_substep = 1e-300` passed the `finite and > 0` check; the network then split
    // every 1 ms physics step into 1e297 RK4 sub-steps (the count saturates usize): the first
    // step never returned. Sub-steps below MIN_PNEUMATIC_SUBSTEP (1 µs) are refused now.
    use pneumatic_teleop::scenario::runner::MIN_PNEUMATIC_SUBSTEP;
    for v in ["1e-300", "5e-324", "9.9e-7"] {
        let (key, shown) = scenario_key(&base_scenario().replacen(
            "duration = 5.0",
            &format!("duration = 5.0\npneumatic_substep = {v}"),
            1,
        ));
        assert_eq!(key, "pneumatic_substep", "{shown}");
    }
    let ok = base_scenario().replacen(
        "duration = 5.0",
        &format!("duration = 5.0\npneumatic_substep = {MIN_PNEUMATIC_SUBSTEP:e}"),
        1,
    );
    Scenario::from_str(&ok, SCENARIO_LABEL, Path::new(".")).expect("1 µs is accepted");
}

#[test]
fn scenario_path_to_a_device_was_read_forever() {
    // Regression: `Scenario::from_file` read with `read_to_string`, so `/dev/zero` never
    // returned. Now only regular files are read, and the error names the path.
    let p = std::path::Path::new("/dev/zero");
    if !p.exists() {
        return;
    }
    let e = pneumatic_teleop::scenario::Scenario::from_file(p).unwrap_err();
    assert!(
        e.to_string().contains("/dev/zero") && e.to_string().contains("regular file"),
        "{e}"
    );
}

#[test]
fn laminar_ratio_below_the_critical_ratio_slipped_through_scenario_overrides() {
    // Regression: only the XML parser checked r_l > b; an override (or calibration) set
    // r_l ≤ b and the flow law clamped it silently. Now the circuit's one validation refuses it.
    let (key, shown) = scenario_key(&base_scenario().replacen(
        "[operator]",
        "[parameters]\n\"valve.v1.laminar_ratio\" = 0.2\n[operator]",
        1,
    ));
    assert_eq!(key, "parameters");
    assert!(
        shown.contains("laminar_ratio") && shown.contains("v1"),
        "{shown}"
    );
}

#[test]
fn a_node_connected_to_nothing_passed_params_and_failed_later_without_a_line() {
    // Regression: an isolated <node> loaded, and `run` failed with an empty element name. Now
    // the loader refuses it, naming the node, its attribute and its line.
    let text = DEFAULT_RIG_URDF.replacen(
        "<node name=\"m1\"/>",
        "<node name=\"m1\"/>\n    <node name=\"orphan\"/>",
        1,
    );
    assert_ne!(text, DEFAULT_RIG_URDF, "test bug: the node was not added");
    let e = rig_error(&text);
    assert_eq!(
        (e.element(), e.name(), e.attribute()),
        (Some("node"), Some("orphan"), Some("name")),
        "{e}"
    );
    assert!(e.to_string().contains("(line "), "{e}");
}

fn tracking_at(step: &str, extra: &str) -> String {
    format!(
        "rig = \"builtin:teleop_5m\"\nduration = 5.0\nphysics_step = {step}\n{extra}\n\
         [operator]\ndrive = \"hand_position\"\n\
         profile = {{ kind = \"sine\", amplitude = 0.005, frequency = 0.5 }}\n\
         [slave]\nmode = \"free\"\n"
    )
}

#[test]
fn a_half_second_step_ran_the_master_to_minus_155_m_and_said_bounded() {
    // Regression: physics_step = 0.5 ran, the rod left its stroke by metres, and summary.json
    // said "bounded": true. Now the step is refused above the rig's stable step (31 ms for the
    // default hand: scenario::divergence::stable_step), naming the key and the limit…
    let sc = Scenario::from_str(&tracking_at("0.5", ""), SCENARIO_LABEL, Path::new(".")).unwrap();
    match pneumatic_teleop::scenario::run(&sc, |_| {}) {
        Err(e @ ScenarioError::Invalid { .. }) => {
            let shown = e.to_string();
            assert!(
                shown.contains("physics_step") && shown.contains("stable step"),
                "{shown}"
            );
        }
        other => panic!(
            "expected a physics_step error, got {:?}",
            other.map(|r| r.summary)
        ),
    }
    // …and, forced with allow_unstable_step, it runs (the end stops keep the rods on their
    // strokes; the result is the user's experiment). A state that does leave physical bounds —
    // a 100 kN push on the master rod squeezes its chamber beyond 100 × the supply pressure —
    // stops the run at that step, with when, what and why in the summary.
    let sc = Scenario::from_str(
        &tracking_at("0.5", "allow_unstable_step = true"),
        SCENARIO_LABEL,
        Path::new("."),
    )
    .unwrap();
    assert!(pneumatic_teleop::scenario::run(&sc, |_| {}).is_ok());
    let push = "rig = \"builtin:teleop_5m\"\nduration = 1.0\n[operator]\ndrive = \"rod_force\"\n\
                profile = { kind = \"step\", from = 0.0, to = -1e5, at = 0.1 }\n\
                [slave]\nmode = \"free\"\n";
    let sc = Scenario::from_str(push, SCENARIO_LABEL, Path::new(".")).unwrap();
    let r = pneumatic_teleop::scenario::run(&sc, |_| {}).unwrap();
    assert!(!r.summary.bounded);
    let d = r.summary.divergence.expect("a divergence record");
    assert!(
        d.quantity.starts_with("p_") || d.quantity.starts_with("x_"),
        "{d:?}"
    );
    assert!(d.t_s >= 0.1 && d.t_s < 1.0, "{d:?}");
    assert!(r.summary.steps < 1000, "the run stopped at the violation");
    // Bevy's 1/60 s stays accepted and bounded.
    let sc = Scenario::from_str(
        &tracking_at("0.0166666667", ""),
        SCENARIO_LABEL,
        Path::new("."),
    )
    .unwrap();
    let r = pneumatic_teleop::scenario::run(&sc, |_| {}).unwrap();
    assert!(r.summary.bounded && r.summary.divergence.is_none());
}

#[test]
fn an_obstacle_overlapping_the_slave_at_t0_was_accepted_and_shoved_it() {
    // Regression: a wall placed behind the slave's starting face loaded and ran, the contact
    // solver pushing the slave out on the first step. Now refused before the run.
    let text = "rig = \"builtin:teleop_5m\"\nduration = 0.5\n[operator]\ndrive = \"rod_force\"\n\
                profile = { kind = \"hold\" }\n[slave]\nmode = \"obstacles\"\n\
                obstacles = [{ kind = \"wall\", position = 0.10 }]\n";
    let sc = Scenario::from_str(text, SCENARIO_LABEL, Path::new(".")).unwrap();
    match pneumatic_teleop::scenario::run(&sc, |_| {}) {
        Err(e @ ScenarioError::Invalid { .. }) => {
            assert!(e.to_string().contains("overlaps the end effector"), "{e}")
        }
        other => panic!("expected a typed error, got {:?}", other.map(|r| r.summary)),
    }
    // At the slave's start (mid-stroke, 0.1375 m) or beyond it is fine.
    let ok = text.replace("position = 0.10", "position = 0.1375");
    let sc = Scenario::from_str(&ok, SCENARIO_LABEL, Path::new(".")).unwrap();
    let r = pneumatic_teleop::scenario::run(&sc, |_| {});
    assert!(r.is_ok(), "{:?}", r.err());
}

#[test]
fn contradictory_slave_settings_are_refused() {
    // A hold position without the held mode, and a vise placed away from where the slave
    // starts (it would overlap the end effector), are typed errors naming the key.
    let base = "rig = \"builtin:teleop_5m\"\nduration = 0.2\n[operator]\ndrive = \"rod_force\"\n\
                profile = { kind = \"hold\" }\n";
    let (key, _) = scenario_key(&format!(
        "{base}[slave]\nmode = \"free\"\nhold_position = 0.1\n"
    ));
    assert_eq!(key, "slave.hold_position");
    let sc = Scenario::from_str(
        &format!("{base}[slave]\nmode = \"held\"\nhold_position = 0.1\n"),
        SCENARIO_LABEL,
        Path::new("."),
    )
    .unwrap();
    match pneumatic_teleop::scenario::run(&sc, |_| {}) {
        Err(e @ ScenarioError::Invalid { .. }) => {
            assert!(e.to_string().contains("would overlap"), "{e}")
        }
        other => panic!("expected a typed error, got {:?}", other.map(|r| r.summary)),
    }
    // Consistent: the slave starts where the vise holds it.
    let sc = Scenario::from_str(
        &format!("initial_slave = 0.1\n{base}[slave]\nmode = \"held\"\nhold_position = 0.1\n"),
        SCENARIO_LABEL,
        Path::new("."),
    )
    .unwrap();
    let r = pneumatic_teleop::scenario::run(&sc, |_| {});
    assert!(r.is_ok(), "{:?}", r.err());
}

// ---- issue 27: the numeric gate (rig::gate) and the parameters' physical bounds ---------------

/// The shipped mesh-wall scenario's folder (its `file` and `rig` are relative to it).
fn mesh_scenario_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios/multi_axis")
}

/// The shipped mesh-wall scenario with its obstacle line replaced by `obstacle`.
fn mesh_scenario(obstacle: &str) -> String {
    let dir = mesh_scenario_dir();
    let text = std::fs::read_to_string(dir.join("gantry_mesh_wall_5m.toml")).unwrap();
    let from = "obstacles = [{ kind = \"mesh\", file = \"../../meshes/wall45.obj\" }]";
    assert!(text.contains(from), "test bug: obstacle line not found");
    text.replace(from, &format!("obstacles = [{obstacle}]"))
}

/// The key of the error loading `text` from the mesh scenario's folder.
fn mesh_scenario_key(text: &str) -> (String, String) {
    match Scenario::from_str(text, SCENARIO_LABEL, &mesh_scenario_dir()) {
        Err(e @ ScenarioError::Invalid { .. }) => {
            let shown = e.to_string();
            let ScenarioError::Invalid { key, .. } = e else {
                unreachable!()
            };
            (key, shown)
        }
        other => panic!("expected ScenarioError::Invalid, got {other:?}"),
    }
}

/// An OBJ file of `text` in a fresh temporary folder; its absolute path.
fn temp_obj(name: &str, text: &str) -> String {
    let dir = std::env::temp_dir().join(format!("pt-hostile-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("m.obj");
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().replace('\\', "/")
}

#[test]
fn a_mesh_scale_offset_or_vertex_of_1e39_made_the_wall_vanish() {
    // Regression: 1e39 is finite in f64 but infinite in f32: the wall vanished in Rapier and
    // the slave passed through it (contact 0 N where 4.1 N was due). Now each is a typed error
    // naming its key.
    let mesh = "{ kind = \"mesh\", file = \"../../meshes/wall45.obj\"";
    let (key, shown) = mesh_scenario_key(&mesh_scenario(&format!("{mesh}, scale = 1e39 }}")));
    assert_eq!(key, "slave.obstacles[0].scale", "{shown}");
    let (key, shown) = mesh_scenario_key(&mesh_scenario(&format!(
        "{mesh}, offset = [1e39, 0.0, 0.0] }}"
    )));
    assert_eq!(key, "slave.obstacles[0].offset[0]", "{shown}");
    // Representable but beyond the world's reach once scaled (the file's 0.47 m × 1e4), or
    // once moved: the key that put it there.
    let (key, shown) = mesh_scenario_key(&mesh_scenario(&format!("{mesh}, scale = 1e4 }}")));
    assert_eq!(key, "slave.obstacles[0].scale", "{shown}");
    assert!(shown.contains("reach"), "{shown}");
    let (key, shown) = mesh_scenario_key(&mesh_scenario(&format!(
        "{mesh}, offset = [999.9, 0.0, 0.0] }}"
    )));
    assert_eq!(key, "slave.obstacles[0].offset", "{shown}");
    // An offset itself beyond reach names its component.
    let (key, shown) = mesh_scenario_key(&mesh_scenario(&format!(
        "{mesh}, offset = [0.0, 2e3, 0.0] }}"
    )));
    assert_eq!(key, "slave.obstacles[0].offset[1]", "{shown}");
    // One vertex coordinate of 1e39 in the file: the file's key, with the line.
    let wall = std::fs::read_to_string(mesh_scenario_dir().join("../../meshes/wall45.obj"))
        .unwrap()
        .replacen("v 0.173578644", "v 1e39", 1);
    let obj = temp_obj("vertex", &wall);
    let (key, shown) = mesh_scenario_key(&mesh_scenario(&format!(
        "{{ kind = \"mesh\", file = \"{obj}\" }}"
    )));
    assert_eq!(key, "slave.obstacles[0].file", "{shown}");
    assert!(shown.contains("line 4"), "{shown}");
    // The controls: the shipped mesh, and the same with scale 1 and a 1 mm offset, load.
    for extra in ["", ", scale = 1.0, offset = [0.0, 0.0, 0.001]"] {
        let text = mesh_scenario(&format!("{mesh}{extra} }}"));
        Scenario::from_str(&text, SCENARIO_LABEL, &mesh_scenario_dir()).expect(extra);
    }
}

#[test]
fn a_mesh_of_only_degenerate_faces_was_an_obstacle_that_is_not_there() {
    // Regression: triangles of zero area (collinear or repeated vertices) loaded as an
    // obstacle no contact could ever touch. Now refused, naming the file key.
    let obj = temp_obj(
        "degenerate",
        "v 0.3 0.3 0.2\nv 0.4 0.4 0.2\nv 0.5 0.5 0.2\nv 0.3 0.3 0.3\nf 1 2 3\nf 4 4 4\nf 1 1 2\n",
    );
    let (key, shown) = mesh_scenario_key(&mesh_scenario(&format!(
        "{{ kind = \"mesh\", file = \"{obj}\" }}"
    )));
    assert_eq!(key, "slave.obstacles[0].file", "{shown}");
    assert!(shown.contains("degenerate"), "{shown}");
    // Also degenerate after scaling: 1e-30 m triangles are zero in f32.
    let (key, shown) = mesh_scenario_key(&mesh_scenario(
        "{ kind = \"mesh\", file = \"../../meshes/wall45.obj\", scale = 1e-30 }",
    ));
    assert_eq!(key, "slave.obstacles[0].file", "{shown}");
}

#[test]
fn a_hand_ramp_to_1e30_m_ran_with_a_1e30_n_hand_force() {
    // Regression: the ramp's target passed the finiteness check; the hand spring pulled with
    // 1e30 N and the master never moved. Positions now stay within the world's reach, forces
    // within rig::gate::MAX_FORCE, in every operator section.
    let (key, shown) = scenario_key(&base_scenario().replacen("to = 0.2", "to = 1e30", 1));
    assert_eq!(key, "operator.profile.to", "{shown}");
    let force = base_scenario()
        .replacen("drive = \"hand_position\"", "drive = \"rod_force\"", 1)
        .replacen("to = 0.2", "to = 1e12", 1);
    let (key, shown) = scenario_key(&force);
    assert_eq!(key, "operator.profile.to", "{shown}");
    // A world-space hand path 1e30 m long.
    let text =
        std::fs::read_to_string(mesh_scenario_dir().join("gantry_box_diagonal_5m.toml")).unwrap();
    let bad = text.replacen("to = [0.03, 0.03, 0.0]", "to = [1e30, 0.03, 0.0]", 1);
    assert_ne!(bad, text, "test bug: hand path not found");
    let (key, shown) = mesh_scenario_key(&bad);
    assert_eq!(key, "hand_path.to", "{shown}");
    // A force of 10 N on the rod is fine.
    let ok = base_scenario()
        .replacen("drive = \"hand_position\"", "drive = \"rod_force\"", 1)
        .replacen("to = 0.2", "to = 10.0", 1);
    Scenario::from_str(&ok, SCENARIO_LABEL, Path::new(".")).expect("10 N rod force");
}

#[test]
fn gas_at_a_few_millikelvin_was_accepted() {
    // Regression: only "> 0" was checked; the ideal-gas air model is refused below 100 K,
    // where air at the rig's pressures condenses (pneumatics::gas::GAS_TEMPERATURE).
    let e = rig_error(&DEFAULT_RIG_URDF.replacen(
        "<gas temperature=\"293.15\"/>",
        "<gas temperature=\"0.005\"/>",
        1,
    ));
    assert_eq!(
        (e.element(), e.attribute()),
        (Some("gas"), Some("temperature")),
        "{e}"
    );
    let (key, shown) = scenario_key(&base_scenario().replacen(
        "[operator]",
        "[parameters]\n\"gas.temperature\" = 0.005\n[operator]",
        1,
    ));
    assert_eq!(key, "parameters", "{shown}");
    assert!(
        shown.contains("gas.temperature") && shown.contains("1e2"),
        "{shown}"
    );
}

#[test]
fn a_supply_loss_to_above_the_supply_was_accepted() {
    // Regression: a supply-loss fault "to" 8 bar on a 7.013 bar supply was accepted (a gain,
    // not a loss). Its pressure must lie in [exhaust, supply] of the valves
    // (CircuitSpec::supply_range, the rule the circuit check uses for supply > exhaust).
    let fault = |p: &str| {
        format!(
            "{}\n[[faults]]\nkind = \"supply_loss\"\nat = 1.0\nduration = 0.5\npressure = {p}\n",
            base_scenario()
        )
    };
    for p in ["8e5", "5e4", "1e-3"] {
        let (key, shown) = scenario_key(&fault(p));
        assert_eq!(key, "faults[0].pressure", "{p}: {shown}");
    }
    // Within the range (3 bar abs), and at its ends (vented: the exhaust; no loss: the
    // supply), it loads.
    for p in ["3e5", "101325.0", "701325.0"] {
        Scenario::from_str(&fault(p), SCENARIO_LABEL, Path::new(".")).expect(p);
    }
}

#[test]
fn params_of_a_rig_with_a_very_long_element_name_overflowed_a_format_width() {
    // Regression: `params` padded names to the longest one; a name longer than u16::MAX
    // characters overflowed the formatter's width (exit 101). Now the column is capped and the
    // long name is printed whole.
    let long = format!("l{}", "x".repeat(70_000));
    let text = DEFAULT_RIG_URDF.replacen("<line name=\"l1\"", &format!("<line name=\"{long}\""), 1);
    assert_ne!(text, DEFAULT_RIG_URDF, "test bug: line not found");
    let dir = std::env::temp_dir().join(format!("pt-hostile-{}-longname", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rig = dir.join("long.urdf");
    std::fs::write(&rig, text).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_pneumatic-teleop"))
        .arg("params")
        .arg(&rig)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "status {:?}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains(&format!("line.{long}.length")),
        "name not printed"
    );
}

/// Every file under `dir` (recursively) whose extension is `ext`.
fn files_under(dir: &Path, ext: &str, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files_under(&p, ext, out);
        } else if p.extension().is_some_and(|x| x == ext) {
            out.push(p);
        }
    }
}

#[test]
fn every_shipped_rig_and_scenario_passes_the_gate_and_the_bounds() {
    // The gate and the tightened bounds refuse nonsense, not the shipped inputs: every rig in
    // urdf/ and every scenario under assets/scenarios/ (sub-folders included) still loads.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let (mut rigs, mut scenarios) = (Vec::new(), Vec::new());
    files_under(&root.join("urdf"), "urdf", &mut rigs);
    files_under(&root.join("assets/scenarios"), "toml", &mut scenarios);
    assert!(
        rigs.len() >= 5 && scenarios.len() >= 10,
        "{rigs:?} {scenarios:?}"
    );
    for p in &rigs {
        pneumatic_teleop::rig::load_rig_file(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    }
    for p in &scenarios {
        Scenario::from_file(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    }
}

#[test]
fn channel_names_with_a_comma_or_a_parent_folder_reached_csv_headers_and_file_names() {
    // Regression: `name="x,y"` gave trace_all.csv a header with more fields than its rows, and
    // `../x` was joined into `trace_../x.csv` unchecked. Both reach file names and CSV headers
    // now only from the safe set A-Z a-z 0-9 _ . - (no leading `.`, no `..`).
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/gantry_xy_5m.urdf");
    let text = std::fs::read_to_string(path).unwrap();
    let from = "<channel name=\"x\"";
    assert!(text.contains(from));
    for bad in ["x,y", "../x", "x/y", ".x", "a..b", "x y", "x&quot;y"] {
        let edited = text.replacen(from, &format!("<channel name=\"{bad}\""), 1);
        match load_rig_str(&edited, RIG_LABEL) {
            Err(e @ RigError::Invalid { .. }) => {
                let shown = e.to_string();
                let RigError::Invalid {
                    file,
                    element,
                    attribute,
                    ..
                } = e
                else {
                    unreachable!()
                };
                assert_eq!(
                    (file.as_str(), element.as_str(), attribute.as_str()),
                    (RIG_LABEL, "channel", "name"),
                    "{bad}: {shown}"
                );
            }
            other => panic!("{bad:?}: expected RigError::Invalid, got {other:?}"),
        }
    }
    // The rule is not stricter than it says: a name using every allowed class loads.
    let edited = text.replacen(from, "<channel name=\"Ax.2-b_c\"", 1);
    load_rig_str(&edited, RIG_LABEL).expect("a safe channel name");
}

#[test]
fn a_failed_write_leaves_the_existing_file_and_no_temporary() {
    // The atomic writer: a write that fails half-way (the closure's error after some bytes)
    // leaves the old file's bytes, no `.NAME.tmp-*` beside it, and an error naming the file.
    use pneumatic_teleop::output::{write_bytes, write_file, Op};
    use std::io::Write;
    let d = std::env::temp_dir().join(format!("pt-atomic-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let target = d.join("trace.csv");
    write_bytes(&target, "old\n").unwrap();
    let e = write_file(&target, |w| {
        w.write_all(b"half a new file")?;
        Err(std::io::Error::other("disk full"))
    })
    .expect_err("the closure failed");
    assert_eq!((e.op, e.path.as_path()), (Op::Write, target.as_path()));
    assert_eq!(
        e.to_string(),
        format!("writing {}: disk full", target.display())
    );
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "old\n");
    let names: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("trace.csv")]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_vertex_of_1e20_blamed_an_unset_scale_and_a_bom_hid_line_1() {
    // Regression (issue 27, B12): a first vertex x = 1e20 (finite in f32, beyond the world's
    // reach as written) was reported under `scale`, which was not set, with no line. Now the
    // file's key with the OBJ line of that vertex.
    let wall =
        std::fs::read_to_string(mesh_scenario_dir().join("../../meshes/wall45.obj")).unwrap();
    let line = wall
        .lines()
        .position(|l| l.starts_with("v "))
        .expect("wall45.obj has vertices")
        + 1;
    let bad = wall.replacen("v 0.173578644", "v 1e20", 1);
    assert_ne!(bad, wall, "the first vertex was replaced");
    let obj = temp_obj("vertex1e20", &bad);
    let (key, shown) = mesh_scenario_key(&mesh_scenario(&format!(
        "{{ kind = \"mesh\", file = \"{obj}\" }}"
    )));
    assert_eq!(key, "slave.obstacles[0].file", "{shown}");
    assert!(shown.contains(&format!("line {line}:")), "{shown}");
    // A UTF-8 byte-order mark and CRLF line ends: line 1 is read (its bad vertex is named
    // there, not skipped), and the same file without the fault loads.
    let bom = "\u{feff}v 0 0 1e20\r\nv 1 0 0\r\nv 0 1 0\r\nf 1 2 3\r\n";
    let obj = temp_obj("bom", bom);
    let (key, shown) = mesh_scenario_key(&mesh_scenario(&format!(
        "{{ kind = \"mesh\", file = \"{obj}\" }}"
    )));
    assert_eq!(key, "slave.obstacles[0].file", "{shown}");
    assert!(shown.contains("line 1:"), "{shown}");
    let crlf = format!("\u{feff}{}", wall.replace('\n', "\r\n"));
    let obj = temp_obj("bomcrlf", &crlf);
    let text = mesh_scenario(&format!("{{ kind = \"mesh\", file = \"{obj}\" }}"));
    Scenario::from_str(&text, SCENARIO_LABEL, &mesh_scenario_dir()).expect("BOM + CRLF loads");
}

#[test]
fn a_channel_named_all_collided_with_the_multi_axis_trace() {
    // Regression (issue 27, B7): channel `all` wrote its `trace_all.csv` over the multi-axis
    // `trace_all.csv`. Refused at load, naming the channel's `name`; `All` (another file name
    // on a case-sensitive system, and the control) loads.
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/gantry_xy_5m.urdf");
    let text = std::fs::read_to_string(path).unwrap();
    let from = "<channel name=\"y\"";
    assert!(text.contains(from));
    let edited = text.replacen(from, "<channel name=\"all\"", 1);
    match load_rig_str(&edited, RIG_LABEL) {
        Err(RigError::Invalid {
            file,
            element,
            name,
            attribute,
            message,
        }) => {
            assert_eq!(
                (file.as_str(), element.as_str(), name.as_str()),
                (RIG_LABEL, "channel", "all")
            );
            assert_eq!(attribute, "name");
            assert!(message.contains("reserved"), "{message}");
        }
        other => panic!("expected RigError::Invalid, got {other:?}"),
    }
    load_rig_str(&text.replacen(from, "<channel name=\"All\"", 1), RIG_LABEL).expect("All");
}

/// The base scenario with `extra` lines added after `duration = 5.0`.
fn with_top_keys(extra: &str) -> String {
    let s = base_scenario();
    assert!(
        s.contains("duration = 5.0\n"),
        "test bug: duration line not found"
    );
    s.replacen("duration = 5.0\n", &format!("duration = 5.0\n{extra}\n"), 1)
}

/// Asserts that `text` (a scenario from the working folder) is refused naming `key`.
fn refused_at(text: &str, key: &str) {
    let (k, shown) = scenario_key(text);
    assert_eq!(k, key, "{shown}");
    assert!(shown.contains(SCENARIO_LABEL), "{shown}");
}

/// Asserts that `text` loads.
fn loads(text: &str, what: &str) {
    Scenario::from_str(text, SCENARIO_LABEL, Path::new("."))
        .unwrap_or_else(|e| panic!("{what}: {e}"));
}

#[test]
fn a_contact_frequency_of_3e38_made_the_wall_force_read_0_n() {
    // Regression: 3e38 Hz (finite in f32, 2π·f·h overflows) and 1e39 Hz (infinite in f32) were
    // accepted: Rapier's contact force read 0 N while the wall held the slave. The frequency
    // is now at most 1 MHz, Rapier's own frequency for rigid joints (beyond it the contact's
    // error reduction has saturated at any step).
    for v in ["3e38", "1e39", "1.000001e6", "0.0"] {
        refused_at(
            &with_top_keys(&format!("contact_frequency = {v}")),
            "contact_frequency",
        );
    }
    // The damping ratio: (0, 100] (Rapier's default is 10).
    for v in ["1e39", "100.001", "0.0"] {
        refused_at(
            &with_top_keys(&format!("contact_damping_ratio = {v}")),
            "contact_damping_ratio",
        );
    }
    // Controls: the shipped 300 Hz, the bound itself, ζ = 100.
    loads(&with_top_keys("contact_frequency = 300.0"), "300 Hz");
    loads(&with_top_keys("contact_frequency = 1e6"), "1 MHz");
    loads(&with_top_keys("contact_damping_ratio = 100.0"), "zeta 100");
}

#[test]
fn solver_iterations_of_1e9_ran_for_ever() {
    // Regression: 1e9 Rapier sub-steps per physics step were accepted (the run never ended).
    // Bounded to 1..=64 (docs/coupling.md: nothing changes beyond 8).
    assert_eq!(
        pneumatic_teleop::scenario::runner::MAX_SOLVER_ITERATIONS,
        64
    );
    for v in ["1000000000", "65"] {
        refused_at(
            &with_top_keys(&format!("solver_iterations = {v}")),
            "solver_iterations",
        );
    }
    for v in ["1", "64"] {
        loads(&with_top_keys(&format!("solver_iterations = {v}")), v);
    }
}

#[test]
fn kp_of_1e295_and_ks_of_1e300_hung_the_analysis() {
    // Regression: the controller's gains had only "> 0" / ">= 0": K_p = 1e295 V/Pa and
    // K_s = 1e300 N/m loaded, `linearize` hung and `run` exited 0. Now K_p <= 1 V/Pa (5 Pa of
    // error saturates the 5 V valve) and K_s <= 1e8 N/m (stiffer than any element of the
    // rig), alike in overrides and in `[controller]`.
    let over = |name: &str, v: &str| {
        base_scenario().replacen(
            "[operator]",
            &format!("[parameters]\n\"controller.stiffness.{name}\" = {v}\n[operator]"),
            1,
        )
    };
    for (name, v) in [
        ("kp", "1e295"),
        ("kp", "1.001"),
        ("ks", "1e300"),
        ("ks", "1.001e8"),
    ] {
        let (key, shown) = scenario_key(&over(name, v));
        assert_eq!(key, "parameters", "{shown}");
        assert!(
            shown.contains(&format!("controller.stiffness.{name}")),
            "{shown}"
        );
    }
    let section = |k: &str, v: &str| {
        base_scenario().replacen(
            "[operator]",
            &format!("[controller]\n{k} = {v}\n[operator]"),
            1,
        )
    };
    for (k, v) in [("kp_v_per_pa", "1e295"), ("ks_n_per_m", "1e300")] {
        let (key, shown) = scenario_key(&section(k, v));
        assert!(
            key.contains("controller") || key == "parameters",
            "{key}: {shown}"
        );
        assert!(shown.contains(SCENARIO_LABEL), "{shown}");
    }
    // Controls: both at their bounds load.
    loads(&over("kp", "1.0"), "kp 1 V/Pa");
    loads(&over("ks", "1e8"), "ks 1e8 N/m");
}

#[test]
fn a_stability_grid_of_1e20_hung_and_the_cli_bounds_match_the_table() {
    // Regression: `stability --kp 1e20:2e20:2 --ks 1e20:2e20:2` hung (the refined phase unwrap
    // bisected both halves of every interval of a noise-like loop gain: 2^40 evaluations).
    // The flags now take the controller table's bounds in their units (1e5 V/bar, 1e5 N/mm),
    // refused before any work, and the grid at the bounds finishes.
    let dir = std::env::temp_dir().join(format!("pt-hostile-{}-grid27", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.join("out");
    let rig = concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/teleop_5m.urdf");
    let run = |kp: &str, ks: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_pneumatic-teleop"))
            .args(["stability", rig, "--kp", kp, "--ks", ks, "--out"])
            .arg(&out)
            .output()
            .unwrap()
    };
    for (kp, ks, flag) in [
        ("1e20:2e20:2", "1:2:2", "--kp"),
        ("1:2:2", "1e20:2e20:2", "--ks"),
        ("1:100001:2", "1:2:2", "--kp"),
    ] {
        let o = run(kp, ks);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{kp} {ks} accepted");
        assert!(err.contains(flag) && err.contains("bound"), "{err}");
        assert!(!out.exists(), "{kp} {ks}: the output folder was created");
    }
    let o = run("5e4:1e5:2", "5e4:1e5:2");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_refined_phase_unwrap_spends_a_bounded_number_of_evaluations() {
    // The cause of the hang above: a loop gain that turns by >= 45 deg in both halves of
    // every interval (here a phase hashed from the frequency's bits, as numerical noise is)
    // was bisected 40 levels deep on both sides (about 1.5^40 = 1e7 evaluations here, 2^40 at
    // worst). The count is now capped at MAX_PHASE_EVALUATIONS; a
    // single resonance is still followed (a handful of evaluations per level).
    use nalgebra::Complex;
    use pneumatic_teleop::analysis::margins::{phase_change, MAX_PHASE_EVALUATIONS};
    let calls = std::cell::Cell::new(0u64);
    let noise = |f: f64| {
        calls.set(calls.get() + 1);
        // A phase from a hash of the frequency's bits: unrelated at any two frequencies.
        let h = f.to_bits().wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11;
        Complex::from_polar(1.0, h as f64 / (1u64 << 53) as f64 * std::f64::consts::TAU)
    };
    let (a, b) = ((1.0, noise(1.0)), (2.0, noise(2.0)));
    calls.set(0);
    let d = phase_change(&noise, a, b, 40);
    assert!(d.is_finite());
    // Exactly the budget: the noise defeats the refinement at every level, so the cap (not
    // the depth) is what ended it.
    assert_eq!(calls.get(), u64::from(MAX_PHASE_EVALUATIONS));
    // A lightly damped pole pair at 1.5 Hz (ζ = 1e-4) between 1 and 2 Hz: the phase falls by
    // 180° (to 0.1°: the end points lie within 0.02° of the asymptotes), followed down one
    // half per level, far below the cap.
    let count = std::cell::Cell::new(0u64);
    let pole = |f: f64| {
        count.set(count.get() + 1);
        let r = f / 1.5;
        Complex::new(1.0, 0.0) / Complex::new(1.0 - r * r, 2e-4 * r)
    };
    let d = phase_change(&pole, (1.0, pole(1.0)), (2.0, pole(2.0)), 40);
    assert!((d + 180.0).abs() < 0.1, "{d}");
    assert!(count.get() < 200, "{}", count.get());
}

#[test]
fn a_friction_coefficient_of_1e39_was_accepted() {
    // Regression: box and plane friction 1e39 (infinite in f32) loaded. Every obstacle's
    // friction is now in [0, 10] (rig::gate::MAX_FRICTION: no engineering pair exceeds ~3).
    let boxed = |mu: &str| {
        base_scenario().replacen(
            "obstacles = [{ kind = \"wall\", position = 0.16 }]",
            &format!(
                "obstacles = [{{ kind = \"box\", position = 0.16, mass = 2.0, friction = {mu} }}]"
            ),
            1,
        )
    };
    for mu in ["1e39", "10.001", "-0.1"] {
        refused_at(&boxed(mu), "slave.obstacles[0].friction");
    }
    loads(&boxed("0.3"), "box friction 0.3");
    loads(&boxed("10.0"), "box friction 10");
    // The world-space kinds, each with its friction key.
    let plane = "{ kind = \"plane\", point = [0.305, 0.3225, 0.3], normal = [0.0, -1.0, 0.0]";
    let sphere = "{ kind = \"sphere\", centre = [0.275, 0.4775, 0.3], radius = 0.05";
    let mesh = "{ kind = \"mesh\", file = \"../../meshes/wall45.obj\"";
    let cuboid =
        "{ kind = \"cuboid\", centre = [0.4, 0.3525, 0.3], half_extents = [0.05, 0.2, 0.1]";
    for o in [plane, sphere, mesh, cuboid] {
        let (key, shown) = mesh_scenario_key(&mesh_scenario(&format!("{o}, friction = 1e39 }}")));
        assert_eq!(key, "slave.obstacles[0].friction", "{o}: {shown}");
        let ok = mesh_scenario(&format!("{o}, friction = 0.5 }}"));
        Scenario::from_str(&ok, SCENARIO_LABEL, &mesh_scenario_dir()).expect(o);
    }
    // A movable cuboid's floor friction too.
    let (key, shown) = mesh_scenario_key(&mesh_scenario(&format!(
        "{cuboid}, mass = 0.3, floor_friction = 1e39 }}"
    )));
    assert_eq!(key, "slave.obstacles[0].floor_friction", "{shown}");
}

#[test]
fn an_angle_of_1e30_was_accepted_with_no_precision_left_in_f32() {
    // Regression: cuboid yaw_deg = 1e30 and URDF rpy="0 0 1e30" loaded; the f32 spacing at
    // 1e30 rad is 1e23 rad, so the orientation Rapier saw was arbitrary. Angles are now
    // within 4π rad (720°), where the spacing is 1.5e-6 rad.
    let cuboid =
        "{ kind = \"cuboid\", centre = [0.4, 0.3525, 0.3], half_extents = [0.05, 0.2, 0.1]";
    for y in ["1e30", "720.1", "-721.0"] {
        let (key, shown) =
            mesh_scenario_key(&mesh_scenario(&format!("{cuboid}, yaw_deg = {y} }}")));
        assert_eq!(key, "slave.obstacles[0].yaw_deg", "{y}: {shown}");
    }
    for y in ["30.0", "-720.0"] {
        let ok = mesh_scenario(&format!("{cuboid}, yaw_deg = {y} }}"));
        Scenario::from_str(&ok, SCENARIO_LABEL, &mesh_scenario_dir()).expect(y);
    }
    let from = "rpy=\"0 0 0\"";
    assert!(
        DEFAULT_RIG_URDF.contains(from),
        "test bug: no rpy in the default rig"
    );
    for bad in ["0 0 1e30", "12.6 0 0", "0 -13 0"] {
        let e = rig_error(&DEFAULT_RIG_URDF.replacen(from, &format!("rpy=\"{bad}\""), 1));
        assert_eq!(e.attribute(), Some("rpy"), "{bad}: {e}");
        assert!(e.to_string().contains("angle"), "{e}");
    }
    // Two turns and a bit under 4π load.
    load_rig_str(
        &DEFAULT_RIG_URDF.replacen(from, "rpy=\"0 0 12.56\"", 1),
        RIG_LABEL,
    )
    .expect("rpy 12.56 rad");
}

#[test]
fn drive_frequencies_above_nyquist_and_faults_outside_the_run_were_accepted() {
    // Regression: sine frequency 1e30, a hand-path circle at 1e30 Hz or of 1e30 turns, and
    // faults wholly outside the run (at = -1 with duration 0.3; at = 5 in a 1 s run) loaded
    // (the faults never acted). Drives are sampled once per physics step: above the Nyquist
    // frequency 1/(2·dt) = 500 Hz at 1 ms they are aliased, not simulated.
    let sine = |f: &str| {
        base_scenario().replacen(
            "profile = { kind = \"ramp\", to = 0.2, start = 0.2, duration = 2.0 }",
            &format!("profile = {{ kind = \"sine\", amplitude = 0.01, frequency = {f} }}"),
            1,
        )
    };
    assert_ne!(sine("1.0"), base_scenario(), "test bug: profile not found");
    for f in ["1e30", "500.5"] {
        refused_at(&sine(f), "operator.profile.frequency");
    }
    loads(&sine("0.4"), "0.4 Hz sine");
    loads(&sine("500.0"), "the Nyquist frequency itself");
    let multi = base_scenario().replacen(
        "profile = { kind = \"ramp\", to = 0.2, start = 0.2, duration = 2.0 }",
        "profile = { kind = \"multisine\", components = [[1.0, 0.01], [1e30, 0.01]] }",
        1,
    );
    refused_at(&multi, "operator.profile.components");
    // The circle: its frequency, and turns beyond those that fit in the run (11 s from 0.5 s at
    // 0.1 Hz: at most 2, counting the last partial one).
    let circle =
        std::fs::read_to_string(mesh_scenario_dir().join("gantry_circle_wall_5m.toml")).unwrap();
    for (from, to, key) in [
        ("frequency = 0.1", "frequency = 1e30", "hand_path.frequency"),
        ("turns = 1.0", "turns = 1e30", "hand_path.turns"),
        ("turns = 1.0", "turns = 2.5", "hand_path.turns"),
    ] {
        let bad = circle.replacen(from, to, 1);
        assert_ne!(bad, circle, "test bug: {from} not found");
        let (k, shown) = mesh_scenario_key(&bad);
        assert_eq!(k, key, "{to}: {shown}");
    }
    let ok = circle.replacen("turns = 1.0", "turns = 2.0", 1);
    Scenario::from_str(&ok, SCENARIO_LABEL, &mesh_scenario_dir()).expect("2 turns");
    // Faults: at < 0 or at >= duration (the base runs 5 s).
    let fault = |at: &str| {
        format!(
            "{}\n[[faults]]\nkind = \"controller_failure\"\nat = {at}\nduration = 0.3\n",
            base_scenario()
        )
    };
    for at in ["-1.0", "5.0", "7.5"] {
        refused_at(&fault(at), "faults[0].at");
    }
    for at in ["0.0", "4.9"] {
        loads(&fault(at), at);
    }
}

// ---- issue 27: bounds, second pass ------------------------------------------------------------
// Every row of every parameter table has a physical bound (pneumatics::params and the tables),
// checked alike for rig attributes, `[parameters]` overrides and faults.

/// The default rig with `from` replaced by `to` once (the edit must hit).
fn rig_with(from: &str, to: &str) -> String {
    let text = DEFAULT_RIG_URDF.replacen(from, to, 1);
    assert_ne!(text, DEFAULT_RIG_URDF, "test bug: `{from}` not found");
    text
}

/// The base scenario with `[parameters]` `name = value`.
fn with_override(name: &str, value: &str) -> String {
    base_scenario().replacen(
        "[operator]",
        &format!("[parameters]\n\"{name}\" = {value}\n[operator]"),
        1,
    )
}

#[test]
fn a_gas_constant_of_1e_6_was_accepted_and_nothing_moved() {
    // Regression: `gas.r` was only "> 0". R = R_u/M runs from 57 J/(kg·K) (SF6) to 4124
    // (hydrogen); 1e-6 would be a gas of 8e6 kg/mol. Bound [50, 5000] (gas::GAS_CONSTANT).
    let (key, shown) = scenario_key(&with_override("gas.r", "1e-6"));
    assert_eq!(key, "parameters", "{shown}");
    assert!(shown.contains("gas.r") && shown.contains("5e3"), "{shown}");
    let e = rig_error(&rig_with(
        "<gas temperature=\"293.15\"/>",
        "<gas temperature=\"293.15\" r=\"1e-6\"/>",
    ));
    assert_eq!(
        (e.element(), e.attribute()),
        (Some("gas"), Some("r")),
        "{e}"
    );
    // Viscosity: gases lie in [1e-6, 1e-4] Pa·s (gas::GAS_VISCOSITY); 1e30 is no gas.
    let (key, shown) = scenario_key(&with_override("gas.viscosity", "1e30"));
    assert_eq!(key, "parameters", "{shown}");
    assert!(
        shown.contains("gas.viscosity") && shown.contains("1e-4"),
        "{shown}"
    );
    // Controls: hydrogen (4124 J/(kg·K)), nitrogen (296.8), nitrogen's viscosity (1.76e-5).
    for (name, v) in [
        ("gas.r", "4124.0"),
        ("gas.r", "296.8"),
        ("gas.viscosity", "1.76e-5"),
    ] {
        Scenario::from_str(&with_override(name, v), SCENARIO_LABEL, Path::new("."))
            .unwrap_or_else(|e| panic!("{name} = {v}: {e}"));
    }
    load_rig_str(
        &rig_with(
            "<gas temperature=\"293.15\"/>",
            "<gas temperature=\"293.15\" r=\"4124\"/>",
        ),
        RIG_LABEL,
    )
    .expect("hydrogen");
}

#[test]
fn seal_friction_of_1e20_n_held_the_slave_for_ever() {
    // Regression: coulomb/breakaway friction were only ">= 0". Bound [0, 1e8] N
    // (params::MAX_PNEUMATIC_FORCE = MAX_PRESSURE · MAX_AREA, the gate's MAX_FORCE).
    let slave = "<cylinder name=\"slave\"";
    let e = rig_error(&rig_with(
        slave,
        "<cylinder coulomb_friction=\"1e20\" breakaway_friction=\"1e20\" name=\"slave\"",
    ));
    assert_eq!(
        (e.element(), e.name(), e.attribute()),
        (Some("cylinder"), Some("slave"), Some("coulomb_friction")),
        "{e}"
    );
    assert!(e.to_string().contains("1e8"), "{e}");
    // Within 1e8 N but above what the air can push: 500 N against the highest reservoir,
    // 701 325 Pa on 4.2e-4 m², i.e. 294.5565 N (computed by hand): a seized cylinder.
    let e = rig_error(&rig_with(
        slave,
        "<cylinder coulomb_friction=\"500\" breakaway_friction=\"500\" name=\"slave\"",
    ));
    let shown = e.to_string();
    assert!(
        shown.contains("slave") && shown.contains("breakaway_friction") && shown.contains("294.55"),
        "{shown}"
    );
    // The same through an override.
    let (key, shown) = scenario_key(&with_override("cylinder.slave.breakaway_friction", "1e9"));
    assert_eq!(key, "parameters", "{shown}");
    assert!(
        shown.contains("cylinder.slave.breakaway_friction"),
        "{shown}"
    );
    // Control: 20 N sliding, 25 N break-away (a 23 mm-bore cylinder's seals) load.
    load_rig_str(
        &rig_with(
            slave,
            "<cylinder coulomb_friction=\"20\" breakaway_friction=\"25\" name=\"slave\"",
        ),
        RIG_LABEL,
    )
    .expect("20 N / 25 N seal friction");
}

#[test]
fn an_extra_volume_of_1e30_m3_was_accepted() {
    // Regression: a node's extra volume was only ">= 0". Bound [0, 1e3] m³ (a thousand
    // params::MAX_VOLUME, 1000-litre receivers: a node may stand in for a vessel).
    let e = rig_error(&rig_with(
        "<node name=\"s1\"/>",
        "<node name=\"s1\" extra_volume=\"1e30\"/>",
    ));
    assert_eq!(
        (e.element(), e.name(), e.attribute()),
        (Some("node"), Some("s1"), Some("extra_volume")),
        "{e}"
    );
    assert!(e.to_string().contains("1e3]"), "{e}");
    let (key, shown) = scenario_key(&with_override("cylinder.*.dead_volume", "2.0"));
    assert_eq!(key, "parameters", "{shown}");
    assert!(shown.contains("dead_volume"), "{shown}");
    // Control: 100 cm³ of manifold at the node loads.
    load_rig_str(
        &rig_with(
            "<node name=\"s1\"/>",
            "<node name=\"s1\" extra_volume=\"1e-4\"/>",
        ),
        RIG_LABEL,
    )
    .expect("100 cm³");
}

/// The base scenario with one sensor fault of `kind` on `sensor` with `key = value`.
fn sensor_fault(kind: &str, sensor: &str, key: &str, value: &str) -> String {
    format!(
        "{}\n[[faults]]\nkind = \"{kind}\"\nat = 0.3\nduration = 0.3\nsensor = \"{sensor}\"\n\
         {key} = {value}\n",
        base_scenario()
    )
}

#[test]
fn sensor_bias_and_noise_beyond_the_sensors_range_were_accepted() {
    // Regression: a bias was only finite and a noise std only >= 0. Bound by the sensor's
    // quantity: a pressure sensor's MAX_PRESSURE (1e8 Pa), a position sensor's stroke
    // (0.275 m in the default rig).
    for (kind, sensor, key, value, bound) in [
        ("sensor_bias", "pm1", "bias", "1e30", "1e8"),
        ("sensor_bias", "xm", "bias", "1000.0", "2.75e-1"),
        ("sensor_bias", "xm", "bias", "-0.3", "2.75e-1"),
        ("sensor_noise", "xs", "std", "1e300", "2.75e-1"),
        ("sensor_noise", "pm1", "std", "2e8", "1e8"),
    ] {
        let (k, shown) = scenario_key(&sensor_fault(kind, sensor, key, value));
        assert_eq!(k, format!("faults[0].{key}"), "{sensor} {value}: {shown}");
        assert!(shown.contains(bound), "{sensor} {value}: {shown}");
    }
    // Controls: 0.1 bar on a pressure sensor, 1 mm and 0.05 mm noise on a position sensor.
    for (kind, sensor, key, value) in [
        ("sensor_bias", "pm1", "bias", "1e4"),
        ("sensor_bias", "xm", "bias", "0.001"),
        ("sensor_noise", "xs", "std", "5e-5"),
        ("sensor_noise", "pm1", "std", "100.0"),
    ] {
        Scenario::from_str(
            &sensor_fault(kind, sensor, key, value),
            SCENARIO_LABEL,
            Path::new("."),
        )
        .unwrap_or_else(|e| panic!("{sensor} {key} = {value}: {e}"));
    }
}

#[test]
fn rig_numbers_above_1e30_no_longer_blame_rapier_and_rows_name_their_bound() {
    // Regression: a heat-transfer coefficient or a band of 1e39 was refused "(Rapier computes
    // in f32)", though neither reaches Rapier. A table row's attribute is now checked against
    // the row's own bound (max_frequency: (0, 1000] Hz); other numbers against the rig
    // file's ceiling, 1e30, without mentioning Rapier.
    let e = rig_error(&rig_with(
        "<cylinder name=\"slave\"",
        "<cylinder thermal=\"energy\" heat_transfer=\"1e39\" name=\"slave\"",
    ));
    assert_eq!(e.attribute(), Some("heat_transfer"), "{e}");
    assert!(!e.to_string().contains("Rapier"), "{e}");
    let e = rig_error(&rig_with(
        "<line name=\"l1\"",
        "<line model=\"distributed\" max_frequency=\"1e39\" name=\"l1\"",
    ));
    assert_eq!(e.attribute(), Some("max_frequency"), "{e}");
    let shown = e.to_string();
    assert!(
        !shown.contains("Rapier") && shown.contains("1e3]"),
        "{shown}"
    );
}

#[test]
fn every_table_row_has_a_ceiling() {
    // The rows that were only "> 0" or ">= 0": each refuses a value beyond its physical
    // ceiling (a factor 10 to 1e4 above it) and keeps a sane one (from the fpmc2013 set or a
    // catalogue), through `[parameters]`.
    for (name, bad, good) in [
        ("cylinder.master.area", "2.0", "8e-4"),
        ("cylinder.master.friction", "1e7", "10.0"),
        ("cylinder.master.piston_leakage", "10.0", "2.5e-14"),
        ("cylinder.master.stribeck_velocity", "10.0", "0.005"),
        ("valve.v1.sonic_conductance", "1e-5", "3e-9"),
        ("valve.v1.natural_frequency", "1e6", "3000.0"),
        ("valve.v1.damping_ratio", "1e3", "1.0"),
        ("valve.v1.gain", "1e3", "0.1"),
        ("valve.v1.max_voltage", "1e3", "10.0"),
        ("controller.stiffness.kp", "1e3", "5e-5"),
        ("controller.stiffness.ks", "1e9", "5000.0"),
        ("controller.stiffness.period", "10.0", "5e-4"),
        ("gas.rho0", "1e3", "1.2"),
        ("gas.prandtl", "7.0", "0.7"),
        ("hand.damping", "1e6", "20.0"),
    ] {
        let (key, shown) = scenario_key(&with_override(name, bad));
        assert_eq!(key, "parameters", "{name} = {bad}: {shown}");
        assert!(shown.contains(name), "{name} = {bad}: {shown}");
        Scenario::from_str(&with_override(name, good), SCENARIO_LABEL, Path::new("."))
            .unwrap_or_else(|e| panic!("{name} = {good}: {e}"));
    }
}
