//! The headless scenario runner: builds the Rapier world, the rig, the obstacles and the
//! operator from a [`Scenario`], steps them, and records a [`TraceRow`] per output period.
//!
//! Per physics step `Δt`:
//! 1. [`PneumaticSystem::pre_step`] (explicit pressure forces, implicit gas spring);
//! 2. the operator's force on the master rod (hand spring–damper or direct rod force), explicit;
//! 3. Rapier's step;
//! 4. [`PneumaticSystem::post_step`] (network integrated along the piston path), the
//!    force-driven hand mass advanced along the master's path, and the end effector's contact
//!    force read from the contact impulses ([`crate::coupling::contact`]).

use super::config::{Drive, Fault, Obstacle, ScenarioConfig, SlaveMode};
use super::error::ScenarioError;
use super::trace::TraceRow;
use crate::coupling::PneumaticSystem;
use crate::pneumatics::params::{ParamLister, ParamRow, ParamSetter, ParamVisitor, Source};
use crate::pneumatics::{CircuitSpec, HandParams};
use crate::rig::build::{build_rig, ChannelInstance, RigInstance};
use crate::rig::urdf::{load_rig_file, load_rig_str, RigDescription, DEFAULT_RIG_URDF};
use rapier3d::prelude::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Largest scenario file read \[bytes\] (16 MiB; a scenario is a few kilobytes).
pub const MAX_SCENARIO_FILE_BYTES: u64 = 16 << 20;

/// The default scenario (5 m rig, slave pushed against a wall), embedded.
pub const DEFAULT_SCENARIO_TOML: &str = include_str!("../../assets/scenarios/wall_5m.toml");

/// Smallest accepted `pneumatic_substep` \[s\]: 1 µs, 250 times below the default 0.25 ms and
/// far below the 0.05 ms at which the accuracy study finds no further change
/// (`docs/performance.md`). A smaller bound only multiplies the RK4 sub-steps per physics step
/// (1e-300 s would make the first step never return).
pub const MIN_PNEUMATIC_SUBSTEP: f64 = 1e-6;

/// A loaded scenario: configuration, rig and resolved parameters.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// File label used in errors and reports.
    pub file: String,
    /// Parsed configuration.
    pub config: ScenarioConfig,
    /// The rig description (circuit *before* overrides).
    pub rig: RigDescription,
    /// The circuit with the scenario's overrides applied.
    pub circuit: CircuitSpec,
    /// Hand parameters with overrides applied.
    pub hand: HandParams,
}

fn default_hand() -> HandParams {
    let p = crate::pneumatics::params::fpmc2013();
    HandParams {
        mass: p.hand_mass.0,
        damping: p.hand_damping.0,
        stiffness: p.hand_stiffness.0,
        sources: [p.hand_mass.1, p.hand_damping.1, p.hand_stiffness.1],
    }
}

impl Scenario {
    /// Visits every model parameter: the circuit's, then the hand's.
    pub fn visit_params(&mut self, v: &mut dyn ParamVisitor) {
        self.circuit.visit_params(v);
        self.hand.visit_params(v);
    }

    /// Sets every parameter matching the dotted `pattern` (`*` matches one name segment) to
    /// `value` (SI) with `source`; returns how many were set (0: the pattern matches nothing).
    /// Bounds are not checked here: see [`Self::check_parameters`].
    pub fn set_parameter(&mut self, pattern: &str, value: f64, source: Source) -> usize {
        let mut setter = ParamSetter {
            pattern,
            value,
            source,
            hits: 0,
        };
        self.visit_params(&mut setter);
        setter.hits
    }

    /// Checks the circuit's consistency rules and every parameter's bound.
    pub fn check_parameters(&self) -> Result<(), ScenarioError> {
        let f = &self.file;
        self.circuit
            .validate()
            .map_err(|e| ScenarioError::invalid(f, "parameters", e.to_string()))?;
        let mut checker = crate::pneumatics::params::BoundChecker::default();
        self.clone().visit_params(&mut checker);
        if let Some(e) = checker.first_error {
            return Err(ScenarioError::invalid(f, "parameters", e.to_string()));
        }
        Ok(())
    }

    /// Loads a scenario file; a relative rig path is resolved against the file's folder.
    pub fn from_file(path: &Path) -> Result<Self, ScenarioError> {
        use std::io::Read;
        let file = path.display().to_string();
        let io = |message: String| ScenarioError::Io {
            file: file.clone(),
            message,
        };
        // Only regular files, and at most MAX_SCENARIO_FILE_BYTES: a device such as /dev/zero
        // would otherwise be read forever.
        let meta = std::fs::metadata(path).map_err(|e| io(e.to_string()))?;
        if !meta.is_file() {
            return Err(io("not a regular file".into()));
        }
        let mut text = String::new();
        std::fs::File::open(path)
            .and_then(|f| {
                f.take(MAX_SCENARIO_FILE_BYTES + 1)
                    .read_to_string(&mut text)
            })
            .map_err(|e| io(e.to_string()))?;
        if text.len() as u64 > MAX_SCENARIO_FILE_BYTES {
            return Err(io(format!(
                "larger than the {MAX_SCENARIO_FILE_BYTES}-byte limit"
            )));
        }
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::from_str(&text, &file, &base)
    }

    /// The embedded default scenario on the embedded default rig.
    pub fn default_wall() -> Result<Self, ScenarioError> {
        let text = DEFAULT_SCENARIO_TOML.replace(
            "rig = \"../../urdf/teleop_5m.urdf\"",
            "rig = \"builtin:teleop_5m\"",
        );
        Self::from_str(&text, "builtin:wall_5m.toml", Path::new("."))
    }

    /// Parses scenario text. `base` resolves a relative rig path.
    pub fn from_str(text: &str, file: &str, base: &Path) -> Result<Self, ScenarioError> {
        let config: ScenarioConfig = toml::from_str(text).map_err(|e| ScenarioError::Toml {
            file: file.to_string(),
            message: e.to_string(),
        })?;
        let rig = if let Some(name) = config.rig.strip_prefix("builtin:") {
            match name {
                "teleop_5m" => load_rig_str(DEFAULT_RIG_URDF, "builtin:teleop_5m.urdf")?,
                other => {
                    return Err(ScenarioError::invalid(
                        file,
                        "rig",
                        format!("unknown builtin rig `{other}` (known: teleop_5m)"),
                    ))
                }
            }
        } else {
            let p: PathBuf = base.join(&config.rig);
            load_rig_file(&p)?
        };
        let mut s = Self {
            file: file.to_string(),
            circuit: rig.circuit.clone(),
            rig,
            config,
            hand: default_hand(),
        };
        s.apply_overrides()?;
        s.check()?;
        Ok(s)
    }

    fn channel_spec(&self) -> Result<&crate::rig::urdf::ChannelSpec, ScenarioError> {
        match &self.config.channel {
            Some(n) => self
                .rig
                .channels
                .iter()
                .find(|c| &c.name == n)
                .ok_or_else(|| {
                    ScenarioError::invalid(
                        &self.file,
                        "channel",
                        format!("rig has no channel `{n}`"),
                    )
                }),
            None => self.rig.channels.first().ok_or_else(|| {
                ScenarioError::invalid(&self.file, "channel", "rig declares no channel".into())
            }),
        }
    }

    fn apply_overrides(&mut self) -> Result<(), ScenarioError> {
        let file = self.file.clone();
        let overrides = self.config.parameters.clone();
        for (name, value) in &overrides {
            if self.set_parameter(name, *value, Source::Scenario(file.clone())) == 0 {
                return Err(ScenarioError::invalid(
                    &file,
                    &format!("parameters.\"{name}\""),
                    "matches no model parameter (see `pneumatic-teleop params`)".into(),
                ));
            }
        }
        // Controller section: the channel's controller.
        let ctrl_name = self.channel_spec()?.controller.clone();
        let c = &self.config.controller;
        let any = c.enabled.is_some()
            || c.kp_v_per_pa.is_some()
            || c.ks_n_per_m.is_some()
            || c.period_s.is_some();
        if let Some(cn) = ctrl_name {
            if let Some(ctrl) = self.circuit.controllers.iter_mut().find(|x| x.name == cn) {
                let src = Source::Scenario(file.clone());
                if let Some(e) = c.enabled {
                    ctrl.enabled = e;
                }
                if let Some(v) = c.kp_v_per_pa {
                    ctrl.kp = v;
                    ctrl.sources[0] = src.clone();
                }
                if let Some(v) = c.ks_n_per_m {
                    ctrl.ks = v;
                    ctrl.sources[1] = src.clone();
                }
                if let Some(v) = c.period_s {
                    ctrl.period = v;
                    ctrl.sources[2] = src;
                }
            }
        } else if any {
            return Err(ScenarioError::invalid(
                &file,
                "controller",
                "the rig's channel has no controller".into(),
            ));
        }
        Ok(())
    }

    fn check(&self) -> Result<(), ScenarioError> {
        let f = &self.file;
        let c = &self.config;
        let pos = |key: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ScenarioError::invalid(
                    f,
                    key,
                    format!("{v} must be finite and > 0"),
                ))
            }
        };
        pos("duration", c.duration)?;
        pos("physics_step", c.physics_step)?;
        if c.duration / c.physics_step > 1e8 {
            return Err(ScenarioError::invalid(
                f,
                "duration",
                "more than 1e8 physics steps".into(),
            ));
        }
        if let Some(v) = c.output_period {
            pos("output_period", v)?;
        }
        if let Some(v) = c.pneumatic_substep {
            pos("pneumatic_substep", v)?;
            if v < MIN_PNEUMATIC_SUBSTEP {
                return Err(ScenarioError::invalid(
                    f,
                    "pneumatic_substep",
                    format!(
                        "{v} s is below the {MIN_PNEUMATIC_SUBSTEP:e} s minimum (it would split \
                         every physics step into more than {:.0e} RK4 sub-steps)",
                        c.physics_step / v
                    ),
                ));
            }
        }
        if let Some(v) = c.contact_frequency {
            pos("contact_frequency", v)?;
        }
        if let Some(v) = c.contact_damping_ratio {
            pos("contact_damping_ratio", v)?;
        }
        if let Some(v) = c.controller.switch_off_at_s {
            if !v.is_finite() {
                return Err(ScenarioError::invalid(
                    f,
                    "controller.switch_off_at_s",
                    format!("{v} is not finite"),
                ));
            }
        }
        if c.solver_iterations == Some(0) {
            return Err(ScenarioError::invalid(
                f,
                "solver_iterations",
                "must be >= 1".into(),
            ));
        }
        let profiles = [
            ("profile", Some(&c.operator.profile)),
            ("disturbance", c.operator.disturbance.as_ref()),
        ];
        for (name, p) in profiles {
            if let Some(p) = p {
                p.check().map_err(|(k, m)| {
                    ScenarioError::invalid(f, &format!("operator.{name}.{k}"), m)
                })?;
            }
        }
        for (i, o) in c.slave.obstacles.iter().enumerate() {
            let key = |k: &str| format!("slave.obstacles[{i}].{k}");
            // One check for every obstacle field, using the parameters' shared bounds.
            use crate::pneumatics::params::Bound;
            let check = |k: &str, v: f64, b: Bound| {
                if b.admits(v) {
                    Ok(())
                } else {
                    Err(ScenarioError::invalid(
                        f,
                        &key(k),
                        format!("{v} must be {}", b.describe()),
                    ))
                }
            };
            let finite = Bound::Open(f64::NEG_INFINITY, f64::INFINITY);
            let fin = |k: &str, v: f64| check(k, v, finite);
            let posv = |k: &str, v: f64| check(k, v, Bound::Positive);
            let nonneg = |k: &str, v: f64| check(k, v, Bound::NonNegative);
            match o {
                Obstacle::Wall { position } => fin("position", *position)?,
                Obstacle::Box {
                    position,
                    mass,
                    friction,
                    size,
                } => {
                    fin("position", *position)?;
                    posv("mass", *mass)?;
                    nonneg("friction", *friction)?;
                    if let Some(s) = size {
                        posv("size", *s)?;
                    }
                }
                Obstacle::SpringPlate {
                    position,
                    stiffness,
                    damping,
                    mass,
                } => {
                    fin("position", *position)?;
                    posv("stiffness", *stiffness)?;
                    nonneg("damping", *damping)?;
                    if let Some(m) = mass {
                        posv("mass", *m)?;
                    }
                }
            }
        }
        for (i, fault) in c.faults.iter().enumerate() {
            self.check_fault(i, fault)?;
        }
        if c.slave.mode != SlaveMode::Obstacles && !c.slave.obstacles.is_empty() {
            return Err(ScenarioError::invalid(
                f,
                "slave.obstacles",
                "obstacles need slave.mode = \"obstacles\"".into(),
            ));
        }
        let ch = self.channel_spec()?;
        self.check_parameters()?;
        // Initial cylinder coordinates must lie on the stroke (after overrides). Checked here so
        // that the error names the scenario key, not the rig file at build time.
        for (key, value, cylinder) in [
            ("initial_master", c.initial_master, &ch.master),
            ("initial_slave", c.initial_slave, &ch.slave),
        ] {
            let Some(x) = value else { continue };
            let Some(stroke) = self
                .circuit
                .cylinders
                .iter()
                .find(|cy| &cy.name == cylinder)
                .map(|cy| cy.stroke)
            else {
                continue;
            };
            if !(x.is_finite() && (0.0..=stroke).contains(&x)) {
                return Err(ScenarioError::invalid(
                    f,
                    key,
                    format!("{x} m is outside cylinder `{cylinder}`'s stroke [0, {stroke}] m"),
                ));
            }
        }
        Ok(())
    }

    fn check_fault(&self, i: usize, fault: &Fault) -> Result<(), ScenarioError> {
        let f = &self.file;
        let key = |k: &str| format!("faults[{i}].{k}");
        let bad = |k: &str, m: String| Err(ScenarioError::invalid(f, &key(k), m));
        let (_, _, at, end) = fault.span();
        if !at.is_finite() {
            return bad("at", format!("{at} is not finite"));
        }
        if end.partial_cmp(&at) != Some(std::cmp::Ordering::Greater) {
            return bad("duration", "must be > 0".into());
        }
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
        match fault {
            Fault::ControllerFailure { .. } => {
                if self.channel_spec()?.controller.is_none() {
                    return bad("kind", "the channel has no controller".into());
                }
            }
            Fault::SupplyLoss { pressure, .. } => {
                if let Some(p) = pressure {
                    if !(p.is_finite() && *p > 0.0) {
                        return bad("pressure", format!("{p} Pa must be finite and > 0"));
                    }
                }
            }
            Fault::Leak {
                node,
                conductance,
                critical_ratio,
                ..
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
            Fault::StuckSpool {
                valve, position, ..
            } => {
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
            Fault::SensorBias { sensor, bias, .. } => {
                known(
                    "sensor",
                    sensor,
                    c.sensors.iter().map(|s| s.name.as_str()).collect(),
                )?;
                if !bias.is_finite() {
                    return bad("bias", format!("{bias} is not finite"));
                }
            }
            Fault::SensorNoise { sensor, std, .. } => {
                known(
                    "sensor",
                    sensor,
                    c.sensors.iter().map(|s| s.name.as_str()).collect(),
                )?;
                if !(std.is_finite() && *std >= 0.0) {
                    return bad("std", format!("{std} must be finite and >= 0"));
                }
            }
            Fault::SensorDropout { sensor, .. } => {
                known(
                    "sensor",
                    sensor,
                    c.sensors.iter().map(|s| s.name.as_str()).collect(),
                )?;
            }
        }
        Ok(())
    }

    /// Every resolved parameter (circuit and hand) with its unit and source.
    pub fn param_rows(&self) -> Vec<ParamRow> {
        let mut lister = ParamLister::default();
        self.clone().visit_params(&mut lister);
        let mut rows = lister.rows;
        // Derived values the solver uses: bias pressures (eq. 17) and rigid-body masses.
        if let Ok(net) = crate::pneumatics::Network::new(&self.circuit) {
            for (c, r) in self.circuit.controllers.iter().zip(net.controllers()) {
                if c.p_eq.is_none() {
                    rows.push(ParamRow {
                        name: format!("controller.{}.p_eq", c.name),
                        value: r.p_eq,
                        unit: "Pa",
                        source: Source::Derived("paper eq. 17 from valve 1, supply and exhaust")
                            .to_string(),
                    });
                }
            }
        }
        for l in &self.rig.links {
            if let Some(m) = l.mass {
                rows.push(ParamRow {
                    name: format!("link.{}.mass", l.name),
                    value: m,
                    unit: "kg",
                    source: Source::Rig(format!(
                        "{}: <link name=\"{}\"> inertial mass",
                        self.rig.file, l.name
                    ))
                    .to_string(),
                });
            }
        }
        rows
    }
}

/// What the slave end effector touches, as built.
#[derive(Clone, Debug, Default)]
struct Built {
    bodies: Vec<RigidBodyHandle>,
}

/// Collision groups: obstacles interact only with the end effector (and the floor with boxes).
const G_RIG: Group = Group::GROUP_1;
const G_OBSTACLE: Group = Group::GROUP_2;
const G_FLOOR: Group = Group::GROUP_3;

/// A running simulation.
pub struct Simulation {
    /// The Rapier world.
    pub world: PhysicsWorld,
    /// The rig in it.
    pub rig: RigInstance,
    /// Index of the channel being driven.
    pub channel: usize,
    /// The scenario.
    pub scenario: Scenario,
    /// Simulated time \[s\].
    pub time: f64,
    /// Steps taken.
    pub steps: u64,
    hand_x: f64,
    hand_v: f64,
    x_m_initial: f64,
    last_hand_force: f64,
    last_hand_pos: f64,
    controller_switched: bool,
    _built: Built,
    fault_active: Vec<bool>,
    fault_target: Vec<usize>,
    faults_active: usize,
}

impl Simulation {
    /// Builds the world for `scenario`.
    pub fn new(scenario: &Scenario) -> Result<Self, ScenarioError> {
        let cfg = &scenario.config;
        let f = &scenario.file;
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -9.81);
        world.integration_parameters.dt = cfg.physics_step as Real;
        if let Some(n) = cfg.solver_iterations {
            world.integration_parameters.num_solver_iterations = n;
        }
        let ip = &mut world.integration_parameters;
        if let Some(f) = cfg.contact_frequency {
            ip.contact_softness.natural_frequency = f as Real;
            ip.static_contact_softness.natural_frequency = f as Real;
        }
        if let Some(z) = cfg.contact_damping_ratio {
            ip.contact_softness.damping_ratio = z as Real;
            ip.static_contact_softness.damping_ratio = z as Real;
        }
        let ch = scenario.channel_spec()?.clone();
        let mut initial = HashMap::new();
        if let Some(x) = cfg.initial_master {
            initial.insert(ch.master.clone(), x);
        }
        if let Some(x) = cfg.initial_slave {
            initial.insert(ch.slave.clone(), x);
        }
        let mut rig = build_rig(
            &scenario.rig,
            &scenario.circuit,
            cfg.joints,
            &initial,
            &mut world.bodies,
            &mut world.colliders,
            &mut world.impulse_joints,
            &mut world.multibody_joints,
        )?;
        if let Some(h) = cfg.pneumatic_substep {
            rig.system.network.h_max = h;
        }
        rig.system.scheme = cfg.coupling.scheme();
        let channel = rig
            .channels
            .iter()
            .position(|c| c.name == ch.name)
            .unwrap_or(0);
        let chi = rig.channels[channel].clone();
        // Rig colliders: group 1; end effector: groups 1 and 2 (touches obstacles).
        for (link, cols) in &rig.colliders {
            let ee = *link == ch.end_effector;
            for c in cols {
                if let Some(co) = world.colliders.get_mut(*c) {
                    let m = if ee { G_RIG | G_OBSTACLE } else { G_RIG };
                    co.set_collision_groups(InteractionGroups::new(
                        m,
                        Group::ALL,
                        InteractionTestMode::And,
                    ));
                }
            }
        }
        let x_m0 = rig.system.positions()[chi.master];
        let x_s0 = rig.system.positions()[chi.slave];
        let built = build_obstacles(scenario, &mut world, &rig, &chi, x_s0)
            .map_err(|m| ScenarioError::invalid(f, "slave", m))?;
        // Initial hand at the master.
        Ok(Self {
            world,
            rig,
            channel,
            scenario: scenario.clone(),
            time: 0.0,
            steps: 0,
            hand_x: x_m0,
            hand_v: 0.0,
            x_m_initial: x_m0,
            last_hand_force: 0.0,
            last_hand_pos: x_m0,
            controller_switched: false,
            _built: built,
            fault_active: vec![false; cfg.faults.len()],
            fault_target: cfg
                .faults
                .iter()
                .map(|fault| {
                    let c = &scenario.circuit;
                    match fault {
                        Fault::Leak { node, .. } => c.node_index(node),
                        Fault::StuckSpool { valve, .. } => c.valve_index(valve),
                        Fault::SensorBias { sensor, .. }
                        | Fault::SensorNoise { sensor, .. }
                        | Fault::SensorDropout { sensor, .. } => c.sensor_index(sensor),
                        _ => Some(0),
                    }
                    .unwrap_or(0)
                })
                .collect(),
            faults_active: 0,
        })
    }

    /// Dynamic or fixed bodies created for the slave's obstacles, in scenario order (held mode:
    /// the two vise walls; a box or plate: its moving body).
    pub fn obstacle_bodies(&self) -> &[RigidBodyHandle] {
        &self._built.bodies
    }

    /// The coupled pneumatic system.
    pub fn system(&self) -> &PneumaticSystem {
        &self.rig.system
    }

    /// The driven channel.
    pub fn channel(&self) -> &ChannelInstance {
        &self.rig.channels[self.channel]
    }

    /// Advances one physics step and returns the state at its end.
    pub fn step(&mut self) -> TraceRow {
        let cfg = &self.scenario.config;
        let dt = cfg.physics_step;
        let t = self.time;
        // Indices only (no clone of the channel: the steady loop must not allocate).
        let (ch_master, ch_controller) = {
            let c = &self.rig.channels[self.channel];
            (c.master, c.controller)
        };
        if let (Some(ts), Some(ci)) = (cfg.controller.switch_off_at_s, ch_controller) {
            if !self.controller_switched && t >= ts - 1e-12 {
                self.rig.system.network.set_controller_enabled(ci, false);
                self.controller_switched = true;
            }
        }
        self.update_faults(t);
        let cfg = &self.scenario.config;
        let w = &mut self.world;
        self.rig.system.pre_step(
            &w.integration_parameters,
            &mut w.bodies,
            &mut w.impulse_joints,
            &mut w.multibody_joints,
        );
        // Operator loads at the scheme's kick time, with the rod at the step's start; their
        // dependence on the rod's motion is handed to the implicit joint spring.
        let tk = t + self.rig.system.kick_time();
        let sm = self.rig.system.start[ch_master];
        let x_m = sm.q - self.rig.system.generators[ch_master].q_min;
        // The rod at the kick time, where the explicit hand force is evaluated.
        let (x_mk, v_mk) = self.rig.system.kick_state(ch_master);
        let hand = &self.scenario.hand;
        // The drive's value at time `ta` with the rod at the step's start.
        let load_at = |ta: f64, hand_x: f64, hand_v: f64| -> f64 {
            match cfg.operator.drive {
                Drive::HandPosition => {
                    let (xh, vh) = cfg.operator.profile.eval(ta, self.x_m_initial);
                    hand.force_on_master(xh, vh, x_mk, v_mk)
                }
                Drive::HandForce => hand.force_on_master(hand_x, hand_v, x_mk, v_mk),
                Drive::RodForce => cfg.operator.profile.eval(ta, 0.0).0,
            }
        };
        let mut f_load = match cfg.operator.drive {
            Drive::HandPosition => load_at(tk, 0.0, 0.0),
            Drive::HandForce => {
                // The hand's state predicted to the kick time (its own acceleration).
                let dtk = tk - t;
                let f_h = cfg.operator.profile.eval(t, 0.0).0;
                let a_h = hand.acceleration(f_h, self.hand_x, self.hand_v, x_m, sm.q_dot);
                let xh = self.hand_x + dtk * self.hand_v + 0.5 * dtk * dtk * a_h;
                let vh = self.hand_v + dtk * a_h;
                load_at(tk, xh, vh)
            }
            Drive::RodForce => load_at(tk, 0.0, 0.0),
        };
        // A drive that starts or steps at t (the hand's state is continuous).
        let eps = 1e-9 * t.abs().max(1.0);
        let mut jump =
            load_at(t + eps, self.hand_x, self.hand_v) - load_at(t - eps, self.hand_x, self.hand_v);
        if let Some(p) = cfg.operator.disturbance.as_ref() {
            f_load += p.eval(tk, 0.0).0;
            jump += p.eval(t + eps, 0.0).0 - p.eval(t - eps, 0.0).0;
        }
        self.rig.system.add_rod_load(
            &mut w.bodies,
            &mut w.impulse_joints,
            &mut w.multibody_joints,
            ch_master,
            f_load,
            jump,
            // Explicit (stable up to ≈ 2·sqrt(m_p/k_h), 40 ms for the default hand): an
            // implicit hand adds a sub-step error that costs more at 1/60 s than it buys.
            0.0,
            0.0,
        );
        w.step();
        self.rig
            .system
            .post_step(&w.bodies, &w.impulse_joints, &w.multibody_joints, dt);
        let x_m1 = self.rig.system.positions()[ch_master];
        if cfg.operator.drive == Drive::HandForce {
            let v_path = (x_m1 - x_m) / dt;
            let f_h = cfg.operator.profile.eval(t + 0.5 * dt, 0.0).0;
            let (x, v) = hand.step_force_driven(f_h, self.hand_x, self.hand_v, x_m, v_path, dt);
            self.hand_x = x;
            self.hand_v = v;
        }
        // What the trace reports at the end of the step, t + dt: the hand force at that
        // instant, from the end positions and the end velocity (second-order estimate).
        let t1 = t + dt;
        let v_m1 = self.rig.system.velocity_at_end(ch_master);
        let (f_hand, x_hand) = match cfg.operator.drive {
            Drive::HandPosition => {
                let (xh, vh) = cfg.operator.profile.eval(t1, self.x_m_initial);
                (hand.force_on_master(xh, vh, x_m1, v_m1), xh)
            }
            Drive::HandForce => (
                hand.force_on_master(self.hand_x, self.hand_v, x_m1, v_m1),
                self.hand_x,
            ),
            Drive::RodForce => (cfg.operator.profile.eval(t1, 0.0).0, x_m1),
        };
        self.last_hand_force = f_hand;
        self.last_hand_pos = x_hand;
        self.time = (self.steps + 1) as f64 * dt;
        self.steps += 1;
        self.row()
    }

    /// Switches the scenario's faults on and off for the step starting at `t` \[s\].
    fn update_faults(&mut self, t: f64) {
        let faults = &self.scenario.config.faults;
        if faults.is_empty() {
            return;
        }
        let ch = &self.rig.channels[self.channel];
        let sys = &mut self.rig.system;
        for (i, fault) in faults.iter().enumerate() {
            let (_, _, start, end) = fault.span();
            let on = t >= start - 1e-12 && t < end - 1e-12;
            if on == self.fault_active[i] {
                continue;
            }
            self.fault_active[i] = on;
            let net = &mut sys.network;
            match fault {
                Fault::ControllerFailure { .. } => {
                    if let Some(ci) = ch.controller {
                        net.set_controller_enabled(ci, !on);
                    }
                }
                Fault::SupplyLoss { pressure, .. } => {
                    for v in ch.valves.iter().flatten() {
                        let p = pressure.unwrap_or(net.valve_exhaust(*v));
                        net.set_valve_supply(*v, on.then_some(p));
                    }
                }
                Fault::Leak {
                    node,
                    conductance,
                    critical_ratio,
                    ..
                } => {
                    let _ = node;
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
                Fault::StuckSpool { position, .. } => {
                    let v = self.fault_target[i];
                    net.faults.stuck[v] = on;
                    sys.state.spools[v].v = 0.0;
                    if let (true, Some(x)) = (on, position) {
                        sys.state.spools[v].x = *x;
                    }
                }
                Fault::SensorBias { bias, .. } => {
                    net.faults.sensor_bias[self.fault_target[i]] = if on { *bias } else { 0.0 };
                }
                Fault::SensorNoise { std, seed, .. } => {
                    net.faults.sensor_noise[self.fault_target[i]] = if on { *std } else { 0.0 };
                    if on {
                        if let Some(s) = seed {
                            sys.state.rng = (*s).max(1);
                        }
                    }
                }
                Fault::SensorDropout { .. } => {
                    net.faults.sensor_dropout[self.fault_target[i]] = on;
                }
            }
        }
        self.faults_active = self.fault_active.iter().filter(|&&a| a).count();
    }

    /// The trace row for the current state (forces: those of the last step).
    pub fn row(&self) -> TraceRow {
        let ch = &self.rig.channels[self.channel];
        let sys = &self.rig.system;
        let axis = sys.end[ch.slave].axis;
        let f_contact = ch.sensor.axial_force(
            &self.world.narrow_phase,
            &self.world.integration_parameters,
            axis,
        );
        let p = |n: usize| sys.node_pressure(n);
        let line = |l: Option<usize>| l.map_or(f64::NAN, |i| sys.state.line_flow[i]);
        let spool = |v: Option<usize>| v.map_or(f64::NAN, |i| sys.state.spools[i].x);
        let volt = |v: Option<usize>| v.map_or(f64::NAN, |i| sys.state.voltage[i]);
        // Line flow sign: positive from master towards slave.
        let line_dir = |l: Option<usize>, node: usize| {
            l.map_or(f64::NAN, |i| {
                let spec = &sys.network.spec().lines[i];
                let from_master = spec.from == sys.network.spec().nodes[node].name;
                if from_master {
                    line(Some(i))
                } else {
                    -line(Some(i))
                }
            })
        };
        let _ = line;
        TraceRow {
            t_s: self.time,
            x_hand_m: self.last_hand_pos,
            x_master_m: sys.positions()[ch.master],
            x_slave_m: sys.positions()[ch.slave],
            v_master_m_s: sys.velocity(ch.master),
            v_slave_m_s: sys.velocity(ch.slave),
            f_hand_n: self.last_hand_force,
            f_contact_n: f_contact,
            p_m1_pa: p(ch.nodes[0]),
            p_m2_pa: p(ch.nodes[1]),
            p_s1_pa: p(ch.nodes[2]),
            p_s2_pa: p(ch.nodes[3]),
            mdot_l1_kg_s: line_dir(ch.lines[0], ch.nodes[0]),
            mdot_l2_kg_s: line_dir(ch.lines[1], ch.nodes[1]),
            spool_1: spool(ch.valves[0]),
            spool_2: spool(ch.valves[1]),
            u_1_v: volt(ch.valves[0]),
            u_2_v: volt(ch.valves[1]),
            faults_active: self.faults_active as f64,
        }
    }

    /// The Rapier-free reference ([`crate::reference`]) of this simulation from its current
    /// state: the same network, network state, cylinder positions and velocities, rod masses
    /// (as Rapier has them), hand, drive and disturbance. The slave load is `Free` or `Held`
    /// from the scenario's slave mode; a scenario with obstacles maps its first wall to a
    /// [`crate::reference::ReferenceLoad::Wall`] of stiffness `wall_stiffness` [N/m] (other obstacles: `None`).
    pub fn reference(&self, wall_stiffness: f64) -> Option<crate::reference::RigReference> {
        use crate::reference::{ReferenceDrive, ReferenceLoad, RigReference};
        let cfg = &self.scenario.config;
        let ch = &self.rig.channels[self.channel];
        let sys = &self.rig.system;
        let mass: Vec<f64> = sys
            .generators
            .iter()
            .map(|g| {
                // Rapier folds the URDF inertial and the colliders into the body's mass at its
                // first step; a copy recomputed now gives the same value before that.
                self.world.bodies.get(g.rod).map_or(f64::NAN, |b| {
                    let mut b = b.clone();
                    b.recompute_mass_properties_from_colliders(&self.world.colliders);
                    b.mass() as f64
                })
            })
            .collect();
        let load = match cfg.slave.mode {
            SlaveMode::Free => ReferenceLoad::Free,
            SlaveMode::Held => ReferenceLoad::Held,
            SlaveMode::Obstacles => match cfg.slave.obstacles.as_slice() {
                [Obstacle::Wall { position }] => ReferenceLoad::Wall {
                    position: *position,
                    stiffness: wall_stiffness,
                    damping: 0.0,
                },
                _ => return None,
            },
        };
        let profile = cfg.operator.profile.clone();
        let x0 = self.x_m_initial;
        let drive = match cfg.operator.drive {
            Drive::HandPosition => {
                ReferenceDrive::HandPosition(Box::new(move |t| profile.eval(t, x0)))
            }
            Drive::HandForce => ReferenceDrive::HandForce(Box::new(move |t| profile.eval(t, 0.0))),
            Drive::RodForce => ReferenceDrive::RodForce(Box::new(move |t| profile.eval(t, 0.0))),
        };
        let mut r = RigReference::new(
            sys.network.clone(),
            sys.state.clone(),
            mass,
            sys.positions().to_vec(),
            ch.master,
            ch.slave,
            self.scenario.hand.clone(),
            drive,
            load,
        )
        .map_err(|e| eprintln!("reference: {e}"))
        .ok()?;
        r.time = self.time;
        for c in 0..r.v.len() {
            r.v[c] = sys.velocity(c);
        }
        r.hand_state = (self.hand_x, self.hand_v);
        if let Some(d) = cfg.operator.disturbance.clone() {
            r.disturbance = Some(Box::new(move |t| d.eval(t, 0.0)));
        }
        Some(r)
    }

    /// Total gas mass in the rig's network \[kg\].
    pub fn gas_mass(&self) -> f64 {
        self.rig.system.network.total_mass(&self.rig.system.state)
    }
}

/// World-frame front (+axis) and back (−axis) face positions of the end effector, along `axis`,
/// and its lateral centre.
fn ee_extent(
    world: &PhysicsWorld,
    ch: &ChannelInstance,
    axis: Vector,
) -> Option<(f64, f64, Vector, Vector)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    let mut mins = Vector::splat(Real::MAX);
    let mut maxs = Vector::splat(-Real::MAX);
    for &c in &ch.sensor.colliders {
        let co = world.colliders.get(c)?;
        // Collider poses are only synced from their bodies during a step; the rig was just
        // moved to its initial positions, so compose the body pose with the local pose.
        let pose = match (co.parent(), co.position_wrt_parent()) {
            (Some(b), Some(local)) => *world.bodies.get(b)?.position() * *local,
            _ => *co.position(),
        };
        let aabb = co.shape().compute_aabb(&pose);
        mins = mins.min(aabb.mins);
        maxs = maxs.max(aabb.maxs);
        for i in 0..8 {
            let p = Vector::new(
                if i & 1 == 0 { aabb.mins.x } else { aabb.maxs.x },
                if i & 2 == 0 { aabb.mins.y } else { aabb.maxs.y },
                if i & 4 == 0 { aabb.mins.z } else { aabb.maxs.z },
            );
            let d = p.dot(axis) as f64;
            lo = lo.min(d);
            hi = hi.max(d);
        }
    }
    if !lo.is_finite() {
        return None;
    }
    let centre = (mins + maxs) * 0.5;
    let lateral = centre - axis * centre.dot(axis);
    Some((hi, lo, lateral, (maxs - mins) * 0.5))
}

fn build_obstacles(
    scenario: &Scenario,
    world: &mut PhysicsWorld,
    rig: &RigInstance,
    ch: &ChannelInstance,
    x_s0: f64,
) -> Result<Built, String> {
    let cfg = &scenario.config;
    let axis = rig.system.start[ch.slave].axis;
    let rot = Rotation::from_rotation_arc(Vector::X, axis);
    let (front, back, lateral, half) =
        ee_extent(world, ch, axis).ok_or("the end effector has no collider")?;
    let face_at = |x: f64| front + (x - x_s0);
    let back_at = |x: f64| back + (x - x_s0);
    let lat_half = half.y.max(half.z).max(0.05) * 2.0;
    let obstacle_groups = InteractionGroups::new(G_OBSTACLE, G_OBSTACLE, InteractionTestMode::And);
    let mut built = Built::default();
    let wall = |world: &mut PhysicsWorld, face: f64, facing_back: bool| {
        let t: Real = 0.05;
        let c = if facing_back {
            lateral + axis * (face as Real + t)
        } else {
            lateral + axis * (face as Real - t)
        };
        let body = world.insert_body(RigidBodyBuilder::fixed().pose(Pose::from_parts(c, rot)));
        world.insert_collider(
            ColliderBuilder::cuboid(t, lat_half, lat_half).collision_groups(obstacle_groups),
            Some(body),
        );
        body
    };
    match cfg.slave.mode {
        SlaveMode::Free => {}
        SlaveMode::Held => {
            let x = cfg.slave.hold_position.unwrap_or(x_s0);
            let stroke = rig.system.network.cylinder_stroke(ch.slave);
            if !(x.is_finite() && (0.0..=stroke).contains(&x)) {
                return Err(format!(
                    "hold_position {x} m outside the stroke [0, {stroke}] m"
                ));
            }
            built.bodies.push(wall(world, face_at(x), true));
            built.bodies.push(wall(world, back_at(x), false));
        }
        SlaveMode::Obstacles => {
            for o in &cfg.slave.obstacles {
                match o {
                    Obstacle::Wall { position } => {
                        built.bodies.push(wall(world, face_at(*position), true))
                    }
                    Obstacle::Box {
                        position,
                        mass,
                        friction,
                        size,
                    } => {
                        let s = size.unwrap_or(0.1) as Real;
                        let face = face_at(*position) as Real;
                        let c = lateral + axis * (face + 0.5 * s);
                        let g = InteractionGroups::new(
                            G_OBSTACLE | G_FLOOR,
                            G_OBSTACLE | G_FLOOR,
                            InteractionTestMode::And,
                        );
                        let vol = s * s * s;
                        let body = world.insert_body(
                            RigidBodyBuilder::dynamic()
                                .pose(Pose::from_parts(c, rot))
                                .can_sleep(false),
                        );
                        world.insert_collider(
                            ColliderBuilder::cuboid(0.5 * s, 0.5 * s, 0.5 * s)
                                .density(*mass as Real / vol)
                                .friction(*friction as Real)
                                .friction_combine_rule(CoefficientCombineRule::Average)
                                .collision_groups(g),
                            Some(body),
                        );
                        // Floor under the box: top face at the box's bottom (gravity is −z).
                        let floor_top = c.z - 0.5 * s;
                        let fc = Vector::new(c.x, c.y, floor_top - 0.05);
                        let floor = world.insert_body(RigidBodyBuilder::fixed().translation(fc));
                        world.insert_collider(
                            ColliderBuilder::cuboid(5.0, 5.0, 0.05)
                                .friction(*friction as Real)
                                .friction_combine_rule(CoefficientCombineRule::Average)
                                .collision_groups(InteractionGroups::new(
                                    G_FLOOR,
                                    G_FLOOR,
                                    InteractionTestMode::And,
                                )),
                            Some(floor),
                        );
                        built.bodies.push(body);
                    }
                    Obstacle::SpringPlate {
                        position,
                        stiffness,
                        damping,
                        mass,
                    } => {
                        let t: Real = 0.01;
                        let face = face_at(*position) as Real;
                        let c = lateral + axis * (face + t);
                        let m = mass.unwrap_or(0.1) as Real;
                        let anchor = world
                            .insert_body(RigidBodyBuilder::fixed().pose(Pose::from_parts(c, rot)));
                        let plate = world.insert_body(
                            RigidBodyBuilder::dynamic()
                                .pose(Pose::from_parts(c, rot))
                                .can_sleep(false),
                        );
                        let vol = 2.0 * t * (2.0 * lat_half) * (2.0 * lat_half);
                        world.insert_collider(
                            ColliderBuilder::cuboid(t, lat_half, lat_half)
                                .density(m / vol)
                                .collision_groups(obstacle_groups),
                            Some(plate),
                        );
                        let joint = PrismaticJointBuilder::new(Vector::X)
                            .motor_model(MotorModel::ForceBased)
                            .motor_position(0.0, *stiffness as Real, *damping as Real)
                            .motor_max_force(Real::MAX)
                            .build();
                        world.impulse_joints.insert(anchor, plate, joint, true);
                        built.bodies.push(plate);
                    }
                }
            }
        }
    }
    Ok(built)
}
