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
