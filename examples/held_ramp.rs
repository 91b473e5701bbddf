//! The paper's force test (Fig. 11), headless: the slave is held at mid-stroke and a force on
//! the master rod ramps to 10 N, with the controller on and off. The steady transmission
//! stiffness is `K_s` with the controller and the isothermal gas spring without; the example
//! prints both next to the linear model's values, from `assets/scenarios/held_ramp_5m.toml` and
//! `held_ramp_passive_5m.toml`.
//!
//! Run with `cargo run --release --example held_ramp`.

use pneumatic_teleop::analysis::loops::held_stiffness;
use pneumatic_teleop::analysis::stiffness_loop;
use pneumatic_teleop::scenario::{self, Scenario};
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios");
    for (file, on) in [
        ("held_ramp_5m.toml", true),
        ("held_ramp_passive_5m.toml", false),
    ] {
        let sc = Scenario::from_file(&dir.join(file))?;
        let r = scenario::run(&sc, |_| {})?;
        let l = stiffness_loop(&sc)?;
        let c = &sc.circuit.controllers[0];
        let linear = held_stiffness(&l, if on { c.kp.value } else { 0.0 }, c.ks.value);
        let s = &r.summary;
        println!(
            "{file:<28} force {:.3} N, x_m − x_s {:.4} mm: stiffness {:.4} N/mm (linear model {:.4} N/mm)",
            s.steady.f_hand_n,
            s.steady.error_m * 1e3,
            s.steady_stiffness_n_per_m.unwrap_or(f64::NAN) * 1e-3,
            linear * 1e-3
        );
    }
    Ok(())
}
