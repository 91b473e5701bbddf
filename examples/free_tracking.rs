//! Free tracking (paper Fig. 9/10), headless: the hand moves the master ±12.5 mm at 0.4 Hz and
//! the slave, touching nothing, follows. The example prints the position tracking error (mean
//! absolute, RMS, maximum, and at rest) over the last five periods, from
//! `assets/scenarios/tracking_5m.toml`.
//!
//! Run with `cargo run --release --example free_tracking`.

use pneumatic_teleop::scenario::{self, Scenario};
use pneumatic_teleop::transparency::tracking_error;
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios/tracking_5m.toml");
    let sc = Scenario::from_file(&path)?;
    let r = scenario::run(&sc, |_| {})?;
    let t1 = sc.config.duration;
    let e = tracking_error(&r.trace, t1 - 5.0 / 0.4, t1, 1e-3);
    println!("tracking error x_m − x_s over the last 5 periods:");
    println!("  mean absolute  {:.4} mm", e.mean_abs_m * 1e3);
    println!("  RMS            {:.4} mm", e.rms_m * 1e3);
    println!("  maximum        {:.4} mm", e.max_abs_m * 1e3);
    println!(
        "  at rest        {:.4} mm ({:.1} % of the time below 1 mm/s)",
        e.at_rest_mean_abs_m * 1e3,
        100.0 * e.at_rest_fraction
    );
    println!("  real time      {:.1}x", r.summary.real_time_factor);
    Ok(())
}
