//! Headless contact scenario: the paper's 5 m rig pushes its slave against a rigid wall while
//! the operator's hand ramps forward, and the example prints, every 0.25 s, what the operator
//! feels next to what the wall pushes back with. It drives the simulation step by step through
//! the library API (the same [`Simulation`] the CLI uses), so it is also a template for
//! embedding the rig in your own loop.
//!
//! Run with `cargo run --release --example wall_contact [SCENARIO.toml]`.

use pneumatic_teleop::scenario::{Scenario, Simulation};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scenario = match std::env::args().nth(1) {
        Some(p) => Scenario::from_file(&PathBuf::from(p))?,
        None => Scenario::default_wall()?,
    };
    let mut sim = Simulation::new(&scenario)?;
    let dt = scenario.config.physics_step;
    let every = (0.25 / dt).round().max(1.0) as u64;
    println!("  t [s]  felt [N]  wall [N]  x_m [mm]  x_s [mm]  P_m1 [bar]  P_m2 [bar]");
    while sim.time < scenario.config.duration - 0.5 * dt {
        let row = sim.step();
        if sim.steps % every == 0 {
            println!(
                "{:7.2} {:9.3} {:9.3} {:9.2} {:9.2} {:11.4} {:11.4}",
                row.t_s,
                row.f_hand_n,
                row.f_contact_n,
                row.x_master_m * 1e3,
                row.x_slave_m * 1e3,
                row.p_m1_pa * 1e-5,
                row.p_m2_pa * 1e-5
            );
        }
    }
    Ok(())
}
