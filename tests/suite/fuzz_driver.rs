//! Stable-toolchain fuzz driver for the rig, scenario, OBJ mesh, hand-path and shard-part parsers.
//!
//! It calls the same target functions as the cargo-fuzz binaries (`fuzz/targets.rs`) on seeded
//! mutations of the shipped rigs (`urdf/*.urdf`) and scenarios (`assets/scenarios/*.toml`, rig
//! replaced by `builtin:teleop_5m` so that they load from text): byte flips, token insertion and
//! deletion, range duplication, splicing of other shipped files, and replacement of numeric
//! tokens by NaN, ±inf, 1e308, -0, subnormals and 400-digit numbers. Every input must return
//! (accepted or refused) without a panic and within a time bound; a watchdog thread aborts the
//! process with the offending input written to `target/fuzz-findings/` if one hangs.
//!
//! - `cargo test --test suite fuzz_driver::`: the quick run (2000 inputs per target).
//! - `FUZZ_ITERS=1000000 cargo test --release --test suite fuzz_driver:: -- --ignored --nocapture`:
//!   the long run (default 200 000 inputs per target); `FUZZ_SEED` picks another sequence.

#[path = "../../fuzz/targets.rs"]
mod targets;

use pneumatic_teleop::rig::{load_rig_file, RigError};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// SplitMix64: a small, well-mixed, seedable generator (Steele, Lea & Flood 2014).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

/// Tokens inserted at random places: XML and TOML syntax, element and key fragments.
const TOKENS: &[&str] = &[
    "<",
    ">",
    "/>",
    "</",
    "\"",
    "'",
    "=",
    "&",
    "&amp;",
    "&#0;",
    "&#x110000;",
    "<!--",
    "-->",
    "<![CDATA[",
    "]]>",
    "<?xml",
    "<!DOCTYPE r [<!ENTITY e \"x\">]>",
    "<link name=\"x\"/>",
    "<joint name=\"j\" type=\"prismatic\">",
    "</joint>",
    "<limit lower=\"0\" upper=\"1\"/>",
    "<axis xyz=\"0 0 0\"/>",
    "<pneumatic_circuit>",
    "<node name=\"m1\"/>",
    "<cylinder ",
    "name=\"\"",
    " ",
    "\n",
    "\t",
    "[",
    "]",
    "{",
    "}",
    "[[",
    "]]",
    ",",
    ".",
    "#",
    "\"\"\"",
    "'''",
    "\\",
    "\\u0000",
    "= ",
    "kind = \"table\"",
    "points = []",
    "[parameters]",
    "\"*.*.*\" = 1",
    "[slave]",
    "mode = \"held\"",
    "obstacles = [{}]",
    "inf",
    "nan",
    "-0",
    "1e308",
    "\u{0}",
    "\u{FEFF}",
    "é",
    "\u{10FFFF}",
];

/// Replacements for numeric tokens.
const NUMBERS: &[&str] = &[
    "NaN",
    "nan",
    "inf",
    "-inf",
    "+inf",
    "1e308",
    "-1e308",
    "1e309",
    "-0",
    "-0.0",
    "0",
    "4.9e-324",
    "2.2250738585072014e-308",
    "1e-300",
    "-1",
    "1e12",
    "1e-6",
    "18446744073709551616",
    "9223372036854775808",
    "-9223372036854775809",
    "0x10",
    "1_000",
    "1e",
    ".",
    "-",
];

fn big_number() -> String {
    format!("1{}", "0".repeat(400))
}

/// The seed corpus: shipped rigs and scenarios.
fn corpus() -> (Vec<String>, Vec<String>) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let read_dir = |dir: &str, ext: &str| -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = std::fs::read_dir(root.join(dir))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == ext))
            .collect();
        v.sort();
        v
    };
    let rigs: Vec<String> = read_dir("urdf", "urdf")
        .iter()
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect();
    let scenarios: Vec<String> = read_dir("assets/scenarios", "toml")
        .iter()
        .map(|p| {
            std::fs::read_to_string(p)
                .unwrap()
                .lines()
                .map(|l| {
                    if l.starts_with("rig = ") {
                        "rig = \"builtin:teleop_5m\""
                    } else {
                        l
                    }
                })
                .collect::<Vec<_>>()
                .join("\n")
        })
        .collect();
    assert!(
        rigs.len() >= 2 && scenarios.len() >= 4,
        "seed corpus missing"
    );
    // The seeds themselves must load: otherwise every mutation tests only the first error.
    for r in &rigs {
        assert!(targets::parse_rig_str(r), "a shipped rig does not load");
    }
    for s in &scenarios {
        assert!(
            targets::parse_scenario_str(s),
            "a shipped scenario does not load:\n{s}"
        );
    }
    (rigs, scenarios)
}

/// The seeds of the OBJ, hand-path and shard-part targets (`fuzz/seeds/parse_obj`, from
/// `assets/meshes`; `parse_hand_path`, the shipped scenarios' `[hand_path]` tables and a table
/// path; `parse_shard_part`, a suite's and a map's part written by the CLI), each of which must
/// parse.
fn seeds(target: &str, parses: fn(&str) -> bool) -> Vec<String> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/seeds")
        .join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    let texts: Vec<String> = files
        .iter()
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect();
    assert!(!texts.is_empty(), "no seeds in {}", dir.display());
    for (f, t) in files.iter().zip(&texts) {
        assert!(parses(t), "seed {} does not parse", f.display());
    }
    texts
}

/// A target: its name, the function (whether the input was accepted) and its seeds.
type Target = (&'static str, fn(&str) -> bool, Vec<String>);

/// The five targets by name, each with its seeds.
fn all_targets() -> Vec<Target> {
    let (rigs, scenarios) = corpus();
    vec![
        ("rig", targets::parse_rig_str as fn(&str) -> bool, rigs),
        ("scenario", targets::parse_scenario_str, scenarios),
        (
            "obj",
            targets::parse_obj_str,
            seeds("parse_obj", targets::parse_obj_str),
        ),
        (
            "hand_path",
            targets::parse_hand_path_str,
            seeds("parse_hand_path", targets::parse_hand_path_str),
        ),
        (
            "shard_part",
            targets::parse_shard_part_str,
            seeds("parse_shard_part", targets::parse_shard_part_str),
        ),
    ]
}

/// Byte ranges of the numeric tokens in `s`.
fn numbers(s: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < s.len() {
        let start_ok = i == 0 || !(s[i - 1].is_ascii_alphanumeric() || s[i - 1] == b'_');
        if start_ok
            && (s[i].is_ascii_digit()
                || (s[i] == b'-' && s.get(i + 1).is_some_and(u8::is_ascii_digit)))
        {
            let mut j = i + 1;
            while j < s.len()
                && (s[j].is_ascii_digit() || matches!(s[j], b'.' | b'e' | b'E' | b'-' | b'+'))
            {
                j += 1;
            }
            out.push((i, j));
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

/// One to four random mutations of `seed` (bytes; the result need not be UTF-8).
fn mutate(rng: &mut Rng, seed: &str, others: &[String]) -> Vec<u8> {
    let mut b = seed.as_bytes().to_vec();
    // Mostly 1–4 mutations (near-valid inputs reach the deep checks); one input in eight gets
    // up to 32 (heavily damaged inputs reach the parsers' error paths).
    let count = if rng.below(8) == 0 {
        1 + rng.below(32)
    } else {
        1 + rng.below(4)
    };
    for _ in 0..count {
        let n = b.len().max(1);
        match rng.below(7) {
            0 => {
                // Byte flip / random byte.
                if !b.is_empty() {
                    let i = rng.below(b.len());
                    b[i] = if rng.below(2) == 0 {
                        b[i] ^ (1 << rng.below(8))
                    } else {
                        rng.next() as u8
                    };
                }
            }
            1 => {
                let t = TOKENS[rng.below(TOKENS.len())];
                let i = rng.below(n);
                b.splice(i.min(b.len())..i.min(b.len()), t.bytes());
            }
            2 => {
                // Delete a range (up to 64 bytes, sometimes a long one).
                if !b.is_empty() {
                    let i = rng.below(b.len());
                    let len = if rng.below(8) == 0 {
                        rng.below(b.len())
                    } else {
                        rng.below(64)
                    };
                    b.drain(i..(i + len).min(b.len()));
                }
            }
            3 => {
                // Duplicate a range in place.
                if !b.is_empty() {
                    let i = rng.below(b.len());
                    let j = (i + rng.below(256)).min(b.len());
                    let chunk = b[i..j].to_vec();
                    b.splice(j..j, chunk);
                }
            }
            4 => {
                // Splice a chunk of another shipped file.
                let o = others[rng.below(others.len())].as_bytes();
                if !o.is_empty() {
                    let i = rng.below(o.len());
                    let j = (i + rng.below(512)).min(o.len());
                    let at = rng.below(n).min(b.len());
                    b.splice(at..at, o[i..j].iter().copied());
                }
            }
            _ => {
                // Replace a numeric token.
                let nums = numbers(&b);
                if !nums.is_empty() {
                    let (i, j) = nums[rng.below(nums.len())];
                    let big = big_number();
                    let k = rng.below(NUMBERS.len() + 1);
                    let rep = if k == NUMBERS.len() {
                        big.as_str()
                    } else {
                        NUMBERS[k]
                    };
                    b.splice(i..j, rep.bytes());
                }
            }
        }
    }
    b
}

/// Statistics of one run.
#[derive(Debug, Default)]
struct Stats {
    inputs: u64,
    accepted: u64,
    slowest: Duration,
    findings: Vec<String>,
    /// Accepted inputs per target.
    accepted_per_target: Vec<(&'static str, u64)>,
}

/// Where findings are written.
fn findings_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("target/fuzz-findings")
}

fn save(name: &str, input: &[u8]) -> PathBuf {
    let dir = findings_dir();
    let _ = std::fs::create_dir_all(&dir);
    let p = dir.join(name);
    let _ = std::fs::write(&p, input);
    p
}

/// Runs `iters` mutated inputs per target. `per_input` bounds the time of one input; a
/// watchdog aborts the process (after saving the input) if one takes 30 times longer.
fn fuzz(iters: u64, seed: u64, per_input: Duration) -> Stats {
    let targets = all_targets();
    let all: Vec<String> = targets.iter().flat_map(|t| t.2.iter()).cloned().collect();
    let mut accepted = vec![0u64; targets.len()];
    let mut rng = Rng(seed);
    let mut stats = Stats::default();
    // Watchdog: `started` holds the start of the current input in µs since `epoch` (0 = idle).
    let epoch = Instant::now();
    let started = Arc::new(AtomicU64::new(0));
    let current: Arc<Mutex<Vec<u8>>> = Arc::default();
    let done = Arc::new(AtomicU64::new(0));
    let watchdog = {
        let (started, current, done) = (started.clone(), current.clone(), done.clone());
        let limit = per_input * 30;
        std::thread::spawn(move || {
            while done.load(Ordering::Relaxed) == 0 {
                std::thread::sleep(Duration::from_millis(200));
                let s = started.load(Ordering::Relaxed);
                if s != 0 && epoch.elapsed().as_micros() as u64 - s > limit.as_micros() as u64 {
                    let input = current.lock().map(|c| c.clone()).unwrap_or_default();
                    let p = save("hang.txt", &input);
                    eprintln!(
                        "fuzz driver: an input hung for more than {limit:?}; saved to {}",
                        p.display()
                    );
                    std::process::abort();
                }
            }
        })
    };
    for k in 0..iters {
        for (ti, (target, parse, seeds)) in targets.iter().enumerate() {
            let seed_text = &seeds[rng.below(seeds.len())];
            let input = mutate(&mut rng, seed_text, &all);
            let text = String::from_utf8_lossy(&input).into_owned();
            if let Ok(mut c) = current.lock() {
                c.clear();
                c.extend_from_slice(text.as_bytes());
            }
            let t0 = Instant::now();
            started.store(epoch.elapsed().as_micros().max(1) as u64, Ordering::Relaxed);
            let r = std::panic::catch_unwind(|| parse(&text));
            started.store(0, Ordering::Relaxed);
            let dt = t0.elapsed();
            stats.inputs += 1;
            stats.slowest = stats.slowest.max(dt);
            match r {
                Ok(true) => {
                    stats.accepted += 1;
                    accepted[ti] += 1;
                }
                Ok(false) => {}
                Err(_) => {
                    let p = save(&format!("panic-{target}-{seed}-{k}.txt"), text.as_bytes());
                    stats.findings.push(format!(
                        "{target} parser panicked; input saved to {}",
                        p.display()
                    ));
                }
            }
            if dt > per_input {
                let p = save(&format!("slow-{target}-{seed}-{k}.txt"), text.as_bytes());
                stats.findings.push(format!(
                    "{target} parser took {dt:?}; input saved to {}",
                    p.display()
                ));
            }
        }
        if stats.findings.len() > 20 {
            break;
        }
    }
    done.store(1, Ordering::Relaxed);
    let _ = watchdog.join();
    stats.accepted_per_target = targets.iter().map(|t| t.0).zip(accepted).collect();
    stats
}

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

#[test]
fn fuzz_parsers_quickly() {
    // 2000 inputs per target in the normal `cargo test`. The per-input bound is generous for a
    // debug build on a loaded 2-core machine: a rig loads in ~1 ms there, a scenario (which
    // loads the embedded rig) in a few ms; 2 s only catches hangs and super-linear blow-ups.
    let stats = fuzz(2000, 1, Duration::from_secs(2));
    assert!(stats.findings.is_empty(), "{:#?}", stats.findings);
    // The mutations must not be so destructive that nothing loads any more (then only the
    // first error path would be exercised): some mutants (e.g. a changed comment or a value
    // within bounds) still load.
    assert!(stats.accepted > 0, "{stats:?}");
    // Per target too, except the shard parts: their digest makes almost every mutant a typed
    // error, which is what the target checks (no panic on any of them).
    for (t, n) in &stats.accepted_per_target {
        assert!(
            *n > 0 || *t == "shard_part",
            "{t}: no mutant accepted ({stats:?})"
        );
    }
}

#[test]
#[ignore = "long: FUZZ_ITERS (default 200000) inputs per target; run with --release"]
fn fuzz_parsers_for_a_while() {
    let iters = env_u64("FUZZ_ITERS", 200_000);
    let seed = env_u64("FUZZ_SEED", 0x5eed);
    let t0 = Instant::now();
    let stats = fuzz(iters, seed, Duration::from_secs(1));
    println!(
        "fuzz driver: {} inputs ({} accepted) in {:.1} s, slowest {:?}",
        stats.inputs,
        stats.accepted,
        t0.elapsed().as_secs_f64(),
        stats.slowest
    );
    assert!(stats.findings.is_empty(), "{:#?}", stats.findings);
}

#[test]
fn the_targets_refuse_invalid_utf8_and_accept_the_seeds() {
    // Regression: this test called the unit-returning libFuzzer entries only, so it could not
    // fail on a seed the parser refused. The `_str` targets say whether the input loaded.
    targets::parse_rig(&[0xff, 0xfe, b'<']);
    targets::parse_scenario(&[0xc3, 0x28]);
    assert!(
        !targets::parse_rig_str("\u{fffd}<"),
        "garbage loaded as a rig"
    );
    let (rigs, scenarios) = corpus();
    assert!(!rigs.is_empty() && !scenarios.is_empty());
    for (i, r) in rigs.iter().enumerate() {
        assert!(targets::parse_rig_str(r), "rig seed {i} refused");
    }
    for (i, sc) in scenarios.iter().enumerate() {
        assert!(targets::parse_scenario_str(sc), "scenario seed {i} refused");
    }
    // The other three: every seed parses (checked in `seeds`), and garbage does not.
    assert_eq!(all_targets().len(), 5);
    assert!(!targets::parse_obj_str("v 0 0 0\nf 1 2 3\n"));
    assert!(!targets::parse_hand_path_str(
        "kind = \"line\"\nto = [0, 0, 0]\nduration = -1\n"
    ));
    assert!(!targets::parse_shard_part_str("shard = 0\ncount = 0\n"));
    targets::parse_obj_bytes(&[0xff]);
    targets::parse_hand_path(&[0xff]);
    targets::parse_shard_part(&[0xff]);
}

#[test]
fn edited_shard_parts_are_typed_errors() {
    // Regression (issue 27): an index or count edited in a part indexed past a vector (a panic).
    // Each edit of the shipped seed gives an error naming the field, never a panic.
    use pneumatic_teleop::analysis::map::MapPart;
    use pneumatic_teleop::report::shard::{parse_part, ShardError};
    let text = &seeds("parse_shard_part", targets::parse_shard_part_str)
        .into_iter()
        .find(|t| t.contains("kps"))
        .unwrap();
    let f = "stability-shard-0-of-2.toml";
    for (from, to, field) in [
        ("shard = 0\n", "shard = 9\n", "shard"),
        ("count = 2\n", "count = 9223372036854775807\n", "count"),
        ("count = 2\n", "count = 0\n", "count"),
    ] {
        match parse_part::<MapPart>(&text.replacen(from, to, 1), f) {
            Err(ShardError::Field { field: got, .. }) => assert_eq!(got, field, "{to}"),
            other => panic!("{to}: {other:?}"),
        }
    }
}

// ---- regression tests for findings ------------------------------------------------------------

#[cfg(unix)]
#[test]
fn rig_path_to_a_device_is_refused() {
    // Finding: a scenario naming `rig = "/dev/zero"` (an absolute path is not resolved against
    // the scenario's folder) made load_rig_file read forever, filling memory. Only regular
    // files of at most MAX_RIG_FILE_BYTES are read now.
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(load_rig_file(Path::new("/dev/zero")));
    });
    let r = rx
        .recv_timeout(Duration::from_secs(10))
        .expect("load_rig_file(/dev/zero) hung");
    match r {
        Err(e @ RigError::Io { .. }) => assert!(e.to_string().contains("/dev/zero"), "{e}"),
        other => panic!("{other:?}"),
    }
    let text = "rig = \"/dev/zero\"\nduration = 1.0\n[operator]\ndrive = \"rod_force\"\nprofile = { kind = \"hold\" }\n";
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(targets::parse_scenario_str(text));
    });
    assert!(!rx
        .recv_timeout(Duration::from_secs(10))
        .expect("scenario hung"));
}
