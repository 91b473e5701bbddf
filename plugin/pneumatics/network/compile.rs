//! Compiling a validated circuit into a [`Network`]: one step per element kind (cylinders,
//! lines, valves, controllers, thermal chambers; the sensors are the resolved targets as they
//! are), each reading the indices of the [`ResolvedCircuit`] that validation produced; no name is looked up here.

use super::super::line_distributed::{self, Design, LineGas};
use super::super::thermal::{self, ThermalGas};
use super::{
    controller, line, ChamberSide, CircuitError, CircuitSpec, ControllerRes, CylRes, LineLump,
    LineModel, LineRes, LinkRes, Network, NetworkFaults, NodeChamber, ThermalRes, ValveRes,
};
use crate::pneumatics::circuit::{LineSpec, ResolvedCircuit, SensorTarget};
use crate::pneumatics::Gas;

/// The network's nodes as they are compiled: the spec's, then the internal nodes of lines.
struct Nodes {
    fixed_volume: Vec<f64>,
    chambers: Vec<Vec<(usize, ChamberSide)>>,
    names: Vec<String>,
}

impl Nodes {
    /// The spec's nodes with their extra volumes and no chambers yet.
    fn of(spec: &CircuitSpec) -> Self {
        Self {
            fixed_volume: spec.nodes.iter().map(|n| n.extra_volume.value).collect(),
            chambers: vec![Vec::new(); spec.nodes.len()],
            names: spec.nodes.iter().map(|n| n.name.clone()).collect(),
        }
    }

    /// Appends an internal node of fixed volume `volume`; its index.
    fn push(&mut self, volume: f64, name: String) -> usize {
        self.fixed_volume.push(volume);
        self.chambers.push(Vec::new());
        self.names.push(name);
        self.fixed_volume.len() - 1
    }

    /// Every node has a volume: a chamber, a lumped line volume or an extra volume.
    fn check_volumes(&self) -> Result<(), CircuitError> {
        for (i, v) in self.fixed_volume.iter().enumerate() {
            if self.chambers[i].is_empty() && *v <= 0.0 {
                return Err(CircuitError::Inconsistent {
                    kind: "node",
                    element: self.names[i].clone(),
                    message: "has no volume: no chamber, no lumped line volume, no extra_volume"
                        .into(),
                });
            }
        }
        Ok(())
    }
}

/// The network's line elements as they are compiled. A spec line's first (or only) element
/// keeps the spec's index; the further elements of a ladder are appended after the spec's.
struct Lines {
    first: Vec<LineRes>,
    further: Vec<LineRes>,
    further_names: Vec<String>,
    links: Vec<LinkRes>,
    /// The RK4 sub-step bound the lines need \[s\].
    h_limit: f64,
}

impl Lines {
    /// Adds element `r`, as its spec line's first one or as a further one called `name`.
    fn push(&mut self, r: LineRes, name: String, first: bool) {
        if first {
            self.first.push(r);
        } else {
            self.further.push(r);
            self.further_names.push(name);
        }
    }
}

/// What every line's compile step reads.
struct LineContext<'a> {
    spec: &'a CircuitSpec,
    rt: f64,
    line_gas: &'a LineGas,
    /// The lowest pressure of the circuit \[Pa\] (the fastest friction and heat terms).
    p_lowest: f64,
}

/// One spec line's geometry and place.
struct LineAt<'a> {
    spec: &'a LineSpec,
    /// Index of the spec line.
    group: usize,
    from: usize,
    to: usize,
}

impl LineAt<'_> {
    /// A line element of this line from node `from` to node `to`, `l` long.
    fn element(&self, from: usize, to: usize, l: f64, inlet: bool) -> LineRes {
        LineRes {
            from,
            to,
            d: self.spec.diameter.value,
            l,
            gain: 1.0,
            tau_scale: 1.0,
            group: self.group,
            inlet,
            // Set by `finish_lines` once the element is complete.
            flow_gain: 0.0,
            tau_per_pa: 0.0,
        }
    }
}

impl Network {
    /// Validates and compiles a circuit. `P_eq` is solved (eq. 17) for controllers without one.
    pub fn new(spec: &CircuitSpec) -> Result<Self, CircuitError> {
        Self::from_resolved(spec, &spec.resolve()?)
    }

    /// Compiles a circuit whose references are already resolved: `resolved` must be what
    /// [`CircuitSpec::resolve`] gives for `spec` (as the per-channel analysis's renumbered
    /// part, `analysis::channel_circuit`, is); [`Self::new`] resolves and calls this.
    pub(crate) fn from_resolved(
        spec: &CircuitSpec,
        resolved: &ResolvedCircuit,
    ) -> Result<Self, CircuitError> {
        let gas = spec.gas.clone();
        let rt = gas.rt();
        let mut nodes = Nodes::of(spec);
        let cyl = compile_cylinders(spec, resolved, &mut nodes);
        let line_gas = LineGas {
            rt,
            mu: gas.viscosity.value,
            kappa: gas.kappa.value,
            prandtl: gas.prandtl.value,
        };
        let p_lowest = spec
            .reservoirs
            .iter()
            .map(|r| r.pressure.value)
            .fold(spec.line_reference_pressure(), f64::min);
        let ctx = LineContext {
            spec,
            rt,
            line_gas: &line_gas,
            p_lowest,
        };
        let mut lines = Lines {
            first: Vec::with_capacity(spec.lines.len()),
            further: Vec::new(),
            further_names: Vec::new(),
            links: Vec::new(),
            h_limit: f64::INFINITY,
        };
        for (group, (l, &[from, to])) in spec.lines.iter().zip(&resolved.line_ends).enumerate() {
            let at = LineAt {
                spec: l,
                group,
                from,
                to,
            };
            compile_line(&ctx, &at, &mut nodes, &mut lines);
        }
        let valves = compile_valves(spec, resolved, &gas);
        let sensors = resolved.sensors.clone();
        let controllers = compile_controllers(spec, resolved, &cyl, &valves)?;
        nodes.check_volumes()?;
        let tgas = ThermalGas {
            r: gas.r.value,
            kappa: gas.kappa.value,
            t_wall: gas.temperature.value,
        };
        let (thermal, node_thermal, h_thermal) =
            compile_thermal(spec, &cyl, nodes.fixed_volume.len(), p_lowest, &tgas);
        let p_ambient = spec
            .reservoirs
            .iter()
            .map(|r| r.pressure.value)
            .fold(f64::INFINITY, f64::min);
        let any_leakage = valves
            .iter()
            .any(|v| v.null_offset != 0.0 || v.underlap != 0.0)
            || cyl
                .iter()
                .any(|c| c.leak_piston != 0.0 || c.leak_ambient != 0.0);
        let mut line_res = lines.first;
        line_res.extend(lines.further);
        finish_lines(&mut line_res, rt, gas.viscosity.value);
        let (node_chamber_start, node_chambers) = flatten_chambers(&nodes.chambers, &cyl);
        let mut line_names: Vec<String> = spec.lines.iter().map(|l| l.name.clone()).collect();
        line_names.extend(lines.further_names);
        Ok(Self {
            spec: spec.clone(),
            gas,
            rt,
            cyl,
            faults: NetworkFaults::none(valves.len(), sensors.len()),
            valves,
            lines: line_res,
            links: lines.links,
            line_gas,
            thermal,
            node_thermal,
            tgas,
            sensors,
            controllers,
            node_fixed_volume: nodes.fixed_volume,
            node_chamber_start,
            node_chambers,
            node_names: nodes.names,
            line_names,
            p_ambient: if p_ambient.is_finite() {
                p_ambient
            } else {
                101_325.0
            },
            any_leakage,
            h_max: lines.h_limit.min(h_thermal).min(2.5e-4),
        })
    }
}

/// The cylinders, each chamber registered at its node.
fn compile_cylinders(spec: &CircuitSpec, r: &ResolvedCircuit, nodes: &mut Nodes) -> Vec<CylRes> {
    spec.cylinders
        .iter()
        .zip(&r.chambers)
        .enumerate()
        .map(|(i, (c, &node))| {
            nodes.chambers[node[0]].push((i, ChamberSide::One));
            nodes.chambers[node[1]].push((i, ChamberSide::Two));
            CylRes {
                node,
                area: c.area.value,
                dead_volume: c.dead_volume.value,
                stroke: c.stroke.value,
                friction: c.friction.value,
                leak_piston: c.leakage.piston.value,
                leak_ambient: c.leakage.ambient.value,
            }
        })
        .collect()
}

/// One spec line: a distributed ladder, a single lumped element or a segmented ladder.
fn compile_line(ctx: &LineContext, at: &LineAt, nodes: &mut Nodes, lines: &mut Lines) {
    let l = at.spec;
    if let LineModel::Distributed { max_frequency } = &l.model {
        let design = ctx.spec.distributed_design(l, max_frequency.value);
        distributed_line(ctx, at, &design, nodes, lines);
    } else if l.segments.max(1) == 1 {
        lumped_line(at, nodes, lines);
    } else {
        segmented_line(at, nodes, lines);
    }
}

/// A single lumped element, its volume at the end(s) [`LineSpec::lump`] names.
fn lumped_line(at: &LineAt, nodes: &mut Nodes, lines: &mut Lines) {
    let l = at.spec;
    let len = l.length.value;
    let vol = line::volume(l.diameter.value, len);
    let v = &mut nodes.fixed_volume;
    match l.lump {
        LineLump::From => v[at.from] += vol,
        LineLump::To => v[at.to] += vol,
        LineLump::Split => {
            v[at.from] += 0.5 * vol;
            v[at.to] += 0.5 * vol;
        }
    }
    lines.push(at.element(at.from, at.to, len, true), String::new(), true);
}

/// A ladder of `segments` lumped elements, each followed by its capacitance at an internal
/// node (the last at `to`).
fn segmented_line(at: &LineAt, nodes: &mut Nodes, lines: &mut Lines) {
    let l = at.spec;
    let n = l.segments.max(1);
    let seg = l.length.value / n as f64;
    let vol = line::volume(l.diameter.value, seg);
    let mut upstream = at.from;
    for k in 1..=n {
        let downstream = if k == n {
            at.to
        } else {
            nodes.push(0.0, format!("{}#{k}", l.name))
        };
        nodes.fixed_volume[downstream] += vol;
        lines.push(
            at.element(upstream, downstream, seg, k == 1),
            format!("{}#{k}", l.name),
            k == 1,
        );
        upstream = downstream;
    }
}

/// A distributed line: the symmetric ladder of line_distributed.rs (½ series, N × (node,
/// series), the last series element a half too), per main node its heat side nodes, and the
/// RK4 sub-step bound of its fastest mode.
fn distributed_line(
    ctx: &LineContext,
    at: &LineAt,
    design: &Design,
    nodes: &mut Nodes,
    lines: &mut Lines,
) {
    let l = at.spec;
    let (d, len) = (l.diameter.value, l.length.value);
    let n = design.segments;
    let dx = len / n as f64;
    let vseg = line::volume(d, dx);
    let kappa = ctx.line_gas.kappa;
    let mut mains = Vec::with_capacity(n);
    for k in 1..=n {
        let main = nodes.push(vseg / kappa, format!("{}#{k}", l.name));
        mains.push(main);
        for (ti, t) in design.thermal.iter().enumerate() {
            let v_side = vseg * (kappa - 1.0) * t.weight / kappa;
            let b = nodes.push(v_side, format!("{}#{k}.heat{}", l.name, ti + 1));
            lines.links.push(LinkRes {
                a: main,
                b,
                v_side,
                tau_factor: t.tau_factor,
                d,
            });
        }
    }
    let mut first = true;
    for k in 0..=n {
        let up = if k == 0 { at.from } else { mains[k - 1] };
        let down = if k == n { at.to } else { mains[k] };
        let seg = if k == 0 || k == n { 0.5 * dx } else { dx };
        for (vi, t) in design.viscous.iter().enumerate() {
            let mut r = at.element(up, down, seg, k == 0);
            r.gain = t.weight;
            r.tau_scale = 8.0 * t.tau_factor;
            lines.push(r, format!("{}#{}.f{}", l.name, k + 1, vi + 1), first);
            first = false;
        }
    }
    // RK4 sub-step bound (real-axis/imaginary-axis limits ≈ 2.8): the ladder's highest
    // acoustic mode ≈ 2.2·c/Δx, and the fastest friction/heat term at the lowest pressure of
    // the circuit, 1.4/τ (κ·the term's own rate, side node included).
    let c = (kappa * ctx.rt).sqrt();
    let tau0 = line_distributed::viscous_tau0(d, ctx.p_lowest, ctx.line_gas);
    let fastest = design
        .viscous
        .iter()
        .map(|t| t.tau_factor * tau0)
        .chain(
            design
                .thermal
                .iter()
                .map(|t| t.tau_factor * tau0 * ctx.line_gas.prandtl),
        )
        .fold(f64::INFINITY, f64::min);
    let lambda = (2.2 * c / dx).max(1.4 / fastest);
    lines.h_limit = lines.h_limit.min(2.0 / lambda);
}

/// The constant factors of every line element's momentum equation (paper eq. 13–14), once its
/// length, diameter, weight and time-constant factor are final: `A·w/L` and `D²/(32·μ·R·T)`,
/// evaluated exactly as [`line::area`] and [`line::friction_time_constant`] do, so the
/// right-hand side gives the same numbers as when it computed them per evaluation.
fn finish_lines(lines: &mut [LineRes], rt: f64, mu: f64) {
    for l in lines {
        l.flow_gain = line::area(l.d) * l.gain / l.l;
        l.tau_per_pa = line::friction_time_constant(l.d, 1.0, rt, mu);
    }
}

/// Every node's chambers in one array, node by node in registration order (the order the
/// volumes are summed in), with their cylinder's geometry; and where each node's run starts.
fn flatten_chambers(
    chambers: &[Vec<(usize, ChamberSide)>],
    cyl: &[CylRes],
) -> (Vec<usize>, Vec<NodeChamber>) {
    let mut start = Vec::with_capacity(chambers.len() + 1);
    let mut flat = Vec::new();
    for (n, node) in chambers.iter().enumerate() {
        start.push(flat.len());
        flat.extend(node.iter().map(|&(c, side)| NodeChamber {
            node: n,
            cyl: c,
            side,
            area: cyl[c].area,
            dead_volume: cyl[c].dead_volume,
            stroke: cyl[c].stroke,
        }));
    }
    start.push(flat.len());
    (start, flat)
}

/// The valves with their port node and reservoir pressures.
fn compile_valves(spec: &CircuitSpec, r: &ResolvedCircuit, gas: &Gas) -> Vec<ValveRes> {
    let p_res = |i: usize| spec.reservoirs[i].pressure.value;
    spec.valves
        .iter()
        .zip(&r.valves)
        .map(|(v, ends)| ValveRes {
            port: ends.port,
            p_supply: p_res(ends.supply),
            p_supply_nominal: p_res(ends.supply),
            p_exhaust: p_res(ends.exhaust),
            law: v.flow.flow_law(),
            spool: v.spool.clone(),
            null_offset: v.imperfections.null_offset.value,
            underlap: v.imperfections.underlap.value,
            flow_gain: v
                .flow
                .flow_law()
                .gain(gas.rho0.value, gas.t0.value, gas.temperature.value),
        })
        .collect()
}

/// The controllers, with the master cylinder's area where none is given and `P_eq` solved
/// from valve 1 (eq. 17) where none is given.
fn compile_controllers(
    spec: &CircuitSpec,
    r: &ResolvedCircuit,
    cyl: &[CylRes],
    valves: &[ValveRes],
) -> Result<Vec<ControllerRes>, CircuitError> {
    spec.controllers
        .iter()
        .zip(&r.controllers)
        .map(|(c, refs)| {
            let area = match (c.area, r.sensors[refs.master_position]) {
                (Some(a), _) => a,
                (None, SensorTarget::Cylinder(ci)) => cyl[ci].area,
                (None, SensorTarget::Node(_)) => unreachable!("validated: position sensor"),
            };
            let v1 = &valves[refs.valves[0]];
            let p_eq = match &c.p_eq {
                Some(p) => p.value,
                None => controller::bias_pressure(&v1.law, v1.p_supply, v1.p_exhaust).ok_or_else(
                    || CircuitError::Inconsistent {
                        kind: "controller",
                        element: c.name.clone(),
                        message: "cannot solve eq. 17 for P_eq".into(),
                    },
                )?,
            };
            Ok(ControllerRes {
                xm: refs.master_position,
                xs: refs.slave_position,
                p: refs.pressures,
                valves: refs.valves,
                kp: c.kp.value,
                ks: c.ks.value,
                area,
                p_eq,
                period: c.period.value,
                enabled: c.enabled,
            })
        })
        .collect()
}

/// The thermal chambers (validated: one chamber per thermal node) in cylinder order, per node
/// its thermal chamber, and the RK4 sub-step bound of their wall relaxation \[s\].
fn compile_thermal(
    spec: &CircuitSpec,
    cyl: &[CylRes],
    node_count: usize,
    p_lowest: f64,
    tgas: &ThermalGas,
) -> (Vec<ThermalRes>, Vec<Option<usize>>, f64) {
    let mut h_limit = f64::INFINITY;
    let mut chambers = Vec::new();
    let mut node_thermal = vec![None; node_count];
    for (i, c) in spec.cylinders.iter().enumerate() {
        let Some(h) = c.thermal.heat_transfer() else {
            continue;
        };
        for (k, side) in [ChamberSide::One, ChamberSide::Two].into_iter().enumerate() {
            let node = cyl[i].node[k];
            node_thermal[node] = Some(chambers.len());
            chambers.push(ThermalRes {
                node,
                cyl: i,
                side,
                h,
            });
        }
        // RK4 sub-step bound: the wall relaxation at the dead volume and the lowest pressure
        // of the circuit (thermal.rs), kept below 2/rate.
        let rate = thermal::relaxation_rate(cyl[i].area, cyl[i].dead_volume, p_lowest, h, tgas);
        if rate > 0.0 {
            h_limit = h_limit.min(2.0 / rate);
        }
    }
    (chambers, node_thermal, h_limit)
}
