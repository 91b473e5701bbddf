//! `cargo +nightly fuzz run parse_shard_part`: shard part parser (suite, map and accuracy parts) on arbitrary UTF-8.
#![no_main]

// Each binary uses one of the targets.
#[allow(dead_code)]
#[path = "../targets.rs"]
mod targets;

libfuzzer_sys::fuzz_target!(|data: &[u8]| targets::parse_shard_part(data));
