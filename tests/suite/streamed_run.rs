//! Issue 27, items 7 and 8: the summary metrics come from every physics step, not from the
//! output rows (so they do not depend on `output_period`), and a streamed run's memory stays
//! flat whatever its length.

use pneumatic_teleop::scenario::vector::Axes;
use pneumatic_teleop::scenario::{
    self, CsvSink, RunResult, Scenario, Summary, TraceMemory, TraceRow, TraceSink,
};
use proptest::prelude::*;
use std::cell::RefCell;
use std::io;
use std::path::Path;
use std::process::Command;
use std::rc::Rc;
use std::sync::OnceLock;

fn load(rel: &str, duration: f64, output_period: Option<f64>) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(rel);
    let mut sc = Scenario::from_file(&path).unwrap();
    sc.config.duration = duration;
    sc.config.output_period = output_period;
    sc
}

/// Every summary of a run (the scenario's channel's, then the others') as JSON with the
/// wall-clock fields zeroed: serde_json writes the shortest text that reads back to the same
/// f64, so equal text is equal bits (for the finite values a summary holds).
fn summaries(r: &RunResult) -> Vec<String> {
    let text = |s: &Summary| {
        let mut s = s.clone();
        s.wall_time_s = 0.0;
        s.real_time_factor = 0.0;
        serde_json::to_string(&s).unwrap()
    };
    std::iter::once(&r.summary)
        .chain(r.channels.iter().map(|c| &c.summary))
        .map(text)
        .collect()
}

/// The two cases: the rigid-wall impact (contact at ≈ 0.45 s) cut to 1 s, and the
/// three-axis gantry pushing a box, cut to 1.5 s (contact at ≈ 1.2 s), whose world-vector
/// summary is in the scenario channel's summary.
const CASES: [(&str, f64); 2] = [
    ("assets/scenarios/wall_impact_5m.toml", 1.0),
    ("assets/scenarios/multi_axis/gantry_box30_5m.toml", 1.5),
];

/// Each case's summaries at the finest output (every 1 ms physics step).
fn fine() -> &'static Vec<Vec<String>> {
    static FINE: OnceLock<Vec<Vec<String>>> = OnceLock::new();
    FINE.get_or_init(|| {
        CASES
            .iter()
            .map(|(f, d)| summaries(&scenario::run(&load(f, *d, Some(1e-3)), |_| {}).unwrap()))
            .collect()
    })
}

#[test]
fn summary_is_the_same_at_every_output_period() {
    for (case, (file, duration)) in CASES.iter().enumerate() {
        let base = &fine()[case];
        // The runs make contact: the peak contact force is a real number to compare.
        let peak = scenario::run(&load(file, *duration, Some(2.0 * duration)), |_| {}).unwrap();
        assert!(
            peak.summary.peak_contact_n > 1.0 && peak.summary.first_contact_s.is_some(),
            "{file}: no contact in {duration} s: {}",
            peak.summary.peak_contact_n
        );
        // An output period longer than the run: only the t = 0 row is output.
        assert_eq!(peak.trace.len(), 1, "{file}");
        assert_eq!(
            &summaries(&peak),
            base,
            "{file}: output period 2 × duration"
        );
        for period in [None, Some(7e-3), Some(1.0)] {
            let r = scenario::run(&load(file, *duration, period), |_| {}).unwrap();
            assert_eq!(&summaries(&r), base, "{file}: output period {period:?}");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4, failure_persistence: None, ..ProptestConfig::default() })]
    /// Any output period from one physics step to past the end of the run (a whole number of
    /// steps or not): the summaries equal the fine output's, bit for bit.
    #[test]
    fn summary_does_not_depend_on_output_period(period in 1e-3f64..2.0, case in 0usize..2) {
        let (file, duration) = CASES[case];
        let r = scenario::run(&load(file, duration, Some(period)), |_| {}).unwrap();
        prop_assert_eq!(&summaries(&r), &fine()[case]);
    }
}

/// A writer into a buffer the test keeps.
#[derive(Clone, Default)]
struct Shared(Rc<RefCell<Vec<u8>>>);

impl io::Write for Shared {
    fn write(&mut self, b: &[u8]) -> io::Result<usize> {
        self.0.borrow_mut().extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

#[test]
fn streamed_csv_is_the_in_memory_csv() {
    // The CLI's streamed files against `write_csv` over the in-memory rows of the same run, the
    // three-axis gantry at a 3 ms output: byte for byte, every file, in the CLI's order.
    let sc = load(
        "assets/scenarios/multi_axis/gantry_box30_5m.toml",
        0.3,
        Some(3e-3),
    );
    let mem = scenario::run(&sc, |_| {}).unwrap();
    let opened: RefCell<Vec<(String, Shared)>> = RefCell::default();
    let mut sink = CsvSink::new(|f| {
        let w = Shared::default();
        opened.borrow_mut().push((format!("{f:?}"), w.clone()));
        Ok(w)
    });
    let streamed = scenario::run_to(&sc, &mut sink, |_| {}).unwrap();
    drop(sink);
    assert!(streamed.trace.is_empty());
    assert_eq!(summaries(&streamed), summaries(&mem));
    let mut want = vec![("Scenario".to_string(), Vec::new())];
    scenario::trace::write_csv(&mut want[0].1, &mem.trace).unwrap();
    for c in &mem.channels {
        let mut v = Vec::new();
        scenario::trace::write_csv(&mut v, &c.trace).unwrap();
        want.push((format!("Channel({:?})", c.name), v));
    }
    let mut all = Vec::new();
    scenario::vector::write_csv(&mut all, &mem.channel_traces()).unwrap();
    want.push(("Combined".into(), all));
    let got: Vec<(String, Vec<u8>)> = opened
        .into_inner()
        .into_iter()
        .map(|(n, w)| (n, w.0.take()))
        .collect();
    assert_eq!(got.len(), want.len());
    assert!(mem.trace.len() > 50, "{} rows", mem.trace.len());
    for ((gn, gb), (wn, wb)) in got.iter().zip(&want) {
        assert_eq!(gn, wn);
        assert!(gb == wb, "{gn}: streamed bytes differ from write_csv's");
    }
}

/// Resident set size of this process \[kB\] (`VmRSS` of /proc/self/status).
fn rss_kb() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let line = status.lines().find(|l| l.starts_with("VmRSS:")).unwrap();
    line.split_whitespace().nth(1).unwrap().parse().unwrap()
}

/// A sink that passes the rows on and reads the RSS at the first row at or after 10 s.
struct Probe<S> {
    inner: S,
    at_10s: Option<u64>,
}

impl<S: TraceSink> TraceSink for Probe<S> {
    fn start(&mut self, channels: &[(String, Axes)]) -> io::Result<()> {
        self.inner.start(channels)
    }
    fn rows(&mut self, rows: &[TraceRow]) -> io::Result<()> {
        if self.at_10s.is_none() && rows[0].t_s >= 10.0 {
            self.at_10s = Some(rss_kb());
        }
        self.inner.rows(rows)
    }
    fn finish(&mut self) -> io::Result<()> {
        self.inner.finish()
    }
}

/// One simulated minute of the three-axis gantry (60 000 steps of 1 ms) at a 1 µs output
/// period (one output instant per step, the finest there is) into `inner`; prints the RSS at
/// 10 s and at the end for [`a_streamed_minute_keeps_memory_flat`].
fn rss_child(inner: impl TraceSink) {
    let sc = load(
        "assets/scenarios/multi_axis/gantry_xyz_hold_5m.toml",
        60.0,
        Some(1e-6),
    );
    let mut probe = Probe {
        inner,
        at_10s: None,
    };
    let r = scenario::run_to(&sc, &mut probe, |_| {}).unwrap();
    assert!(r.summary.bounded && r.summary.steps == 60_000);
    println!("RSS_KB {} {}", probe.at_10s.unwrap(), rss_kb());
}

#[test]
#[ignore = "a helper of a_streamed_minute_keeps_memory_flat, which runs it in a process of its own"]
fn rss_child_streamed() {
    // The CLI's `run`: every row formatted as CSV, into a writer that discards it.
    rss_child(CsvSink::new(|_| Ok(io::sink())));
}

#[test]
#[ignore = "a helper of a_streamed_minute_keeps_memory_flat, which runs it in a process of its own"]
fn rss_child_in_memory() {
    // What the CLI's `run` did before: every row kept.
    rss_child(TraceMemory::default());
}

#[test]
fn a_streamed_minute_keeps_memory_flat() {
    // The tests of this binary share one process (and its RSS) as threads, so each
    // measurement runs in a child process of its own: this binary again, filtered to one
    // ignored helper. Independent of --test-threads and of what the other tests allocate.
    let spawn = |name: &str| {
        Command::new(std::env::current_exe().unwrap())
            .args([
                name,
                "--exact",
                "--ignored",
                "--nocapture",
                "--test-threads=1",
            ])
            .output()
            .unwrap()
    };
    let growth = |name: &str| {
        let out = spawn(name);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{name}: {text}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        // libtest prints the test's name on the same line before its output.
        let line = text
            .lines()
            .find_map(|l| l.split_once("RSS_KB ").map(|(_, v)| v))
            .unwrap_or_else(|| panic!("{name} printed no RSS: {text}"));
        let kb: Vec<u64> = line.split(' ').map(|x| x.parse().unwrap()).collect();
        println!("{name}: RSS {} kB at 10 s, {} kB at 60 s", kb[0], kb[1]);
        kb[1] as f64 - kb[0] as f64
    };
    let (streamed, kept) = std::thread::scope(|s| {
        let a = s.spawn(|| growth("streamed_run::rss_child_streamed"));
        let b = s.spawn(|| growth("streamed_run::rss_child_in_memory"));
        (a.join().unwrap(), b.join().unwrap())
    });
    // Streamed: nothing grows with the run; 10 MB (the bound) leaves room for the
    // allocator's and Rapier's fluctuations.
    assert!(
        streamed <= 10_240.0,
        "streamed run grew {streamed} kB in 50 s simulated"
    );
    // The measurement sees what keeping the rows costs: 3 channels × 50 000 rows × 152 B
    // (19 f64) = 22.8 MB from 10 s to 60 s; more than 10 MB, or this test could not fail.
    assert!(kept > 10_240.0, "in-memory run grew only {kept} kB");
}
