//! The `<pneumatic_circuit>` extension: nodes, cylinders, valves, lines, sensors, controllers, and circuit errors mapped to file, element and attribute.

use super::channel::{check_channels, infer_channel};
use super::xml::{line_of, El};
use super::{
    elements, ChamberThermal, ChannelSpec, CircuitError, CircuitSpec, CylinderLeakage,
    CylinderSpec, Gas, JointInfo, JointKind, LineLump, LineModel, LineSpec, LinkInfo, Node,
    NodeSpec, Param, ReservoirSpec, RigError, SealFriction, SensorKind, SensorSpec, Source,
    SpoolParams, StiffnessControllerSpec, ValveImperfections, ValveParams, ValveSpec,
    MAX_DISTRIBUTED_SEGMENTS, MAX_LINE_SEGMENTS, STROKE_TOLERANCE,
};
use crate::pneumatics::params::{table_default, xml_attributes};

pub(super) fn empty_circuit() -> CircuitSpec {
    CircuitSpec {
        gas: Gas::default(),
        reservoirs: Vec::new(),
        nodes: Vec::new(),
        cylinders: Vec::new(),
        valves: Vec::new(),
        lines: Vec::new(),
        sensors: Vec::new(),
        controllers: Vec::new(),
        initial_pressure: None,
    }
}

/// The tags `<pneumatic_circuit>` accepts, for the unknown-element message.
const CIRCUIT_ELEMENTS: &str = "gas, reservoir, node, cylinder, valve, line, sensor, controller, \
                                channel or initial_pressure";

/// Parses `<pneumatic_circuit>`: one function per element kind below, then the circuit's
/// consistency rules (mapped to file, element and attribute) and the channels.
pub(super) fn parse_circuit(
    file: &str,
    node: Node,
    links: &[LinkInfo],
    joints: &[JointInfo],
) -> Result<(CircuitSpec, Vec<ChannelSpec>), RigError> {
    let top = El::new(file, node, "pneumatic_circuit", false, &["parameters"])?;
    if let Some(p) = top.opt("parameters") {
        if p != "fpmc2013" {
            return Err(top.err(
                "parameters",
                format!("unknown parameter set `{p}`; the only set is `fpmc2013`"),
            ));
        }
    }
    let mut circuit = empty_circuit();
    let mut channels = Vec::new();
    let mut channel_nodes = Vec::new();
    let (mut seen_gas, mut seen_initial) = (false, false);

    for c in node.children() {
        if c.is_text() && c.text().is_some_and(|t| !t.trim().is_empty()) {
            return Err(top.err("text", "unexpected text content".into()));
        }
        if !c.is_element() {
            continue;
        }
        match c.tag_name().name() {
            "gas" => {
                if std::mem::replace(&mut seen_gas, true) {
                    return Err(top.err("gas", "more than one <gas>".into()));
                }
                parse_gas(file, c, &mut circuit.gas)?;
            }
            "reservoir" => circuit.reservoirs.push(parse_reservoir(file, c)?),
            "node" => circuit.nodes.push(parse_node(file, c)?),
            "cylinder" => circuit.cylinders.push(parse_cylinder(file, c, joints)?),
            "valve" => circuit.valves.push(parse_valve(file, c)?),
            "line" => circuit.lines.push(parse_line(file, c)?),
            "sensor" => circuit.sensors.push(parse_sensor(file, c)?),
            "controller" => circuit.controllers.push(parse_controller(file, c)?),
            "channel" => {
                channels.push(parse_channel(file, c)?);
                channel_nodes.push(c);
            }
            "initial_pressure" => {
                if std::mem::replace(&mut seen_initial, true) {
                    return Err(top.err(
                        "initial_pressure",
                        "more than one <initial_pressure>".into(),
                    ));
                }
                circuit.initial_pressure = Some(parse_initial_pressure(file, c)?);
            }
            other => {
                return Err(top.err(
                    other,
                    format!(
                        "unknown element <{other}> in <pneumatic_circuit>; expected \
                         {CIRCUIT_ELEMENTS}"
                    ),
                ))
            }
        }
    }

    validate_circuit(file, node, &circuit)?;
    if channels.is_empty() {
        channels.push(infer_channel(&top, &circuit, links, joints)?);
    }
    check_channels(file, &channel_nodes, &channels, &circuit, links)?;
    Ok((circuit, channels))
}

/// [`CircuitSpec::validate`], its error mapped to file, element and attribute and pointed at
/// the element's line where it can be found.
fn validate_circuit(file: &str, node: Node, circuit: &CircuitSpec) -> Result<(), RigError> {
    circuit.validate().map_err(|e| {
        let mut err = map_circuit_error(file, circuit, e);
        if let RigError::Invalid {
            element,
            name,
            message,
            ..
        } = &mut err
        {
            let tag = element.as_str();
            let found = if tag == "pneumatic_circuit" {
                Some(node)
            } else {
                elements(node).find(|c| {
                    c.has_tag_name(tag) && (name.is_empty() || c.attribute("name") == Some(name))
                })
            };
            if let Some(n) = found {
                message.push_str(&format!(" (line {})", line_of(n)));
            }
        }
        err
    })
}

/// `<gas r temperature viscosity rho0 t0>`: overrides of [`Gas::default`] (the attributes of
/// [`Gas::PARAMS`]).
fn parse_gas(file: &str, c: Node, gas: &mut Gas) -> Result<(), RigError> {
    let attrs: Vec<&str> = xml_attributes(Gas::PARAMS).collect();
    let e = El::new(file, c, "gas", false, &attrs)?;
    e.read_params(Gas::PARAMS, gas)
}

/// `<reservoir name pressure>` (absolute pressure, required).
fn parse_reservoir(file: &str, c: Node) -> Result<ReservoirSpec, RigError> {
    let attrs: Vec<&str> = xml_attributes(ReservoirSpec::PARAMS).collect();
    let e = El::new(file, c, "reservoir", true, &attrs)?;
    let mut r = ReservoirSpec::with_defaults(e.name.clone());
    e.read_params(ReservoirSpec::PARAMS, &mut r)?;
    let pressure = e.req_num("pressure")?;
    if pressure <= 0.0 {
        return Err(e.err("pressure", format!("{pressure} Pa must be > 0 (absolute)")));
    }
    Ok(r)
}

/// `<node name extra_volume>` (extra volume 0 m³ when not given).
fn parse_node(file: &str, c: Node) -> Result<NodeSpec, RigError> {
    let attrs: Vec<&str> = xml_attributes(NodeSpec::PARAMS).collect();
    let e = El::new(file, c, "node", true, &attrs)?;
    let mut n = NodeSpec::with_defaults(e.name.clone());
    e.read_params(NodeSpec::PARAMS, &mut n)?;
    Ok(n)
}

/// `<cylinder name joint chamber1 chamber2 …>` with the attributes of the cylinder's, its seal
/// leakage's and seal friction's tables and its thermal model: the stroke is the prismatic
/// joint's limit range (a given `stroke` must agree with it).
fn parse_cylinder(file: &str, c: Node, joints: &[JointInfo]) -> Result<CylinderSpec, RigError> {
    let attrs: Vec<&str> = ["joint", "chamber1", "chamber2"]
        .into_iter()
        .chain(xml_attributes(CylinderSpec::PARAMS))
        .chain(xml_attributes(CylinderLeakage::PARAMS))
        .chain(xml_attributes(SealFriction::PARAMS))
        .chain(["thermal"])
        .chain(xml_attributes(ChamberThermal::PARAMS))
        .collect();
    let e = El::new(file, c, "cylinder", true, &attrs)?;
    let joint_name = e.req("joint")?;
    let joint = joints
        .iter()
        .find(|j| j.name == joint_name)
        .ok_or_else(|| e.err("joint", format!("names no joint: `{joint_name}`")))?;
    let Some((lower, upper)) = joint.limit.filter(|_| joint.kind == JointKind::Prismatic) else {
        return Err(e.err(
            "joint",
            format!(
                "joint `{joint_name}` is {}, a cylinder needs a prismatic joint",
                joint.kind.as_str()
            ),
        ));
    };
    let stroke = upper - lower;
    if let Some(s) = e.num("stroke")? {
        if (s - stroke).abs() > STROKE_TOLERANCE {
            return Err(e.err(
                "stroke",
                format!(
                    "stroke {s} m disagrees with joint `{joint_name}` limits \
                     (upper − lower = {stroke} m)"
                ),
            ));
        }
    }
    let thermal = parse_thermal(&e)?;
    let mut cyl = CylinderSpec::with_defaults(
        e.name.clone(),
        joint_name.clone(),
        e.req("chamber1")?,
        e.req("chamber2")?,
        CylinderLeakage::none(),
        SealFriction::none(),
        thermal,
    );
    e.read_params(CylinderSpec::PARAMS, &mut cyl)?;
    cyl.stroke = Param::new(
        stroke,
        Source::Rig(format!("{file}: joint `{joint_name}` limits")),
    );
    e.read_params(CylinderLeakage::PARAMS, &mut cyl.leakage)?;
    e.read_params(SealFriction::PARAMS, &mut cyl.seal_friction)?;
    if e.opt("breakaway_friction").is_none() {
        // Break-away defaults to the Coulomb level (no Stribeck peak) when only F_c is given.
        cyl.seal_friction.breakaway = cyl.seal_friction.coulomb.clone();
    }
    Ok(cyl)
}

/// A `<cylinder>`'s `thermal` model and, with `thermal="energy"`, its required
/// `heat_transfer` (the row of [`ChamberThermal::PARAMS`]).
fn parse_thermal(e: &El) -> Result<ChamberThermal, RigError> {
    match e.opt("thermal") {
        None | Some("isothermal") => {
            if e.opt("heat_transfer").is_some() {
                return Err(e.err(
                    "heat_transfer",
                    "is only read with thermal=\"energy\" (the chambers are isothermal)".into(),
                ));
            }
            Ok(ChamberThermal::Isothermal)
        }
        Some("energy") => {
            let Some(h) = e.num("heat_transfer")? else {
                return Err(e.err(
                    "heat_transfer",
                    "thermal=\"energy\" needs the wall heat-transfer coefficient \
                     heat_transfer [W/(m^2*K)] (0 for adiabatic chambers)"
                        .into(),
                ));
            };
            Ok(ChamberThermal::Energy {
                heat_transfer: Param::new(
                    h,
                    Source::Rig(format!("{}: cylinder `{}`", e.file, e.name)),
                ),
            })
        }
        Some(other) => Err(e.err(
            "thermal",
            format!("unknown thermal model `{other}` (expected `isothermal` or `energy`)"),
        )),
    }
}

/// `<valve name port supply exhaust …>`: the attributes of the ISO 6358 flow, spool and
/// imperfection tables.
fn parse_valve(file: &str, c: Node) -> Result<ValveSpec, RigError> {
    let attrs: Vec<&str> = ["port", "supply", "exhaust"]
        .into_iter()
        .chain(xml_attributes(ValveParams::PARAMS))
        .chain(xml_attributes(SpoolParams::PARAMS))
        .chain(xml_attributes(ValveImperfections::PARAMS))
        .collect();
    let e = El::new(file, c, "valve", true, &attrs)?;
    let mut flow = ValveParams::fpmc2013();
    e.read_params(ValveParams::PARAMS, &mut flow)?;
    // `laminar_ratio > critical_ratio` is checked with the circuit (`CircuitSpec::validate`).
    let mut valve = ValveSpec {
        name: e.name.clone(),
        port: e.req("port")?,
        supply: e.req("supply")?,
        exhaust: e.req("exhaust")?,
        flow,
        spool: SpoolParams::fpmc2013(),
        imperfections: ValveImperfections::none(),
    };
    e.read_params(SpoolParams::PARAMS, &mut valve.spool)?;
    e.read_params(ValveImperfections::PARAMS, &mut valve.imperfections)?;
    Ok(valve)
}

/// `<line name from to length diameter lump segments model max_frequency>`.
fn parse_line(file: &str, c: Node) -> Result<LineSpec, RigError> {
    let attrs: Vec<&str> = ["from", "to"]
        .into_iter()
        .chain(xml_attributes(LineSpec::PARAMS))
        .chain(["lump", "segments", "model"])
        .chain(xml_attributes(LineModel::PARAMS))
        .collect();
    let e = El::new(file, c, "line", true, &attrs)?;
    let model = match e.opt("model") {
        None | Some("lumped") => {
            if e.opt("max_frequency").is_some() {
                return Err(e.err(
                    "max_frequency",
                    "only a `model=\"distributed\"` line has a `max_frequency`".into(),
                ));
            }
            LineModel::Lumped
        }
        Some("distributed") => {
            let mut model = LineModel::Distributed {
                max_frequency: table_default(LineModel::PARAMS, "max_frequency"),
            };
            e.read_params(LineModel::PARAMS, &mut model)?;
            if let LineModel::Distributed { max_frequency } = &model {
                let f = max_frequency.value;
                if !(f > 0.0 && f <= 1000.0) {
                    return Err(e.err("max_frequency", format!("{f} Hz is not in (0, 1000]")));
                }
            }
            model
        }
        Some(other) => {
            return Err(e.err(
                "model",
                format!("`{other}` is not one of lumped, distributed"),
            ))
        }
    };
    let lump = match e.opt("lump") {
        None | Some("to") => LineLump::To,
        Some("from") => LineLump::From,
        Some("split") => LineLump::Split,
        Some(other) => {
            return Err(e.err("lump", format!("`{other}` is not one of to, from, split")))
        }
    };
    let distributed = matches!(model, LineModel::Distributed { .. });
    let max_segments = if distributed {
        MAX_DISTRIBUTED_SEGMENTS
    } else {
        MAX_LINE_SEGMENTS
    };
    let segments = match e.num("segments")? {
        None if distributed => 0,
        None => 1,
        Some(n) if n.fract() == 0.0 && (1.0..=max_segments as f64).contains(&n) => n as usize,
        Some(n) => {
            return Err(e.err(
                "segments",
                format!("{n} is not a whole number in 1..={max_segments}"),
            ))
        }
    };
    let mut line = LineSpec::with_defaults(
        e.name.clone(),
        e.req("from")?,
        e.req("to")?,
        lump,
        segments,
        model,
    );
    e.read_params(LineSpec::PARAMS, &mut line)?;
    Ok(line)
}

/// `<sensor name type="position" cylinder>` or `<sensor name type="pressure" node>`.
fn parse_sensor(file: &str, c: Node) -> Result<SensorSpec, RigError> {
    let e = El::new(file, c, "sensor", true, &["type", "cylinder", "node"])?;
    let ty = e.req("type")?;
    let kind = match ty.as_str() {
        "position" => {
            if e.opt("node").is_some() {
                return Err(e.err(
                    "node",
                    "a position sensor names a `cylinder`, not a `node`".into(),
                ));
            }
            SensorKind::Position {
                cylinder: e.req("cylinder")?,
            }
        }
        "pressure" => {
            if e.opt("cylinder").is_some() {
                return Err(e.err(
                    "cylinder",
                    "a pressure sensor names a `node`, not a `cylinder`".into(),
                ));
            }
            SensorKind::Pressure {
                node: e.req("node")?,
            }
        }
        other => {
            return Err(e.err(
                "type",
                format!("unknown sensor type `{other}`; expected position or pressure"),
            ))
        }
    };
    Ok(SensorSpec {
        name: e.name.clone(),
        kind,
    })
}

/// `<controller name type="cascaded_stiffness" …>`: sensors, valves, gains, period, `P_eq`.
fn parse_controller(file: &str, c: Node) -> Result<StiffnessControllerSpec, RigError> {
    let attrs: Vec<&str> = [
        "type",
        "master_position",
        "slave_position",
        "pressure1",
        "pressure2",
        "valve1",
        "valve2",
    ]
    .into_iter()
    .chain(xml_attributes(StiffnessControllerSpec::PARAMS))
    .chain(["area", "enabled"])
    .collect();
    let e = El::new(file, c, "controller", true, &attrs)?;
    let ty = e.req("type")?;
    if ty != "cascaded_stiffness" {
        return Err(e.err(
            "type",
            format!("unknown controller type `{ty}`; the only type is cascaded_stiffness"),
        ));
    }
    let enabled = match e.opt("enabled") {
        None | Some("true") => true,
        Some("false") => false,
        Some(other) => return Err(e.err("enabled", format!("`{other}` is not true or false"))),
    };
    let mut controller = StiffnessControllerSpec::with_defaults(
        e.name.clone(),
        e.req("master_position")?,
        e.req("slave_position")?,
        [e.req("pressure1")?, e.req("pressure2")?],
        [e.req("valve1")?, e.req("valve2")?],
        None,
        None,
        enabled,
    );
    e.read_params(StiffnessControllerSpec::PARAMS, &mut controller)?;
    // Not given: solved from valve 1's parameters (paper eq. 17) when the network compiles.
    controller.p_eq = e.num("p_eq")?.map(|v| Param::new(v, e.source("p_eq")));
    controller.area = e.num("area")?;
    Ok(controller)
}

/// `<channel name master slave end_effector controller>`.
fn parse_channel(file: &str, c: Node) -> Result<ChannelSpec, RigError> {
    let e = El::new(
        file,
        c,
        "channel",
        true,
        &["master", "slave", "end_effector", "controller"],
    )?;
    Ok(ChannelSpec {
        name: e.name.clone(),
        master: e.req("master")?,
        slave: e.req("slave")?,
        end_effector: e.req("end_effector")?,
        controller: e.opt("controller").map(str::to_string),
    })
}

/// `<initial_pressure value>` \[Pa\] absolute.
fn parse_initial_pressure(file: &str, c: Node) -> Result<f64, RigError> {
    let e = El::new(file, c, "initial_pressure", false, &["value"])?;
    let v = e.req_num("value")?;
    if v <= 0.0 {
        return Err(e.err("value", format!("{v} Pa must be > 0 (absolute)")));
    }
    Ok(v)
}

/// Maps a [`CircuitError`] to the element kind, name and attribute it concerns.
pub(super) fn map_circuit_error(file: &str, circuit: &CircuitSpec, e: CircuitError) -> RigError {
    let message = e.to_string();
    let (element, name, attribute): (String, String, String) = match e {
        CircuitError::Duplicate { kind, name } => match kind {
            "cylinder joint" => {
                let cyl = circuit
                    .cylinders
                    .iter()
                    .rev()
                    .find(|c| c.joint == name)
                    .map_or(name.clone(), |c| c.name.clone());
                ("cylinder".into(), cyl, "joint".into())
            }
            "node/reservoir" => ("node".into(), name, "name".into()),
            k => (k.into(), name, "name".into()),
        },
        CircuitError::UnknownReference {
            kind,
            element,
            field,
            ..
        } => (kind.into(), element, field.into()),
        CircuitError::OutOfBounds(v) => split_param_name(&v.name),
        CircuitError::Inconsistent {
            kind,
            element,
            message,
        } => {
            let field = message
                .strip_prefix('`')
                .and_then(|m| m.split_once('`'))
                .map(|(f, _)| f.to_string());
            let attribute = field.unwrap_or_else(|| {
                match kind {
                    "valve" => "supply",
                    "cylinder" => "chamber2",
                    "line" => "to",
                    _ => "name",
                }
                .to_string()
            });
            (kind.into(), element, attribute)
        }
    };
    RigError::Invalid {
        file: file.to_string(),
        element,
        name,
        attribute,
        message,
    }
}

/// `valve.v1.sonic_conductance` → (`valve`, `v1`, `sonic_conductance`).
pub(super) fn split_param_name(dotted: &str) -> (String, String, String) {
    if dotted == "circuit.initial_pressure" {
        return ("initial_pressure".into(), String::new(), "value".into());
    }
    match (dotted.split_once('.'), dotted.rsplit_once('.')) {
        (Some((kind, rest)), Some((_, attr))) => {
            let name = rest.strip_suffix(attr).unwrap_or("").trim_end_matches('.');
            (kind.into(), name.into(), attr.into())
        }
        _ => ("pneumatic_circuit".into(), String::new(), dotted.into()),
    }
}
