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
