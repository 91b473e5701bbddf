//! The fuzz targets (rig, scenario, OBJ mesh, hand path, shard part), shared by the cargo-fuzz binaries (`fuzz/fuzz_targets/*.rs`) and the
//! stable-toolchain driver (`tests/suite/fuzz_driver.rs`), so that both exercise the same code.
//!
//! A target returns normally for every input, accepted or refused; a panic, abort or hang is a
//! finding.

use pneumatic_teleop::rig::load_rig_str;
use pneumatic_teleop::scenario::path::HandPath;
use pneumatic_teleop::scenario::runner::mesh::parse_obj;
use pneumatic_teleop::scenario::Scenario;
use std::path::Path;

/// Folder that relative rig paths of fuzzed scenarios resolve against. It does not exist, so a
/// scenario naming a rig file gets an I/O error instead of reading the file system; absolute
/// paths are still read (see `rig_path_to_a_device_is_refused` in tests/suite/fuzz_driver.rs).
pub const NO_DIR: &str = "/nonexistent-fuzz-base";

/// Parses `text` as a rig file.
pub fn parse_rig_str(text: &str) -> bool {
    load_rig_str(text, "fuzz.urdf").is_ok()
}

/// Parses `text` as a scenario file (a `builtin:` rig loads from memory).
pub fn parse_scenario_str(text: &str) -> bool {
    Scenario::from_str(text, "fuzz.toml", Path::new(NO_DIR)).is_ok()
}

/// Parses `text` as an OBJ mesh (a `mesh` obstacle's file).
pub fn parse_obj_str(text: &str) -> bool {
    parse_obj(text).is_ok()
}

/// Parses `text` as a scenario's `[hand_path]` table and, if it passes its checks, evaluates it
/// at a few times (before, during and long after the motion).
pub fn parse_hand_path_str(text: &str) -> bool {
    let Ok(path) = toml::from_str::<HandPath>(text) else {
        return false;
    };
    if path.check().is_err() {
        return false;
    }
    for t in [0.0, 0.5, 3.0, 1e6] {
        let _ = path.eval(t);
    }
    true
}

/// Parses `text` as a shard's part file of each kind (suite, stability map, accuracy study).
pub fn parse_shard_part_str(text: &str) -> bool {
    pneumatic_teleop::report::shard::parse_any_part(text)
}

/// libFuzzer entry for the rig parser: arbitrary bytes, UTF-8 only.
pub fn parse_rig(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        parse_rig_str(text);
    }
}

/// libFuzzer entry for the scenario parser: arbitrary bytes, UTF-8 only.
pub fn parse_scenario(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        parse_scenario_str(text);
    }
}

/// libFuzzer entry for the OBJ parser: arbitrary bytes, UTF-8 only.
pub fn parse_obj_bytes(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        parse_obj_str(text);
    }
}

/// libFuzzer entry for the hand-path parser: arbitrary bytes, UTF-8 only.
pub fn parse_hand_path(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        parse_hand_path_str(text);
    }
}

/// libFuzzer entry for the shard-part parser: arbitrary bytes, UTF-8 only.
pub fn parse_shard_part(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        parse_shard_part_str(text);
    }
}
