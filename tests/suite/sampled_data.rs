//! The sampled controller's response to a continuous master motion
//! (`StiffnessLoop::sampled_motion_response`, `analysis::loops::hybrid`): against an
//! independent time-domain simulation of the linear sampled-data loop, and against the
//! continuous controller where the two must agree.

use nalgebra::{Complex, DMatrix, DVector};
use pneumatic_teleop::analysis::loops::{tracking_response, STABILITY_TOL};
use pneumatic_teleop::analysis::{self, Load, StiffnessLoop, Timing};
use pneumatic_teleop::scenario::Scenario;
use pneumatic_teleop::transparency::impedance::predicted_zt;
use pneumatic_teleop::transparency::zwidth::{environment_loop, Environment};
use std::f64::consts::PI;
use std::path::Path;

/// The shipped 5 m rig (paper gains, 1 kHz controller) with a held master.
fn rig_5m() -> Scenario {
    let text = "rig = \"../../urdf/teleop_5m.urdf\"\nduration = 1.0\n\
                [operator]\ndrive = \"hand_position\"\nprofile = { kind = \"hold\" }\n";
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios");
    Scenario::from_str(text, "test.toml", &base).expect("scenario loads")
}

/// What a lock-in at `f` measures on the time-domain run: `Z_t = F̂_hand/V̂_m` [N·s/m] and
/// `x̂_s/x̂_m` [-].
struct LockIn {
    zt: Complex<f64>,
    tracking: Complex<f64>,
}

/// The linear sampled-data loop of `l` (master prescribed) simulated in the time domain,
/// independently of the frequency-domain formula: the continuous plant augmented with the
/// master's harmonic oscillator (`X = sin ωt`, `V = ω·cos ωt` as states `ξ = [X, V/ω]`) is
/// propagated exactly over sub-steps `h = T/20` by one matrix exponential (Van Loan, valve
/// voltages held); at every controller instant `t_k = kT` the cascade of the paper reads the
/// sensors, `u_n = K_p·(s_n·(K_s/A_p)·(x_m − x_s) − P_mn)`, `s = [−½, +½]`, and holds `u` to
/// `t_k + T`. The run starts on the periodic orbit: with the motion's period `P` a whole number
/// of controller periods, the closed loop's map over `P` is linear, `q(P) = Ψ·q(0)`, and the
/// plant state that `Ψ` returns to itself, `x₀ = (I − Ψ_xx)⁻¹·Ψ_xξ·ξ₀`, has no transient.
/// Over that one period the felt force `F_hand = m·V̇ + β·V − A_p·(P_m1 − P_m2)` (the master
/// rod's equation), `x_m` and `x_s` are locked in at `ω`, sampled at every sub-step.
fn simulate(l: &StiffnessLoop, kp: f64, ks: f64, f: f64) -> LockIn {
    let p = &l.plant;
    let g = &p.lti;
    let c = &p.network.controllers()[l.controller];
    let valves = c.valves.map(|v| p.input_valve(v));
    let pr = c.p.map(|s| p.output_sensor(s));
    let (xm, xs) = (p.output_position(l.master), p.output_position(l.slave));
    let mo = p.input_motion(l.master).expect("master prescribed");
    let n_sub = 20;
    let (t, w) = (l.period, 2.0 * PI * f);
    let h = t / n_sub as f64;
    let n = g.order();
    // [A_aug B_aug; 0 0], A_aug = [A, B_X, ω·B_V; 0, 0, ω; 0, −ω, 0], B_aug = [B_u; 0].
    let mut big = DMatrix::<f64>::zeros(n + 4, n + 4);
    big.view_mut((0, 0), (n, n)).copy_from(&g.a);
    big.view_mut((0, n), (n, 1)).copy_from(&g.b.column(mo));
    big.view_mut((0, n + 1), (n, 1))
        .copy_from(&(g.b.column(mo + 1) * w));
    big[(n, n + 1)] = w;
    big[(n + 1, n)] = -w;
    for (j, &v) in valves.iter().enumerate() {
        big.view_mut((0, n + 2 + j), (n, 1))
            .copy_from(&g.b.column(v));
    }
    let hold = |dt: f64| {
        let e = (&big * dt).exp();
        (
            e.view((0, 0), (n + 2, n + 2)).into_owned(),
            e.view((0, n + 2), (n + 2, 2)).into_owned(),
        )
    };
    // An output row of the augmented state (no feed-through from the valves into these rows).
    let row = |r: usize| -> DVector<f64> {
        for &v in &valves {
            assert_eq!(g.d[(r, v)], 0.0, "valve feed-through into output {r}");
        }
        let mut c_r = DVector::zeros(n + 2);
        c_r.rows_mut(0, n).copy_from(&g.c.row(r).transpose());
        c_r[n] = g.d[(r, mo)];
        c_r[n + 1] = w * g.d[(r, mo + 1)];
        c_r
    };
    let (r_p1, r_p2, r_xm, r_xs) = (row(pr[0]), row(pr[1]), row(xm), row(xs));
    // The controller as a map of the state: u = K_y·q.
    let k = ks / c.area;
    let mut ky = DMatrix::<f64>::zeros(2, n + 2);
    for (i, (s, r_p)) in [(-0.5, &r_p1), (0.5, &r_p2)].into_iter().enumerate() {
        let u_row = (&r_xm - &r_xs) * (kp * s * k) - r_p * kp;
        ky.row_mut(i).copy_from(&u_row.transpose());
    }
    // The closed loop over one controller period, then over the motion's period P.
    let (phi_t, gam_t) = hold(t);
    let per = (1.0 / (f * t)).round() as usize;
    assert!(
        (per as f64 * t * f - 1.0).abs() < 1e-12,
        "{f} Hz: P/T not whole"
    );
    let mut q = periodic_start(&phi_t + &gam_t * &ky, per, n);
    let q_start = q.clone();
    let (phi, gam) = hold(h);
    let mut u = DVector::<f64>::zeros(2);
    let mut next = q.clone();
    let zero = Complex::new(0.0, 0.0);
    let (mut fh, mut xmh, mut xsh) = (zero, zero, zero);
    let (m, beta, area) = (
        p.masses[l.master],
        p.network.cylinder_friction(l.master),
        p.network.cylinder_area(l.master),
    );
    for j in 0..per * n_sub {
        if j % n_sub == 0 {
            u.gemv(1.0, &ky, &q, 0.0);
        }
        // Rectangle sum over one whole period of ω, a whole number of periods T: exact for
        // every line except the sidebands at ω ± 2π·20·i/T (i ≠ 0).
        let ph = Complex::from_polar(1.0, -w * j as f64 * h);
        let (x, v) = (q[n], w * q[n + 1]);
        let dp = r_p1.dot(&q) - r_p2.dot(&q);
        fh += ph * (-m * w * w * x + beta * v - area * dp);
        xmh += ph * r_xm.dot(&q);
        xsh += ph * r_xs.dot(&q);
        next.gemv(1.0, &phi, &q, 0.0);
        next.gemv(1.0, &gam, &u, 1.0);
        std::mem::swap(&mut q, &mut next);
    }
    // Back where it started: the orbit is periodic (round-off of per·20 exact steps).
    let drift = (&q - &q_start).amax() / q_start.amax();
    assert!(drift < 1e-8, "{f} Hz: not periodic, drift {drift:e}");
    LockIn {
        zt: fh / (Complex::new(0.0, w) * xmh),
        tracking: xsh / xmh,
    }
}

/// The augmented state `[x₀, ξ₀ = (0, 1)]` on the periodic orbit of the closed loop whose
/// one-period map is `mc` (order `n + 2`, the oscillator last), over `per` periods: `Ψ = mc^per`
/// (by squaring), `x₀ = (I − Ψ_xx)⁻¹·Ψ_xξ·ξ₀`.
fn periodic_start(mc: DMatrix<f64>, per: usize, n: usize) -> DVector<f64> {
    let mut psi = DMatrix::<f64>::identity(n + 2, n + 2);
    let (mut sq, mut e) = (mc, per);
    while e > 0 {
        if e & 1 == 1 {
            psi = &psi * &sq;
        }
        sq = &sq * &sq;
        e >>= 1;
    }
    let xi0 = nalgebra::Vector2::new(0.0, 1.0);
    let lhs = DMatrix::<f64>::identity(n, n) - psi.view((0, 0), (n, n));
    let x0 = lhs
        .lu()
        .solve(&(psi.view((0, n), (n, 2)) * xi0))
        .expect("closed loop has no mode returning to itself over P");
    let mut q = DVector::<f64>::zeros(n + 2);
    q.rows_mut(0, n).copy_from(&x0);
    q.rows_mut(n, 2).copy_from(&xi0);
    q
}

#[test]
fn sampled_data_response_matches_a_time_domain_simulation_of_the_sampled_loop() {
    // The 5 m rig at the paper's gains, 1 kHz controller, master prescribed, slave free and on
    // a 2 N/mm spring with 5 N·s/m and 0.1 kg. Frequencies whose period is a whole number of
    // controller periods (so the lock-in window is whole periods of both), up to half Nyquist.
    //
    // Tolerance 1e-8 relative (complex): the plant is propagated exactly (one matrix
    // exponential; round-off ~1e-13 per step, accumulating to at most ~1e-8 over the 8·10⁴
    // steps of the longest run); the rectangle sum over whole periods of ω and T at T/20 is
    // exact except for the held command's sidebands at ω ± 2π·20/T (20 kHz), which the plant
    // (100 Hz valve spool, chamber integrator) passes at ~1e-12 of the fundamental; the run
    // starts on the periodic orbit (no transient). Measured ≤ 7e-12. The ZOH model that held
    // the master's motion was 26 % off here at 0.25 Hz (free slave), so the check can fail.
    let sc = rig_5m();
    let l0 = analysis::stiffness_loop(&sc).unwrap();
    let c = &sc.circuit.controllers[0];
    let (kp, ks) = (c.kp.value, c.ks.value);
    let spring = Environment {
        stiffness: 2000.0,
        damping: 5.0,
        mass: 0.1,
    };
    for env in [Environment::FREE, spring] {
        let l = environment_loop(&l0, Load::Fixed, &env).unwrap();
        assert!(l.closed(kp, ks, Timing::Sampled).is_stable(STABILITY_TOL));
        let freqs = [0.25, 2.0, 8.0, 40.0, 250.0];
        let zt = predicted_zt(&l0, &env, kp, ks, Timing::Sampled, &freqs);
        for (&f, z) in freqs.iter().zip(&zt) {
            let sim = simulate(&l, kp, ks, f);
            let err = (sim.zt - z).norm() / z.norm();
            eprintln!("{env:?} {f} Hz: Z_t sim {} model {z}: {err:e}", sim.zt);
            assert!(err < 1e-8, "{f} Hz, {env:?}: Z_t {} vs {z}: {err}", sim.zt);
            if env == Environment::FREE {
                let g = tracking_response(&l0, kp, ks, Timing::Sampled, f);
                let err = (sim.tracking - g).norm() / g.norm();
                eprintln!("{f} Hz: x_s/x_m sim {} model {g}: {err:e}", sim.tracking);
                assert!(err < 1e-8, "{f} Hz: x_s/x_m {} vs {g}: {err}", sim.tracking);
            }
        }
    }
}

#[test]
fn sampled_felt_damping_of_the_free_slave_matches_the_continuous_controller_at_low_frequency() {
    // At 0.25 Hz (ωT = 1.6e-3) the 1 kHz controller is quasi-continuous: the felt damping
    // Re(Z_t) of the free slave (β of both rods plus the lines' Poiseuille drop, 5.74 N·s/m,
    // docs/transparency.md) must be the continuous loop's. The sampled controller differs by
    // its half-sample command delay, a phase ωT/2 = 8e-4 rad on the controller's share of
    // Z_t, whose effect on Re(Z_t) is second order here (measured 5e-9 relative); bound 1e-4,
    // ten times below the 0.1 % to which the Rapier runs agree with the continuous model (the
    // ZOH model that held the master's motion gave 7.25 against 5.75 N·s/m, 26 %). Also the
    // tracking bandwidth, which the calibration's sampled targets use: within 1 % of the
    // continuous one (the hold's lag ωT/2 is 0.06 rad at 18 Hz, and the −3 dB point is a
    // magnitude, moved at second order; measured 0.15 %).
    let sc = rig_5m();
    let l = analysis::stiffness_loop(&sc).unwrap();
    let c = &sc.circuit.controllers[0];
    let (kp, ks) = (c.kp.value, c.ks.value);
    let at = |timing| predicted_zt(&l, &Environment::FREE, kp, ks, timing, &[0.25])[0];
    let (s, k) = (at(Timing::Sampled), at(Timing::Continuous));
    eprintln!("free slave at 0.25 Hz: Z_t sampled {s}, continuous {k}");
    assert!(
        (s.re - k.re).abs() < 1e-4 * k.re,
        "felt damping sampled {} vs continuous {} N·s/m",
        s.re,
        k.re
    );
    let bw = |timing| analysis::loops::tracking_bandwidth(&l, kp, ks, timing);
    let (bs, bc) = (bw(Timing::Sampled), bw(Timing::Continuous));
    eprintln!("tracking bandwidth sampled {bs} Hz, continuous {bc} Hz");
    assert!((bs - bc).abs() < 0.01 * bc, "{bs} vs {bc} Hz");
}
