//! The command line under hostile use (issue 14): a closed output pipe ends quietly, hostile
//! arguments and files give an error message and a non-zero status, never a panic.

use std::io::Read;
use std::process::{Command, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_pneumatic-teleop");

fn root(p: &str) -> String {
    format!("{}/{p}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
#[cfg(unix)]
fn a_closed_output_pipe_ends_quietly_instead_of_panicking() {
    // Regression: `params RIG | head` ended with exit 101, "failed printing to stdout: Broken
    // pipe". Read one byte, close the pipe, let the program write on: it must end by SIGPIPE
    // (status 141 in a shell) or 0, with nothing on stderr.
    use std::os::unix::process::ExitStatusExt;
    for args in [
        vec!["params", "urdf/teleop_5m.urdf"],
        vec!["linearize", "urdf/teleop_5m.urdf"],
    ] {
        let mut child = Command::new(BIN)
            .args(args.iter().map(|a| {
                if a.ends_with(".urdf") {
                    root(a)
                } else {
                    a.to_string()
                }
            }))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut out = child.stdout.take().unwrap();
        let mut byte = [0u8; 1];
        out.read_exact(&mut byte).unwrap();
        drop(out);
        let status = child.wait().unwrap();
        let mut err = String::new();
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
        assert!(
            status.success() || status.signal() == Some(libc_sigpipe()),
            "{args:?}: {status:?}, stderr: {err}"
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

#[cfg(unix)]
fn libc_sigpipe() -> i32 {
    13 // SIGPIPE on Linux and the BSDs.
}

#[test]
fn hostile_arguments_and_files_give_an_error_and_a_nonzero_status() {
    let dir = std::env::temp_dir().join(format!("pt-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let garbage = dir.join("garbage.toml");
    std::fs::write(&garbage, "this is = = not toml").unwrap();
    let bad_rig = dir.join("bad.urdf");
    std::fs::write(&bad_rig, "<robot name=\"r\"><link name=\"a\"></robot>").unwrap();
    let g = garbage.display().to_string();
    let b = bad_rig.display().to_string();
    let cases: Vec<Vec<&str>> = vec![
        vec!["run", "/nonexistent/scenario.toml"],
        vec!["run", &g],
        vec!["params", &b],
        vec!["linearize", &b],
        vec!["params", "/dev/null"],
        vec!["stability", &b, "--kp", "1:2:3", "--ks", "1:2:3"],
        vec![
            "stability",
            "urdf/teleop_5m.urdf",
            "--kp",
            "a:b:c",
            "--ks",
            "1:2:3",
        ],
        vec!["calibrate", &b],
        vec!["nonsense-subcommand"],
    ];
    for args in cases {
        let out = Command::new(BIN)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
        assert!(!err.trim().is_empty(), "{args:?}: no error message");
    }
}

// ---- output folders and files (issue 27, item 3) ------------------------------------------------

/// A fresh, empty scratch folder for one test.
fn scratch(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("pt-out-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A 0.2 s wall scenario (200 steps: well under a second) in `dir`, its rig by absolute path.
fn short_scenario(dir: &std::path::Path, name: &str) -> std::path::PathBuf {
    let text = std::fs::read_to_string(root("assets/scenarios/wall_5m.toml"))
        .unwrap()
        .replace("../../urdf/teleop_5m.urdf", &root("urdf/teleop_5m.urdf"))
        .replace("duration = 5.0", "duration = 0.2");
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn cli(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(BIN)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .unwrap();
    let (o, e) = (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    );
    assert!(!e.contains("panicked"), "{args:?} panicked: {e}");
    (out.status.success(), o, e)
}

/// Names of the files left in `dir` (recursively), sorted.
fn files_in(dir: &std::path::Path) -> Vec<String> {
    let mut v = Vec::new();
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                v.extend(files_in(&p));
            } else {
                v.push(p.display().to_string());
            }
        }
    }
    v.sort();
    v
}

#[test]
fn out_naming_an_existing_file_or_a_path_under_one_fails_before_the_run_naming_it() {
    // Regression: "File exists (os error 17)", no path, after the simulation ran. Now the
    // folder is checked first: the error names `--out` and the path, stdout has no summary
    // (print_summary runs after the simulation), the file is untouched. A path *under* a
    // regular file fails for root as well (no permission bits involved).
    let d = scratch("outfile");
    let sc = short_scenario(&d, "short.toml");
    let file = d.join("a_file");
    std::fs::write(&file, "keep\n").unwrap();
    for out in [file.clone(), file.join("sub")] {
        let o = out.display().to_string();
        let (ok, stdout, err) = cli(&["run", &sc.display().to_string(), "--out", &o]);
        assert!(!ok, "--out {o} succeeded");
        assert!(err.contains("--out") && err.contains(&o), "{err}");
        assert!(err.contains("not a directory"), "{err}");
        assert!(!stdout.contains("simulated"), "the run happened: {stdout}");
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep\n");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
#[cfg(unix)]
fn an_unwritable_out_folder_fails_before_the_run_naming_it() {
    use std::os::unix::fs::PermissionsExt;
    let d = scratch("readonly");
    let sc = short_scenario(&d, "short.toml");
    let ro = d.join("ro");
    std::fs::create_dir(&ro).unwrap();
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
    // As root (CI containers) permission bits are not enforced: nothing to test then.
    if std::fs::write(ro.join("probe"), "").is_ok() {
        println!("skipped: this process can write into a 0o555 folder (running as root)");
        let _ = std::fs::remove_dir_all(&d);
        return;
    }
    let o = ro.display().to_string();
    let (ok, stdout, err) = cli(&["run", &sc.display().to_string(), "--out", &o]);
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
    assert!(!ok);
    assert!(err.contains("--out") && err.contains(&o), "{err}");
    assert!(!stdout.contains("simulated"), "the run happened: {stdout}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_existing_trace_stays_untouched_when_a_later_file_cannot_be_written() {
    // Regression: trace.csv was overwritten, then writing summary.json failed. Here
    // summary.json is a (non-empty) folder, which no rename can replace, for root too: the
    // run fails naming it, trace.csv keeps its old bytes and no temporary is left behind.
    let d = scratch("later");
    let sc = short_scenario(&d, "short.toml");
    let out = d.join("out");
    std::fs::create_dir_all(out.join("summary.json").join("x")).unwrap();
    std::fs::write(out.join("trace.csv"), "old\n").unwrap();
    let (ok, _, err) = cli(&[
        "run",
        &sc.display().to_string(),
        "--out",
        &out.display().to_string(),
    ]);
    assert!(!ok);
    assert!(
        err.contains(&out.join("summary.json").display().to_string()),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("trace.csv")).unwrap(),
        "old\n"
    );
    let left: Vec<String> = files_in(&out);
    assert_eq!(
        left,
        vec![out.join("trace.csv").display().to_string()],
        "temporaries left"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_suite_with_one_broken_scenario_writes_nothing() {
    // Regression: the good scenarios' traces, summaries and figures were written, then the
    // broken one failed. Every scenario is loaded first now: the error names the broken file
    // and the output folder stays empty. A file stem with a comma (it becomes a folder and a
    // figure name) is refused the same way.
    let d = scratch("suite");
    let dir = d.join("scenarios");
    std::fs::create_dir_all(&dir).unwrap();
    short_scenario(&dir, "a_good.toml");
    let broken = dir.join("b_broken.toml");
    std::fs::write(&broken, "duration = 1.0\nunknown_key = 3\n").unwrap();
    let out = d.join("out");
    let args = |out: &std::path::Path| {
        vec![
            "suite".to_string(),
            "--dir".into(),
            dir.display().to_string(),
            "--out".into(),
            out.display().to_string(),
            "--no-sweeps".into(),
        ]
    };
    let a = args(&out);
    let (ok, _, err) = cli(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(!ok);
    assert!(err.contains(&broken.display().to_string()), "{err}");
    assert_eq!(files_in(&out), Vec::<String>::new());
    assert!(!out.join("figures").exists());
    std::fs::remove_file(&broken).unwrap();
    let comma = dir.join("c,d.toml");
    short_scenario(&dir, "c,d.toml");
    let (ok, _, err) = cli(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(!ok);
    assert!(
        err.contains(&comma.display().to_string()) && err.contains("file name"),
        "{err}"
    );
    assert_eq!(files_in(&out), Vec::<String>::new());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_one_point_stability_axis_is_refused_before_any_work() {
    // Regression: `--kp 1:1:1` was allowed by the flag's message, the CSV was written, then the
    // contour plot (two points per axis needed) failed. Now N >= 2 and MIN < MAX, checked
    // before the output folder is even created.
    let d = scratch("grid");
    let out = d.join("out");
    for (kp, ks) in [("1:1:1", "1:2:3"), ("1:2:3", "2:3:1"), ("2:2:3", "1:2:3")] {
        let (ok, _, err) = cli(&[
            "stability",
            "urdf/teleop_5m.urdf",
            "--kp",
            kp,
            "--ks",
            ks,
            "--out",
            &out.display().to_string(),
        ]);
        assert!(!ok, "{kp} {ks} accepted");
        assert!(err.contains("2 <= N"), "{err}");
        assert!(!out.exists(), "{kp} {ks}: the output folder was created");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn merge_checks_every_part_before_writing_any_output() {
    // Regression: merge wrote the suite's report, then found the map's shards incomplete. A
    // complete one-shard suite beside a stability map with shard 1 of 2 missing: the merge
    // fails on the map, and suite.md, summary.json and the figures are not written.
    let d = scratch("merge");
    let dir = d.join("scenarios");
    std::fs::create_dir_all(&dir).unwrap();
    short_scenario(&dir, "short.toml");
    let out = d.join("out");
    let o = out.display().to_string();
    let (ok, _, err) = cli(&[
        "suite",
        "--dir",
        &dir.display().to_string(),
        "--out",
        &o,
        "--no-sweeps",
        "--shard",
        "0/1",
    ]);
    assert!(ok, "{err}");
    let (ok, _, err) = cli(&[
        "stability",
        "urdf/teleop_5m.urdf",
        "--kp",
        "1:2:2",
        "--ks",
        "1:2:2",
        "--out",
        &o,
        "--shard",
        "0/2",
    ]);
    assert!(ok, "{err}");
    let before = files_in(&out);
    let (ok, _, err) = cli(&["merge", "--out", &o]);
    assert!(!ok, "merged with a map shard missing");
    assert!(err.contains("missing"), "{err}");
    assert_eq!(files_in(&out), before, "files written by a failing merge");
    assert!(!out.join("suite.md").exists());
    let _ = std::fs::remove_dir_all(&d);
}

// ---- names and paths that collide (issue 27, B6-B8) ---------------------------------------------

/// The suite of `dir` into `out` without sweeps; `(success, stderr)`.
fn suite_no_sweeps(dir: &std::path::Path, out: &std::path::Path) -> (bool, String) {
    let (d, o) = (dir.display().to_string(), out.display().to_string());
    let (ok, _, err) = cli(&["suite", "--dir", &d, "--out", &o, "--no-sweeps"]);
    (ok, err)
}

#[test]
fn a_scenario_failing_at_build_time_leaves_the_other_scenarios_outputs_as_they_were() {
    // Regression (B6): a scenario that loads but fails when its world is built (an obstacle
    // overlapping the end effector at t = 0) ran beside the good one, which replaced its
    // figure and created its folder before the suite failed. Every per-scenario file is staged
    // now: an earlier figure keeps its bytes, a fresh folder gets nothing.
    let d = scratch("buildfail");
    let dir = d.join("scenarios");
    std::fs::create_dir_all(&dir).unwrap();
    let good = short_scenario(&dir, "a_good.toml");
    let out = d.join("out");
    let (ok, err) = suite_no_sweeps(&dir, &out);
    assert!(ok, "{err}");
    let figure = out.join("figures/a_good.png");
    let before = std::fs::read(&figure).unwrap();
    // Another run length: a replaced figure would differ.
    let text = std::fs::read_to_string(&good).unwrap();
    std::fs::write(&good, text.replace("duration = 0.2", "duration = 0.3")).unwrap();
    let overlap = format!(
        "rig = \"{}\"\nchannel = \"x\"\nduration = 0.2\njoints = \"multibody\"\n\
         [operator]\ndrive = \"hand_position\"\nprofile = {{ kind = \"hold\" }}\n\
         [slave]\nmode = \"obstacles\"\n\
         obstacles = [{{ kind = \"sphere\", centre = [0.305, 0.3175, 0.3], radius = 0.05 }}]\n",
        root("urdf/gantry_xy_5m.urdf")
    );
    let broken = dir.join("z_overlap.toml");
    std::fs::write(&broken, overlap).unwrap();
    let listed = files_in(&out);
    let (ok, err) = suite_no_sweeps(&dir, &out);
    assert!(!ok);
    assert!(
        err.contains(&broken.display().to_string()) && err.contains("overlaps"),
        "{err}"
    );
    assert_eq!(std::fs::read(&figure).unwrap(), before, "figure replaced");
    assert_eq!(files_in(&out), listed, "no file added or left behind");
    let fresh = d.join("fresh");
    let (ok, _) = suite_no_sweeps(&dir, &fresh);
    assert!(!ok);
    assert_eq!(files_in(&fresh), Vec::<String>::new());
    assert!(!fresh.join("a_good").exists() && !fresh.join("figures").exists());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn suite_file_names_that_collide_with_its_own_outputs_are_refused_before_any_work() {
    // Regression (B7): `figures.toml` and `summary.json.toml` ran everything, then failed
    // "replacing …/summary.json: is a directory". Reserved stems, and any stem one of whose
    // outputs is another output (`felt_stiffness` → figures/felt_stiffness.png, the sweep's;
    // `x` and `x_zt_over_ze` → two figures/x_zt_over_ze.png), are refused first; nothing is
    // created.
    let d = scratch("collide");
    for (names, want) in [
        (&["figures.toml"][..], "reserved"),
        (&["summary.toml"][..], "reserved"),
        (&["suite.toml"][..], "reserved"),
        (&["summary.json.toml"][..], "collides"),
        (&["suite.md.toml"][..], "collides"),
        (&["felt_stiffness.toml"][..], "collides"),
        (&["x.toml", "x_zt_over_ze.toml"][..], "collides"),
    ] {
        let dir = d.join(names[0]).with_extension("dir");
        std::fs::create_dir_all(&dir).unwrap();
        short_scenario(&dir, "a_good.toml");
        for n in names {
            short_scenario(&dir, n);
        }
        let out = dir.join("out");
        let (ok, err) = suite_no_sweeps(&dir, &out);
        assert!(!ok, "{names:?}");
        assert!(
            err.contains(want) && err.contains("file name"),
            "{names:?}: {err}"
        );
        assert!(!out.exists(), "{names:?}: created the output folder");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn outputs_that_are_the_jobs_own_inputs_are_refused_and_left_untouched() {
    // Regression (B8): `run OUT/trace.csv --out OUT` overwrote the scenario with its trace, and
    // `calibrate RIG --write RIG` replaced the rig. Each is refused now, naming both paths, the input byte for byte as it
    // was.
    let d = scratch("clobber");
    let out = d.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let scenario = short_scenario(&out, "trace.csv");
    let bytes = std::fs::read(&scenario).unwrap();
    let (ok, o, err) = cli(&[
        "run",
        &scenario.display().to_string(),
        "--out",
        &out.display().to_string(),
    ]);
    assert!(!ok && o.is_empty());
    assert!(
        err.contains("refusing to write") && err.contains("is the input"),
        "{err}"
    );
    assert_eq!(std::fs::read(&scenario).unwrap(), bytes);
    assert_eq!(files_in(&out), vec![scenario.display().to_string()]);
    // calibrate --write onto its own rig: refused before the fit.
    let rig = out.join("rig.urdf");
    std::fs::copy(root("urdf/teleop_5m.urdf"), &rig).unwrap();
    let rig_bytes = std::fs::read(&rig).unwrap();
    let r = rig.display().to_string();
    let (ok, _, err) = cli(&["calibrate", &r, "--write", &r]);
    assert!(!ok);
    assert!(
        err.contains("refusing to write") && err.contains("is the input"),
        "{err}"
    );
    assert_eq!(std::fs::read(&rig).unwrap(), rig_bytes);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_failing_run_leaves_no_output_folder_it_created() {
    // Regression (B6, minor): a run that failed left the empty `--out` folder it had created.
    let d = scratch("runfail");
    let broken = d.join("broken.toml");
    std::fs::write(&broken, "duration = 1.0\nunknown_key = 3\n").unwrap();
    let out = d.join("new_out");
    let (ok, _, err) = cli(&[
        "run",
        &broken.display().to_string(),
        "--out",
        &out.display().to_string(),
    ]);
    assert!(!ok && err.contains("broken.toml"), "{err}");
    assert!(!out.exists());
    // A folder that existed before stays.
    std::fs::create_dir_all(&out).unwrap();
    let (ok, _, _) = cli(&[
        "run",
        &broken.display().to_string(),
        "--out",
        &out.display().to_string(),
    ]);
    assert!(!ok);
    assert!(out.is_dir());
    let _ = std::fs::remove_dir_all(&d);
}
