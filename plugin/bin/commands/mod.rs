//! One file per command of the `pneumatic-teleop` CLI.

pub(crate) mod accuracy;
pub(crate) mod calibrate;
pub(crate) mod coupling;
pub(crate) mod linearize;
pub(crate) mod merge;
pub(crate) mod optimize;
pub(crate) mod params;
pub(crate) mod reproduce;
pub(crate) mod run;
pub(crate) mod stability;
pub(crate) mod suite;
