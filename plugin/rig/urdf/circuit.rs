//! The `<pneumatic_circuit>` extension: nodes, cylinders, valves, lines, sensors, controllers, and circuit errors mapped to file, element and attribute.

use super::channel::{check_channels, infer_channel};
use super::xml::{line_of, El};
use super::{
    elements, fpmc2013, ChamberThermal, ChannelSpec, CircuitError, CircuitSpec, CylinderLeakage,
    CylinderSpec, Fpmc2013, Gas, JointInfo, JointKind, LineLump, LineModel, LineSpec, LinkInfo,
    Node, NodeSpec, Param, ReservoirSpec, RigError, SealFriction, SensorKind, SensorSpec, Source,
    SpoolParams, StiffnessControllerSpec, ValveImperfections, ValveParams, ValveSpec,
    MAX_DISTRIBUTED_SEGMENTS, MAX_LINE_SEGMENTS, STROKE_TOLERANCE,
};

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
    let fp = fpmc2013();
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
            "cylinder" => circuit
                .cylinders
                .push(parse_cylinder(file, c, joints, &fp)?),
            "valve" => circuit.valves.push(parse_valve(file, c, &fp)?),
            "line" => circuit.lines.push(parse_line(file, c, &fp)?),
            "sensor" => circuit.sensors.push(parse_sensor(file, c)?),
            "controller" => circuit.controllers.push(parse_controller(file, c, &fp)?),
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

/// `<gas r temperature viscosity rho0 t0>`: overrides of [`Gas::default`].
fn parse_gas(file: &str, c: Node, gas: &mut Gas) -> Result<(), RigError> {
    let e = El::new(
        file,
        c,
        "gas",
        false,
        &["r", "temperature", "viscosity", "rho0", "t0"],
    )?;
    for (attr, p) in [
        ("r", &mut gas.r),
        ("temperature", &mut gas.temperature),
        ("viscosity", &mut gas.viscosity),
        ("rho0", &mut gas.rho0),
        ("t0", &mut gas.t0),
    ] {
        if let Some(x) = e.num(attr)? {
            p.set(x, e.source(attr));
        }
    }
    Ok(())
}

/// `<reservoir name pressure>` (absolute pressure, required).
fn parse_reservoir(file: &str, c: Node) -> Result<ReservoirSpec, RigError> {
    let e = El::new(file, c, "reservoir", true, &["pressure"])?;
    let pressure = e.req_num("pressure")?;
    if pressure <= 0.0 {
        return Err(e.err("pressure", format!("{pressure} Pa must be > 0 (absolute)")));
    }
    Ok(ReservoirSpec {
        name: e.name.clone(),
        pressure: Param::new(pressure, e.source("pressure")),
    })
}

/// `<node name extra_volume>` (extra volume 0 m³ when not given).
fn parse_node(file: &str, c: Node) -> Result<NodeSpec, RigError> {
    let e = El::new(file, c, "node", true, &["extra_volume"])?;
    let extra_volume = e.sourced(
        "extra_volume",
        &Param::new(
            0.0,
            Source::Derived(
                "no extra volume given: 0 m³ (valve-to-chamber tubes neglected, docs/model.md)",
            ),
        ),
    )?;
    Ok(NodeSpec {
        name: e.name.clone(),
        extra_volume,
    })
}

/// `<cylinder name joint chamber1 chamber2 area dead_volume friction stroke>`: the stroke is the
/// prismatic joint's limit range (a given `stroke` must agree with it).
#[expect(
    clippy::too_many_lines,
    reason = "one <cylinder> element: its attributes in document order, each parsed and bounded where it is read"
)]
fn parse_cylinder(
    file: &str,
    c: Node,
    joints: &[JointInfo],
    fp: &Fpmc2013,
) -> Result<CylinderSpec, RigError> {
    let e = El::new(
        file,
        c,
        "cylinder",
        true,
        &[
            "joint",
            "chamber1",
            "chamber2",
            "area",
            "dead_volume",
            "friction",
            "stroke",
            "piston_leakage",
            "ambient_leakage",
            "coulomb_friction",
            "breakaway_friction",
            "stribeck_velocity",
            "thermal",
            "heat_transfer",
        ],
    )?;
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
    let thermal = match e.opt("thermal") {
        None | Some("isothermal") => {
            if e.opt("heat_transfer").is_some() {
                return Err(e.err(
                    "heat_transfer",
                    "is only read with thermal=\"energy\" (the chambers are isothermal)".into(),
                ));
            }
            ChamberThermal::Isothermal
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
            ChamberThermal::Energy {
                heat_transfer: Param::new(h, Source::Rig(format!("{file}: cylinder `{}`", e.name))),
            }
        }
        Some(other) => {
            return Err(e.err(
                "thermal",
                format!("unknown thermal model `{other}` (expected `isothermal` or `energy`)"),
            ))
        }
    };
    Ok(CylinderSpec {
        name: e.name.clone(),
        joint: joint_name.clone(),
        chamber1: e.req("chamber1")?,
        chamber2: e.req("chamber2")?,
        area: e.sourced("area", &fp.area)?,
        dead_volume: e.sourced("dead_volume", &fp.dead_volume)?,
        friction: e.sourced("friction", &fp.friction)?,
        stroke: Param::new(
            stroke,
            Source::Rig(format!("{file}: joint `{joint_name}` limits")),
        ),
        leakage: {
            let none = CylinderLeakage::none();
            CylinderLeakage {
                piston: e.sourced("piston_leakage", &none.piston)?,
                ambient: e.sourced("ambient_leakage", &none.ambient)?,
            }
        },
        seal_friction: {
            let none = SealFriction::none();
            let coulomb = e.sourced("coulomb_friction", &none.coulomb)?;
            // Break-away defaults to the Coulomb level (no Stribeck peak) when only F_c is given.
            let breakaway = e.sourced("breakaway_friction", &coulomb)?;
            SealFriction {
                coulomb,
                breakaway,
                stribeck_velocity: e.sourced("stribeck_velocity", &none.stribeck_velocity)?,
            }
        },
        thermal,
    })
}

/// `<valve name port supply exhaust …>`: ISO 6358 flow and spool parameters.
fn parse_valve(file: &str, c: Node, fp: &Fpmc2013) -> Result<ValveSpec, RigError> {
    let e = El::new(
        file,
        c,
        "valve",
        true,
        &[
            "port",
            "supply",
            "exhaust",
            "sonic_conductance",
            "critical_ratio",
            "laminar_ratio",
            "natural_frequency",
            "damping_ratio",
            "gain",
            "max_voltage",
            "null_offset",
            "underlap",
        ],
    )?;
    let flow = ValveParams {
        sonic_conductance: e.sourced("sonic_conductance", &fp.sonic_conductance)?,
        critical_ratio: e.sourced("critical_ratio", &fp.critical_ratio)?,
        laminar_ratio: e.sourced("laminar_ratio", &fp.laminar_ratio)?,
    };
    // `laminar_ratio > critical_ratio` is checked with the circuit (`CircuitSpec::validate`).
    Ok(ValveSpec {
        name: e.name.clone(),
        port: e.req("port")?,
        supply: e.req("supply")?,
        exhaust: e.req("exhaust")?,
        flow,
        spool: SpoolParams {
            natural_frequency: e.sourced("natural_frequency", &fp.spool_natural_frequency)?,
            damping_ratio: e.sourced("damping_ratio", &fp.spool_damping_ratio)?,
            gain: e.sourced("gain", &fp.spool_gain)?,
            max_voltage: e.sourced("max_voltage", &fp.max_voltage)?,
        },
        imperfections: {
            let none = ValveImperfections::none();
            ValveImperfections {
                null_offset: e.sourced("null_offset", &none.null_offset)?,
                underlap: e.sourced("underlap", &none.underlap)?,
            }
        },
    })
}

/// `<line name from to length diameter lump segments model max_frequency>`.
fn parse_line(file: &str, c: Node, fp: &Fpmc2013) -> Result<LineSpec, RigError> {
    let e = El::new(
        file,
        c,
        "line",
        true,
        &[
            "from",
            "to",
            "length",
            "diameter",
            "lump",
            "segments",
            "model",
            "max_frequency",
        ],
    )?;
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
            let max_frequency = e.sourced(
                "max_frequency",
                &Param::new(
                    30.0,
                    Source::Assumption(crate::pneumatics::circuit::DISTRIBUTED_DEFAULT_BAND),
                ),
            )?;
            let f = max_frequency.value;
            if !(f > 0.0 && f <= 1000.0) {
                return Err(e.err("max_frequency", format!("{f} Hz is not in (0, 1000]")));
            }
            LineModel::Distributed { max_frequency }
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
    Ok(LineSpec {
        name: e.name.clone(),
        from: e.req("from")?,
        to: e.req("to")?,
        length: e.sourced("length", &fp.line_length)?,
        diameter: e.sourced("diameter", &fp.line_diameter)?,
        lump,
        segments,
        model,
    })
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
fn parse_controller(
    file: &str,
    c: Node,
    fp: &Fpmc2013,
) -> Result<StiffnessControllerSpec, RigError> {
    let e = El::new(
        file,
        c,
        "controller",
        true,
        &[
            "type",
            "master_position",
            "slave_position",
            "pressure1",
            "pressure2",
            "valve1",
            "valve2",
            "kp",
            "ks",
            "period",
            "p_eq",
            "area",
            "enabled",
        ],
    )?;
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
    Ok(StiffnessControllerSpec {
        name: e.name.clone(),
        master_position: e.req("master_position")?,
        slave_position: e.req("slave_position")?,
        pressures: [e.req("pressure1")?, e.req("pressure2")?],
        valves: [e.req("valve1")?, e.req("valve2")?],
        kp: e.sourced("kp", &fp.kp)?,
        ks: e.sourced("ks", &fp.ks)?,
        period: e.sourced("period", &fp.control_period)?,
        // Not given: solved from valve 1's parameters (paper eq. 17) when the network compiles.
        p_eq: e.num("p_eq")?.map(|v| Param::new(v, e.source("p_eq"))),
        area: e.num("area")?,
        enabled,
    })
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
