//! `suite`: every contact scenario of a folder with the transparency report.

use crate::{check_out, parse_shard, Res};
use std::path::Path;

pub(crate) fn suite(
    dir: &Path,
    out: &Path,
    traces: bool,
    sweeps: bool,
    shard: Option<&str>,
) -> Res {
    use pneumatic_teleop::report::suite::{run_suite, SuiteOptions};
    let shard = parse_shard(shard)?;
    check_out("--out", out)?;
    let opts = SuiteOptions {
        dir: dir.to_path_buf(),
        out: out.to_path_buf(),
        traces,
        sweeps,
        shard,
    };
    let t0 = std::time::Instant::now();
    let bar = |done: usize, total: usize, what: &str| {
        let n = done * 30 / total.max(1);
        eprintln!(
            "[{}{}] {done:2}/{total} {:6.1} s  {what}",
            "#".repeat(n),
            " ".repeat(30 - n),
            t0.elapsed().as_secs_f64()
        );
    };
    let r = run_suite(&opts, &bar).map_err(|e| e.to_string())?;
    print_suite(&r);
    match shard {
        Some(s) => println!(
            "shard {}/{}: {}",
            s.index,
            s.count,
            out.join(format!("shard-{}-of-{}.toml", s.index, s.count))
                .display()
        ),
        None => println!("report: {}", out.join("suite.md").display()),
    }
    Ok(())
}

pub(crate) fn print_suite(r: &pneumatic_teleop::report::suite::SuiteReport) {
    println!(
        "{:<26} {:>7} {:>10} {:>10} {:>9} {:>10} {:>10} {:>6}",
        "scenario", "bounded", "felt [N]", "contact[N]", "ratio", "|e| [mm]", "E_min [J]", "RTF"
    );
    for s in &r.scenarios {
        println!(
            "{:<26} {:>7} {:>10.4} {:>10.4} {:>9} {:>10.4} {:>10.2e} {:>6.1}",
            s.name,
            s.summary.bounded,
            s.summary.steady.f_hand_n,
            s.summary.steady.f_contact_n,
            s.steady_ratio.map_or("-".into(), |x| format!("{x:.5}")),
            s.tracking.mean_abs_m * 1e3,
            s.master_port.min_energy_j,
            s.summary.real_time_factor
        );
    }
}
