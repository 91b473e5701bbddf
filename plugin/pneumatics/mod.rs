//! Pure pneumatic component models (f64, SI, no Rapier).
//!
//! One file per physical component, each with its equation, source and limitations:
//! [`gas`], [`chamber`], [`valve`], [`spool`], [`line`](mod@line), [`hand`], [`controller`], and the fault
//! models [`fault`]; valve null offset, underlap and seal leakage are [`leakage`]; Coulomb/Stribeck seal
//! friction is [`seal_friction`]; thermal chambers (energy equation, wall heat) are [`thermal`]. The circuit description is [`circuit`], parameter provenance and the
//! `fpmc2013` set are [`params`], [`network`] compiles a circuit into an integrable model, and
//! [`dual`] is the forward-mode dual number that gives the linearisation exact Jacobians. The
//! model they implement is `docs/model.md`.

pub mod chamber;
pub mod circuit;
pub mod controller;
pub mod dual;
pub mod exergy;
pub mod fault;
pub mod gas;
pub mod hand;
pub mod leakage;
pub mod line;
pub mod line_distributed;
pub mod line_exact;
pub mod network;
pub mod params;
pub mod presets;
pub mod seal_friction;
pub mod spool;
pub mod thermal;
pub mod valve;

pub use circuit::{
    CircuitError, CircuitSpec, ControllerRefs, CylinderSpec, LineLump, LineModel, LineSpec,
    NodeSpec, ReservoirSpec, ResolvedCircuit, SensorKind, SensorSpec, SensorTarget,
    StiffnessControllerSpec, ValveEnds, ValveSpec,
};
pub use gas::Gas;
pub use hand::HandParams;
pub use network::{CylinderMotion, Network, NetworkState};
pub use params::Source;
pub use presets::fpmc2013;
pub use spool::{SpoolParams, SpoolState};
pub use valve::ValveParams;
