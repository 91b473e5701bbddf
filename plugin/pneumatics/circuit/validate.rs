//! The consistency rules of a [`CircuitSpec`]: unique names, references that resolve, and every
//! parameter within its bound ([`CircuitSpec::validate`]); resolving the references is where
//! names become indices ([`CircuitSpec::resolve`], [`ResolvedCircuit`]).
//!
//! The rules run element kind by element kind in a fixed order (names, cylinders, valves,
//! lines, sensors, controllers, bounds, reservoir pressures, initial pressure, unused nodes), so
//! that a circuit with several faults always reports the same first one.

use super::{
    ChamberThermal, CircuitError, CircuitSpec, ControllerRefs, LineModel, LineSpec,
    ResolvedCircuit, SensorKind, SensorTarget, ValveEnds, MAX_DISTRIBUTED_SEGMENTS,
    MAX_LINE_SEGMENTS,
};
use crate::pneumatics::params::{BoundChecker, BoundViolation, PRESSURE};
use crate::pneumatics::seal_friction::SEAL_FORCE;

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

/// The element whose references are being resolved, for its error messages.
struct Referrer<'a> {
    kind: &'static str,
    element: &'a str,
}

impl Referrer<'_> {
    /// `found` (the index of `name` among the `target`s) or the typed error naming `field`.
    fn resolve(
        &self,
        field: &'static str,
        target: &'static str,
        found: Option<usize>,
        name: &str,
    ) -> Result<usize, CircuitError> {
        found.ok_or_else(|| CircuitError::UnknownReference {
            kind: self.kind,
            element: self.element.to_string(),
            field,
            target,
            name: name.to_string(),
        })
    }

    /// The node called `name`, referenced by `field`.
    fn node(
        &self,
        spec: &CircuitSpec,
        field: &'static str,
        name: &str,
    ) -> Result<usize, CircuitError> {
        self.resolve(field, "node", spec.node_index(name), name)
    }

    /// A [`CircuitError::Inconsistent`] of this element.
    fn inconsistent(&self, message: String) -> CircuitError {
        CircuitError::Inconsistent {
            kind: self.kind,
            element: self.element.to_string(),
            message,
        }
    }
}

impl CircuitSpec {
    /// Checks names, references and parameter bounds. Never panics.
    pub fn validate(&self) -> Result<(), CircuitError> {
        self.resolve().map(|_| ())
    }

    /// Checks the circuit as [`Self::validate`] does and returns its references resolved to
    /// indices: the only name lookup the compiler and the analysis need. Never panics.
    pub fn resolve(&self) -> Result<ResolvedCircuit, CircuitError> {
        self.check_names()?;
        let chambers = self.resolve_cylinders()?;
        let valves = self.resolve_valves()?;
        let line_ends = self.resolve_lines()?;
        let sensors = self.resolve_sensors()?;
        let controllers = self.resolve_controllers(&sensors)?;
        self.check_bounds()?;
        self.check_reservoir_pressures(&valves)?;
        self.check_initial_pressure()?;
        let resolved = ResolvedCircuit {
            chambers,
            valves,
            line_ends,
            sensors,
            controllers,
        };
        self.check_nodes_used(&resolved)?;
        Ok(resolved)
    }

    /// Unique names within each kind, cylinder joints, and across nodes and reservoirs.
    fn check_names(&self) -> Result<(), CircuitError> {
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
        )
    }

    /// Per cylinder its two chamber nodes: different, of their own if thermal, and a seal
    /// friction whose break-away is not below its Coulomb level.
    fn resolve_cylinders(&self) -> Result<Vec<[usize; 2]>, CircuitError> {
        let mut chambers = Vec::with_capacity(self.cylinders.len());
        for c in &self.cylinders {
            let me = Referrer {
                kind: "cylinder",
                element: &c.name,
            };
            let ends = [
                me.node(self, "chamber1", &c.chamber1)?,
                me.node(self, "chamber2", &c.chamber2)?,
            ];
            if ends[0] == ends[1] {
                return Err(me.inconsistent(format!("both chambers on node `{}`", c.chamber1)));
            }
            if c.thermal != ChamberThermal::Isothermal {
                // One temperature per thermal chamber: its node may hold no other chamber.
                for node_name in [&c.chamber1, &c.chamber2] {
                    let shared = self.cylinders.iter().any(|o| {
                        o.name != c.name && (&o.chamber1 == node_name || &o.chamber2 == node_name)
                    });
                    if shared {
                        return Err(me.inconsistent(format!(
                            "`thermal` chambers need a node of their own; `{node_name}` \
                             also holds another cylinder's chamber"
                        )));
                    }
                }
            }
            let f = &c.seal_friction;
            if f.breakaway.value < f.coulomb.value {
                return Err(me.inconsistent(format!(
                    "`breakaway_friction` {} N is below coulomb_friction {} N (the Stribeck \
                     curve falls from break-away to Coulomb)",
                    f.breakaway.value, f.coulomb.value
                )));
            }
            // The largest force the circuit's air can put on the piston: its highest reservoir
            // pressure on the whole area against vacuum. A seal that holds more is seized. (A force
            // beyond the row's own bound is left to the bound check, which names the parameter.)
            let p_max = self
                .reservoirs
                .iter()
                .map(|r| r.pressure.value)
                .fold(0.0, f64::max);
            let f_max = p_max * c.area.value;
            if SEAL_FORCE.admits(f.breakaway.value)
                && !self.reservoirs.is_empty()
                && f.breakaway.value > f_max
            {
                return Err(me.inconsistent(format!(
                    "`breakaway_friction` {} N exceeds {f_max} N, the highest reservoir \
                     pressure ({p_max} Pa) on the piston area ({} m²): the air could never \
                     move the rod",
                    f.breakaway.value, c.area.value
                )));
            }
            chambers.push(ends);
        }
        Ok(chambers)
    }

    /// Per valve its port node and reservoirs, and a laminar region above the choked one.
    fn resolve_valves(&self) -> Result<Vec<ValveEnds>, CircuitError> {
        let mut valves = Vec::with_capacity(self.valves.len());
        for va in &self.valves {
            let me = Referrer {
                kind: "valve",
                element: &va.name,
            };
            let port = me.node(self, "port", &va.port)?;
            // The laminar cubic must sit above the choked region (it starts at r_l > b); the
            // flow law would otherwise clamp r_l silently. Checked here, so that the XML
            // parser, scenario overrides, calibration and code-built circuits share it.
            let (b, rl) = (va.flow.critical_ratio.value, va.flow.laminar_ratio.value);
            if b > 0.0 && b < 1.0 && rl < 1.0 && rl <= b {
                return Err(me.inconsistent(format!(
                    "`laminar_ratio` {rl} must be above critical_ratio {b}"
                )));
            }
            let reservoir = |field, name: &str| {
                me.resolve(field, "reservoir", self.reservoir_index(name), name)
            };
            valves.push(ValveEnds {
                port,
                supply: reservoir("supply", &va.supply)?,
                exhaust: reservoir("exhaust", &va.exhaust)?,
            });
        }
        Ok(valves)
    }

    /// Per line its two end nodes (different), and a segment count within its model's range.
    fn resolve_lines(&self) -> Result<Vec<[usize; 2]>, CircuitError> {
        let mut ends = Vec::with_capacity(self.lines.len());
        for l in &self.lines {
            let me = Referrer {
                kind: "line",
                element: &l.name,
            };
            if let Some(message) = self.bad_segments(l) {
                return Err(me.inconsistent(message));
            }
            let from = me.node(self, "from", &l.from)?;
            let to = me.node(self, "to", &l.to)?;
            if from == to {
                return Err(me.inconsistent(format!("joins node `{}` to itself", l.from)));
            }
            ends.push([from, to]);
        }
        Ok(ends)
    }

    /// What is wrong with line `l`'s segment count, if anything.
    fn bad_segments(&self, l: &LineSpec) -> Option<String> {
        match &l.model {
            LineModel::Lumped => (l.segments == 0 || l.segments > MAX_LINE_SEGMENTS).then(|| {
                format!(
                    "`segments` {} must be in 1..={MAX_LINE_SEGMENTS}",
                    l.segments
                )
            }),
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
        }
    }

    /// Per sensor the cylinder or node it reads.
    fn resolve_sensors(&self) -> Result<Vec<SensorTarget>, CircuitError> {
        self.sensors
            .iter()
            .map(|s| {
                let me = Referrer {
                    kind: "sensor",
                    element: &s.name,
                };
                Ok(match &s.kind {
                    SensorKind::Position { cylinder } => SensorTarget::Cylinder(me.resolve(
                        "cylinder",
                        "cylinder",
                        self.cylinder_index(cylinder),
                        cylinder,
                    )?),
                    SensorKind::Pressure { node } => {
                        SensorTarget::Node(me.node(self, "node", node)?)
                    }
                })
            })
            .collect()
    }

    /// Per controller its sensors (position or pressure as each field needs) and valves, and a
    /// positive area if one is given.
    fn resolve_controllers(
        &self,
        sensors: &[SensorTarget],
    ) -> Result<Vec<ControllerRefs>, CircuitError> {
        let mut controllers = Vec::with_capacity(self.controllers.len());
        for c in &self.controllers {
            let me = Referrer {
                kind: "controller",
                element: &c.name,
            };
            let sensor = |field, name: &str, want_position: bool| {
                let i = me.resolve(field, "sensor", self.sensor_index(name), name)?;
                let is_pos = matches!(sensors[i], SensorTarget::Cylinder(_));
                if is_pos != want_position {
                    let want = if want_position {
                        "position"
                    } else {
                        "pressure"
                    };
                    return Err(me.inconsistent(format!(
                        "`{field}` must name a {want} sensor, `{name}` is not"
                    )));
                }
                Ok(i)
            };
            let master_position = sensor("master_position", &c.master_position, true)?;
            let slave_position = sensor("slave_position", &c.slave_position, true)?;
            let pressures = [
                sensor("pressure1", &c.pressures[0], false)?,
                sensor("pressure2", &c.pressures[1], false)?,
            ];
            let valve =
                |field, name: &str| me.resolve(field, "valve", self.valve_index(name), name);
            let valves = [
                valve("valve1", &c.valves[0])?,
                valve("valve2", &c.valves[1])?,
            ];
            if c.area.is_some_and(|a| !(a.is_finite() && a > 0.0)) {
                return Err(BoundViolation {
                    name: format!("controller.{}.area", c.name),
                    value: c.area.unwrap_or(f64::NAN),
                    unit: "m^2",
                    bound: "finite and > 0".into(),
                }
                .into());
            }
            controllers.push(ControllerRefs {
                master_position,
                slave_position,
                pressures,
                valves,
            });
        }
        Ok(controllers)
    }

    /// Every parameter within its bound.
    fn check_bounds(&self) -> Result<(), CircuitError> {
        let mut checker = BoundChecker::default();
        self.clone().visit_params(&mut checker);
        checker.first_error.map_or(Ok(()), |e| Err(e.into()))
    }

    /// The range `[exhaust, supply]` \[Pa\] of the pressures valve `valve`'s supply port may
    /// hold: its exhaust reservoir's pressure (a vented supply) up to its supply reservoir's.
    /// The one cross-parameter pressure rule: the circuit's check (rig files and overrides)
    /// requires the range to be non-empty (supply above exhaust), and a supply-loss fault's
    /// pressure must lie in it. `None`: no such valve, or a reservoir name that does not resolve.
    pub fn supply_range(&self, valve: &str) -> Option<(f64, f64)> {
        let va = self.valves.iter().find(|v| v.name == valve)?;
        let p = |name: &str| {
            self.reservoirs
                .iter()
                .find(|r| r.name == name)
                .map(|r| r.pressure.value)
        };
        Some((p(&va.exhaust)?, p(&va.supply)?))
    }

    /// Every valve's supply above its exhaust ([`Self::supply_range`] not empty).
    fn check_reservoir_pressures(&self, valves: &[ValveEnds]) -> Result<(), CircuitError> {
        for (va, ends) in self.valves.iter().zip(valves) {
            let s = &self.reservoirs[ends.supply];
            let e = &self.reservoirs[ends.exhaust];
            if self.supply_range(&va.name).is_none_or(|(lo, hi)| hi <= lo) {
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
        Ok(())
    }

    /// The initial pressure, if given, within [`PRESSURE`].
    fn check_initial_pressure(&self) -> Result<(), CircuitError> {
        let Some(p) = self.initial_pressure else {
            return Ok(());
        };
        let b = PRESSURE;
        if b.admits(p) {
            return Ok(());
        }
        Err(BoundViolation {
            name: "circuit.initial_pressure".into(),
            value: p,
            unit: "Pa",
            bound: b.describe(),
        }
        .into())
    }

    /// Every node holds gas something acts on: a chamber, a valve port or a line end. An
    /// isolated node is a typo (a misspelt reference elsewhere), not a model.
    fn check_nodes_used(&self, r: &ResolvedCircuit) -> Result<(), CircuitError> {
        let mut used = vec![false; self.nodes.len()];
        let ends = r.chambers.iter().flatten();
        let ports = r.valves.iter().map(|v| &v.port);
        for &n in ends.chain(ports).chain(r.line_ends.iter().flatten()) {
            used[n] = true;
        }
        match used.iter().position(|u| !u) {
            None => Ok(()),
            Some(i) => Err(CircuitError::Inconsistent {
                kind: "node",
                element: self.nodes[i].name.clone(),
                message: "`name`: no cylinder chamber, valve port or line uses this node".into(),
            }),
        }
    }
}
