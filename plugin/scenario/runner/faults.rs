//! Fault modes: the checks of a scenario's `[[faults]]` and their switching during a run.

use super::{Fault, FaultKind, Scenario, ScenarioError, Simulation};
use crate::pneumatics::circuit::SensorKind;
use crate::pneumatics::params::{Bound, MAX_PRESSURE, MAX_STROKE, PRESSURE};

impl Scenario {
    /// Checks `faults[i]`: its start and duration, then its kind's own keys.
    pub(super) fn check_fault(&self, i: usize, fault: &Fault) -> Result<(), ScenarioError> {
        let bad = |k: &str, m: String| {
            Err(ScenarioError::invalid(
                &self.file,
                &format!("faults[{i}].{k}"),
                m,
            ))
        };
        let (at, end) = (fault.at, fault.end());
        if !at.is_finite() {
            return bad("at", format!("{at} is not finite"));
        }
        // A fault starting before the run or at/after its end is not the fault written: it
        // never acts, or acts from t = 0 cut short.
        let run = self.config.duration;
        if !(0.0..run).contains(&at) {
            return bad(
                "at",
                format!(
                    "{at} s is outside the run [0, {run}) s: the fault would never act as written"
                ),
            );
        }
        if end.partial_cmp(&at) != Some(std::cmp::Ordering::Greater) {
            return bad("duration", "must be > 0".into());
        }
        self.check_fault_kind(i, &fault.kind)
    }

    /// The index of the element `faults[i]` acts on (a leak's node, a stuck spool's valve, a
    /// sensor fault's sensor; 0, unused, for the kinds without one). An unknown name, which
    /// [`Self::check_fault`] refuses at load, is an error here too, not a silent index 0.
    pub(super) fn fault_target(&self, i: usize, fault: &Fault) -> Result<usize, ScenarioError> {
        let c = &self.circuit;
        let (what, index) = match &fault.kind {
            FaultKind::Leak { node, .. } => ("node", c.node_index(node)),
            FaultKind::StuckSpool { valve, .. } => ("valve", c.valve_index(valve)),
            FaultKind::SensorBias { sensor, .. }
            | FaultKind::SensorNoise { sensor, .. }
            | FaultKind::SensorDropout { sensor } => ("sensor", c.sensor_index(sensor)),
            _ => return Ok(0),
        };
        index.ok_or_else(|| {
            ScenarioError::invalid(
                &self.file,
                &format!("faults[{i}].{what}"),
                format!("no such {what} in the circuit"),
            )
        })
    }

    /// Checks the keys of `faults[i]`'s kind `kind`: one match arm per kind, names against the
    /// circuit, values against their ranges.
    fn check_fault_kind(&self, i: usize, kind: &FaultKind) -> Result<(), ScenarioError> {
        let f = &self.file;
        let key = |k: &str| format!("faults[{i}].{k}");
        let bad = |k: &str, m: String| Err(ScenarioError::invalid(f, &key(k), m));
        let c = &self.circuit;
        let known = |what: &str, name: &str, names: Vec<&str>| -> Result<(), ScenarioError> {
            if names.contains(&name) {
                Ok(())
            } else {
                Err(ScenarioError::invalid(
                    f,
                    &key(what),
                    format!(
                        "no {what} `{name}` in the circuit (known: {})",
                        names.join(", ")
                    ),
                ))
            }
        };
        match kind {
            FaultKind::ControllerFailure => {
                if self.channel_spec()?.controller.is_none() {
                    return bad("kind", "the channel has no controller".into());
                }
            }
            FaultKind::SupplyLoss { pressure } => {
                if let Some(p) = pressure {
                    self.check_supply_loss(i, *p)?;
                }
            }
            FaultKind::Leak {
                node,
                conductance,
                critical_ratio,
            } => {
                known(
                    "node",
                    node,
                    c.nodes.iter().map(|n| n.name.as_str()).collect(),
                )?;
                if !(conductance.is_finite() && *conductance > 0.0 && *conductance < 1e-6) {
                    return bad(
                        "conductance",
                        format!("{conductance} m³/(Pa·s) must be in (0, 1e-6)"),
                    );
                }
                if let Some(b) = critical_ratio {
                    if !(b.is_finite() && *b >= 0.0 && *b < 1.0) {
                        return bad("critical_ratio", format!("{b} must be in [0, 1)"));
                    }
                }
            }
            FaultKind::StuckSpool { valve, position } => {
                known(
                    "valve",
                    valve,
                    c.valves.iter().map(|v| v.name.as_str()).collect(),
                )?;
                if let Some(x) = position {
                    if !(x.is_finite() && (-1.0..=1.0).contains(x)) {
                        return bad("position", format!("{x} must be in [-1, 1]"));
                    }
                }
            }
            FaultKind::SensorBias { sensor, bias } => {
                known(
                    "sensor",
                    sensor,
                    c.sensors.iter().map(|s| s.name.as_str()).collect(),
                )?;
                let (limit, what) = self.sensor_range(sensor);
                if !Bound::Closed(-limit, limit).admits(*bias) {
                    return bad(
                        "bias",
                        format!("{bias:e} must be in [-{limit:e}, {limit:e}] ({what})"),
                    );
                }
            }
            FaultKind::SensorNoise { sensor, std, .. } => {
                known(
                    "sensor",
                    sensor,
                    c.sensors.iter().map(|s| s.name.as_str()).collect(),
                )?;
                let (limit, what) = self.sensor_range(sensor);
                if !Bound::Closed(0.0, limit).admits(*std) {
                    return bad("std", format!("{std:e} must be in [0, {limit:e}] ({what})"));
                }
            }
            FaultKind::SensorDropout { sensor } => {
                known(
                    "sensor",
                    sensor,
                    c.sensors.iter().map(|s| s.name.as_str()).collect(),
                )?;
            }
        }
        Ok(())
    }
}

impl Scenario {
    /// The largest bias or noise standard deviation of sensor `name` (known to exist), in its
    /// unit, with the reason in words: a position sensor's stroke \[m\] (an error larger than
    /// the range it measures puts every reading outside that range), a pressure sensor's
    /// [`MAX_PRESSURE`] \[Pa\] (the largest absolute pressure any parameter may have).
    fn sensor_range(&self, name: &str) -> (f64, String) {
        let c = &self.circuit;
        let kind = c.sensors.iter().find(|s| s.name == name).map(|s| &s.kind);
        match kind {
            Some(SensorKind::Position { cylinder }) => {
                let stroke = c.cylinders.iter().find(|y| &y.name == cylinder);
                let stroke = stroke.map_or(MAX_STROKE, |y| y.stroke.value);
                (stroke, format!("m: the stroke of cylinder `{cylinder}`"))
            }
            _ => (
                MAX_PRESSURE,
                "Pa: the largest absolute pressure, MAX_PRESSURE".into(),
            ),
        }
    }

    /// A supply-loss fault's remaining pressure `p` \[Pa abs\] (`faults[i].pressure`): an
    /// absolute pressure within the parameters' bound, and for every valve of the circuit
    /// within [`CircuitSpec::supply_range`](crate::pneumatics::CircuitSpec::supply_range):
    /// not above the supply it replaces (a loss), not below the exhaust (a vented line
    /// at the most; below it the "supply" would be a vacuum pump).
    fn check_supply_loss(&self, i: usize, p: f64) -> Result<(), ScenarioError> {
        let bad = |m: String| {
            Err(ScenarioError::invalid(
                &self.file,
                &format!("faults[{i}].pressure"),
                m,
            ))
        };
        if !PRESSURE.admits(p) {
            return bad(format!("{p} Pa must be {}", PRESSURE.describe()));
        }
        for va in &self.circuit.valves {
            let Some((lo, hi)) = self.circuit.supply_range(&va.name) else {
                continue;
            };
            if !(lo..=hi).contains(&p) {
                return bad(format!(
                    "{p} Pa is outside valve `{}`'s range [{lo}, {hi}] Pa: a supply loss \
                     lowers the supply `{}` ({hi} Pa) at most to the exhaust `{}` ({lo} Pa)",
                    va.name, va.supply, va.exhaust
                ));
            }
        }
        Ok(())
    }
}

impl Simulation {
    /// Switches the scenario's faults on and off for the step starting at `t` \[s\]. An
    /// instance that switches applies its one-off action (a stuck spool's position, a noise
    /// seed), then the state of its kind and target is recomposed from every active instance
    /// ([`Simulation::compose_faults`]), so overlapping instances stack instead of one's end
    /// switching the others off.
    pub(super) fn update_faults(&mut self, t: f64) {
        if self.scenario.config.faults.is_empty() {
            return;
        }
        for i in 0..self.scenario.config.faults.len() {
            let fault = &self.scenario.config.faults[i];
            let on = t >= fault.at - 1e-12 && t < fault.end() - 1e-12;
            if on == self.fault_active[i] {
                continue;
            }
            self.fault_active[i] = on;
            self.fault_edge(i, on);
            self.compose_faults(i);
        }
        self.faults_active = self.fault_active.iter().filter(|&&a| a).count();
    }

    /// The one-off action of fault `i` switching `on` (or off), before its kind is recomposed:
    /// a stuck spool stops (velocity 0) and, starting while the spool is not already stuck,
    /// jumps to its `position`; a noise fault with a `seed` reseeds the generator at its start.
    fn fault_edge(&mut self, i: usize, on: bool) {
        let sys = &mut self.rig.system;
        let target = self.fault_target[i];
        match &self.scenario.config.faults[i].kind {
            FaultKind::StuckSpool { position, .. } => {
                let already = sys.network.faults.stuck[target];
                sys.state.spools[target].v = 0.0;
                if let (true, false, Some(x)) = (on, already, position) {
                    sys.state.spools[target].x = *x;
                }
            }
            FaultKind::SensorNoise { seed: Some(s), .. } if on => {
                sys.state.rng = (*s).max(1);
            }
            _ => {}
        }
    }

    /// Sets the network's state for fault `i`'s kind and target from every active instance of
    /// that kind and target (`pneumatics::fault`, "Overlapping faults"): a controller failure,
    /// stuck spool or sensor dropout acts while any instance is active; supply losses give the
    /// lowest of their pressures; leaks on one node with one critical ratio add their
    /// conductances (one orifice of the sum), other leaks act side by side; biases add; noise
    /// standard deviations add in quadrature (independent noises).
    fn compose_faults(&mut self, i: usize) {
        let faults = &self.scenario.config.faults;
        let target = self.fault_target[i];
        let kind = &faults[i].kind;
        // The active instances of fault i's kind on its target.
        let active: Vec<&FaultKind> = faults
            .iter()
            .enumerate()
            .filter(|&(j, f)| {
                self.fault_active[j]
                    && std::mem::discriminant(&f.kind) == std::mem::discriminant(kind)
                    && (self.fault_target[j] == target || matches!(kind, FaultKind::Leak { .. }))
            })
            .map(|(_, f)| &f.kind)
            .collect();
        let ch = &self.rig.channels[self.channel];
        let net = &mut self.rig.system.network;
        match kind {
            FaultKind::ControllerFailure => {
                if let Some(ci) = ch.controller {
                    net.set_controller_enabled(ci, active.is_empty());
                }
            }
            FaultKind::SupplyLoss { .. } => {
                for v in ch.valves.iter().flatten() {
                    let exhaust = net.valve_exhaust(*v);
                    let p = active
                        .iter()
                        .filter_map(|k| match k {
                            FaultKind::SupplyLoss { pressure } => Some(pressure.unwrap_or(exhaust)),
                            _ => None,
                        })
                        .reduce(f64::min);
                    net.set_valve_supply(*v, p);
                }
            }
            FaultKind::Leak { .. } => {
                let p_a = ch
                    .valves
                    .iter()
                    .flatten()
                    .next()
                    .map_or(101_325.0, |v| net.valve_exhaust(*v));
                net.faults.leaks =
                    composed_leaks(faults, &self.fault_active, &self.fault_target, p_a);
            }
            FaultKind::StuckSpool { .. } => net.faults.stuck[target] = !active.is_empty(),
            FaultKind::SensorBias { .. } => {
                net.faults.sensor_bias[target] = active
                    .iter()
                    .filter_map(|k| match k {
                        FaultKind::SensorBias { bias, .. } => Some(*bias),
                        _ => None,
                    })
                    .reduce(|a, b| a + b)
                    .unwrap_or(0.0);
            }
            FaultKind::SensorNoise { .. } => {
                let stds: Vec<f64> = active
                    .iter()
                    .filter_map(|k| match k {
                        FaultKind::SensorNoise { std, .. } => Some(*std),
                        _ => None,
                    })
                    .collect();
                net.faults.sensor_noise[target] = match stds[..] {
                    [] => 0.0,
                    [s] => s,
                    _ => stds.iter().map(|s| s * s).sum::<f64>().sqrt(),
                };
            }
            FaultKind::SensorDropout { .. } => {
                net.faults.sensor_dropout[target] = !active.is_empty();
            }
        }
    }
}

/// The leak orifices of the active (`active[j]`) leak faults, on nodes `target[j]`, to ambient
/// `p_a` \[Pa\]: one per node and critical ratio, of the summed conductance, in the order of
/// their first fault.
fn composed_leaks(
    faults: &[Fault],
    active: &[bool],
    target: &[usize],
    p_a: f64,
) -> Vec<crate::pneumatics::fault::Leak> {
    // (node, critical ratio, summed conductance)
    let mut sums: Vec<(usize, f64, f64)> = Vec::new();
    for (j, f) in faults.iter().enumerate() {
        let FaultKind::Leak {
            conductance,
            critical_ratio,
            ..
        } = &f.kind
        else {
            continue;
        };
        if !active[j] {
            continue;
        }
        let (node, b) = (target[j], critical_ratio.unwrap_or(0.3));
        match sums
            .iter_mut()
            .find(|(n, c, _)| *n == node && c.to_bits() == b.to_bits())
        {
            Some(s) => s.2 += conductance,
            None => sums.push((node, b, *conductance)),
        }
    }
    sums.into_iter()
        .map(|(node, b, c)| crate::pneumatics::fault::Leak {
            node,
            law: crate::pneumatics::valve::FlowLaw::new(c, b, 0.999),
            p_ambient: p_a,
        })
        .collect()
}
