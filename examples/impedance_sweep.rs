//! Transmitted impedance against a soft object, headless (Lawrence 1993): a multisine force on
//! the master rod (0.25–8 Hz) over a preload keeps the slave on a spring-mounted plate; the
//! example reads `Z_t = F_hand/V_m` and `Z_e = F_contact/V_s` at each line by Fourier transform
//! over whole periods and prints `Z_t/Z_e` next to the linear model's prediction, from
//! `assets/scenarios/impedance_5m.toml`.
//!
//! Run with `cargo run --release --example impedance_sweep`.

use pneumatic_teleop::analysis::{loops::Timing, stiffness_loop};
use pneumatic_teleop::scenario::{self, config::Obstacle, Scenario};
use pneumatic_teleop::transparency::impedance::{predicted_zt, ImpedanceEstimate};
use pneumatic_teleop::transparency::Environment;
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios/impedance_5m.toml");
    let sc = Scenario::from_file(&path)?;
    let env = match sc.config.slave.obstacles.first() {
        Some(Obstacle::SpringPlate(plate)) => Environment {
            stiffness: plate.stiffness,
            damping: plate.damping,
            mass: plate.mass.unwrap_or(0.1),
        },
        _ => return Err("the scenario needs a spring plate".into()),
    };
    let freqs = [0.25, 0.5, 1.0, 2.0, 4.0, 8.0];
    let r = scenario::run(&sc, |_| {})?;
    let est = ImpedanceEstimate::from_trace(&r.trace, 4.0, 12.0, &freqs).ok_or("short trace")?;
    let l = stiffness_loop(&sc)?;
    let c = &sc.circuit.controllers[0];
    let pred = predicted_zt(&l, &env, c.kp.value, c.ks.value, Timing::Sampled, &freqs);
    println!("f [Hz]  |Zt/Ze| [dB] measured  linear   phase [deg] measured  linear");
    for (p, z) in est.points.iter().zip(pred) {
        let q = z / env.impedance(p.freq_hz);
        println!(
            "{:6.2} {:22.3} {:8.3} {:21.2} {:7.2}",
            p.freq_hz,
            p.ratio_db,
            20.0 * q.norm().log10(),
            p.ratio_phase_deg,
            q.arg().to_degrees()
        );
    }
    Ok(())
}
