//! Benchmarks (criterion) of the linear analysis on models with distributed lines: the
//! linearisation of `urdf/teleop_5m_distributed.urdf` (832 states) as shipped and with its lines'
//! band left out (`analysis::line_band` chooses it), and one map row of it. With
//! `ANALYSIS_TARGETS=1` it then times, once each, the issue-25 targets that take minutes — the
//! linearisation of `urdf/teleop_15m_distributed.urdf` (2344 states) and the 50×50 stability map
//! of the 5 m rig — and prints them against the goals (5 s, 120 s). Results:
//! `docs/performance.md`, "Linear analysis at scale".
//!
//! `cargo bench --bench analysis`

use criterion::{black_box, Criterion};
use pneumatic_teleop::analysis::export::{linearization, linearization_with};
use pneumatic_teleop::analysis::map::{linspace, phase_margin_map, stable_count};
use pneumatic_teleop::analysis::{stiffness_loop, Timing};
use pneumatic_teleop::scenario::Scenario;
use std::path::Path;
use std::time::Instant;

/// The shipped rig `name` as a scenario (hand holding, slave free), its distributed lines'
/// `max_frequency` removed when `auto`.
fn rig(name: &str, auto: bool) -> Scenario {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut text = std::fs::read_to_string(root.join("urdf").join(name)).unwrap();
    if auto {
        text = text.replace(" max_frequency=\"30\"", "");
    }
    let dir = std::env::temp_dir();
    let file = format!("bench_{}{name}", if auto { "auto_" } else { "" });
    std::fs::write(dir.join(&file), text).unwrap();
    let sc = format!(
        "rig = \"{file}\"\nduration = 1.0\n[operator]\ndrive = \"hand_position\"\n\
         profile = {{ kind = \"hold\" }}\n"
    );
    Scenario::from_str(&sc, &file, &dir).unwrap()
}

fn grid(n: usize) -> (Vec<f64>, Vec<f64>) {
    let kps = linspace(0.5, 6.0, n).iter().map(|v| v * 1e-5).collect();
    let kss = linspace(0.2, 6.0, n).iter().map(|v| v * 1e3).collect();
    (kps, kss)
}

fn bench_linearize(c: &mut Criterion) {
    let mut g = c.benchmark_group("linearize_5m_distributed");
    g.sample_size(10);
    let shipped = rig("teleop_5m_distributed.urdf", false);
    g.bench_function("shipped_30_hz_832_states", |b| {
        b.iter(|| black_box(linearization(&shipped, Timing::Sampled).unwrap()))
    });
    let auto = rig("teleop_5m_distributed.urdf", true);
    g.bench_function("band_left_out", |b| {
        b.iter(|| black_box(linearization(&auto, Timing::Sampled).unwrap()))
    });
    let l = stiffness_loop(&shipped).unwrap();
    let (_, kss) = grid(50);
    g.bench_function("map_row_50_points", |b| {
        b.iter(|| {
            black_box(phase_margin_map(
                &l,
                &[2.9e-5],
                &kss,
                Timing::Sampled,
                &|_| {},
            ))
        })
    });
    g.finish();
}

/// The slow targets, timed once.
fn targets() {
    if std::env::var_os("ANALYSIS_TARGETS").is_none() {
        println!("(ANALYSIS_TARGETS=1 also times the 15 m linearisation and the 50x50 map)");
        return;
    }
    for (name, auto) in [
        ("teleop_15m_distributed.urdf", false),
        ("teleop_15m_distributed.urdf", true),
    ] {
        let sc = rig(name, auto);
        let t = Instant::now();
        // As `pneumatic-teleop linearize` without `--json`: the figures, not the matrices.
        let lin = linearization_with(&sc, Timing::Sampled, false, &mut |_, _| {}).unwrap();
        println!(
            "linearize {name}{}: {} states, {:.1} s (goal 5 s); phase margin {:.3} deg",
            if auto { " (band left out)" } else { "" },
            lin.states.len(),
            t.elapsed().as_secs_f64(),
            lin.margins.phase_margin_deg
        );
    }
    let l = stiffness_loop(&rig("teleop_5m_distributed.urdf", false)).unwrap();
    let (kps, kss) = grid(50);
    let t = Instant::now();
    let map = phase_margin_map(&l, &kps, &kss, Timing::Sampled, &|_| {});
    let stable = stable_count(&map);
    println!(
        "50x50 map of teleop_5m_distributed: {:.1} s (goal 120 s), {stable} stable",
        t.elapsed().as_secs_f64()
    );
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    bench_linearize(&mut c);
    c.final_summary();
    targets();
}
