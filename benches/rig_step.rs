//! Benchmarks (criterion): the rig's step against the bare Rapier step it rides on, the
//! pneumatic post-step alone, the 50×50 phase-margin map, and a parallel nonlinear sweep on one
//! and two threads.
//!
//! `cargo bench --bench rig_step` runs them and, after criterion's report, prints the ratios
//! the goals are stated in: the pneumatic overhead over the bare step (goal ≤ 25 %), the ratio
//! to the MuJoCo peer, the cost per rig-step of N rigs in one world and of N worlds on a rayon
//! pool (N = 1 … 256; with `SCALING_PLOT=path.png` also plotted), and the sweeps' speed-up on
//! two threads (4 runs: goal ≥ 1.8×; 256 runs: ≥ 1.9×), measured by interleaved batches so
//! that both sides see the same machine state. Method and results: `docs/performance.md`.

use criterion::{black_box, Criterion};
use pneumatic_teleop::analysis::map::{linspace, phase_margin_map};
use pneumatic_teleop::analysis::{stiffness_loop, Timing};
use pneumatic_teleop::rig::build::JointMode;
use pneumatic_teleop::scenario::{self, Scenario, Simulation};
use rayon::prelude::*;
use std::time::Instant;

/// `n` independent rigs in one Rapier world (1 m apart along y, no contact between them), each
/// with its own pneumatic system and a hand holding its master: a fleet in a game.
struct Fleet {
    pipeline: rapier3d::prelude::PhysicsPipeline,
    islands: rapier3d::prelude::IslandManager,
    broad: rapier3d::prelude::DefaultBroadPhase,
    narrow: rapier3d::prelude::NarrowPhase,
    ccd: rapier3d::prelude::CCDSolver,
    bodies: rapier3d::prelude::RigidBodySet,
    colliders: rapier3d::prelude::ColliderSet,
    impulse: rapier3d::prelude::ImpulseJointSet,
    multibody: rapier3d::prelude::MultibodyJointSet,
    params: rapier3d::prelude::IntegrationParameters,
    rigs: Vec<(pneumatic_teleop::rig::build::RigInstance, f64)>,
    hand: pneumatic_teleop::pneumatics::HandParams,
}

impl Fleet {
    fn new(n: usize) -> Self {
        use rapier3d::prelude::*;
        let desc = pneumatic_teleop::rig::load_rig_str(
            pneumatic_teleop::rig::DEFAULT_RIG_URDF,
            "fleet.urdf",
        )
        .unwrap();
        let (mut bodies, mut colliders) = (RigidBodySet::new(), ColliderSet::new());
        let (mut impulse, mut multibody) = (ImpulseJointSet::new(), MultibodyJointSet::new());
        let rigs = (0..n)
            .map(|k| {
                let origin = Pose::from_translation(Vector::new(0.0, k as Real * 1.0, 0.0));
                let r = pneumatic_teleop::rig::build::build_rig_at(
                    &desc,
                    &desc.circuit,
                    JointMode::Impulse,
                    &Default::default(),
                    origin,
                    &mut bodies,
                    &mut colliders,
                    &mut impulse,
                    &mut multibody,
                )
                .unwrap();
                let x_m = r.system.positions()[r.channels[0].master];
                (r, x_m)
            })
            .collect();
        // As the runner does: rig parts touch obstacles only (here there are none).
        for (_, co) in colliders.iter_mut() {
            co.set_collision_groups(InteractionGroups::new(
                Group::GROUP_1,
                Group::GROUP_2,
                InteractionTestMode::And,
            ));
        }
        Self {
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad: DefaultBroadPhase::new(),
            narrow: NarrowPhase::new(),
            ccd: CCDSolver::new(),
            bodies,
            colliders,
            impulse,
            multibody,
            params: IntegrationParameters {
                dt: 1e-3,
                ..Default::default()
            },
            rigs,
            hand: pneumatic_teleop::pneumatics::HandParams::fpmc2013(),
        }
    }

    fn step(&mut self) {
        use rapier3d::prelude::*;
        for (r, x_h) in &mut self.rigs {
            let m = r.channels[0].master;
            let sys = &mut r.system;
            sys.pre_step(
                &self.params,
                &mut self.bodies,
                &mut self.impulse,
                &mut self.multibody,
            );
            let f = sys.hand_force_at_kick(m, &self.hand, *x_h, 0.0);
            sys.add_rod_load(
                &mut self.bodies,
                &mut self.impulse,
                &mut self.multibody,
                m,
                f,
                0.0,
                0.0,
                0.0,
            );
        }
        self.pipeline.step(
            Vector::new(0.0, 0.0, -9.81),
            &self.params,
            &mut self.islands,
            &mut self.broad,
            &mut self.narrow,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse,
            &mut self.multibody,
            &mut self.ccd,
            &(),
            &(),
        );
        for (r, _) in &mut self.rigs {
            r.system
                .post_step(&self.bodies, &self.impulse, &self.multibody);
        }
    }
}

/// The default wall scenario advanced into steady contact (the hand has stopped at 2.2 s),
/// with impulse joints (the default) or multibody joints.
fn settled_wall_with(joints: JointMode) -> Simulation {
    let mut sc = Scenario::default_wall().expect("embedded scenario");
    sc.config.joints = joints;
    let mut sim = Simulation::new(&sc).expect("world builds");
    while sim.time < 2.5 {
        sim.step();
    }
    sim
}

fn settled_wall() -> Simulation {
    settled_wall_with(JointMode::Impulse)
}

fn bench_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("rig_step_1khz_wall_contact");
    // Bare: the same world (bodies, joints, the slave's contact with the wall), the forces and
    // implicit joint springs of the last full step still applied (Rapier keeps user forces until
    // they are reset), no pneumatics, no operator, no contact read-out.
    let mut bare = settled_wall();
    g.bench_function("bare_rapier_step", |b| b.iter(|| bare.world.step()));
    let mut full = settled_wall();
    g.bench_function("full_rig_step", |b| b.iter(|| black_box(full.step())));
    let mut bare_mb = settled_wall_with(JointMode::Multibody);
    g.bench_function("bare_rapier_step_multibody", |b| {
        b.iter(|| bare_mb.world.step())
    });
    let mut full_mb = settled_wall_with(JointMode::Multibody);
    g.bench_function("full_rig_step_multibody", |b| {
        b.iter(|| black_box(full_mb.step()))
    });
    let mut post = settled_wall();
    g.bench_function("pneumatic_post_step_only", |b| {
        b.iter(|| {
            let w = &post.world;
            post.rig
                .system
                .post_step(&w.bodies, &w.impulse_joints, &w.multibody_joints)
        })
    });
    g.finish();
}

fn kp_ks_grid(n: usize) -> (Vec<f64>, Vec<f64>) {
    let kps = linspace(0.5, 6.0, n).iter().map(|v| v * 1e-5).collect();
    let kss = linspace(0.2, 6.0, n).iter().map(|v| v * 1e3).collect();
    (kps, kss)
}

fn bench_map(c: &mut Criterion) {
    let sc = Scenario::default_wall().unwrap();
    let l = stiffness_loop(&sc).unwrap();
    let (kps, kss) = kp_ks_grid(50);
    let mut g = c.benchmark_group("phase_margin_map");
    g.sample_size(10);
    g.bench_function("50x50_sampled", |b| {
        b.iter(|| black_box(phase_margin_map(&l, &kps, &kss, Timing::Sampled, &|_| {})))
    });
    g.finish();
}

/// Four 1 s wall runs with different K_s, in a pool of `threads`.
fn sweep(threads: usize) -> f64 {
    sweep_runs(threads, 4, 1.0)
}

/// `runs` wall runs of `duration` \[s\] with K_s spread over 1.5–3 N/mm, in a pool of
/// `threads`; returns the sum of their steady hand forces (so nothing is optimised away).
fn sweep_runs(threads: usize, runs: usize, duration: f64) -> f64 {
    let base = Scenario::default_wall().unwrap();
    let cases: Vec<Scenario> = (0..runs)
        .map(|i| {
            let mut s = base.clone();
            s.config.duration = duration;
            s.circuit.controllers[0].ks.value = 1500.0 + 1500.0 * i as f64 / runs as f64;
            s
        })
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        cases
            .par_iter()
            .map(|s| scenario::run(s, |_| {}).unwrap().summary.steady.f_hand_n)
            .sum()
    })
}

fn bench_sweep(c: &mut Criterion) {
    let mut g = c.benchmark_group("nonlinear_sweep_4_runs");
    g.sample_size(10);
    for t in [1, 2] {
        g.bench_function(format!("threads_{t}"), |b| b.iter(|| black_box(sweep(t))));
    }
    g.finish();
}

/// Median over `rounds` of the per-call time [s] of `f` in batches of `n`, interleaved with
/// `g` (same count) so that both see the same machine state.
fn interleaved(rounds: usize, n: usize, mut f: impl FnMut(), mut g: impl FnMut()) -> (f64, f64) {
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for _ in 0..rounds {
        let t = Instant::now();
        for _ in 0..n {
            f();
        }
        a.push(t.elapsed().as_secs_f64() / n as f64);
        let t = Instant::now();
        for _ in 0..n {
            g();
        }
        b.push(t.elapsed().as_secs_f64() / n as f64);
    }
    let med = |v: &mut Vec<f64>| {
        v.sort_by(|x, y| x.total_cmp(y));
        v[v.len() / 2]
    };
    (med(&mut a), med(&mut b))
}

/// The peer's time per 1 ms step [s] from `../shared/peers/mujoco_numba_rig.py` (run with
/// `$PEER_PYTHON`, default `python3`), or why it could not be run.
fn peer_step() -> Result<f64, String> {
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/peers/mujoco_numba_rig.py");
    if !script.exists() {
        return Err(format!("{} not found", script.display()));
    }
    let python = std::env::var("PEER_PYTHON").unwrap_or_else(|_| "python3".into());
    let out = std::process::Command::new(&python)
        .arg(&script)
        .output()
        .map_err(|e| format!("{python}: {e}"))?;
    let text = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        let last = err.lines().last().unwrap_or("").to_string();
        return Err(format!(
            "{python} failed ({last}); set PEER_PYTHON to a Python with mujoco and numba"
        ));
    }
    // "…, 9.2 us/step, …"
    text.split(',')
        .find_map(|f| f.trim().strip_suffix(" us/step"))
        .and_then(|v| v.trim().parse::<f64>().ok())
        .map(|us| us * 1e-6)
        .ok_or_else(|| format!("no \"us/step\" in the peer's output: {text}"))
}

/// Cost per rig-step [s] of `n` independent worlds (one rig each, settled in wall contact)
/// stepped together on a rayon pool of `threads`: a Monte Carlo or sweep in lock-step. Median
/// of 7 batches.
fn pool_per_rig_step(n: usize, threads: usize) -> f64 {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let mut sims: Vec<Simulation> = (0..n).map(|_| settled_wall()).collect();
    let steps = (4000 / n).max(20);
    let mut t: Vec<f64> = (0..7)
        .map(|_| {
            let t0 = Instant::now();
            pool.install(|| {
                sims.par_iter_mut().for_each(|s| {
                    for _ in 0..steps {
                        black_box(s.step());
                    }
                })
            });
            t0.elapsed().as_secs_f64() / (steps * n) as f64
        })
        .collect();
    t.sort_by(|a, b| a.total_cmp(b));
    t[t.len() / 2]
}

/// Writes the scaling figure (cost per rig-step against N, both ways) to `path`.
fn scaling_plot(path: &str, fleet: &[(f64, f64)], pool: &[(f64, f64)], threads: usize) {
    use pneumatic_teleop::report::{line_plot, LinePlot, Series};
    let plot = LinePlot {
        title: "Cost per rig-step at 1 kHz against the number of rigs".into(),
        x_label: "rigs N".into(),
        y_label: "time per rig-step [µs]".into(),
        series: vec![
            Series::new(
                "N rigs in one Rapier world (1 thread), free, hand holding the master",
                fleet.to_vec(),
            ),
            Series::new(
                format!("N worlds on a rayon pool ({threads} threads), wall contact"),
                pool.to_vec(),
            ),
        ],
        log_x: true,
        log_y: false,
    };
    match line_plot(std::path::Path::new(path), &plot, (900, 500)) {
        Ok(()) => println!("scaling plot written to {path}"),
        Err(e) => println!("scaling plot not written: {e}"),
    }
}

#[expect(
    clippy::too_many_lines,
    reason = "the side-by-side timing table: one measurement after another, printed in table order"
)]
fn ratios() {
    println!();
    // Many rigs in one world: cost per rig-step, N = 1 … 256 (median of 11 batches).
    let mut one = 0.0;
    let mut fleet_points = Vec::new();
    for n in [1usize, 4, 16, 64, 256] {
        let mut f = Fleet::new(n);
        for _ in 0..50 {
            f.step();
        }
        let steps = (2000 / n).max(5);
        let mut t: Vec<f64> = (0..11)
            .map(|_| {
                let t0 = Instant::now();
                for _ in 0..steps {
                    f.step();
                }
                t0.elapsed().as_secs_f64() / (steps * n) as f64
            })
            .collect();
        t.sort_by(|a, b| a.total_cmp(b));
        let per = t[t.len() / 2];
        if n == 1 {
            one = per;
        }
        fleet_points.push((n as f64, per * 1e6));
        println!(
            "fleet of {n:3} rigs in one world: {:.2} µs per rig-step, {:.2}× one rig's (goal: no \
             superlinear growth, ≤ 1×)",
            per * 1e6,
            per / one
        );
    }
    // Many worlds on a pool: the same N, each rig its own world, stepped in parallel.
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut pool_points = Vec::new();
    for n in [1usize, 4, 16, 64, 256] {
        let per = pool_per_rig_step(n, threads);
        pool_points.push((n as f64, per * 1e6));
        println!(
            "{n:3} worlds on a rayon pool of {threads}: {:.2} µs per rig-step (wall contact)",
            per * 1e6
        );
    }
    if let Ok(path) = std::env::var("SCALING_PLOT") {
        scaling_plot(&path, &fleet_points, &pool_points, threads);
    }
    // The peer first and last, around our measurement (the machines are noisy).
    let peer_before = peer_step();
    for joints in [JointMode::Impulse, JointMode::Multibody] {
        let mut bare = settled_wall_with(joints);
        let mut full = settled_wall_with(joints);
        let (tb, tf) = interleaved(
            31,
            500,
            || bare.world.step(),
            || {
                black_box(full.step());
            },
        );
        println!(
            "rig step at 1 kHz in wall contact, {joints:?} joints: bare Rapier {:.2} µs, full rig \
             {:.2} µs, pneumatic overhead {:+.1} % (goal ≤ +25 %)",
            tb * 1e6,
            tf * 1e6,
            100.0 * (tf / tb - 1.0)
        );
        let peer_after = peer_step();
        match (peer_before.as_ref(), peer_after.as_ref()) {
            (Ok(a), Ok(b)) => {
                let peer = 0.5 * (a + b);
                println!(
                    "  against the peer (MuJoCo + numba, {:.2} µs, mean of a run before and \
                     after): {:.2}× its time (goal ≤ 0.8×)",
                    peer * 1e6,
                    tf / peer
                );
            }
            (Err(e), _) | (_, Err(e)) => println!("  peer not run: {e}"),
        }
    }
    let sim = settled_wall();
    let st = &sim.system().state;
    let bytes = std::mem::size_of_val(st)
        + 8 * (st.node_mass.len() + st.line_flow.len() + st.voltage.len() + st.next_sample.len())
        + std::mem::size_of_val(&st.spools[..]);
    println!(
        "pneumatic state per rig: {bytes} bytes ({} nodes, {} lines, {} valves)",
        st.node_mass.len(),
        st.line_flow.len(),
        st.spools.len()
    );
    let (t1, t2) = interleaved(
        5,
        1,
        || {
            black_box(sweep(1));
        },
        || {
            black_box(sweep(2));
        },
    );
    println!(
        "nonlinear sweep (4 runs): 1 thread {:.3} s, 2 threads {:.3} s, speed-up {:.2}x on {} \
         cores (goal ≥ 1.8x)",
        t1,
        t2,
        t1 / t2,
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );
    let (t1, t2) = interleaved(
        3,
        1,
        || {
            black_box(sweep_runs(1, 256, 0.25));
        },
        || {
            black_box(sweep_runs(2, 256, 0.25));
        },
    );
    println!(
        "nonlinear sweep (256 runs of 0.25 s): 1 thread {t1:.2} s, 2 threads {t2:.2} s, speed-up \
         {:.2}x (goal ≥ 1.9x on 2 cores)",
        t1 / t2
    );
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    bench_step(&mut c);
    bench_map(&mut c);
    bench_sweep(&mut c);
    c.final_summary();
    ratios();
}
