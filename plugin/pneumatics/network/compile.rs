//! Compiling a validated circuit into a [`Network`]: resolved cylinders, valves, lines, sensors, controllers, node volumes, `P_eq`.

use super::{
    controller, line, ChamberSide, CircuitError, CircuitSpec, ControllerRes, CylRes, LineLump,
    LineModel, LineRes, LinkRes, Network, NetworkFaults, SensorKind, SensorRes, ThermalRes,
    ValveRes,
};

impl Network {
    /// Validates and compiles a circuit. `P_eq` is solved (eq. 17) for controllers without one.
    #[expect(
        clippy::too_many_lines,
        reason = "compiles the element kinds in dependency order (nodes, cylinders, valves, lines, sensors, controllers), each a short block that needs the index maps of the ones before"
    )]
    pub fn new(spec: &CircuitSpec) -> Result<Self, CircuitError> {
        spec.validate()?;
        let gas = spec.gas.clone();
        let rt = gas.rt();
        let nn = spec.nodes.len();
        let idx = |n: &str| spec.node_index(n).unwrap_or(0);
        let mut node_fixed_volume: Vec<f64> =
            spec.nodes.iter().map(|n| n.extra_volume.value).collect();
        let mut node_chambers = vec![Vec::new(); nn];
        let cyl: Vec<CylRes> = spec
            .cylinders
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let node = [idx(&c.chamber1), idx(&c.chamber2)];
                node_chambers[node[0]].push((i, ChamberSide::One));
                node_chambers[node[1]].push((i, ChamberSide::Two));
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
            .collect();
        // Lines: a spec line's first (or only) element keeps the spec's index; the further
        // segments of a ladder, and its internal nodes, are appended after the spec's.
        let mut node_names: Vec<String> = spec.nodes.iter().map(|n| n.name.clone()).collect();
        let mut line_names: Vec<String> = spec.lines.iter().map(|l| l.name.clone()).collect();
        let mut lines: Vec<LineRes> = Vec::with_capacity(spec.lines.len());
        let mut extra_lines: Vec<LineRes> = Vec::new();
        let mut extra_line_names: Vec<String> = Vec::new();
        let mut links: Vec<LinkRes> = Vec::new();
        let mut h_limit = f64::INFINITY;
        let line_gas = super::super::line_distributed::LineGas {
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
        for (group, l) in spec.lines.iter().enumerate() {
            let (from, to) = (idx(&l.from), idx(&l.to));
            let (d, len) = (l.diameter.value, l.length.value);
            let element = |from: usize, to: usize, l: f64, inlet: bool| LineRes {
                from,
                to,
                d,
                l,
                gain: 1.0,
                tau_scale: 1.0,
                group,
                inlet,
            };
            let mut push = |r: LineRes, name: String, first: bool| {
                if first {
                    lines.push(r);
                } else {
                    extra_lines.push(r);
                    extra_line_names.push(name);
                }
            };
            if let LineModel::Distributed { max_frequency } = &l.model {
                // Symmetric ladder (line_distributed.rs): ½ series, N × (node, series), the
                // last series element a half too; per main node its heat side nodes.
                let design = spec.distributed_design(l, max_frequency.value);
                let n = design.segments;
                let dx = len / n as f64;
                let vseg = line::volume(d, dx);
                let kappa = gas.kappa.value;
                let mut mains = Vec::with_capacity(n);
                for k in 1..=n {
                    node_fixed_volume.push(vseg / kappa);
                    node_chambers.push(Vec::new());
                    node_names.push(format!("{}#{k}", l.name));
                    let main = node_fixed_volume.len() - 1;
                    mains.push(main);
                    for (ti, t) in design.thermal.iter().enumerate() {
                        let v_side = vseg * (kappa - 1.0) * t.weight / kappa;
                        node_fixed_volume.push(v_side);
                        node_chambers.push(Vec::new());
                        node_names.push(format!("{}#{k}.heat{}", l.name, ti + 1));
                        links.push(LinkRes {
                            a: main,
                            b: node_fixed_volume.len() - 1,
                            v_side,
                            tau_factor: t.tau_factor,
                            d,
                        });
                    }
                }
                let mut first = true;
                for k in 0..=n {
                    let up = if k == 0 { from } else { mains[k - 1] };
                    let down = if k == n { to } else { mains[k] };
                    let seg = if k == 0 || k == n { 0.5 * dx } else { dx };
                    for (vi, t) in design.viscous.iter().enumerate() {
                        let mut r = element(up, down, seg, k == 0);
                        r.gain = t.weight;
                        r.tau_scale = 8.0 * t.tau_factor;
                        push(r, format!("{}#{}.f{}", l.name, k + 1, vi + 1), first);
                        first = false;
                    }
                }
                // RK4 sub-step bound (real-axis/imaginary-axis limits ≈ 2.8): the ladder's
                // highest acoustic mode ≈ 2.2·c/Δx, and the fastest friction/heat term at the
                // lowest pressure of the circuit, 1.4/τ (κ·the term's own rate, side node
                // included).
                let c = (kappa * rt).sqrt();
                let tau0 = super::super::line_distributed::viscous_tau0(d, p_lowest, &line_gas);
                let fastest = design
                    .viscous
                    .iter()
                    .map(|t| t.tau_factor * tau0)
                    .chain(
                        design
                            .thermal
                            .iter()
                            .map(|t| t.tau_factor * tau0 * gas.prandtl.value),
                    )
                    .fold(f64::INFINITY, f64::min);
                let lambda = (2.2 * c / dx).max(1.4 / fastest);
                h_limit = h_limit.min(2.0 / lambda);
                continue;
            }
            let n = l.segments.max(1);
            if n == 1 {
                let vol = line::volume(d, len);
                match l.lump {
                    LineLump::From => node_fixed_volume[from] += vol,
                    LineLump::To => node_fixed_volume[to] += vol,
                    LineLump::Split => {
                        node_fixed_volume[from] += 0.5 * vol;
                        node_fixed_volume[to] += 0.5 * vol;
                    }
                }
                push(element(from, to, len, true), String::new(), true);
                continue;
            }
            let seg = len / n as f64;
            let vol = line::volume(d, seg);
            let mut upstream = from;
            for k in 1..=n {
                let downstream = if k == n {
                    to
                } else {
                    node_fixed_volume.push(0.0);
                    node_chambers.push(Vec::new());
                    node_names.push(format!("{}#{k}", l.name));
                    node_fixed_volume.len() - 1
                };
                node_fixed_volume[downstream] += vol;
                push(
                    element(upstream, downstream, seg, k == 1),
                    format!("{}#{k}", l.name),
                    k == 1,
                );
                upstream = downstream;
            }
        }
        lines.extend(extra_lines);
        line_names.extend(extra_line_names);
        let valves: Vec<ValveRes> = spec
            .valves
            .iter()
            .map(|v| {
                let p_res = |name: &str| {
                    spec.reservoirs[spec.reservoir_index(name).unwrap_or(0)]
                        .pressure
                        .value
                };
                ValveRes {
                    port: idx(&v.port),
                    p_supply: p_res(&v.supply),
                    p_supply_nominal: p_res(&v.supply),
                    p_exhaust: p_res(&v.exhaust),
                    law: v.flow.flow_law(),
                    spool: v.spool.clone(),
                    null_offset: v.imperfections.null_offset.value,
                    underlap: v.imperfections.underlap.value,
                }
            })
            .collect();
        let sensors: Vec<SensorRes> = spec
            .sensors
            .iter()
            .map(|s| match &s.kind {
                SensorKind::Position { cylinder } => {
                    SensorRes::Position(spec.cylinder_index(cylinder).unwrap_or(0))
                }
                SensorKind::Pressure { node } => SensorRes::Pressure(idx(node)),
            })
            .collect();
        let mut controllers = Vec::new();
        for c in &spec.controllers {
            let s = |n: &str| spec.sensor_index(n).unwrap_or(0);
            let xm = s(&c.master_position);
            let valves_i = [
                spec.valve_index(&c.valves[0]).unwrap_or(0),
                spec.valve_index(&c.valves[1]).unwrap_or(0),
            ];
            let area = match (c.area, sensors[xm]) {
                (Some(a), _) => a,
                (None, SensorRes::Position(ci)) => cyl[ci].area,
                (None, SensorRes::Pressure(_)) => unreachable!("validated: position sensor"),
            };
            let v1 = &valves[valves_i[0]];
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
            controllers.push(ControllerRes {
                xm,
                xs: s(&c.slave_position),
                p: [s(&c.pressures[0]), s(&c.pressures[1])],
                valves: valves_i,
                kp: c.kp.value,
                ks: c.ks.value,
                area,
                p_eq,
                period: c.period.value,
                enabled: c.enabled,
            });
        }
        for (i, v) in node_fixed_volume.iter().enumerate() {
            if node_chambers[i].is_empty() && *v <= 0.0 {
                return Err(CircuitError::Inconsistent {
                    kind: "node",
                    element: node_names[i].clone(),
                    message: "has no volume: no chamber, no lumped line volume, no extra_volume"
                        .into(),
                });
            }
        }
        let faults = NetworkFaults::none(valves.len(), sensors.len());
        let p_ambient = spec
            .reservoirs
            .iter()
            .map(|r| r.pressure.value)
            .fold(f64::INFINITY, f64::min);
        // Thermal chambers (validated: one chamber per thermal node), in cylinder order.
        let tgas = super::super::thermal::ThermalGas {
            r: gas.r.value,
            kappa: gas.kappa.value,
            t_wall: gas.temperature.value,
        };
        let mut thermal = Vec::new();
        let mut node_thermal = vec![None; node_fixed_volume.len()];
        for (i, c) in spec.cylinders.iter().enumerate() {
            let Some(h) = c.thermal.heat_transfer() else {
                continue;
            };
            for (k, side) in [ChamberSide::One, ChamberSide::Two].into_iter().enumerate() {
                let node = cyl[i].node[k];
                node_thermal[node] = Some(thermal.len());
                thermal.push(ThermalRes {
                    node,
                    cyl: i,
                    side,
                    h,
                });
            }
            // RK4 sub-step bound: the wall relaxation at the dead volume and the lowest
            // pressure of the circuit (thermal.rs), kept below 2/rate.
            let rate = super::super::thermal::relaxation_rate(
                cyl[i].area,
                cyl[i].dead_volume,
                p_lowest,
                h,
                &tgas,
            );
            if rate > 0.0 {
                h_limit = h_limit.min(2.0 / rate);
            }
        }
        let any_leakage = valves
            .iter()
            .any(|v| v.null_offset != 0.0 || v.underlap != 0.0)
            || cyl
                .iter()
                .any(|c| c.leak_piston != 0.0 || c.leak_ambient != 0.0);
        Ok(Self {
            spec: spec.clone(),
            gas,
            rt,
            cyl,
            valves,
            lines,
            links,
            line_gas,
            thermal,
            node_thermal,
            tgas,
            sensors,
            controllers,
            node_fixed_volume,
            node_chambers,
            node_names,
            line_names,
            p_ambient: if p_ambient.is_finite() {
                p_ambient
            } else {
                101_325.0
            },
            any_leakage,
            h_max: h_limit.min(2.5e-4),
            faults,
        })
    }
}
