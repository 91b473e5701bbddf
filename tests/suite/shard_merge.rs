//! Sharded suites (issue 17, part 4): `suite --shard K/N` on N machines, then `merge`, gives
//! the report of one unsharded run, bit for bit except the fields that time the run.

use pneumatic_teleop::report::suite::{merge_suite, run_suite, Shard, SuiteOptions};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

/// `value` without the keys that measure the machine (`wall_time_s`, `real_time_factor`).
fn untimed(mut value: serde_json::Value) -> serde_json::Value {
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                m.remove("wall_time_s");
                m.remove("real_time_factor");
                m.values_mut().for_each(strip);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    strip(&mut value);
    value
}

/// `suite.md` without the summary table's last column (the real-time factor).
fn untimed_md(md: &str) -> String {
    md.lines()
        .map(|l| {
            if l.starts_with("| `") {
                let t = l.trim_end_matches('|').trim_end();
                t[..t.rfind('|').unwrap()].to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn read_json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn three_shards_merged_equal_the_unsharded_suite() {
    // Four scenarios (wall, tracking, the multisine impedance measurement: NaN-free floats,
    // options, nested estimates) and both sweeps (the Z-width holds K_e = ∞): 6 work items on
    // 3 shards, so every shard has scenarios and one shard a sweep.
    let tmp = std::env::temp_dir().join(format!("pt_shard_{}", std::process::id()));
    let dir = tmp.join("scenarios");
    std::fs::create_dir_all(&dir).unwrap();
    let rig = root().join("urdf/teleop_5m.urdf").display().to_string();
    for (name, cut) in [
        ("wall_5m", Some(("duration = 5.0", "duration = 2.5"))),
        ("tracking_5m", None),
        ("impedance_5m", None),
        ("soft_plate_5m", None),
    ] {
        let mut text =
            std::fs::read_to_string(root().join(format!("assets/scenarios/{name}.toml")))
                .unwrap()
                .replace("../../urdf/teleop_5m.urdf", &rig);
        if let Some((a, b)) = cut {
            text = text.replace(a, b);
        }
        std::fs::write(dir.join(format!("{name}.toml")), text).unwrap();
    }
    let opts = |out: &str, shard: Option<Shard>| SuiteOptions {
        dir: dir.clone(),
        out: tmp.join(out),
        traces: false,
        sweeps: true,
        shard,
    };
    let whole = opts("whole", None);
    run_suite(&whole, &|_, _, _| {}).unwrap();
    for k in 0..3 {
        let shard = Shard { index: k, count: 3 };
        run_suite(&opts("sharded", Some(shard)), &|_, _, _| {}).unwrap();
        assert!(tmp.join(format!("sharded/shard-{k}-of-3.toml")).exists());
    }
    let merged = merge_suite(&tmp.join("sharded")).unwrap();
    assert_eq!(merged.scenarios.len(), 4);
    assert!(!merged.zwidth.is_empty() && !merged.felt.is_empty());
    assert_eq!(
        untimed(read_json(&tmp.join("whole/summary.json"))),
        untimed(read_json(&tmp.join("sharded/summary.json")))
    );
    let md = |d: &str| std::fs::read_to_string(tmp.join(d).join("suite.md")).unwrap();
    assert_eq!(untimed_md(&md("whole")), untimed_md(&md("sharded")));
    // Every figure, byte for byte.
    let mut figs: Vec<_> = std::fs::read_dir(tmp.join("whole/figures"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    figs.sort();
    assert!(figs.len() >= 6, "{figs:?}");
    for f in &figs {
        let a = std::fs::read(tmp.join("whole/figures").join(f)).unwrap();
        let b = std::fs::read(tmp.join("sharded/figures").join(f)).unwrap();
        assert!(a == b, "figure {f:?} differs");
    }
    // A missing shard is refused, naming it.
    std::fs::remove_file(tmp.join("sharded/shard-1-of-3.toml")).unwrap();
    let e = merge_suite(&tmp.join("sharded")).unwrap_err().to_string();
    assert!(e.contains("shard 1/3 is missing"), "{e}");
    let _ = std::fs::remove_dir_all(&tmp);
}

#[test]
fn shard_specs_are_checked() {
    assert_eq!(Shard::parse("2/5"), Ok(Shard { index: 2, count: 5 }));
    for bad in ["5/5", "1/0", "a/2", "3", "-1/2"] {
        assert!(Shard::parse(bad).is_err(), "{bad}");
    }
}

#[test]
fn a_sharded_stability_map_merges_into_the_unsharded_files_byte_for_byte() {
    // `stability` on the 5 m rig, a 7 × 5 grid: once whole, once as shards 0/3, 1/3, 2/3 and
    // `merge`. Each row depends only on its K_p, so the CSV and the PNG must be identical bytes.
    let bin = env!("CARGO_BIN_EXE_pneumatic-teleop");
    let tmp = std::env::temp_dir().join(format!("pt_map_shard_{}", std::process::id()));
    let rig = root().join("urdf/teleop_5m.urdf");
    let run = |args: &[&str]| {
        let o = std::process::Command::new(bin).args(args).output().unwrap();
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    };
    let grid = ["--kp", "0.5:6:7", "--ks", "0.2:6:5"];
    let whole = tmp.join("whole");
    let sharded = tmp.join("sharded");
    let mut args = vec!["stability", rig.to_str().unwrap()];
    args.extend(grid);
    run(&[&args[..], &["--out", whole.to_str().unwrap()]].concat());
    for k in 0..3 {
        let s = format!("{k}/3");
        run(&[
            &args[..],
            &["--out", sharded.to_str().unwrap(), "--shard", &s],
        ]
        .concat());
    }
    run(&["merge", "--out", sharded.to_str().unwrap()]);
    for f in ["stability.csv", "stability.png"] {
        let a = std::fs::read(whole.join(f)).unwrap();
        let b = std::fs::read(sharded.join(f)).unwrap();
        assert!(a == b, "{f} differs");
    }
    // A missing shard is refused.
    std::fs::remove_file(sharded.join("stability-shard-2-of-3.toml")).unwrap();
    let o = std::process::Command::new(bin)
        .args(["merge", "--out", sharded.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("shard 2/3 is missing"));
    let _ = std::fs::remove_dir_all(&tmp);
}

#[test]
fn accuracy_shards_merge_into_the_unsharded_study() {
    // A short study (the free-tracking scenario cut to 1 s, three physics steps × two
    // sub-steps, one group on each joint kind) run whole and as three shards (candidate i to
    // shard i mod 3): the assembled points equal the whole run's except the two timing fields,
    // and assembling refuses a missing or doubled shard.
    use pneumatic_teleop::report::performance::{
        accuracy_per_cost_selected, assemble_accuracy, candidates, AccuracyPart,
    };
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut sc = pneumatic_teleop::scenario::Scenario::from_file(
        &root.join("assets/scenarios/tracking_5m.toml"),
    )
    .unwrap();
    sc.config.duration = 1.0;
    let mut mb = sc.clone();
    mb.config.joints = pneumatic_teleop::rig::build::JointMode::Multibody;
    let groups = [
        (
            sc,
            "t",
            candidates(&[1e-3, 2e-3, 1.0 / 60.0], &[2.5e-4, 1e-3]),
        ),
        (mb, "t_mb", candidates(&[1e-3, 2e-3], &[2.5e-4])),
    ];
    let study = |keep: &dyn Fn(usize) -> bool| {
        let mut out = Vec::new();
        let mut offset = 0;
        for (s, label, c) in &groups {
            let k = |i: usize| keep(offset + i);
            out.extend(
                accuracy_per_cost_selected(s, label, c, &k)
                    .unwrap()
                    .into_iter()
                    .map(|(i, p)| (offset + i, p)),
            );
            offset += c.len();
        }
        out
    };
    let total = groups.iter().map(|g| g.2.len()).sum::<usize>();
    let whole: Vec<_> = study(&|_| true).into_iter().map(|(_, p)| p).collect();
    assert_eq!(whole.len(), total);
    let parts: Vec<AccuracyPart> = (0..3)
        .map(|k| {
            let part = AccuracyPart {
                shard: k,
                count: 3,
                provenance: pneumatic_teleop::scenario::provenance::Provenance::new("test"),
                total,
                points: study(&|i| i % 3 == k),
            };
            // Through TOML, as the CLI writes and reads it.
            toml::from_str(&toml::to_string(&part).unwrap()).unwrap()
        })
        .collect();
    let merged = assemble_accuracy(&parts).unwrap();
    for (a, b) in merged.iter().zip(&whole) {
        let strip = |p: &pneumatic_teleop::report::performance::CostPoint| {
            let mut p = p.clone();
            p.wall_s = 0.0;
            p.real_time_factor = 0.0;
            p
        };
        assert_eq!(strip(a), strip(b));
    }
    assert!(assemble_accuracy(&parts[..2])
        .unwrap_err()
        .contains("missing"));
    let doubled = [parts[0].clone(), parts[0].clone(), parts[2].clone()];
    assert!(assemble_accuracy(&doubled).is_err());
}

/// A folder `name` under the temporary folder, empty.
fn fresh(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pt_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs the CLI; `(success, stderr)`.
fn cli(args: &[&str]) -> (bool, String) {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_pneumatic-teleop"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// A small stability map (5 K_p rows × 2 K_s) of `rig` as shard `k/n` into `out`.
fn map_shard(rig: &Path, out: &Path, k: usize, n: usize) -> (bool, String) {
    let s = format!("{k}/{n}");
    cli(&[
        "stability",
        rig.to_str().unwrap(),
        "--kp",
        "1:5:5",
        "--ks",
        "1:2:2",
        "--out",
        out.to_str().unwrap(),
        "--shard",
        &s,
    ])
}

/// Both shards of a 2-shard map of a copy of the 5 m rig in `tmp/out`: the folder, shard 1's
/// part file and its text.
fn two_map_shards(tmp: &Path) -> (PathBuf, PathBuf, String) {
    let rig = tmp.join("rig.urdf");
    std::fs::copy(root().join("urdf/teleop_5m.urdf"), &rig).unwrap();
    let out = tmp.join("out");
    for k in 0..2 {
        let (ok, e) = map_shard(&rig, &out, k, 2);
        assert!(ok, "{e}");
    }
    let part = out.join("stability-shard-1-of-2.toml");
    let text = std::fs::read_to_string(&part).unwrap();
    (out, part, text)
}

#[test]
fn edited_shard_fields_are_typed_errors_naming_file_and_field() {
    // Two shards of a small map, then the index or count field of one edited (to an index past
    // the count, a huge count, another shard's index, a missing field): merge must fail with an
    // error naming the file and the field, never panic (exit 101).
    let tmp = fresh("shard_edit");
    let (out, part, text) = two_map_shards(&tmp);
    assert!(text.contains("shard = 1\n") && text.contains("count = 2\n"));
    let cases = [
        ("shard = 1\n", "shard = 7\n", "field `shard`"),
        ("count = 2\n", "count = 99999999999\n", "field `count`"),
        ("shard = 1\n", "shard = 0\n", "field `shard`"),
        ("count = 2\n", "", "missing field `count`"),
    ];
    for (from, to, field) in cases {
        std::fs::write(&part, text.replacen(from, to, 1)).unwrap();
        let (ok, e) = cli(&["merge", "--out", out.to_str().unwrap()]);
        assert!(!ok && !e.contains("panicked"), "{to:?}: {e}");
        assert!(
            e.contains("stability-shard-1-of-2.toml") && e.contains(field),
            "{to:?}: {e}"
        );
    }
    // An edited provenance is caught by its digest.
    let edited = text.replacen("command=stability", "command=stabilitx", 1);
    assert_ne!(edited, text);
    std::fs::write(&part, edited).unwrap();
    let (ok, e) = cli(&["merge", "--out", out.to_str().unwrap()]);
    assert!(!ok && e.contains("provenance.digest"), "{e}");
    let _ = std::fs::remove_dir_all(&tmp);
}

#[test]
fn a_map_whose_rig_was_edited_between_shards_is_refused() {
    // Shard 0 of the rig as shipped, shard 1 after one line length was changed: the rows of two
    // rigs must not be stitched; merge names both parts and the rig file's digest.
    let tmp = fresh("shard_rig_edit");
    let rig = tmp.join("rig.urdf");
    let text = std::fs::read_to_string(root().join("urdf/teleop_5m.urdf")).unwrap();
    std::fs::write(&rig, &text).unwrap();
    let out = tmp.join("out");
    assert!(map_shard(&rig, &out, 0, 2).0);
    let edited = text.replacen("length=\"5", "length=\"6", 1);
    assert_ne!(edited, text, "the rig has a 5 m line");
    std::fs::write(&rig, edited).unwrap();
    assert!(map_shard(&rig, &out, 1, 2).0);
    let (ok, e) = cli(&["merge", "--out", out.to_str().unwrap()]);
    assert!(!ok, "merged two rigs");
    assert!(
        e.contains("stability-shard-0-of-2.toml")
            && e.contains("stability-shard-1-of-2.toml")
            && e.contains("provenance.files[`")
            && e.contains("rig.urdf"),
        "{e}"
    );
    assert!(!out.join("stability.csv").exists());
    let _ = std::fs::remove_dir_all(&tmp);
}

#[test]
fn suites_with_the_same_scenario_names_but_other_contents_are_refused() {
    // Two folders each holding `a.toml` and `b.toml` (tracking runs of 0.2 s), one with b's
    // amplitude changed: shard 0 from the first, shard 1 from the second, into one folder.
    // The file lists agree (same names), the contents do not: merge refuses, naming the file.
    let tmp = fresh("shard_same_names");
    let rig = root().join("urdf/teleop_5m.urdf").display().to_string();
    let base = std::fs::read_to_string(root().join("assets/scenarios/tracking_5m.toml"))
        .unwrap()
        .replace("../../urdf/teleop_5m.urdf", &rig)
        .replace("duration = 10.0", "duration = 0.2");
    let out = tmp.join("out");
    for (k, amplitude) in [(0, "0.0125"), (1, "0.0100")] {
        let dir = tmp.join(format!("s{k}"));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("a.toml"), &base).unwrap();
        let b = base.replace("amplitude = 0.0125", &format!("amplitude = {amplitude}"));
        std::fs::write(dir.join("b.toml"), b).unwrap();
        let opts = SuiteOptions {
            dir,
            out: out.clone(),
            traces: false,
            sweeps: false,
            shard: Some(Shard { index: k, count: 2 }),
        };
        run_suite(&opts, &|_, _, _| {}).unwrap();
    }
    let e = merge_suite(&out).unwrap_err().to_string();
    assert!(
        e.contains("shard-0-of-2.toml")
            && e.contains("shard-1-of-2.toml")
            && e.contains("provenance.files[`b.toml`]"),
        "{e}"
    );
    assert!(!out.join("suite.md").exists());
    // Shards of one folder merge.
    let _ = std::fs::remove_dir_all(&out);
    for k in 0..2 {
        let opts = SuiteOptions {
            dir: tmp.join("s0"),
            out: out.clone(),
            traces: false,
            sweeps: false,
            shard: Some(Shard { index: k, count: 2 }),
        };
        run_suite(&opts, &|_, _, _| {}).unwrap();
    }
    assert_eq!(merge_suite(&out).unwrap().scenarios.len(), 2);
    let _ = std::fs::remove_dir_all(&tmp);
}

#[test]
fn an_absurd_shard_count_is_refused_before_any_work() {
    // 5 K_p rows cannot feed 6 shards; a suite of 2 scenarios without sweeps not 3; N = 0 and
    // N above MAX_SHARDS are refused by the parser. Nothing is written.
    let tmp = fresh("shard_absurd");
    let out = tmp.join("out");
    let (ok, e) = map_shard(&root().join("urdf/teleop_5m.urdf"), &out, 0, 6);
    assert!(!ok && e.contains("at most 5"), "{e}");
    assert!(!out.exists(), "wrote before refusing");
    let dir = tmp.join("scenarios");
    std::fs::create_dir_all(&dir).unwrap();
    for n in ["a", "b"] {
        std::fs::copy(
            root().join("assets/scenarios/tracking_5m.toml"),
            dir.join(format!("{n}.toml")),
        )
        .unwrap();
    }
    let opts = SuiteOptions {
        dir,
        out: out.clone(),
        traces: false,
        sweeps: false,
        shard: Some(Shard { index: 0, count: 3 }),
    };
    let e = run_suite(&opts, &|_, _, _| {}).unwrap_err().to_string();
    assert!(e.contains("at most 2"), "{e}");
    assert!(!out.exists(), "wrote before refusing");
    assert!(Shard::parse("0/0").is_err());
    let e = Shard::parse("0/1000000").unwrap_err();
    assert!(e.contains("100000"), "{e}");
    let _ = std::fs::remove_dir_all(&tmp);
}

#[test]
fn edited_results_in_a_map_part_are_refused_and_nothing_is_written() {
    // Regression (issue 27, B10): a row's `ks` (a grid coordinate) or its phase margin (a
    // result) edited in a stability part merged silently. Now the point's coordinates are
    // checked against the grid, and a digest over the whole part catches any other edit; the
    // merge writes nothing.
    let tmp = fresh("shard_results");
    let (out, part, text) = two_map_shards(&tmp);
    // The control: the parts as written merge (then the merged files are removed again).
    let (ok, e) = cli(&["merge", "--out", out.to_str().unwrap()]);
    assert!(ok, "{e}");
    for f in ["stability.csv", "stability.png"] {
        std::fs::remove_file(out.join(f)).unwrap();
    }
    let margin = text.find("phase_margin_deg = ").expect("a phase margin") + 19;
    let mut edited_margin = text.clone();
    edited_margin.insert(margin, '1');
    let cases = [
        (
            text.replacen("ks = 1000.0", "ks = 1500.0", 1),
            "field `rows[0][0]`",
        ),
        (edited_margin, "field `content_digest`"),
        (
            text.replacen("content_digest = ", "content_digesx = ", 1),
            "field `content_digest`",
        ),
    ];
    for (edited, field) in cases {
        assert_ne!(edited, text);
        std::fs::write(&part, &edited).unwrap();
        let (ok, e) = cli(&["merge", "--out", out.to_str().unwrap()]);
        assert!(!ok && !e.contains("panicked"), "{field}: {e}");
        assert!(
            e.contains("stability-shard-1-of-2.toml") && e.contains(field),
            "{field}: {e}"
        );
        assert!(
            !out.join("stability.csv").exists(),
            "{field}: wrote the CSV"
        );
        assert!(
            !out.join("stability.png").exists(),
            "{field}: wrote the figure"
        );
    }
    let _ = std::fs::remove_dir_all(&tmp);
}

#[test]
fn a_grid_mismatch_prints_the_values_not_their_bits() {
    // Regression (issue 27, B11): `field kps differs ([4536524183238306033, …])`. Two parts of
    // one provenance whose K_p grids differ: the message shows the grids' values.
    use pneumatic_teleop::analysis::map::MapPart;
    use pneumatic_teleop::report::shard::check_one_job;
    let part = |shard: usize, kps: Vec<f64>| MapPart {
        shard,
        count: 2,
        provenance: pneumatic_teleop::scenario::provenance::Provenance::new("test"),
        kps,
        kss: vec![1000.0],
        operating_point: (2.9e-5, 2400.0),
        source: "rig.urdf".into(),
        sampled: true,
        rows: Vec::new(),
    };
    let parts = [part(0, vec![1e-5, 2e-5]), part(1, vec![1e-5, 3e-5])];
    let names = ["a.toml".to_string(), "b.toml".to_string()];
    let e = check_one_job(&parts, &names, "dir")
        .unwrap_err()
        .to_string();
    assert!(e.contains("field `kps`"), "{e}");
    assert!(e.contains("1e-5, 2e-5") && e.contains("1e-5, 3e-5"), "{e}");
    assert!(!e.contains(&1e-5f64.to_bits().to_string()), "{e}");
}
