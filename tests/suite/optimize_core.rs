//! The design optimiser's numerics (`pneumatic_teleop::optimize`, issue 28) on problems with
//! known answers: NSGA-II on ZDT1–3 (Zitzler, Deb & Thiele 2000) against their analytic
//! hypervolumes and on Deb's constrained CONSTR against its analytic front; the hypervolume
//! against hand and lattice counts; Morris on linear and interacting functions; Sobol' on the
//! Ishigami function and an additive linear one; determinism and typed errors.

use std::f64::consts::PI;
use std::sync::atomic::{AtomicUsize, Ordering};

use pneumatic_teleop::optimize::{
    hypervolume, morris, morris_design, morris_from_values, non_dominated, nsga2, sobol,
    sobol_design, sobol_from_values, Bounds, Evaluation, Individual, Nsga2Config, OptimizeError,
    Problem, Rng,
};

/// A ZDT problem (Zitzler, Deb & Thiele, Evol. Comput. 8(2), 2000) on 30 variables in [0, 1]:
/// `f₁ = x₁`, `g = 1 + 9·Σᵢ₌₂ⁿ xᵢ/(n − 1)`, `f₂ = g·h(f₁/g)`; the front is `g = 1`.
struct Zdt {
    bounds: Bounds,
    h: fn(f64, f64) -> f64,
}

impl Zdt {
    fn new(h: fn(f64, f64) -> f64) -> Self {
        Self {
            bounds: Bounds::new(&[(0.0, 1.0); 30]),
            h,
        }
    }
}

impl Problem for Zdt {
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }
    fn n_objectives(&self) -> usize {
        2
    }
    fn evaluate(&self, x: &[f64]) -> Evaluation {
        let g = 1.0 + 9.0 * x[1..].iter().sum::<f64>() / 29.0;
        Evaluation::feasible(vec![x[0], g * (self.h)(x[0], g)])
    }
}

fn zdt1(f1: f64, g: f64) -> f64 {
    1.0 - (f1 / g).sqrt()
}
fn zdt2(f1: f64, g: f64) -> f64 {
    1.0 - (f1 / g).powi(2)
}
fn zdt3(f1: f64, g: f64) -> f64 {
    1.0 - (f1 / g).sqrt() - f1 / g * (10.0 * PI * f1).sin()
}

/// The budget of the ZDT runs: 200 × 250 = 50 000 evaluations. Why not 100: the best any
/// 100-point set can do on ZDT2 against (1, 1) is ≈ 98.6 % of the analytic hypervolume (evenly
/// spread points lose the staircase's triangles, ≈ ½·Σ Δf₁Δf₂; computed for the 2-D staircase
/// of 100 points spread evenly in arc length), so the 1 % target needs more points.
fn zdt_config() -> Nsga2Config {
    Nsga2Config {
        population: 300,
        generations: 250,
        seed: 2026,
        ..Nsga2Config::default()
    }
}

fn front_objectives(pop: &[Individual]) -> Vec<Vec<f64>> {
    non_dominated(pop)
        .into_iter()
        .map(|i| pop[i].evaluation.objectives.clone())
        .collect()
}

fn zdt_ratio(h: fn(f64, f64) -> f64, analytic: f64) -> f64 {
    let pop = nsga2(&Zdt::new(h), &zdt_config(), &|_, _| {}).unwrap();
    hypervolume(&front_objectives(&pop), &[1.0, 1.0]) / analytic
}

/// ZDT1's front `f₂ = 1 − √f₁` against (1, 1): `HV = ∫₀¹ √f₁ df₁ = 2/3`. The final population
/// reaches within 1 % (the target).
#[test]
fn zdt1_hypervolume_within_one_percent() {
    let ratio = zdt_ratio(zdt1, 2.0 / 3.0);
    eprintln!("ZDT1 hypervolume ratio {ratio:.6}");
    assert!((0.99..=1.0).contains(&ratio), "ZDT1 ratio {ratio}");
}

/// ZDT2's front `f₂ = 1 − f₁²` against (1, 1): `HV = ∫₀¹ f₁² df₁ = 1/3`.
#[test]
fn zdt2_hypervolume_within_one_percent() {
    let ratio = zdt_ratio(zdt2, 1.0 / 3.0);
    eprintln!("ZDT2 hypervolume ratio {ratio:.6}");
    assert!((0.99..=1.0).contains(&ratio), "ZDT2 ratio {ratio}");
}

/// ZDT3's disconnected front: the non-dominated parts of `f₂ = 1 − √f₁ − f₁ sin(10πf₁)` (`g = 1`).
/// Its hypervolume against (1, 1), by an independent 1-D scan: the region dominated at abscissa
/// `t` reaches down to the running minimum of `f₂` over `[0, t]`, so
/// `HV = ∫₀¹ (1 − min(1, min_{s≤t} f₂(s))) dt`. The integrand is monotone, so the left and right
/// Riemann sums on 10⁶ intervals bracket it; their mean is within ½·1.8·10⁻⁶ of it.
fn zdt3_analytic() -> f64 {
    let n = 1_000_000;
    let h = 1.0 / f64::from(n);
    let mut run_min = f64::INFINITY;
    let (mut left, mut right) = (0.0, 0.0);
    let mut prev = 0.0;
    for k in 0..=n {
        let t = f64::from(k) * h;
        run_min = run_min.min(zdt3(t, 1.0));
        let height = 1.0 - run_min.min(1.0);
        if k > 0 {
            left += prev * h;
            right += height * h;
        }
        prev = height;
    }
    0.5 * (left + right)
}

#[test]
fn zdt3_hypervolume_within_one_percent() {
    let analytic = zdt3_analytic();
    let ratio = zdt_ratio(zdt3, analytic);
    eprintln!("ZDT3 analytic hypervolume {analytic:.6}, ratio {ratio:.6}");
    assert!((0.99..=1.0).contains(&ratio), "ZDT3 ratio {ratio}");
}

/// Deb's CONSTR (Deb, Pratap, Agarwal & Meyarivan 2002, Table V): minimise `f₁ = x₁`,
/// `f₂ = (1 + x₂)/x₁` on `x₁ ∈ [0.1, 1]`, `x₂ ∈ [0, 5]`, subject to `x₂ + 9x₁ ≥ 6` and
/// `−x₂ + 9x₁ ≥ 1`. Its front: `x₂ = 6 − 9x₁` on `x₁ ∈ [7/18, 2/3]` (both constraints active
/// at 7/18) and `x₂ = 0` on `[2/3, 1]`, i.e. `f₂* = max(7 − 9f₁, 1)/f₁` for `f₁ ∈ [7/18, 1]`.
struct Constr(Bounds);

impl Problem for Constr {
    fn bounds(&self) -> &Bounds {
        &self.0
    }
    fn n_objectives(&self) -> usize {
        2
    }
    fn evaluate(&self, x: &[f64]) -> Evaluation {
        let violation = (6.0 - x[1] - 9.0 * x[0]).max(0.0) + (1.0 + x[1] - 9.0 * x[0]).max(0.0);
        Evaluation {
            objectives: vec![x[0], (1.0 + x[1]) / x[0]],
            violation,
        }
    }
}

/// The analytic front `f₂*(f₁)` of CONSTR.
fn constr_front(f1: f64) -> f64 {
    (7.0 - 9.0 * f1).max(1.0) / f1
}

/// Every final point is feasible and on or above the analytic front (never below it, to
/// rounding: nothing feasible is); every point lies within 0.02 of the front in objectives
/// normalised by the front's extent (`f₁` over 11/18, `f₂` over 8: a convergence tolerance, 2 %
/// of the front's size: the front's left branch lies on the slanted constraint `x₂ = 6 − 9x₁`,
/// which per-variable SBX and mutation approach only gradually); and the hypervolume against
/// `(1, 9)` is within 1 % of the analytic
/// `∫ (9 − f₂*) df₁ = 18·(2/3 − 7/18) − 7 ln(12/7) + 3 − ln(3/2) = 8 − 7 ln(12/7) − ln(3/2)`.
#[test]
fn constr_front_is_feasible_and_analytic() {
    let problem = Constr(Bounds::new(&[(0.1, 1.0), (0.0, 5.0)]));
    let config = Nsga2Config {
        population: 200,
        generations: 250,
        seed: 5,
        ..Nsga2Config::default()
    };
    let pop = nsga2(&problem, &config, &|_, _| {}).unwrap();
    // The analytic front sampled every 1e-5 in f₁ (spacing ≤ 5e-4 normalised: negligible).
    let lo = 7.0 / 18.0;
    let front: Vec<(f64, f64)> = (0..=61_111)
        .map(|k| {
            let f1 = lo + f64::from(k) * 1e-5;
            (f1, constr_front(f1))
        })
        .collect();
    let mut worst = 0.0_f64;
    for ind in &pop {
        assert_eq!(ind.evaluation.violation, 0.0, "infeasible {:?}", ind.x);
        let [f1, f2] = ind.evaluation.objectives[..] else {
            unreachable!("two objectives")
        };
        assert!(f1 >= lo - 1e-12, "f1 {f1} left of the front");
        assert!(
            f2 >= constr_front(f1) * (1.0 - 1e-12),
            "below the front: {f1} {f2}"
        );
        let distance = front
            .iter()
            .map(|&(a, b)| (((f1 - a) / (11.0 / 18.0)).powi(2) + ((f2 - b) / 8.0).powi(2)).sqrt())
            .fold(f64::INFINITY, f64::min);
        worst = worst.max(distance);
    }
    let objectives: Vec<Vec<f64>> = pop
        .iter()
        .map(|p| p.evaluation.objectives.clone())
        .collect();
    let analytic = 8.0 - 7.0 * (12.0_f64 / 7.0).ln() - 1.5_f64.ln();
    let ratio = hypervolume(&objectives, &[1.0, 9.0]) / analytic;
    eprintln!(
        "CONSTR worst normalised distance to the front {worst:.2e}, hypervolume ratio {ratio:.6}"
    );
    assert!(worst < 0.02, "{worst}");
    assert!((0.99..=1.0).contains(&ratio), "{ratio}");
}

/// 2-D by hand: (1,3), (2,2), (3,1) against (4,4) are vertical strips of heights 1, 2, 3 over
/// unit widths: 6. A dominated point (3,3), a duplicate and a point beyond the reference (5,0)
/// add nothing; every order of the points gives the same value (exact: all sums are small
/// integers).
#[test]
fn hypervolume_hand_cases() {
    let mut pts = vec![
        vec![1.0, 3.0],
        vec![2.0, 2.0],
        vec![3.0, 1.0],
        vec![3.0, 3.0],
        vec![2.0, 2.0],
        vec![5.0, 0.0],
    ];
    assert_eq!(hypervolume(&pts, &[4.0, 4.0]), 6.0);
    pts.reverse();
    assert_eq!(hypervolume(&pts, &[4.0, 4.0]), 6.0);
    pts.swap(0, 3);
    assert_eq!(hypervolume(&pts, &[4.0, 4.0]), 6.0);
    // 3-D by inclusion–exclusion: three boxes of 6 each, pairwise overlaps 2 each, the triple
    // overlap 1: 18 − 6 + 1 = 13.
    let p3 = vec![
        vec![1.0, 2.0, 3.0],
        vec![2.0, 3.0, 1.0],
        vec![3.0, 1.0, 2.0],
    ];
    assert_eq!(hypervolume(&p3, &[4.0; 3]), 13.0);
    let mut q3 = p3.clone();
    q3.push(vec![3.0, 3.0, 3.0]);
    q3.rotate_left(2);
    assert_eq!(hypervolume(&q3, &[4.0; 3]), 13.0);
}

/// Against a lattice count: for points with integer coordinates in `[0, 8)` and reference
/// `(8, …)`, the dominated region is a union of unit cells, a cell `c` being in it iff some
/// point is `≤ c` componentwise; counting the cells is exact and shares nothing with the
/// slicing algorithm. 20 random sets each in 2-D and 3-D.
#[test]
fn hypervolume_matches_lattice_count() {
    let mut rng = Rng::new(11);
    for d in [2usize, 3] {
        for _ in 0..20 {
            let n = 1 + rng.below(12);
            #[expect(clippy::cast_precision_loss, reason = "small integers")]
            let pts: Vec<Vec<f64>> = (0..n)
                .map(|_| (0..d).map(|_| rng.below(8) as f64).collect())
                .collect();
            let cells = 8usize.pow(u32::try_from(d).unwrap());
            let count = (0..cells)
                .filter(|&c| {
                    #[expect(clippy::cast_precision_loss, reason = "small integers")]
                    let cell: Vec<f64> = (0..d).map(|k| ((c >> (3 * k)) & 7) as f64).collect();
                    pts.iter().any(|p| p.iter().zip(&cell).all(|(a, b)| a <= b))
                })
                .count();
            #[expect(clippy::cast_precision_loss, reason = "a cell count")]
            let expected = count as f64;
            assert_eq!(hypervolume(&pts, &vec![8.0; d]), expected, "{pts:?}");
        }
    }
}

/// `f = 3x₀ − 2x₁ + 0.5x₂` on ranges 2, 2 and 4: every elementary effect is `aᵢRᵢ`, so
/// `μ = (6, −4, 2)`, `μ* = (6, 4, 2)` and `σ = 0`, to rounding (1e-12 relative: the values are
/// O(10) and each effect is a difference over a step of ≈ 1).
#[test]
fn morris_linear_function_is_exact() {
    let bounds = Bounds::new(&[(0.0, 2.0), (-1.0, 1.0), (10.0, 14.0)]);
    let f = |x: &[f64]| vec![3.0 * x[0] - 2.0 * x[1] + 0.5 * x[2]];
    let r = morris(&bounds, 10, 4, 3, &f).unwrap();
    for (i, (mu, star)) in [(6.0, 6.0), (-4.0, 4.0), (2.0, 2.0)]
        .into_iter()
        .enumerate()
    {
        assert!(
            (r.mu[0][i] - mu).abs() < 1e-12 * 6.0,
            "mu {i}: {}",
            r.mu[0][i]
        );
        assert!((r.mu_star[0][i] - star).abs() < 1e-12 * 6.0);
        assert!(r.sigma[0][i] < 1e-11, "sigma {i}: {}", r.sigma[0][i]);
    }
}

/// `f = x₀ + x₁x₂ + x₃` on [0, 1]⁴: the effects of x₀ and x₃ are 1 on every trajectory
/// (`σ = 0` to rounding), those of x₁ and x₂ are the other one's value, which differs between
/// trajectories, so their `σ > 0` (on the 4-level grid the other factor is one of 0, 1/3, 2/3,
/// 1: σ is at least ≈ 0.1 unless 20 trajectories all draw the same level). A second output,
/// `x₀` alone, has `μ* = (1, 0, 0, 0)`.
#[test]
fn morris_interaction_shows_in_sigma_only() {
    let bounds = Bounds::new(&[(0.0, 1.0); 4]);
    let f = |x: &[f64]| vec![x[0] + x[1] * x[2] + x[3], x[0]];
    let r = morris(&bounds, 20, 4, 8, &f).unwrap();
    for i in [0, 3] {
        assert!(r.sigma[0][i] < 1e-12, "sigma {i} {}", r.sigma[0][i]);
        assert!((r.mu_star[0][i] - 1.0).abs() < 1e-12);
    }
    for i in [1, 2] {
        assert!(r.sigma[0][i] > 0.1, "sigma {i} {}", r.sigma[0][i]);
    }
    assert_eq!(r.mu_star[1], vec![1.0, 0.0, 0.0, 0.0]);
}

/// The Ishigami function `sin x₁ + a sin² x₂ + b x₃⁴ sin x₁` on [−π, π]³, a = 7, b = 0.1
/// (Ishigami & Homma 1990; Saltelli et al. 2010): `V = a²/8 + bπ⁴/5 + b²π⁸/18 + ½`,
/// `V₁ = ½(1 + bπ⁴/5)²`, `V₂ = a²/8`, `V₃ = 0`, `V₁₃ = 8b²π⁸/225`; so S₁ = 0.3139,
/// S₂ = 0.4424, S₃ = 0, S_T1 = (V₁ + V₁₃)/V, S_T2 = S₂, S_T3 = V₁₃/V = 0.2437. With N = 40 000
/// (200 000 evaluations) each estimate is within 4 of its standard errors (the estimator is a
/// mean of N independent terms; 4σ leaves a 6·10⁻⁵ chance per index), and those errors are below
/// 0.01 (so the check has teeth).
#[test]
fn sobol_ishigami_matches_analytic_indices() {
    let (a, b) = (7.0, 0.1);
    let bounds = Bounds::new(&[(-PI, PI); 3]);
    let f =
        move |x: &[f64]| vec![x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin()];
    let r = sobol(&bounds, 40_000, 17, &f).unwrap();
    let pi4 = PI.powi(4);
    let v = a * a / 8.0 + b * pi4 / 5.0 + b * b * pi4 * pi4 / 18.0 + 0.5;
    let v1 = 0.5 * (1.0 + b * pi4 / 5.0).powi(2);
    let v2 = a * a / 8.0;
    let v13 = 8.0 * b * b * pi4 * pi4 / 225.0;
    let s1 = [v1 / v, v2 / v, 0.0];
    let st = [(v1 + v13) / v, v2 / v, v13 / v];
    assert!((s1[0] - 0.3139).abs() < 1e-4 && (s1[1] - 0.4424).abs() < 1e-4);
    assert!((st[2] - 0.2437).abs() < 1e-4);
    for i in 0..3 {
        let (e1, et) = (r.first_order_se[0][i], r.total_se[0][i]);
        eprintln!(
            "Ishigami S{} = {:.4} ± {e1:.4} (analytic {:.4}), ST = {:.4} ± {et:.4} ({:.4})",
            i + 1,
            r.first_order[0][i],
            s1[i],
            r.total[0][i],
            st[i]
        );
        assert!(e1 < 0.01 && et < 0.01, "standard errors {e1} {et}");
        assert!((r.first_order[0][i] - s1[i]).abs() < 4.0 * e1, "S{}", i + 1);
        assert!((r.total[0][i] - st[i]).abs() < 4.0 * et, "ST{}", i + 1);
    }
}

/// An additive linear function `Σ aᵢxᵢ`, xᵢ uniform with variance `Rᵢ²/12`: `Sᵢ = S_Tᵢ =
/// aᵢ²σᵢ²/Σⱼ aⱼ²σⱼ²`; each estimate within 4 standard errors (as for Ishigami).
#[test]
fn sobol_additive_linear_function() {
    let a = [1.0, -2.0, 0.5, 0.0];
    let bounds = Bounds::new(&[(0.0, 1.0), (2.0, 3.0), (-2.0, 2.0), (0.0, 5.0)]);
    let var: Vec<f64> = (0..4)
        .map(|i| a[i] * a[i] * bounds.range(i).powi(2) / 12.0)
        .collect();
    let total: f64 = var.iter().sum();
    let f = move |x: &[f64]| vec![x.iter().zip(&a).map(|(x, a)| x * a).sum()];
    let r = sobol(&bounds, 20_000, 4, &f).unwrap();
    for (i, v) in var.iter().enumerate() {
        let s = v / total;
        let (e1, et) = (r.first_order_se[0][i], r.total_se[0][i]);
        assert!((r.first_order[0][i] - s).abs() <= 4.0 * e1 + 1e-12, "S{i}");
        assert!((r.total[0][i] - s).abs() <= 4.0 * et + 1e-12, "ST{i}");
    }
    // x₃ does not enter: its A_B rows equal A's values exactly.
    assert_eq!(r.total[0][3], 0.0);
    assert!((r.variance[0] - total).abs() < 0.05 * total);
}

/// The same seed gives the same run, bit for bit; the progress callback sees 0 … generations.
#[test]
fn nsga2_is_deterministic_and_reports_progress() {
    let problem = Zdt::new(zdt1);
    let config = Nsga2Config {
        population: 40,
        generations: 30,
        seed: 9,
        ..Nsga2Config::default()
    };
    let calls = AtomicUsize::new(0);
    let last = AtomicUsize::new(usize::MAX);
    let progress = |done: usize, total: usize| {
        assert_eq!(total, 30);
        calls.fetch_add(1, Ordering::Relaxed);
        last.store(done, Ordering::Relaxed);
    };
    let a = nsga2(&problem, &config, &progress).unwrap();
    assert_eq!(
        (calls.load(Ordering::Relaxed), last.load(Ordering::Relaxed)),
        (31, 30)
    );
    let b = nsga2(&problem, &config, &|_, _| {}).unwrap();
    assert_eq!(a, b);
    let other = Nsga2Config { seed: 10, ..config };
    assert_ne!(a, nsga2(&problem, &other, &|_, _| {}).unwrap());
}

/// Sequential and parallel agree bit for bit: the sensitivity results from values computed by
/// a plain loop equal those of `morris`/`sobol` (which evaluate on rayon with `parallel`), and
/// NSGA-II on one thread equals NSGA-II on four.
#[test]
fn sequential_equals_parallel() {
    let bounds = Bounds::new(&[(0.0, 1.0), (-1.0, 2.0), (3.0, 4.0)]);
    let f = |x: &[f64]| vec![(x[0] * x[1]).sin() + x[2].powi(3), x[0] - x[2]];
    let design = morris_design(&bounds, 12, 6, 21).unwrap();
    let values: Vec<Vec<f64>> = design.iter().map(|x| f(x)).collect();
    assert_eq!(
        morris_from_values(&bounds, &design, &values).unwrap(),
        morris(&bounds, 12, 6, 21, &f).unwrap()
    );
    let design = sobol_design(&bounds, 500, 22).unwrap();
    let values: Vec<Vec<f64>> = design.iter().map(|x| f(x)).collect();
    assert_eq!(
        sobol_from_values(&bounds, 500, &values).unwrap(),
        sobol(&bounds, 500, 22, &f).unwrap()
    );
    #[cfg(feature = "parallel")]
    {
        let problem = Zdt::new(zdt3);
        let config = Nsga2Config {
            population: 60,
            generations: 20,
            ..Nsga2Config::default()
        };
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| nsga2(&problem, &config, &|_, _| {}).unwrap())
        };
        assert_eq!(run(1), run(4));
    }
}

struct Faulty {
    bounds: Bounds,
    fault: fn(&[f64]) -> Evaluation,
}

impl Problem for Faulty {
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }
    fn n_objectives(&self) -> usize {
        2
    }
    fn evaluate(&self, x: &[f64]) -> Evaluation {
        (self.fault)(x)
    }
}

/// Bad inputs are typed errors naming what is wrong, never panics.
#[test]
fn bad_inputs_are_typed_errors() {
    let ok = |_: &[f64]| Evaluation::feasible(vec![0.0, 0.0]);
    let run = |bounds: Bounds, fault: fn(&[f64]) -> Evaluation, population: usize| {
        let config = Nsga2Config {
            population,
            generations: 2,
            ..Nsga2Config::default()
        };
        nsga2(&Faulty { bounds, fault }, &config, &|_, _| {}).map(|_| ())
    };
    let unit = || Bounds::new(&[(0.0, 1.0), (0.0, 1.0)]);
    assert_eq!(
        run(Bounds::new(&[]), ok, 10),
        Err(OptimizeError::NoVariables)
    );
    assert!(matches!(
        run(Bounds::new(&[(0.0, 1.0), (1.0, 0.5)]), ok, 10),
        Err(OptimizeError::InvertedBound { index: 1, .. })
    ));
    assert!(matches!(
        run(Bounds::new(&[(0.0, f64::INFINITY)]), ok, 10),
        Err(OptimizeError::NonFiniteBound { index: 0, .. })
    ));
    assert_eq!(run(unit(), ok, 0), Err(OptimizeError::ZeroPopulation));
    assert_eq!(run(unit(), ok, 7), Err(OptimizeError::Population(7)));
    let short = |_: &[f64]| Evaluation::feasible(vec![1.0]);
    assert!(matches!(
        run(unit(), short, 10),
        Err(OptimizeError::ObjectiveCount {
            point: 0,
            expected: 2,
            got: 1
        })
    ));
    let nan = |x: &[f64]| Evaluation::feasible(vec![x[0], f64::NAN]);
    assert!(matches!(
        run(unit(), nan, 10),
        Err(OptimizeError::NonFiniteObjective { index: 1, .. })
    ));
    let negative = |_: &[f64]| Evaluation {
        objectives: vec![0.0, 0.0],
        violation: -1.0,
    };
    assert!(matches!(
        run(unit(), negative, 10),
        Err(OptimizeError::Violation { point: 0, .. })
    ));
    let f = |x: &[f64]| vec![x[0]];
    assert_eq!(morris(&unit(), 4, 5, 1, &f), Err(OptimizeError::Levels(5)));
    assert!(matches!(
        morris(&unit(), 1, 4, 1, &f),
        Err(OptimizeError::TooFew { got: 1, .. })
    ));
    assert!(matches!(
        sobol(&Bounds::new(&[(2.0, 2.0)]), 100, 1, &f),
        Err(OptimizeError::InvertedBound { index: 0, .. })
    ));
    assert!(matches!(
        sobol_from_values(&unit(), 10, &vec![vec![0.0]; 39]),
        Err(OptimizeError::DesignLength {
            expected: 40,
            got: 39,
            ..
        })
    ));
    // A design whose second point repeats the first is not a trajectory.
    let mut design = morris_design(&unit(), 3, 4, 2).unwrap();
    design[1] = design[0].clone();
    let values = vec![vec![0.0]; design.len()];
    assert!(matches!(
        morris_from_values(&unit(), &design, &values),
        Err(OptimizeError::NotATrajectory { .. })
    ));
}
