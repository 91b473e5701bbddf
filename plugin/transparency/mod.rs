//! Force transparency: how faithfully the operator feels what the slave touches, and where the
//! coupling stops being stable.
//!
//! - [`steady`] — steady force ratio `f_hand/f_contact`, felt stiffness against environment
//!   stiffness, position tracking error (mean absolute, RMS, at rest), from traces;
//! - [`passivity`] — the passivity observer on the master port (Hannaford & Ryu 2002) and on the
//!   whole two-port;
//! - [`impedance`] — transmitted impedance `Z_t/Z_e` (Lawrence 1993): measured from a multisine
//!   run by discrete Fourier transform at the excitation lines, and predicted by the linear
//!   model;
//! - [`environment`] — the linear environment (spring–damper–mass) on the slave axis, shared by
//!   the impedance prediction and the Z-width;
//! - [`zwidth`] — the Z-width (Colgate & Brown 1994): which environment stiffnesses stay stable
//!   at given gains, the largest stable `K_s` per environment, and the range of impedances
//!   rendered;
//!
//! The contact-scenario suite that runs every scenario with these metrics and writes a report is
//! [`crate::report::suite`].
//!
//! Layer: uses [`crate::scenario`] (traces, the headless runner) and [`crate::analysis`] (the
//! linear model); nothing here talks to Rapier directly.

pub mod environment;
pub mod impedance;
pub mod passivity;
pub mod steady;
pub mod zwidth;

pub use environment::Environment;
pub use impedance::{ImpedanceEstimate, ImpedancePoint};
pub use passivity::PassivityObserver;
pub use steady::{felt_stiffness, steady_ratio, tracking_error, TrackingError};
