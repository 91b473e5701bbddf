//! # pneumatic_teleop
//!
//! A passive pneumatic teleoperation system (Elmasry & Liermann, FPMC2013) simulated inside the
//! Rapier physics engine: an operator's hand pushes a master pneumatic cylinder, two long lines
//! connect it to a slave cylinder, and two proportional valves at the master run a cascaded
//! position→pressure stiffness controller. When the slave touches an object, the operator feels
//! it through the air.
//!
//! Layers, each importing only from those above it in this list:
//! 1. [`pneumatics`] — pure f64 component models and the network integrator (no Rapier), and
//!    [`reference`](mod@reference), the whole rig as one ODE (the coupling tests' oracle), and
//!    [`numeric`] (the RK4 stepper and bisection they share) and [`optimize`] (NSGA-II, hypervolume,
//!    Morris and Sobol sensitivity: pure numerics);
//! 2. [`coupling`] — force generators on Rapier prismatic joints, contact-force measurement;
//! 3. [`rig`] (URDF + `<pneumatic_circuit>` loading), [`scenario`] (TOML scenarios, the
//!    headless runner, traces and summaries), [`analysis`] (linearisation, margins, the
//!    phase-margin map), [`transparency`] (force-transparency metrics, `Z_t/Z_e`, Z-width) and
//!    `report` (feature `report`: figures, the reproduction report, the contact-scenario suite);
//! 4. the `pneumatic-teleop` CLI and, behind the cargo feature `bevy`, the Bevy plugin
//!    (`bevy_plugin`, on bevy_rapier3d).
//!
//! All quantities are SI; pressures are absolute. The model: `docs/model.md`; the map of the
//! code: `ARCHITECTURE.md`; common names: [`prelude`].

#![warn(missing_docs)]

pub mod analysis;
#[cfg(feature = "bevy")]
pub mod bevy_plugin;
pub mod coupling;
pub mod numeric;
pub mod optimize;
pub mod output;
pub mod pneumatics;
pub mod prelude;
pub mod reference;
#[cfg(feature = "report")]
pub mod report;
pub mod rig;
pub mod scenario;
pub mod transparency;
