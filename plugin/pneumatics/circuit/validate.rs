//! The consistency rules of a [`CircuitSpec`]: unique names, references that resolve, and every
//! parameter within its bound ([`CircuitSpec::validate`]).

use super::{
    ChamberThermal, CircuitError, CircuitSpec, LineModel, SensorKind, MAX_DISTRIBUTED_SEGMENTS,
    MAX_LINE_SEGMENTS,
};

/// The first name of `names` that repeats, as a [`CircuitError::Duplicate`] of `kind`.
fn check_unique<'a>(
    kind: &'static str,
    names: impl Iterator<Item = &'a str>,
) -> Result<(), CircuitError> {
    let mut seen = std::collections::HashSet::new();
    for n in names {
        if !seen.insert(n) {
            return Err(CircuitError::Duplicate {
                kind,
                name: n.to_string(),
            });
        }
    }
    Ok(())
}

impl CircuitSpec {
    /// Checks names, references and parameter bounds. Never panics.
    #[expect(
        clippy::too_many_lines,
        reason = "the circuit's consistency rules one after another, each a few self-contained lines; kept together so that the whole rule set (and its error catalogue) reads in one place"
    )]
    pub fn validate(&self) -> Result<(), CircuitError> {
        check_unique("reservoir", self.reservoirs.iter().map(|x| x.name.as_str()))?;
        check_unique("node", self.nodes.iter().map(|x| x.name.as_str()))?;
        check_unique("cylinder", self.cylinders.iter().map(|x| x.name.as_str()))?;
        check_unique("valve", self.valves.iter().map(|x| x.name.as_str()))?;
        check_unique("line", self.lines.iter().map(|x| x.name.as_str()))?;
        check_unique("sensor", self.sensors.iter().map(|x| x.name.as_str()))?;
        check_unique(
            "controller",
            self.controllers.iter().map(|x| x.name.as_str()),
        )?;
        check_unique(
            "cylinder joint",
            self.cylinders.iter().map(|x| x.joint.as_str()),
        )?;
        // Names are unique across nodes and reservoirs too, so that a port cannot be ambiguous.
        check_unique(
            "node/reservoir",
            self.nodes
                .iter()
                .map(|x| x.name.as_str())
                .chain(self.reservoirs.iter().map(|x| x.name.as_str())),
        )?;

        let node = |kind, element: &str, field, name: &str| {
            self.node_index(name)
                .map(|_| ())
                .ok_or_else(|| CircuitError::UnknownReference {
                    kind,
                    element: element.to_string(),
                    field,
                    target: "node",
                    name: name.to_string(),
                })
        };
        for c in &self.cylinders {
            node("cylinder", &c.name, "chamber1", &c.chamber1)?;
            node("cylinder", &c.name, "chamber2", &c.chamber2)?;
            if c.chamber1 == c.chamber2 {
                return Err(CircuitError::Inconsistent {
                    kind: "cylinder",
                    element: c.name.clone(),
                    message: format!("both chambers on node `{}`", c.chamber1),
                });
            }
            if c.thermal != ChamberThermal::Isothermal {
                // One temperature per thermal chamber: its node may hold no other chamber.
                for node_name in [&c.chamber1, &c.chamber2] {
                    let shared = self.cylinders.iter().any(|o| {
                        o.name != c.name && (&o.chamber1 == node_name || &o.chamber2 == node_name)
                    });
                    if shared {
                        return Err(CircuitError::Inconsistent {
                            kind: "cylinder",
                            element: c.name.clone(),
                            message: format!(
                                "`thermal` chambers need a node of their own; `{node_name}` \
                                 also holds another cylinder's chamber"
                            ),
                        });
                    }
                }
            }
            let f = &c.seal_friction;
            if f.breakaway.value < f.coulomb.value {
                return Err(CircuitError::Inconsistent {
                    kind: "cylinder",
                    element: c.name.clone(),
                    message: format!(
                        "`breakaway_friction` {} N is below coulomb_friction {} N (the Stribeck \
                         curve falls from break-away to Coulomb)",
                        f.breakaway.value, f.coulomb.value
                    ),
                });
            }
        }
        for va in &self.valves {
            node("valve", &va.name, "port", &va.port)?;
            // The laminar cubic must sit above the choked region (it starts at r_l > b); the
            // flow law would otherwise clamp r_l silently. Checked here, so that the XML
            // parser, scenario overrides, calibration and code-built circuits share it.
            let (b, rl) = (va.flow.critical_ratio.value, va.flow.laminar_ratio.value);
            if b > 0.0 && b < 1.0 && rl < 1.0 && rl <= b {
                return Err(CircuitError::Inconsistent {
                    kind: "valve",
                    element: va.name.clone(),
                    message: format!("`laminar_ratio` {rl} must be above critical_ratio {b}"),
                });
            }
            for (field, r) in [("supply", &va.supply), ("exhaust", &va.exhaust)] {
                if self.reservoir_index(r).is_none() {
                    return Err(CircuitError::UnknownReference {
                        kind: "valve",
                        element: va.name.clone(),
                        field,
                        target: "reservoir",
                        name: r.clone(),
                    });
                }
            }
        }
        for l in &self.lines {
            let bad_segments = match &l.model {
                LineModel::Lumped => {
                    (l.segments == 0 || l.segments > MAX_LINE_SEGMENTS).then(|| {
                        format!(
                            "`segments` {} must be in 1..={MAX_LINE_SEGMENTS}",
                            l.segments
                        )
                    })
                }
                LineModel::Distributed { max_frequency } => {
                    let n = self.distributed_design(l, max_frequency.value).segments;
                    (!(2..=MAX_DISTRIBUTED_SEGMENTS).contains(&n)).then(|| {
                        format!(
                            "a distributed line needs 2..={MAX_DISTRIBUTED_SEGMENTS} segments; \
                             this one has {n} (`segments`, or from `max_frequency` = {} Hz and \
                             length {} m)",
                            max_frequency.value, l.length.value
                        )
                    })
                }
            };
            if let Some(message) = bad_segments {
                return Err(CircuitError::Inconsistent {
                    kind: "line",
                    element: l.name.clone(),
                    message,
                });
            }
            node("line", &l.name, "from", &l.from)?;
            node("line", &l.name, "to", &l.to)?;
            if l.from == l.to {
                return Err(CircuitError::Inconsistent {
                    kind: "line",
                    element: l.name.clone(),
                    message: format!("joins node `{}` to itself", l.from),
                });
            }
        }
        for s in &self.sensors {
            match &s.kind {
                SensorKind::Position { cylinder } => {
                    if self.cylinder_index(cylinder).is_none() {
                        return Err(CircuitError::UnknownReference {
                            kind: "sensor",
                            element: s.name.clone(),
                            field: "cylinder",
                            target: "cylinder",
                            name: cylinder.clone(),
                        });
                    }
                }
                SensorKind::Pressure { node: n } => node("sensor", &s.name, "node", n)?,
            }
        }
        for c in &self.controllers {
            let sensor = |field, name: &str, want_position: bool| {
                let i = self
                    .sensor_index(name)
                    .ok_or_else(|| CircuitError::UnknownReference {
                        kind: "controller",
                        element: c.name.clone(),
                        field,
                        target: "sensor",
                        name: name.to_string(),
                    })?;
                let is_pos = matches!(self.sensors[i].kind, SensorKind::Position { .. });
                if is_pos != want_position {
                    return Err(CircuitError::Inconsistent {
                        kind: "controller",
                        element: c.name.clone(),
                        message: format!(
                            "`{field}` must name a {} sensor, `{name}` is not",
                            if want_position {
                                "position"
                            } else {
                                "pressure"
                            }
                        ),
                    });
                }
                Ok(())
            };
            sensor("master_position", &c.master_position, true)?;
            sensor("slave_position", &c.slave_position, true)?;
            sensor("pressure1", &c.pressures[0], false)?;
            sensor("pressure2", &c.pressures[1], false)?;
            for (field, va) in [("valve1", &c.valves[0]), ("valve2", &c.valves[1])] {
                if self.valve_index(va).is_none() {
                    return Err(CircuitError::UnknownReference {
                        kind: "controller",
                        element: c.name.clone(),
                        field,
                        target: "valve",
                        name: va.clone(),
                    });
                }
            }
            if c.area.is_some_and(|a| !(a.is_finite() && a > 0.0)) {
                return Err(crate::pneumatics::params::BoundViolation {
                    name: format!("controller.{}.area", c.name),
                    value: c.area.unwrap_or(f64::NAN),
                    unit: "m^2",
                    bound: "finite and > 0".into(),
                }
                .into());
            }
        }

        // Bounds on every parameter.
        let mut checker = crate::pneumatics::params::BoundChecker::default();
        self.clone().visit_params(&mut checker);
        if let Some(e) = checker.first_error {
            return Err(e.into());
        }
        for va in &self.valves {
            let s = &self.reservoirs[self.reservoir_index(&va.supply).unwrap_or(0)];
            let e = &self.reservoirs[self.reservoir_index(&va.exhaust).unwrap_or(0)];
            if s.pressure.value <= e.pressure.value {
                return Err(CircuitError::Inconsistent {
                    kind: "valve",
                    element: va.name.clone(),
                    message: format!(
                        "supply `{}` ({} Pa) is not above exhaust `{}` ({} Pa)",
                        s.name, s.pressure.value, e.name, e.pressure.value
                    ),
                });
            }
        }
        if let Some(p) = self.initial_pressure {
            let b = crate::pneumatics::params::Bound::PositiveAtMost(
                crate::pneumatics::params::MAX_PRESSURE,
            );
            if !b.admits(p) {
                return Err(crate::pneumatics::params::BoundViolation {
                    name: "circuit.initial_pressure".into(),
                    value: p,
                    unit: "Pa",
                    bound: b.describe(),
                }
                .into());
            }
        }
        // Every node holds gas something acts on: a chamber, a valve port or a line end. An
        // isolated node is a typo (a misspelt reference elsewhere), not a model.
        for n in &self.nodes {
            let used = self
                .cylinders
                .iter()
                .any(|c| c.chamber1 == n.name || c.chamber2 == n.name)
                || self.valves.iter().any(|v| v.port == n.name)
                || self
                    .lines
                    .iter()
                    .any(|l| l.from == n.name || l.to == n.name);
            if !used {
                return Err(CircuitError::Inconsistent {
                    kind: "node",
                    element: n.name.clone(),
                    message: "`name`: no cylinder chamber, valve port or line uses this node"
                        .into(),
                });
            }
        }
        Ok(())
    }
}
