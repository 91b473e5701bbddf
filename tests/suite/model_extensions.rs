//! The model beyond the paper's simulation (issue 16), tested on the whole rig against closed
//! forms: valve null offset → error at rest.

use pneumatic_teleop::scenario::{self, Scenario};
use std::path::Path;

fn rig_scenario(parameters: &str, operator: &str, duration: f64) -> Scenario {
    let text = format!(
        "rig = \"builtin:teleop_5m\"\nduration = {duration}\n[parameters]\n{parameters}\n\
         [operator]\n{operator}\n[slave]\nmode = \"free\"\n"
    );
    Scenario::from_str(&text, "model_extensions.toml", Path::new(".")).unwrap()
}

#[test]
fn valve_null_offsets_give_the_closed_form_error_at_rest() {
    // At rest every flow is zero, so each (zero-lap) spool sits where its offset is cancelled:
    // x_v = −x_0,n, i.e. u_n = −x_0,n/K_v = K_p·(P_ref,n − P_mn). The free slave at rest has
    // P_s1 = P_s2, and the resting lines give P_m1 = P_s2, P_m2 = P_s1, so P_m1 = P_m2 and
    // P_ref,2 − P_ref,1 = K_s·e/A_p = (x_0,1 − x_0,2)/(K_v·K_p):
    //   e = x_m − x_s = A_p·(x_0,1 − x_0,2)/(K_s·K_v·K_p).
    // With the paper's gains a 1 % offset difference gives ≈ 0.3 mm (the experiment's 0.6 mm
    // at rest is a 2 % difference).
    for (x01, x02) in [(0.01, -0.01), (0.0, 0.01), (-0.005, 0.0)] {
        let sc = rig_scenario(
            &format!("\"valve.v1.null_offset\" = {x01}\n\"valve.v2.null_offset\" = {x02}"),
            "drive = \"hand_position\"\nprofile = { kind = \"hold\" }",
            6.0,
        );
        let c = &sc.circuit;
        let ctrl = &c.controllers[0];
        let a_p = c.cylinders[0].area.value;
        let k_v = c.valves[0].spool.gain.value;
        let expect = a_p * (x01 - x02) / (ctrl.ks.value * k_v * ctrl.kp.value);
        let r = scenario::run(&sc, |_| {}).unwrap();
        let e = r.summary.steady.error_m;
        // The steady window's mean. Measured 0.003–0.006 % off; the bound, 0.5 %, leaves room
        // for the settling transient left after 6 s (slowest closed-loop pole ≈ 1 s) and the
        // slave's f32 position floor (≈ 1e-7 m, 0.07 % of the smallest case).
        assert!(
            (e - expect).abs() <= 0.005 * expect.abs(),
            "x0 = ({x01}, {x02}): rest error {e:e} m, closed form {expect:e} m"
        );
    }
}

#[test]
fn slave_seal_friction_stops_the_slave_inside_the_stiction_band_and_holds_it() {
    // Slave seal friction F_c = 1.7 N, F_b = 2.2 N; the hand moves 40 mm and holds. At rest the
    // slave is held by stiction, so the rig is the held-slave case: the operator feels
    // K_s·(x_m − x_s) (the transmission stiffness), and the slave stays only while that force
    // is below break-away: |e| ≤ F_b/K_s. Both at the 1 ms step and at Bevy's 1/60 s.
    use pneumatic_teleop::rig::build::JointMode;
    for (dt, joints) in [
        (1e-3, JointMode::Impulse),
        (1.0 / 60.0, JointMode::Impulse),
        (1e-3, JointMode::Multibody),
    ] {
        let mut sc = rig_scenario(
            "\"cylinder.slave.coulomb_friction\" = 1.7\n\
             \"cylinder.slave.breakaway_friction\" = 2.2\n\
             \"cylinder.slave.stribeck_velocity\" = 0.005",
            "drive = \"hand_position\"\n\
             profile = { kind = \"ramp\", to = 0.1775, start = 0.2, duration = 2.0 }",
            5.0,
        );
        sc.config.physics_step = dt;
        sc.config.joints = joints;
        let ks = sc.circuit.controllers[0].ks.value;
        let r = scenario::run(&sc, |_| {}).unwrap();
        assert!(r.summary.bounded, "dt {dt} {joints:?}: unbounded");
        let last = r.trace.last().unwrap();
        let e = last.x_master_m - last.x_slave_m;
        assert!(
            e.abs() <= 2.2 / ks,
            "dt {dt}: rest error {e:e} m beyond F_b/K_s = {:e} m",
            2.2 / ks
        );
        // Stuck: over the last second the slave does not move (f32 floor ≈ 1e-7 m) at 1 ms. At
        // 1/60 s it creeps by ≈ 2e-5 m/s, against the pneumatic force on it: a drift of
        // Rapier's sub-step solve of the friction lock beside the joint's gas-spring motor at
        // that step (docs/model.md, limitations); bounded here at 5e-5 m over the second.
        let creep_bound = if dt < 2e-3 { 1e-6 } else { 5e-5 };
        let t_end = last.t_s;
        let xs: Vec<f64> = r
            .trace
            .iter()
            .filter(|row| row.t_s >= t_end - 1.0)
            .map(|row| row.x_slave_m)
            .collect();
        let span = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - xs.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!(
            span < creep_bound,
            "dt {dt}: slave crept {span:e} m at rest"
        );
        // Held by stiction: felt force = K_s·e. 1 %: the controller's steady state is exact,
        // the residue is the master's settling and the hand damper (measured < 0.5 %).
        let felt = last.f_hand_n;
        assert!(
            (felt - ks * e).abs() <= 0.01 * (ks * e).abs(),
            "dt {dt}: felt {felt} N vs K_s·e = {} N",
            ks * e
        );
    }
}
