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
