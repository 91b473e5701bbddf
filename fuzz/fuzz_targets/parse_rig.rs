//! `cargo +nightly fuzz run parse_rig`: URDF + `<pneumatic_circuit>` loader on arbitrary UTF-8.
#![no_main]

// Each binary uses one of the two targets.
#[allow(dead_code)]
#[path = "../targets.rs"]
mod targets;

libfuzzer_sys::fuzz_target!(|data: &[u8]| targets::parse_rig(data));
