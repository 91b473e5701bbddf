//! Steps the default wall scenario (the slave in steady contact) `N` times after settling, bare
//! (Rapier's step alone, `bare`) or whole (`full`: pneumatics, operator, contact read-out), so
//! that `valgrind --tool=callgrind` counts the instructions of exactly those steps:
//! `scripts/callgrind_step.sh` runs it twice (N and 2N) and reports the difference per step
//! with the functions it is spent in (docs/performance.md, "The Rapier step").
//!
//! `cargo run --release --example step_profile -- bare 20000 [impulse|multibody] [SOLVER_ITERATIONS]`

use pneumatic_teleop::rig::build::JointMode;
use pneumatic_teleop::scenario::{Scenario, Simulation};

fn main() {
    let mut args = std::env::args().skip(1);
    let mode = args.next().unwrap_or_else(|| "full".into());
    let n: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(10_000);
    let joints = match args.next().as_deref() {
        Some("multibody") => JointMode::Multibody,
        _ => JointMode::Impulse,
    };
    let mut sc = Scenario::default_wall().expect("embedded scenario");
    sc.config.joints = joints;
    // Rapier's sub-steps per step (`solver_iterations`; Rapier's default 4).
    sc.config.solver_iterations = args.next().and_then(|s| s.parse().ok());
    let mut sim = Simulation::new(&sc).expect("world builds");
    while sim.time < 2.5 {
        sim.step();
    }
    let t0 = std::time::Instant::now();
    match mode.as_str() {
        "bare" => (0..n).for_each(|_| sim.world.step()),
        _ => (0..n).for_each(|_| {
            std::hint::black_box(sim.step());
        }),
    }
    let per = t0.elapsed().as_secs_f64() / n.max(1) as f64;
    println!("{mode} {n} steps: {:.2} µs per step", per * 1e6);
}
