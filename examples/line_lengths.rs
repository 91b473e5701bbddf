//! The wall scenario on 5, 10 and 15 m lines, headless: steady transparency (felt against
//! contact force) from the Rapier runs, and from the linear model the largest controller
//! stiffness `K_s` that stays stable against the wall, which falls as the lines get longer.
//! From `assets/scenarios/wall_5m.toml`, `wall_10m.toml` and `wall_15m.toml`.
//!
//! Run with `cargo run --release --example line_lengths`.

use pneumatic_teleop::analysis::{loops::Timing, plant::Load, stiffness_loop};
use pneumatic_teleop::scenario::{self, Scenario};
use pneumatic_teleop::transparency::zwidth::{max_stable_ks, Environment};
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios");
    println!("lines  felt [N]  contact [N]  error [%]  stable K_s on the wall [N/mm]");
    for (file, len) in [
        ("wall_5m.toml", 5),
        ("wall_10m.toml", 10),
        ("wall_15m.toml", 15),
    ] {
        let sc = Scenario::from_file(&dir.join(file))?;
        let r = scenario::run(&sc, |_| {})?;
        let l = stiffness_loop(&sc)?;
        let hand = Load::Spring {
            stiffness: sc.hand.stiffness.value,
            damping: sc.hand.damping.value,
        };
        let kp = sc.circuit.controllers[0].kp.value;
        let k = max_stable_ks(&l, hand, &Environment::RIGID, kp, Timing::Sampled, 1e5);
        let s = &r.summary.steady;
        println!(
            "{len:3} m {:9.4} {:12.4} {:10.5} {:12.3}",
            s.f_hand_n,
            s.f_contact_n,
            100.0 * (s.f_hand_n / s.f_contact_n - 1.0),
            k * 1e-3
        );
    }
    Ok(())
}
