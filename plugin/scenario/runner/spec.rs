//! The scenario as loaded and checked: rig, circuit, hand, configuration, parameter overrides.

use super::obstacles::FieldCheck;
use super::{
    load_rig_file, load_rig_str, CircuitSpec, HandParams, ParamLister, ParamRow, ParamSetter,
    ParamVisitor, Path, PathBuf, RigDescription, ScenarioConfig, ScenarioError, SlaveMode, Source,
    DEFAULT_RIG_URDF, DEFAULT_SCENARIO_TOML, MAX_SCENARIO_FILE_BYTES, MIN_PNEUMATIC_SUBSTEP,
};
use crate::rig::gate;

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
    /// The triangle meshes of `mesh` obstacles, aligned with `config.slave.obstacles` (`None`
    /// for other kinds), read when the scenario is loaded.
    pub meshes: Vec<Option<super::mesh::TriangleMesh>>,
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
        let circuit = |source| ScenarioError::Circuit {
            file: f.clone(),
            source: Box::new(source),
        };
        self.circuit.validate().map_err(circuit)?;
        let mut checker = crate::pneumatics::params::BoundChecker::default();
        self.clone().visit_params(&mut checker);
        if let Some(e) = checker.first_error {
            return Err(circuit(crate::pneumatics::CircuitError::OutOfBounds(e)));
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

    /// A rig file wrapped in the minimal scenario `params`, `linearize`, `stability` and
    /// `calibrate` use for a rig (hand-held master holding still, free slave, 1 s), so that
    /// the hand parameters resolve too; the rig is checked first, its errors as
    /// [`ScenarioError::Rig`].
    pub fn from_rig_file(path: &Path) -> Result<Self, ScenarioError> {
        load_rig_file(path)?;
        let text = format!(
            "rig = {:?}\nduration = 1.0\n[operator]\ndrive = \"hand_position\"\nprofile = {{ kind = \"hold\" }}\n",
            path.file_name().map(|f| f.to_string_lossy().to_string()).unwrap_or_default()
        );
        let base = path.parent().unwrap_or(Path::new("."));
        Self::from_str(&text, &path.display().to_string(), base)
    }

    /// A scenario file, or (extension `.urdf`, any case) a rig file in the minimal scenario of
    /// [`Self::from_rig_file`]: what every command that takes `RIG_OR_SCENARIO` loads.
    pub fn from_rig_or_scenario_file(path: &Path) -> Result<Self, ScenarioError> {
        let is_urdf = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("urdf"));
        if is_urdf {
            Self::from_rig_file(path)
        } else {
            Self::from_file(path)
        }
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
        // `[operator]` may be left out only for a `[hand_path]` (serde fills a default in).
        let has_operator = text
            .parse::<toml::Table>()
            .map_or(true, |t| t.contains_key("operator"));
        match (&config.hand_path, has_operator) {
            (None, false) => {
                return Err(ScenarioError::invalid(
                    file,
                    "operator",
                    "missing: give an [operator] table (or a [hand_path] for a world-space \
                     trajectory of a multi-axis rig)"
                        .into(),
                ))
            }
            (Some(_), true) => {
                return Err(ScenarioError::invalid(
                    file,
                    "hand_path",
                    "is given together with [operator]: the hand path drives every channel, \
                     leave [operator] and [drives.*] out"
                        .into(),
                ))
            }
            (Some(_), false) if !config.drives.is_empty() => {
                return Err(ScenarioError::invalid(
                    file,
                    "hand_path",
                    "is given together with [drives.*]: the hand path drives every channel".into(),
                ))
            }
            _ => {}
        }
        if let Some(p) = &config.hand_path {
            p.check()
                .map_err(|(k, m)| ScenarioError::invalid(file, &format!("hand_path.{k}"), m))?;
        }
        let meshes = super::obstacles::load_meshes(&config.slave.obstacles, file, base)?;
        let mut s = Self {
            file: file.to_string(),
            circuit: rig.circuit.clone(),
            rig,
            config,
            hand: HandParams::fpmc2013(),
            meshes,
        };
        s.apply_overrides()?;
        s.check()?;
        Ok(s)
    }

    pub(super) fn channel_spec(&self) -> Result<&crate::rig::urdf::ChannelSpec, ScenarioError> {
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

    pub(super) fn apply_overrides(&mut self) -> Result<(), ScenarioError> {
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
                // One way per value: a `[parameters]` override (applied above, its source is
                // this scenario) and a `[controller]` key for the same value is an error, not a
                // precedence rule.
                for (key, given, dotted, current) in [
                    ("kp_v_per_pa", c.kp_v_per_pa.is_some(), "kp", &ctrl.kp),
                    ("ks_n_per_m", c.ks_n_per_m.is_some(), "ks", &ctrl.ks),
                    ("period_s", c.period_s.is_some(), "period", &ctrl.period),
                ] {
                    if given && matches!(current.source, Source::Scenario(_)) {
                        return Err(ScenarioError::invalid(
                            &file,
                            &format!("controller.{key}"),
                            format!(
                                "also set by the parameter override `controller.{cn}.{dotted}`: \
                                 set it one way"
                            ),
                        ));
                    }
                }
                let src = Source::Scenario(file.clone());
                if let Some(e) = c.enabled {
                    ctrl.enabled = e;
                }
                if let Some(v) = c.kp_v_per_pa {
                    ctrl.kp.set(v, src.clone());
                }
                if let Some(v) = c.ks_n_per_m {
                    ctrl.ks.set(v, src.clone());
                }
                if let Some(v) = c.period_s {
                    ctrl.period.set(v, src);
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

    #[expect(
        clippy::too_many_lines,
        reason = "the scenario's cross-checks one after another (each key against the rig), each self-contained"
    )]
    pub(super) fn check(&self) -> Result<(), ScenarioError> {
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
        if let Some(v) = c.world_step {
            pos("world_step", v)?;
            let r = v / c.physics_step;
            if !(1.0 - 1e-9..=1e6).contains(&r) || (r - r.round()).abs() > 1e-9 * r {
                return Err(ScenarioError::invalid(
                    f,
                    "world_step",
                    format!(
                        "{v} s is not a whole multiple (1 to 1e6) of physics_step {} s; with \
                         {} rig steps per world step take physics_step = {:e}",
                        c.physics_step,
                        r.ceil().clamp(1.0, 1e6),
                        v / r.ceil().clamp(1.0, 1e6)
                    ),
                ));
            }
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
        if let Some(v) = c.controller.switch_off_at_s {
            if !v.is_finite() {
                return Err(ScenarioError::invalid(
                    f,
                    "controller.switch_off_at_s",
                    format!("{v} is not finite"),
                ));
            }
        }
        // Every operator's profile (values through its drive's numeric gate) and disturbance
        // (a force).
        let operators = std::iter::once(("operator".to_string(), &c.operator))
            .chain(c.drives.iter().map(|(n, o)| (format!("drives.{n}"), o)));
        for (section, o) in operators {
            let profiles = [
                ("profile", Some(&o.profile), o.drive.gate()),
                ("disturbance", o.disturbance.as_ref(), gate::force),
            ];
            for (name, p, g) in profiles {
                if let Some(p) = p {
                    p.check_as(g).map_err(|(k, m)| {
                        ScenarioError::invalid(f, &format!("{section}.{name}.{k}"), m)
                    })?;
                }
            }
        }
        self.check_limits()?;
        for (index, o) in c.slave.obstacles.iter().enumerate() {
            o.kind().check(&FieldCheck { file: f, index })?;
        }
        for (i, fault) in c.faults.iter().enumerate() {
            self.check_fault(i, fault)?;
        }
        if c.slave.mode != SlaveMode::Held && c.slave.hold_position.is_some() {
            return Err(ScenarioError::invalid(
                f,
                "slave.hold_position",
                "hold_position needs slave.mode = \"held\"".into(),
            ));
        }
        if c.slave.mode != SlaveMode::Obstacles && !c.slave.obstacles.is_empty() {
            return Err(ScenarioError::invalid(
                f,
                "slave.obstacles",
                "obstacles need slave.mode = \"obstacles\"".into(),
            ));
        }
        let ch = self.channel_spec()?;
        for name in c.drives.keys() {
            let field = format!("drives.{name}");
            if name == &ch.name {
                return Err(ScenarioError::invalid(
                    f,
                    &field,
                    format!("channel `{name}` is the scenario's channel: its drive is [operator]"),
                ));
            }
            if !self.rig.channels.iter().any(|k| &k.name == name) {
                let known: Vec<&str> = self.rig.channels.iter().map(|k| k.name.as_str()).collect();
                return Err(ScenarioError::invalid(
                    f,
                    &field,
                    format!(
                        "the rig has no channel `{name}` (channels: {})",
                        known.join(", ")
                    ),
                ));
            }
        }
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
                .map(|cy| cy.stroke.value)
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
}

impl Scenario {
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
