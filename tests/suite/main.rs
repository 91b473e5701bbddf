//! The test suite in one binary (one link instead of one per file: the build and the disk are
//! what a newcomer waits for, docs/performance.md "Build"). Each module is one subject; run one
//! with `cargo test --release --test suite MODULE::`. `tests/allocations.rs` (a counting global
//! allocator) and `tests/bevy_plugin.rs` (feature `bevy`) stay binaries of their own.

mod common;

mod axis_locks;
mod calibration;
mod cli;
mod contour_lines;
#[cfg(feature = "parallel")]
mod coupling_accuracy;
mod determinism;
mod distributed_line;
mod energy_balance;
mod faults;
mod fuzz_driver;
mod hostile_inputs;
mod invariants;
mod linear_analysis;
mod long_run;
mod model_extensions;
mod model_reduction;
mod multi_axis;
mod multirate;
#[cfg(feature = "report")]
mod optimize;
mod optimize_core;
mod pneumatics_models;
mod rapier_coupling;
mod rig_loading;
mod sampled_data;
mod scenario_loading;
mod seal_friction;
mod shard_merge;
mod streamed_run;
mod thermal_chambers;
#[cfg(feature = "report")]
mod transparency;
