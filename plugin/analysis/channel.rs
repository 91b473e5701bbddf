//! One channel's part of a circuit, with its references renumbered from the whole circuit's
//! [`ResolvedCircuit`] instead of resolved by name a second time.

use crate::pneumatics::{CircuitSpec, ControllerRefs, ResolvedCircuit, SensorTarget, ValveEnds};

/// A channel's part of a circuit and its references as indices into that part.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelCircuit {
    /// The channel's elements, in the whole circuit's order.
    pub spec: CircuitSpec,
    /// `spec`'s references, as [`CircuitSpec::resolve`] would give them (renumbered from the
    /// whole circuit's, so no name is looked up again).
    pub resolved: ResolvedCircuit,
}

/// The part of `spec` that belongs to the channel of cylinders `master` and `slave` and
/// controller `controller`: their chamber nodes and every node, line and valve connected to
/// them, the sensors reading those cylinders and nodes, the reservoirs of those valves, and the
/// one controller; element order is kept, so a one-channel circuit comes back unchanged. Two
/// channels share nothing but fixed-pressure reservoirs, so the channel's linear model is exact
/// without the others (which, uncontrolled in a one-channel analysis, would only add their
/// conserved gas masses as marginal modes). `resolved` is `spec`'s references
/// ([`CircuitSpec::resolve`]); the closure runs on its indices, and the part's own references
/// are those indices renumbered. `None` if the controller reads a sensor or drives a valve
/// outside the part.
pub fn channel_circuit(
    spec: &CircuitSpec,
    resolved: &ResolvedCircuit,
    master: &str,
    slave: &str,
    controller: &str,
) -> Option<ChannelCircuit> {
    let cyl_in: Vec<bool> = spec
        .cylinders
        .iter()
        .map(|c| c.name == master || c.name == slave)
        .collect();
    let mut node_in = vec![false; spec.nodes.len()];
    for (c, ends) in resolved.chambers.iter().enumerate() {
        if cyl_in[c] {
            for &n in ends {
                node_in[n] = true;
            }
        }
    }
    // Close over lines (both ends).
    loop {
        let mut grew = false;
        for &[from, to] in &resolved.line_ends {
            if (node_in[from] || node_in[to]) && !(node_in[from] && node_in[to]) {
                node_in[from] = true;
                node_in[to] = true;
                grew = true;
            }
        }
        if !grew {
            break;
        }
    }
    let valve_in: Vec<bool> = resolved.valves.iter().map(|v| node_in[v.port]).collect();
    let reservoir_in: Vec<bool> = (0..spec.reservoirs.len())
        .map(|r| {
            resolved
                .valves
                .iter()
                .zip(&valve_in)
                .any(|(v, &kept)| kept && (v.supply == r || v.exhaust == r))
        })
        .collect();
    let line_in: Vec<bool> = resolved.line_ends.iter().map(|e| node_in[e[0]]).collect();
    let sensor_in: Vec<bool> = resolved
        .sensors
        .iter()
        .map(|t| match *t {
            SensorTarget::Cylinder(c) => cyl_in[c],
            SensorTarget::Node(n) => node_in[n],
        })
        .collect();
    let controller_in: Vec<bool> = spec
        .controllers
        .iter()
        .map(|c| c.name == controller)
        .collect();
    let part = CircuitSpec {
        gas: spec.gas.clone(),
        reservoirs: kept(&spec.reservoirs, &reservoir_in),
        nodes: kept(&spec.nodes, &node_in),
        cylinders: kept(&spec.cylinders, &cyl_in),
        valves: kept(&spec.valves, &valve_in),
        lines: kept(&spec.lines, &line_in),
        sensors: kept(&spec.sensors, &sensor_in),
        controllers: kept(&spec.controllers, &controller_in),
        initial_pressure: spec.initial_pressure,
    };
    let keep = Keep {
        node: node_in,
        cyl: cyl_in,
        reservoir: reservoir_in,
        valve: valve_in,
        line: line_in,
        sensor: sensor_in,
        controller: controller_in,
    };
    Some(ChannelCircuit {
        spec: part,
        resolved: renumbered(resolved, &keep)?,
    })
}

/// Which elements of each kind a channel's part keeps.
struct Keep {
    node: Vec<bool>,
    cyl: Vec<bool>,
    reservoir: Vec<bool>,
    valve: Vec<bool>,
    line: Vec<bool>,
    sensor: Vec<bool>,
    controller: Vec<bool>,
}

/// `resolved`'s entries for the kept elements, with every index renumbered into the part;
/// `None` if a kept element refers to one left out.
fn renumbered(resolved: &ResolvedCircuit, keep: &Keep) -> Option<ResolvedCircuit> {
    let (node, cyl, res) = (
        renumber(&keep.node),
        renumber(&keep.cyl),
        renumber(&keep.reservoir),
    );
    let (valve, sensor) = (renumber(&keep.valve), renumber(&keep.sensor));
    let nodes2 = |e: [usize; 2]| Some([node[e[0]]?, node[e[1]]?]);
    Some(ResolvedCircuit {
        chambers: remap(&resolved.chambers, &keep.cyl, nodes2)?,
        valves: remap(&resolved.valves, &keep.valve, |v| {
            Some(ValveEnds {
                port: node[v.port]?,
                supply: res[v.supply]?,
                exhaust: res[v.exhaust]?,
            })
        })?,
        line_ends: remap(&resolved.line_ends, &keep.line, nodes2)?,
        sensors: remap(&resolved.sensors, &keep.sensor, |t| match t {
            SensorTarget::Cylinder(c) => cyl[c].map(SensorTarget::Cylinder),
            SensorTarget::Node(n) => node[n].map(SensorTarget::Node),
        })?,
        controllers: remap(&resolved.controllers, &keep.controller, |c| {
            Some(ControllerRefs {
                master_position: sensor[c.master_position]?,
                slave_position: sensor[c.slave_position]?,
                pressures: [sensor[c.pressures[0]]?, sensor[c.pressures[1]]?],
                valves: [valve[c.valves[0]]?, valve[c.valves[1]]?],
            })
        })?,
    })
}

/// The elements of `items` that `keep` admits, in order.
fn kept<T: Clone>(items: &[T], keep: &[bool]) -> Vec<T> {
    items
        .iter()
        .zip(keep)
        .filter(|&(_, &k)| k)
        .map(|(x, _)| x.clone())
        .collect()
}

/// The kept elements of `items`, each renumbered by `f` (`None` if any reference leaves the
/// part).
fn remap<T: Clone, U>(items: &[T], keep: &[bool], f: impl Fn(T) -> Option<U>) -> Option<Vec<U>> {
    kept(items, keep).into_iter().map(f).collect()
}

/// Each element's index among the kept ones (`None` for an element left out).
fn renumber(keep: &[bool]) -> Vec<Option<usize>> {
    let mut next = 0;
    keep.iter()
        .map(|&k| {
            k.then(|| {
                next += 1;
                next - 1
            })
        })
        .collect()
}
