//! `linearize`: the linear model about the equilibrium and its margins.

use crate::{progress_bar, scenario_or_rig, Res};
use pneumatic_teleop::analysis::{self, Timing};
use std::path::Path;

pub(crate) fn linearize(path: &Path, json: bool, timing: Timing) -> Res {
    let sc = scenario_or_rig(path)?;
    let mut bar = progress_bar();
    let lin = analysis::export::linearization_with(&sc, timing, json, &mut |f, _| bar(f))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&lin)?);
        return Ok(());
    }
    println!(
        "linear model          {} ({} states, {:?})",
        lin.source,
        lin.states.len(),
        timing
    );
    if let Some(b) = &lin.line_band {
        print_band(b);
    }
    if let Some(r) = &lin.model_reduction {
        println!(
            "model reduction       {} -> {} states (rational Krylov, {} shifts): max relative error {:.1e} over {} frequencies {:.0e}..{:.0e} Hz",
            r.full_order, r.order, r.shifts, r.max_rel_error, r.check_points, r.f_lo_hz, r.f_hi_hz
        );
    }
    println!(
        "operating point       P_eq {:.4} bar abs, residual {:.2e} 1/s",
        lin.p_eq_pa * 1e-5,
        lin.residual
    );
    println!(
        "gains                 K_p {:.3} V/bar, K_s {:.3} N/mm, period {:.3} ms",
        lin.kp_v_per_pa * 1e5,
        lin.ks_n_per_m * 1e-3,
        lin.period_s * 1e3
    );
    println!(
        "phase margin          {:.2} deg at {:.3} Hz",
        lin.margins.phase_margin_deg, lin.margins.crossover_hz
    );
    println!(
        "gain margin           {:.2} dB at {:.3} Hz",
        lin.margins.gain_margin_db, lin.margins.phase_crossover_hz
    );
    println!("closed loop stable    {}", lin.closed_loop_stable);
    println!(
        "held stiffness        closed loop {:.4} N/mm, passive (K_p = 0) {:.4} N/mm",
        lin.closed_loop_stiffness_n_per_m * 1e-3,
        lin.passive_stiffness_n_per_m * 1e-3
    );
    println!("tracking bandwidth    {:.3} Hz", lin.bandwidth_hz);
    println!("states:");
    for (s, v) in lin.states.iter().zip(&lin.operating_point) {
        println!("  {:<24} {:>14.6e} {}", s.name, v, s.unit);
    }
    Ok(())
}

/// What `analysis::line_band` chose for lines whose rig leaves `max_frequency` out.
pub(crate) fn print_band(b: &analysis::line_band::BandChoice) {
    println!(
        "line band             {:.2} Hz chosen for {} ({} states): margins within {:.4} deg and {:.4} dB of {:.2} Hz (set max_frequency in the rig to decide it)",
        b.band_hz,
        b.lines.join(", "),
        b.states,
        b.phase_margin_change_deg,
        b.gain_margin_change_db,
        b.previous_band_hz
    );
}
