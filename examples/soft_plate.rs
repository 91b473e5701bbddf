//! Felt stiffness against soft objects, headless: a plate on a spring is pushed with two force
//! holds on the master rod, for environment stiffnesses from 0.2 to 20 N/mm, controller on and
//! off. The operator feels the transmission and the environment in series,
//! `K_t·K_e/(K_t + K_e)` (`K_t = K_s` with the controller, the trapped-gas spring without); the
//! example prints the simulated felt stiffness next to that, from
//! `assets/scenarios/soft_plate_5m.toml`.
//!
//! Run with `cargo run --release --example soft_plate`.

use pneumatic_teleop::report::suite::felt_stiffness_sweep;
use pneumatic_teleop::scenario::Scenario;
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios/soft_plate_5m.toml");
    let sc = Scenario::from_file(&path)?;
    let points =
        felt_stiffness_sweep(&sc, &[200.0, 1000.0, 5000.0, 20000.0]).map_err(|e| e.to_string())?;
    println!("K_e [N/mm]  controller  felt [N/mm]  series [N/mm]  error");
    for p in points {
        println!(
            "{:10.1}  {:>10}  {:11.4}  {:13.4}  {:+.3} %",
            p.k_env_n_per_m * 1e-3,
            if p.controller { "on" } else { "off" },
            p.felt_n_per_m * 1e-3,
            p.series_n_per_m * 1e-3,
            100.0 * (p.felt_n_per_m / p.series_n_per_m - 1.0)
        );
    }
    Ok(())
}
