//! Pushing a box across a floor with Coulomb friction, headless: the slave pushes a 2 kg box
//! (μ = 0.3) at 20 mm/s and then 40 mm/s. The operator feels μ·m·g plus the viscous terms
//! (piston friction and the laminar line resistance, both ∝ v), and the box's inertia at the
//! speed change. The example prints felt and contact force per constant-speed phase next to
//! that closed-form prediction, from `assets/scenarios/box_push_5m.toml`.
//!
//! Run with `cargo run --release --example box_push`.

use pneumatic_teleop::scenario::{self, config::Obstacle, Scenario};
use pneumatic_teleop::transparency::steady::window_mean;
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios/box_push_5m.toml");
    let sc = Scenario::from_file(&path)?;
    let (mass, mu) = match sc.config.slave.obstacles.first() {
        Some(Obstacle::Box(b)) => (b.mass, b.friction),
        _ => return Err("the scenario needs a box".into()),
    };
    let c = &sc.circuit;
    let ap = c.cylinders[0].area.value;
    // Viscous terms: β per piston, 32·μ·L·A_p²/(A·D²) per line (Hagen–Poiseuille).
    let b_visc: f64 = c.cylinders.iter().map(|cy| cy.friction.value).sum::<f64>()
        + c.lines
            .iter()
            .map(|l| {
                let a = std::f64::consts::PI * l.diameter.value * l.diameter.value / 4.0;
                32.0 * c.gas.viscosity.value * l.length.value * ap * ap
                    / (a * l.diameter.value * l.diameter.value)
            })
            .sum::<f64>();
    let r = scenario::run(&sc, |_| {})?;
    println!(
        "μ·m·g = {:.4} N, viscous terms {b_visc:.3} N·s/m",
        mu * mass * 9.81
    );
    println!("phase            v [mm/s]   felt [N]  contact [N]  μmg + B·v [N]");
    for (name, t0, t1) in [("20 mm/s", 2.0, 3.4), ("40 mm/s", 4.2, 4.9)] {
        let v = window_mean(&r.trace, t0, t1, |row| row.v_slave_m_s);
        let fh = window_mean(&r.trace, t0, t1, |row| row.f_hand_n);
        let fc = window_mean(&r.trace, t0, t1, |row| row.f_contact_n);
        println!(
            "{name:<14} {:9.2} {:10.4} {:12.4} {:14.4}",
            v * 1e3,
            fh,
            fc,
            mu * mass * 9.81 + b_visc * v
        );
    }
    Ok(())
}
