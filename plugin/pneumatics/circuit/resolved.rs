//! A validated circuit with every name reference resolved to an index ([`ResolvedCircuit`]).
//!
//! [`CircuitSpec::resolve`](super::CircuitSpec::resolve) is the one place where names are
//! looked up: an unknown name becomes a typed [`super::CircuitError::UnknownReference`] there,
//! and every later stage (the network compiler, the per-channel analysis) reads these indices
//! instead of looking the names up again. Indices are into the spec's own element lists:
//! node indices into `nodes`, reservoir indices into `reservoirs`, and so on.

/// What a sensor reads, by index.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SensorTarget {
    /// The coordinate of cylinder `i` (index into `cylinders`).
    Cylinder(usize),
    /// The pressure of node `i` (index into `nodes`).
    Node(usize),
}

/// A valve's references.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ValveEnds {
    /// Node of the valve's port.
    pub port: usize,
    /// Supply reservoir.
    pub supply: usize,
    /// Exhaust reservoir.
    pub exhaust: usize,
}

/// A controller's references.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ControllerRefs {
    /// Position sensor on the master cylinder (index into `sensors`).
    pub master_position: usize,
    /// Position sensor on the slave cylinder.
    pub slave_position: usize,
    /// Pressure sensors of line 1 and line 2.
    pub pressures: [usize; 2],
    /// Valves of line 1 and line 2 (indices into `valves`).
    pub valves: [usize; 2],
}

/// Every reference of a validated [`super::CircuitSpec`] as indices, one entry per element, in
/// the spec's element order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ResolvedCircuit {
    /// Per cylinder, the nodes of chamber 1 and chamber 2.
    pub chambers: Vec<[usize; 2]>,
    /// Per valve, its port node and reservoirs.
    pub valves: Vec<ValveEnds>,
    /// Per line, its `from` and `to` nodes.
    pub line_ends: Vec<[usize; 2]>,
    /// Per sensor, what it reads.
    pub sensors: Vec<SensorTarget>,
    /// Per controller, its sensors and valves.
    pub controllers: Vec<ControllerRefs>,
}
