//! The paper's safety fallback, headless: with the slave pushing a wall, the controller is
//! switched off (spools centred, gas trapped in each master-chamber–line–slave-chamber side).
//! The force stays, and when the hand pushes 20 mm further the extra force passes through the
//! trapped gas spring. The example prints the felt and contact force before and after the
//! switch-off and after the extra push, from `assets/scenarios/passive_fallback_5m.toml`.
//!
//! Run with `cargo run --release --example passive_fallback`.

use pneumatic_teleop::scenario::{self, Scenario};
use pneumatic_teleop::transparency::steady::window_mean;
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios/passive_fallback_5m.toml");
    let sc = Scenario::from_file(&path)?;
    let r = scenario::run(&sc, |_| {})?;
    println!(
        "controller off at {:?} s",
        sc.config.controller.switch_off_at_s
    );
    println!("window          felt [N]  contact [N]");
    for (name, t0, t1) in [
        ("controller on", 2.8, 3.0),
        ("just off", 3.2, 3.5),
        ("pushed 20 mm", 6.0, 6.5),
        ("released", 8.0, 8.5),
    ] {
        let fh = window_mean(&r.trace, t0, t1, |row| row.f_hand_n);
        let fc = window_mean(&r.trace, t0, t1, |row| row.f_contact_n);
        println!("{name:<14} {fh:9.4} {fc:12.4}");
    }
    println!("bounded: {}", r.summary.bounded);
    Ok(())
}
