//! Rigid-wall contact cycle, headless: the hand drives the master at 0.26 m/s so the slave hits
//! a wall at about 0.2 m/s, pushes steadily, then lets go. The example prints the phases: the
//! impact (peak contact and felt force, penetration), the steady push (felt vs contact force)
//! and the release, from `assets/scenarios/wall_impact_5m.toml`.
//!
//! Run with `cargo run --release --example wall_impact`.

use pneumatic_teleop::scenario::{self, config::Obstacle, Scenario};
use pneumatic_teleop::transparency::steady::window_mean;
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios/wall_impact_5m.toml");
    let sc = Scenario::from_file(&path)?;
    let wall = match sc.config.slave.obstacles.first() {
        Some(Obstacle::Wall(wall)) => wall.position,
        _ => return Err("the scenario needs a wall".into()),
    };
    let r = scenario::run(&sc, |_| {})?;
    let first = r.trace.iter().position(|row| row.f_contact_n > 0.01);
    if let Some(i) = first {
        let row = &r.trace[i];
        println!(
            "impact at {:.3} s, slave at {:.3} m/s",
            row.t_s,
            r.trace[i - 1].v_slave_m_s
        );
    }
    let max = |f: fn(&scenario::TraceRow) -> f64| r.trace.iter().map(f).fold(f64::MIN, f64::max);
    println!("peak contact force  {:8.3} N", max(|row| row.f_contact_n));
    println!("peak felt force     {:8.3} N", max(|row| row.f_hand_n));
    println!(
        "penetration         {:8.3} mm (end effector beyond the wall face)",
        (max(|row| row.x_slave_m) - wall) * 1e3
    );
    let fh = window_mean(&r.trace, 2.2, 2.6, |row| row.f_hand_n);
    let fc = window_mean(&r.trace, 2.2, 2.6, |row| row.f_contact_n);
    println!(
        "steady push         felt {fh:.4} N, contact {fc:.4} N ({:+.4} %)",
        100.0 * (fh / fc - 1.0)
    );
    let end = r.trace.last().ok_or("empty trace")?;
    println!(
        "after release       contact {:.4} N, slave {:.2} mm behind the wall",
        end.f_contact_n,
        (wall - end.x_slave_m) * 1e3
    );
    Ok(())
}
