//! The `<pneumatic_circuit>` extension: nodes, cylinders, valves, lines, sensors, controllers, and circuit errors mapped to file, element and attribute.

#[allow(unused_imports)]
use super::*;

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

// ---------------------------------------------------------------------------------------------
// Low-level helpers
// ---------------------------------------------------------------------------------------------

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
    let mut seen_gas = false;
    let mut seen_initial = false;

    for c in node.children() {
        if c.is_text() && c.text().is_some_and(|t| !t.trim().is_empty()) {
            return Err(top.err("text", "unexpected text content".into()));
        }
        if !c.is_element() {
            continue;
        }
        match c.tag_name().name() {
            "gas" => {
                let e = El::new(
                    file,
                    c,
                    "gas",
                    false,
                    &["r", "temperature", "viscosity", "rho0", "t0"],
                )?;
                if seen_gas {
                    return Err(top.err("gas", "more than one <gas>".into()));
                }
                seen_gas = true;
                let g = &mut circuit.gas;
                let [s0, s1, s2, s3, s4] = &mut g.sources;
                for (attr, v, s) in [
                    ("r", &mut g.r, s0),
                    ("temperature", &mut g.temperature, s1),
                    ("viscosity", &mut g.viscosity, s2),
                    ("rho0", &mut g.rho0, s3),
                    ("t0", &mut g.t0, s4),
                ] {
                    if let Some(x) = e.num(attr)? {
                        *v = x;
                        *s = e.source(attr);
                    }
                }
            }
            "reservoir" => {
                let e = El::new(file, c, "reservoir", true, &["pressure"])?;
                let pressure = e.req_num("pressure")?;
                if pressure <= 0.0 {
                    return Err(e.err("pressure", format!("{pressure} Pa must be > 0 (absolute)")));
                }
                circuit.reservoirs.push(ReservoirSpec {
                    name: e.name.clone(),
                    pressure,
                    pressure_source: e.source("pressure"),
                });
            }
            "node" => {
                let e = El::new(file, c, "node", true, &["extra_volume"])?;
                let (extra_volume, extra_volume_source) = e.sourced(
                    "extra_volume",
                    &(
                        0.0,
                        Source::Derived(
                            "no extra volume given: 0 m³ (valve-to-chamber tubes neglected, \
                             docs/model.md)",
                        ),
                    ),
                )?;
                circuit.nodes.push(NodeSpec {
                    name: e.name.clone(),
                    extra_volume,
                    extra_volume_source,
                });
            }
            "cylinder" => {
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
                    ],
                )?;
                let joint_name = e.req("joint")?;
                let joint = joints
                    .iter()
                    .find(|j| j.name == joint_name)
                    .ok_or_else(|| e.err("joint", format!("names no joint: `{joint_name}`")))?;
                let Some((lower, upper)) =
                    joint.limit.filter(|_| joint.kind == JointKind::Prismatic)
                else {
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
                let area = e.sourced("area", &fp.area)?;
                let dead = e.sourced("dead_volume", &fp.dead_volume)?;
                let friction = e.sourced("friction", &fp.friction)?;
                circuit.cylinders.push(CylinderSpec {
                    name: e.name.clone(),
                    joint: joint_name.clone(),
                    chamber1: e.req("chamber1")?,
                    chamber2: e.req("chamber2")?,
                    area: area.0,
                    dead_volume: dead.0,
                    friction: friction.0,
                    stroke,
                    sources: [
                        area.1,
                        dead.1,
                        friction.1,
                        Source::Rig(format!("{file}: joint `{joint_name}` limits")),
                    ],
                });
            }
            "valve" => {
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
                    ],
                )?;
                let cc = e.sourced("sonic_conductance", &fp.sonic_conductance)?;
                let b = e.sourced("critical_ratio", &fp.critical_ratio)?;
                let rl = e.sourced("laminar_ratio", &fp.laminar_ratio)?;
                if b.0 > 0.0 && b.0 < 1.0 && rl.0 < 1.0 && rl.0 <= b.0 {
                    return Err(e.err(
                        "laminar_ratio",
                        format!(
                            "laminar_ratio {} must be above critical_ratio {}",
                            rl.0, b.0
                        ),
                    ));
                }
                let om = e.sourced("natural_frequency", &fp.spool_natural_frequency)?;
                let ze = e.sourced("damping_ratio", &fp.spool_damping_ratio)?;
                let ga = e.sourced("gain", &fp.spool_gain)?;
                let mv = e.sourced("max_voltage", &fp.max_voltage)?;
                circuit.valves.push(ValveSpec {
                    name: e.name.clone(),
                    port: e.req("port")?,
                    supply: e.req("supply")?,
                    exhaust: e.req("exhaust")?,
                    flow: ValveParams {
                        sonic_conductance: cc.0,
                        critical_ratio: b.0,
                        laminar_ratio: rl.0,
                        sources: [cc.1, b.1, rl.1],
                    },
                    spool: SpoolParams {
                        natural_frequency: om.0,
                        damping_ratio: ze.0,
                        gain: ga.0,
                        max_voltage: mv.0,
                        sources: [om.1, ze.1, ga.1, mv.1],
                    },
                });
            }
            "line" => {
                let e = El::new(
                    file,
                    c,
                    "line",
                    true,
                    &["from", "to", "length", "diameter", "lump"],
                )?;
                let length = e.sourced("length", &fp.line_length)?;
                let diameter = e.sourced("diameter", &fp.line_diameter)?;
                let lump = match e.opt("lump") {
                    None | Some("to") => LineLump::To,
                    Some("from") => LineLump::From,
                    Some("split") => LineLump::Split,
                    Some(other) => {
                        return Err(
                            e.err("lump", format!("`{other}` is not one of to, from, split"))
                        )
                    }
                };
                circuit.lines.push(LineSpec {
                    name: e.name.clone(),
                    from: e.req("from")?,
                    to: e.req("to")?,
                    length: length.0,
                    diameter: diameter.0,
                    lump,
                    sources: [length.1, diameter.1],
                });
            }
            "sensor" => {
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
                circuit.sensors.push(SensorSpec {
                    name: e.name.clone(),
                    kind,
                });
            }
            "controller" => {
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
                        format!(
                            "unknown controller type `{ty}`; the only type is cascaded_stiffness"
                        ),
                    ));
                }
                let kp = e.sourced("kp", &fp.kp)?;
                let ks = e.sourced("ks", &fp.ks)?;
                let period = e.sourced("period", &fp.control_period)?;
                let p_eq = e.num("p_eq")?;
                let p_eq_source = if p_eq.is_some() {
                    e.source("p_eq")
                } else {
                    Source::Derived("paper eq. 17")
                };
                let enabled = match e.opt("enabled") {
                    None | Some("true") => true,
                    Some("false") => false,
                    Some(other) => {
                        return Err(e.err("enabled", format!("`{other}` is not true or false")))
                    }
                };
                circuit.controllers.push(StiffnessControllerSpec {
                    name: e.name.clone(),
                    master_position: e.req("master_position")?,
                    slave_position: e.req("slave_position")?,
                    pressures: [e.req("pressure1")?, e.req("pressure2")?],
                    valves: [e.req("valve1")?, e.req("valve2")?],
                    kp: kp.0,
                    ks: ks.0,
                    period: period.0,
                    p_eq,
                    area: e.num("area")?,
                    enabled,
                    sources: [kp.1, ks.1, period.1, p_eq_source],
                });
            }
            "channel" => {
                let e = El::new(
                    file,
                    c,
                    "channel",
                    true,
                    &["master", "slave", "end_effector", "controller"],
                )?;
                channels.push(ChannelSpec {
                    name: e.name.clone(),
                    master: e.req("master")?,
                    slave: e.req("slave")?,
                    end_effector: e.req("end_effector")?,
                    controller: e.opt("controller").map(str::to_string),
                });
                channel_nodes.push(c);
            }
            "initial_pressure" => {
                let e = El::new(file, c, "initial_pressure", false, &["value"])?;
                if seen_initial {
                    return Err(top.err(
                        "initial_pressure",
                        "more than one <initial_pressure>".into(),
                    ));
                }
                seen_initial = true;
                let v = e.req_num("value")?;
                if v <= 0.0 {
                    return Err(e.err("value", format!("{v} Pa must be > 0 (absolute)")));
                }
                circuit.initial_pressure = Some(v);
            }
            other => {
                return Err(top.err(
                    other,
                    format!(
                        "unknown element <{other}> in <pneumatic_circuit>; expected gas, \
                         reservoir, node, cylinder, valve, line, sensor, controller, channel or \
                         initial_pressure"
                    ),
                ))
            }
        }
    }

    circuit.validate().map_err(|e| {
        let mut err = map_circuit_error(file, &circuit, e);
        // Point at the element's line where it can be found.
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
    })?;

    if channels.is_empty() {
        channels.push(infer_channel(&top, &circuit, links, joints)?);
    }
    check_channels(file, &channel_nodes, &channels, &circuit, links)?;
    Ok((circuit, channels))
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
