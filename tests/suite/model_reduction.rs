//! The reduction of large sparse plants (`analysis::reduce`, issue 25): a reduced model against
//! the full one where the reduction never looked (between its check frequencies, and through
//! the ZOH, which folds every frequency into the band), and the rig's loop figures computed on
//! the reduced plant against the full plant's. Expected values are the full model's own.

use nalgebra::{Complex, DMatrix};
use pneumatic_teleop::analysis::loops::tracking_bandwidth;
use pneumatic_teleop::analysis::lti::{log_grid, Domain, Lti};
use pneumatic_teleop::analysis::reduce::{reduce, CHECK_F_LO_HZ, REDUCTION_TOL};
use pneumatic_teleop::analysis::{self, Timing};

/// A chain of `k` masses `m` \[kg\] joined by springs `s` \[N/m\] with dampers `c` \[N·s/m\]
/// between neighbours and `c_g` to ground at each mass, the last one tied to ground by a spring:
/// Rayleigh damping `ζ(ω) = c_g/(2mω) + c·ω/(2s)`, at least `sqrt(c_g·c/(m·s))` (0.063 here)
/// at every mode. Input: a force on the first mass; outputs: the first and last positions.
fn chain(k: usize) -> Lti {
    let (m, s, c, c_g) = (1e-3, 1e4, 2.0, 2e-2);
    let n = 2 * k;
    let mut a = DMatrix::zeros(n, n);
    for i in 0..k {
        let (x, v) = (2 * i, 2 * i + 1);
        a[(x, v)] = 1.0;
        a[(v, v)] -= c_g / m;
        for j in [i.wrapping_sub(1), i + 1] {
            // Neighbour j (the last mass's right neighbour is the ground).
            let ground = j == k;
            if j == usize::MAX {
                continue;
            }
            a[(v, x)] -= s / m;
            a[(v, v)] -= c / m;
            if !ground {
                a[(v, 2 * j)] += s / m;
                a[(v, 2 * j + 1)] += c / m;
            }
        }
    }
    let mut b = DMatrix::zeros(n, 1);
    b[(1, 0)] = 1.0 / m;
    let mut cm = DMatrix::zeros(2, n);
    cm[(0, 0)] = 1.0;
    cm[(1, n - 2)] = 1.0;
    Lti {
        a,
        b,
        c: cm,
        d: DMatrix::zeros(2, 1),
        domain: Domain::Continuous,
    }
}

/// Largest `|G_r − G| / max(|G|, 1e-3·max|G|)` over `vals` (per output, the reduction's own
/// error measure).
fn rel_error(full: &[DMatrix<Complex<f64>>], red: &[DMatrix<Complex<f64>>]) -> f64 {
    let mut worst = 0.0f64;
    for o in 0..full[0].nrows() {
        let peak = full.iter().map(|g| g[(o, 0)].norm()).fold(0.0, f64::max);
        for (g, r) in full.iter().zip(red) {
            let scale = g[(o, 0)].norm().max(1e-3 * peak);
            worst = worst.max((r[(o, 0)] - g[(o, 0)]).norm() / scale);
        }
    }
    worst
}

fn responses(model: &Lti, freqs: &[f64]) -> Vec<DMatrix<Complex<f64>>> {
    let ev = model.evaluator();
    freqs
        .iter()
        .map(|&f| ev.eval_matrix_at(model.freq_var(f)))
        .collect()
}

#[test]
fn a_reduced_chain_matches_the_full_one_between_its_check_points_and_through_the_zoh() {
    // 300 masses, 600 states: modes from 2.6 Hz to 1 kHz, every one damped by ζ ≥ 0.063.
    let full = chain(300);
    let period = 1e-3;
    let red = reduce(&full, 100.0 / period, REDUCTION_TOL).expect("the chain reduces");
    assert!(red.info.order < full.order() / 2, "{:?}", red.info);
    assert!(red.info.max_rel_error <= REDUCTION_TOL);
    // Continuous, at the geometric midpoints of the check grid (never interpolated nor
    // checked). The stated limitation: resonances with ζ above 0.05 are resolved by the grid, so
    // between points the error may exceed the tolerance on the grid by the curvature between
    // them, not by orders of magnitude: 10× the tolerance.
    let grid = log_grid(CHECK_F_LO_HZ, 100.0 / period, 24);
    let mids: Vec<f64> = grid.windows(2).map(|w| (w[0] * w[1]).sqrt()).collect();
    let e = rel_error(&responses(&full, &mids), &responses(&red.lti, &mids));
    assert!(e <= 10.0 * REDUCTION_TOL, "between check points: {e:.2e}");
    // Sampled: the dense ZOH of the full chain against the reduced chain's, up to Nyquist.
    // The folded response's error is the grid's (≤ 1e-5) plus the tail beyond 100/T, where
    // G − G_r falls as 1/s³ (matched CB, CAB): the same 10× the tolerance.
    let freqs = log_grid(1e-2, 0.999 * 0.5 / period, 40);
    let e = rel_error(
        &responses(&full.zoh(period), &freqs),
        &responses(&red.lti.zoh(period), &freqs),
    );
    assert!(e <= 10.0 * REDUCTION_TOL, "through the ZOH: {e:.2e}");
}

#[test]
fn the_5m_distributed_rigs_loop_figures_on_the_reduced_plant_equal_the_full_plants() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let sc = pneumatic_teleop::scenario::Scenario::from_str(
        "rig = \"teleop_5m_distributed.urdf\"\nduration = 1.0\n[operator]\n\
         drive = \"hand_position\"\nprofile = { kind = \"hold\" }\n",
        "reduction.toml",
        &root.join("urdf"),
    )
    .expect("rig loads");
    let base = analysis::stiffness_loop(&sc).unwrap();
    let c = base.plant.network.controllers()[base.controller].clone();
    let full = base.clone().reduce_from(usize::MAX);
    let reduced = base.reduce_from(0);
    for timing in [Timing::Sampled, Timing::Continuous] {
        let freqs = full.default_grid(timing);
        let a = full.analyse(c.kp, c.ks, timing, &freqs);
        let b = reduced.analyse(c.kp, c.ks, timing, &freqs);
        let info = &reduced.reduction().expect("832 states reduce").info;
        assert!(info.order < info.full_order / 2, "{info:?}");
        // A relative error ε ≤ 1e-5 in the loop gain moves its phase by ≤ 1e-5 rad (6e-4°)
        // and its magnitude by ≤ 1e-4 dB; the crossovers move by ε over the slope of |L| and of
        // its phase there: 1e-3 (° and dB) and 1e-4 (relative) leave room for both.
        let (ma, mb) = (a.margins, b.margins);
        assert!(
            (ma.phase_margin_deg - mb.phase_margin_deg).abs() < 1e-3,
            "{timing:?}: {ma:?} vs {mb:?}"
        );
        assert!(
            (ma.gain_margin_db - mb.gain_margin_db).abs() < 1e-3,
            "{timing:?}: {ma:?} vs {mb:?}"
        );
        assert!(
            (ma.crossover_hz / mb.crossover_hz - 1.0).abs() < 1e-4,
            "{timing:?}: {ma:?} vs {mb:?}"
        );
        assert_eq!(a.closed_loop_stable, b.closed_loop_stable, "{timing:?}");
        // Poles are not compared one by one: only G is matched, and a Ritz value of a mode
        // that carries little of G can sit far from the full model's pole (measured: a real
        // pole at −9.2 1/s moved by 1e-4 of its magnitude, a weakly observable 350 Hz line
        // mode by 15 %), which the stability flag above and the margins do not feel.
        let (bw_a, bw_b) = (
            tracking_bandwidth(&full, c.kp, c.ks, timing),
            tracking_bandwidth(&reduced, c.kp, c.ks, timing),
        );
        // The −3 dB point moves by ε over |d ln|G|/d ln f| (about 1 there): 1e-4 relative.
        assert!(
            (bw_a / bw_b - 1.0).abs() < 1e-4,
            "{timing:?}: {bw_a} vs {bw_b}"
        );
    }
}

/// The bordered band solve (the pistons' states taken out of the band, module doc of
/// `analysis::banded`) on the 5 m distributed rig's loaded plant, balanced as the reduction
/// balances it, over the reduction's check range: G from the bordered solve against G from a
/// dense LU with partial pivoting (an independent solve of the same system), and the plain
/// band LU's for scale.
#[test]
fn the_bordered_band_solve_equals_a_dense_lu_on_the_5m_rig() {
    use nalgebra::{Complex, DMatrix};
    use pneumatic_teleop::analysis::banded::BandedEvaluator;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let sc = pneumatic_teleop::scenario::Scenario::from_str(
        "rig = \"teleop_5m_distributed.urdf\"\nduration = 1.0\n[operator]\n\
         drive = \"hand_position\"\nprofile = { kind = \"hold\" }\n",
        "border.toml",
        &root.join("urdf"),
    )
    .expect("rig loads");
    let l = analysis::stiffness_loop(&sc).unwrap();
    let p = &l.plant;
    let border = p.piston_states();
    assert_eq!(border.len(), 4, "two free pistons, x and v each");
    let (a, b, c) = p.lti.balanced();
    let plain = BandedEvaluator::new(&a, &b, &c).expect("sparse");
    let bordered = BandedEvaluator::new_bordered(&a, &b, &c, &border).expect("sparse");
    assert_eq!(bordered.border(), 4, "the border pays on a ring of lines");
    let ((pl, pu), (bl, bu)) = (plain.bandwidths(), bordered.bandwidths());
    assert!(bl + bu < pl + pu, "{pl}+{pu} -> {bl}+{bu}");
    let n = a.nrows();
    let cc = c.map(|x| Complex::new(x, 0.0));
    let bc = b.map(|x| Complex::new(x, 0.0));
    let mut worst = [0.0f64; 2];
    for k in 0..=18 {
        // 1e-4 Hz to 1e5 Hz, 2 points per decade (the reduction's check range).
        let f = 1e-4 * 10f64.powf(k as f64 / 2.0);
        let v = Complex::new(0.0, 2.0 * std::f64::consts::PI * f);
        let m = DMatrix::from_fn(n, n, |i, j| {
            let d = if i == j { v } else { Complex::new(0.0, 0.0) };
            d - Complex::new(a[(i, j)], 0.0)
        });
        let dense = &cc * m.lu().solve(&bc).expect("not a pole");
        let peak = dense.iter().map(|z| z.norm()).fold(0.0, f64::max);
        for (w, ev) in worst.iter_mut().zip([&plain, &bordered]) {
            let g = ev.transfer_at(v).expect("not a pole");
            for (x, y) in g.iter().zip(dense.iter()) {
                // Each entry against its own size, floored at 1e-9 of the largest entry
                // (entries through zero carry only absolute round-off).
                *w = w.max((x - y).norm() / y.norm().max(1e-9 * peak));
            }
        }
    }
    // Backward-stable solves of one system differ by its condition number times ε; near
    // 1e-4 Hz the trapped gas mass makes vI − A nearly singular (κ up to ~1e8). Measured
    // (2026-12-18, 4 points per decade): plain band 1.6e-8, bordered 3.0e-10. The bordered
    // solve is the reduction's reference for its 1e-5 tolerance: 1e-8 keeps it 1000× below;
    // the plain band LU (the unreduced models' evaluator) is held to 1e-7.
    assert!(worst[1] <= 1e-8, "bordered: {:.2e}", worst[1]);
    assert!(worst[0] <= 1e-7, "plain: {:.2e}", worst[0]);
}
