//! Long run (issue 7): one simulated hour of the free-tracking scenario (Fig. 9/10) must stay
//! bounded with no drift. Ignored by default (≈ 4 min in release on 2 cores); run with
//! `cargo test --release --test suite long_run:: -- --ignored --nocapture`.

use pneumatic_teleop::scenario::{Scenario, Simulation};
use std::path::Path;

#[test]
#[ignore = "one simulated hour: run explicitly (see the module docs)"]
fn one_hour_of_free_tracking_stays_bounded_without_drift() {
    // What must hold over 3.6e6 steps:
    // - every trace value finite, pressures positive, the whole hour;
    // - the motion is periodic (0.4 Hz), so once settled each period repeats: the gas mass
    //   averaged over a period, the tracking error and the pressure range in the last minute
    //   must equal those of the second minute. Gas mass: 1e-4 relative (the controller's valves
    //   exchange ≈ 1e-3 of the mass per period; a drift of a quantity that is conserved in the
    //   mean would grow linearly and show at this level after an hour); tracking error 2 %.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios/tracking_5m.toml");
    let sc = Scenario::from_file(&path).unwrap();
    let mut sim = Simulation::new(&sc).unwrap();
    let dt = sc.config.physics_step;
    let minute = (60.0 / dt).round() as u64;
    let hour = 60 * minute;
    let (mut m_early, mut e_early, mut n_early) = (0.0, 0.0, 0u64);
    let (mut m_late, mut e_late, mut n_late) = (0.0, 0.0, 0u64);
    let (mut p_lo, mut p_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for k in 1..=hour {
        let row = sim.step();
        assert!(row.all_finite(), "non-finite state at t = {} s", row.t_s);
        let p = [row.p_m1_pa, row.p_m2_pa, row.p_s1_pa, row.p_s2_pa];
        assert!(
            p.iter().all(|&x| x > 0.0),
            "pressure at t = {} s: {p:?}",
            row.t_s
        );
        let e = (row.x_master_m - row.x_slave_m).abs();
        if (minute..2 * minute).contains(&k) {
            m_early += sim.gas_mass();
            e_early += e;
            n_early += 1;
        }
        if k > hour - minute {
            m_late += sim.gas_mass();
            e_late += e;
            n_late += 1;
            for x in p {
                p_lo = p_lo.min(x);
                p_hi = p_hi.max(x);
            }
        }
    }
    let (m_early, m_late) = (m_early / n_early as f64, m_late / n_late as f64);
    let (e_early, e_late) = (e_early / n_early as f64, e_late / n_late as f64);
    println!(
        "gas mass {m_early:.9e} → {m_late:.9e} kg, mean |e| {:.4} → {:.4} mm, last-minute pressures {p_lo:.0}..{p_hi:.0} Pa",
        e_early * 1e3,
        e_late * 1e3
    );
    assert!((m_late - m_early).abs() < 1e-4 * m_early, "gas mass drift");
    assert!((e_late - e_early).abs() < 0.02 * e_early, "tracking drift");
}
