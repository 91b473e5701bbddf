//! Teleoperation channels: inferred from the circuit or declared, and checked against it.

use super::xml::El;
use super::{
    bad, ChannelSpec, CircuitSpec, HashMap, HashSet, JointInfo, LinkInfo, Node, RigError,
    SensorKind,
};

pub(super) fn infer_channel(
    top: &El,
    circuit: &CircuitSpec,
    links: &[LinkInfo],
    joints: &[JointInfo],
) -> Result<ChannelSpec, RigError> {
    let none = || {
        top.err(
            "channel",
            "no <channel> given (one can only be inferred from exactly two cylinders and one \
             controller)"
                .into(),
        )
    };
    let [ctrl] = circuit.controllers.as_slice() else {
        return Err(none());
    };
    if circuit.cylinders.len() != 2 {
        return Err(none());
    }
    let cylinder_of = |sensor: &str| {
        circuit.sensors.iter().find_map(|s| match &s.kind {
            SensorKind::Position { cylinder } if s.name == sensor => Some(cylinder.clone()),
            _ => None,
        })
    };
    let (Some(master), Some(slave)) = (
        cylinder_of(&ctrl.master_position),
        cylinder_of(&ctrl.slave_position),
    ) else {
        return Err(none());
    };
    let end_effector = circuit
        .cylinders
        .iter()
        .find(|c| c.name == slave)
        .and_then(|c| joints.iter().find(|j| j.name == c.joint))
        .map(|j| j.child.clone())
        .ok_or_else(none)?;
    if !links
        .iter()
        .any(|l| l.name == end_effector && l.has_collision)
    {
        return Err(top.err(
            "channel",
            format!(
                "no <channel> given, and the inferred end effector `{end_effector}` (the slave \
                 rod link) has no primitive <collision>"
            ),
        ));
    }
    Ok(ChannelSpec {
        name: ctrl.name.clone(),
        master,
        slave,
        end_effector,
        controller: Some(ctrl.name.clone()),
    })
}

pub(super) fn check_channels(
    file: &str,
    nodes: &[Node],
    channels: &[ChannelSpec],
    circuit: &CircuitSpec,
    links: &[LinkInfo],
) -> Result<(), RigError> {
    let mut names = HashSet::new();
    let mut used_cylinders: HashMap<&str, &str> = HashMap::new();
    for (i, ch) in channels.iter().enumerate() {
        let err = |attr: &str, message: String| match nodes.get(i) {
            Some(&n) => bad(file, n, "channel", &ch.name, attr, message),
            None => RigError::Invalid {
                file: file.to_string(),
                element: "channel".into(),
                name: ch.name.clone(),
                attribute: attr.to_string(),
                message,
            },
        };
        // The name reaches file names (`trace_NAME.csv`) and CSV headers (`trace_all.csv`).
        crate::output::check_name(&ch.name).map_err(|m| err("name", m))?;
        if crate::output::RESERVED_CHANNEL_NAMES.contains(&ch.name.as_str()) {
            return Err(err(
                "name",
                format!(
                    "`{}` is reserved: `trace_{}.csv` is the multi-axis trace of all channels",
                    ch.name, ch.name
                ),
            ));
        }
        if !names.insert(ch.name.as_str()) {
            return Err(err("name", format!("duplicate channel name `{}`", ch.name)));
        }
        for (attr, cyl) in [("master", &ch.master), ("slave", &ch.slave)] {
            if circuit.cylinder_index(cyl).is_none() {
                return Err(err(attr, format!("names no cylinder: `{cyl}`")));
            }
            if let Some(other) = used_cylinders.insert(cyl, &ch.name) {
                return Err(err(
                    attr,
                    format!("cylinder `{cyl}` is already used by channel `{other}`"),
                ));
            }
        }
        match links.iter().find(|l| l.name == ch.end_effector) {
            None => {
                return Err(err(
                    "end_effector",
                    format!("names no link: `{}`", ch.end_effector),
                ))
            }
            Some(l) if !l.has_collision => {
                return Err(err(
                    "end_effector",
                    format!(
                        "link `{}` has no <collision> with a primitive shape, so it cannot \
                         sense contact",
                        l.name
                    ),
                ))
            }
            Some(_) => {}
        }
        if let Some(cn) = &ch.controller {
            let Some(ctrl) = circuit.controllers.iter().find(|c| &c.name == cn) else {
                return Err(err("controller", format!("names no controller: `{cn}`")));
            };
            let cylinder_of = |sensor: &str| {
                circuit.sensors.iter().find_map(|s| match &s.kind {
                    SensorKind::Position { cylinder } if s.name == sensor => {
                        Some(cylinder.as_str())
                    }
                    _ => None,
                })
            };
            if cylinder_of(&ctrl.master_position) != Some(ch.master.as_str())
                || cylinder_of(&ctrl.slave_position) != Some(ch.slave.as_str())
            {
                return Err(err(
                    "controller",
                    format!(
                        "controller `{cn}` senses other cylinders than master `{}` / slave `{}`",
                        ch.master, ch.slave
                    ),
                ));
            }
        }
    }
    Ok(())
}
