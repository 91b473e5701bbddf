//! `cargo +nightly fuzz run parse_hand_path`: `[hand_path]` table parser and its checks on arbitrary UTF-8.
#![no_main]

// Each binary uses one of the targets.
#[allow(dead_code)]
#[path = "../targets.rs"]
mod targets;

libfuzzer_sys::fuzz_target!(|data: &[u8]| targets::parse_hand_path(data));
