//! A scenario's `[[faults]]`: when each starts and ends, and what fails (the equations of each
//! kind: [`crate::pneumatics::fault`]).

use serde::Deserialize;

/// A fault switched on at `at` \[s\] and, with a `duration` \[s\], off again (recovery). Names refer
/// to the rig's circuit (`pneumatic-teleop params` lists them). Equations:
/// [`crate::pneumatics::fault`].
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(from = "RawFault")]
pub struct Fault {
    /// Start \[s\].
    pub at: f64,
    /// Duration \[s\] (default: for good).
    pub duration: Option<f64>,
    /// What fails (the `kind` key and the kind's own keys).
    pub kind: FaultKind,
}

/// What a [`Fault`] does, with the keys of its kind. Overlapping instances of one kind stack
/// (a failure acts while any instance does, leak conductances add, the lowest supply pressure
/// wins, …): [`crate::pneumatics::fault`], "Overlapping faults".
#[derive(Clone, Debug, PartialEq)]
pub enum FaultKind {
    /// The channel's controller fails: voltages to zero, spools centre, gas trapped (passive).
    ControllerFailure,
    /// The supply of every valve of the channel drops to `pressure` [Pa abs] (default: the
    /// exhaust pressure, a vented supply line).
    SupplyLoss {
        /// Remaining supply pressure [Pa abs].
        pressure: Option<f64>,
    },
    /// An orifice from node `node` to ambient (the exhaust pressure).
    Leak {
        /// Node name (a chamber node, e.g. `m1`, `s2`).
        node: String,
        /// Sonic conductance of the leak [m³/(Pa·s)] (> 0; the valves have 4.5e-9).
        conductance: f64,
        /// Critical pressure ratio [-] (default 0.3).
        critical_ratio: Option<f64>,
    },
    /// Valve `valve`'s spool sticks where it is, or at `position`.
    StuckSpool {
        /// Valve name.
        valve: String,
        /// Relative spool position it sticks at [-] in [−1, 1] (default: where it is).
        position: Option<f64>,
    },
    /// Sensor `sensor` reads `bias` [m or Pa] too high.
    SensorBias {
        /// Sensor name.
        sensor: String,
        /// Bias [sensor unit]: `|bias|` at most the stroke of a position sensor's cylinder
        /// \[m\], [`MAX_PRESSURE`](crate::pneumatics::params::MAX_PRESSURE) for a pressure
        /// sensor \[Pa\].
        bias: f64,
    },
    /// Sensor `sensor` gets white noise of standard deviation `std` [m or Pa] per sample.
    SensorNoise {
        /// Sensor name.
        sensor: String,
        /// Standard deviation [sensor unit], ≥ 0 and at most the bias's bound (a position
        /// sensor's stroke, a pressure sensor's `MAX_PRESSURE`).
        std: f64,
        /// Seed of the noise generator (default: fixed).
        seed: Option<u64>,
    },
    /// Sensor `sensor` drops out: the controller holds its last reading.
    SensorDropout {
        /// Sensor name.
        sensor: String,
    },
}

impl Fault {
    /// End \[s\]: `at + duration`, or ∞ without a duration.
    pub fn end(&self) -> f64 {
        self.duration.map_or(f64::INFINITY, |d| self.at + d)
    }

    /// `(kind, target, start \[s\], end \[s\] or ∞)`.
    pub fn span(&self) -> (&'static str, &str, f64, f64) {
        (self.kind.name(), self.kind.target(), self.at, self.end())
    }
}

impl FaultKind {
    /// The kind's name in the scenario file (`kind = "..."`).
    pub fn name(&self) -> &'static str {
        match self {
            FaultKind::ControllerFailure => "controller_failure",
            FaultKind::SupplyLoss { .. } => "supply_loss",
            FaultKind::Leak { .. } => "leak",
            FaultKind::StuckSpool { .. } => "stuck_spool",
            FaultKind::SensorBias { .. } => "sensor_bias",
            FaultKind::SensorNoise { .. } => "sensor_noise",
            FaultKind::SensorDropout { .. } => "sensor_dropout",
        }
    }

    /// The named circuit element it acts on (node, valve or sensor), `""` for the channel-wide
    /// kinds (controller failure, supply loss).
    pub fn target(&self) -> &str {
        match self {
            FaultKind::ControllerFailure | FaultKind::SupplyLoss { .. } => "",
            FaultKind::Leak { node, .. } => node,
            FaultKind::StuckSpool { valve, .. } => valve,
            FaultKind::SensorBias { sensor, .. }
            | FaultKind::SensorNoise { sensor, .. }
            | FaultKind::SensorDropout { sensor } => sensor,
        }
    }
}

/// The file form of a [`Fault`]: one table per fault, `kind` as the tag, `at` and `duration`
/// beside the kind's own keys (serde's `flatten` would lose `deny_unknown_fields`). Field docs:
/// [`Fault`] and [`FaultKind`].
#[derive(Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
enum RawFault {
    ControllerFailure {
        at: f64,
        duration: Option<f64>,
    },
    SupplyLoss {
        at: f64,
        duration: Option<f64>,
        pressure: Option<f64>,
    },
    Leak {
        node: String,
        at: f64,
        duration: Option<f64>,
        conductance: f64,
        critical_ratio: Option<f64>,
    },
    StuckSpool {
        valve: String,
        at: f64,
        duration: Option<f64>,
        position: Option<f64>,
    },
    SensorBias {
        sensor: String,
        at: f64,
        duration: Option<f64>,
        bias: f64,
    },
    SensorNoise {
        sensor: String,
        at: f64,
        duration: Option<f64>,
        std: f64,
        seed: Option<u64>,
    },
    SensorDropout {
        sensor: String,
        at: f64,
        duration: Option<f64>,
    },
}

impl From<RawFault> for Fault {
    fn from(raw: RawFault) -> Self {
        let (at, duration, kind) = match raw {
            RawFault::ControllerFailure { at, duration } => {
                (at, duration, FaultKind::ControllerFailure)
            }
            RawFault::SupplyLoss {
                at,
                duration,
                pressure,
            } => (at, duration, FaultKind::SupplyLoss { pressure }),
            RawFault::Leak {
                node,
                at,
                duration,
                conductance,
                critical_ratio,
            } => (
                at,
                duration,
                FaultKind::Leak {
                    node,
                    conductance,
                    critical_ratio,
                },
            ),
            RawFault::StuckSpool {
                valve,
                at,
                duration,
                position,
            } => (at, duration, FaultKind::StuckSpool { valve, position }),
            RawFault::SensorBias {
                sensor,
                at,
                duration,
                bias,
            } => (at, duration, FaultKind::SensorBias { sensor, bias }),
            RawFault::SensorNoise {
                sensor,
                at,
                duration,
                std,
                seed,
            } => (at, duration, FaultKind::SensorNoise { sensor, std, seed }),
            RawFault::SensorDropout {
                sensor,
                at,
                duration,
            } => (at, duration, FaultKind::SensorDropout { sensor }),
        };
        Fault { at, duration, kind }
    }
}
