//! Fault modes: the checks of a scenario's `[[faults]]` and their switching during a run.

use super::{Fault, FaultKind, Scenario, ScenarioError, Simulation};
use crate::pneumatics::params::PRESSURE;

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
                if !bias.is_finite() {
                    return bad("bias", format!("{bias} is not finite"));
                }
            }
            FaultKind::SensorNoise { sensor, std, .. } => {
                known(
                    "sensor",
                    sensor,
                    c.sensors.iter().map(|s| s.name.as_str()).collect(),
                )?;
                if !(std.is_finite() && *std >= 0.0) {
                    return bad("std", format!("{std} must be finite and >= 0"));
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
    /// Switches the scenario's faults on and off for the step starting at `t` \[s\].
    pub(super) fn update_faults(&mut self, t: f64) {
        let faults = &self.scenario.config.faults;
        if faults.is_empty() {
            return;
        }
        let ch = &self.rig.channels[self.channel];
        let sys = &mut self.rig.system;
        for (i, fault) in faults.iter().enumerate() {
            let on = t >= fault.at - 1e-12 && t < fault.end() - 1e-12;
            if on == self.fault_active[i] {
                continue;
            }
            self.fault_active[i] = on;
            let net = &mut sys.network;
            match &fault.kind {
                FaultKind::ControllerFailure => {
                    if let Some(ci) = ch.controller {
                        net.set_controller_enabled(ci, !on);
                    }
                }
                FaultKind::SupplyLoss { pressure } => {
                    for v in ch.valves.iter().flatten() {
                        let p = pressure.unwrap_or(net.valve_exhaust(*v));
                        net.set_valve_supply(*v, on.then_some(p));
                    }
                }
                FaultKind::Leak {
                    conductance,
                    critical_ratio,
                    ..
                } => {
                    let n = self.fault_target[i];
                    if on {
                        let b = critical_ratio.unwrap_or(0.3);
                        let p_a = ch
                            .valves
                            .iter()
                            .flatten()
                            .next()
                            .map_or(101_325.0, |v| net.valve_exhaust(*v));
                        let law = crate::pneumatics::valve::FlowLaw::new(*conductance, b, 0.999);
                        net.faults.leaks.push(crate::pneumatics::fault::Leak {
                            node: n,
                            law,
                            p_ambient: p_a,
                        });
                    } else {
                        net.faults.leaks.retain(|l| l.node != n);
                    }
                }
                FaultKind::StuckSpool { position, .. } => {
                    let v = self.fault_target[i];
                    net.faults.stuck[v] = on;
                    sys.state.spools[v].v = 0.0;
                    if let (true, Some(x)) = (on, position) {
                        sys.state.spools[v].x = *x;
                    }
                }
                FaultKind::SensorBias { bias, .. } => {
                    net.faults.sensor_bias[self.fault_target[i]] = if on { *bias } else { 0.0 };
                }
                FaultKind::SensorNoise { std, seed, .. } => {
                    net.faults.sensor_noise[self.fault_target[i]] = if on { *std } else { 0.0 };
                    if on {
                        if let Some(s) = seed {
                            sys.state.rng = (*s).max(1);
                        }
                    }
                }
                FaultKind::SensorDropout { .. } => {
                    net.faults.sensor_dropout[self.fault_target[i]] = on;
                }
            }
        }
        self.faults_active = self.fault_active.iter().filter(|&&a| a).count();
    }
}
