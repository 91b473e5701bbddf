//! `run` and the default command: one scenario, its trace and summary.

use crate::{check_out, progress_bar, Res};
use pneumatic_teleop::output::{Batch, Staged};
use pneumatic_teleop::scenario::{self, Scenario, Summary};
use std::path::{Path, PathBuf};

pub(crate) fn print_summary(s: &Summary) {
    let fmt_opt = |v: Option<f64>, scale: f64, unit: &str| {
        v.map_or("n/a".to_string(), |x| format!("{:.4} {unit}", x * scale))
    };
    println!("scenario              {}", s.scenario);
    println!(
        "simulated             {:.3} s in {} steps of {:.3} ms ({:.3} s wall, {:.1}x real time)",
        s.duration_s,
        s.steps,
        s.physics_step_s * 1e3,
        s.wall_time_s,
        s.real_time_factor
    );
    println!(
        "steady hand force     {:.4} N   (force the operator feels)",
        s.steady.f_hand_n
    );
    println!(
        "steady contact force  {:.4} N   (force the slave exerts on the environment)",
        s.steady.f_contact_n
    );
    println!(
        "transparency error    {}",
        fmt_opt(s.transparency_error, 100.0, "%")
    );
    println!("steady x_m - x_s      {:.4} mm", s.steady.error_m * 1e3);
    println!(
        "steady stiffness      {}",
        fmt_opt(s.steady_stiffness_n_per_m, 1e-3, "N/mm")
    );
    println!(
        "tracking error        mean |e| {:.4} mm, rms {:.4} mm, max {:.4} mm",
        s.tracking_error_mean_abs_m * 1e3,
        s.tracking_error_rms_m * 1e3,
        s.tracking_error_max_m * 1e3
    );
    println!(
        "pressures             {:.4} .. {:.4} bar abs, P_eq {}",
        s.min_pressure_pa * 1e-5,
        s.max_pressure_pa * 1e-5,
        fmt_opt(s.p_eq_pa, 1e-5, "bar")
    );
    println!(
        "gas mass drift        {:.3e} (relative)",
        s.gas_mass_drift_rel
    );
    for f in &s.faults {
        println!(
            "fault                 {} {} from {:.3} s to {}",
            f.kind,
            f.target,
            f.start_s,
            f.end_s
                .map_or("the end".to_string(), |e| format!("{e:.3} s"))
        );
    }
    println!("bounded               {}", s.bounded);
}

pub(crate) fn run_default() -> Res {
    let sc = Scenario::default_wall()?;
    println!("pneumatic-teleop: default scenario (5 m rig, slave pushed against a rigid wall)");
    let r = scenario::run(&sc, progress_bar())?;
    println!();
    println!("   t [s]   hand force [N]   wall force [N]   x_master [mm]   x_slave [mm]");
    let every = (r.trace.len() / 10).max(1);
    for row in r.trace.iter().step_by(every).chain(r.trace.last()) {
        println!(
            "{:8.3}   {:14.4}   {:14.4}   {:13.3}   {:12.3}",
            row.t_s,
            row.f_hand_n,
            row.f_contact_n,
            row.x_master_m * 1e3,
            row.x_slave_m * 1e3
        );
    }
    println!();
    print_summary(&r.summary);
    Ok(())
}

/// Runs `path` and streams its traces into `out` as the run goes (memory flat whatever the
/// run's length); the summaries are written at the end.
pub(crate) fn run_file(path: &Path, out: &Path) -> Res {
    let created = !out.exists();
    let r = run_file_in(path, out);
    if r.is_err() && created {
        // Only if still empty: a failed run leaves no folder it made.
        let _ = std::fs::remove_dir(out);
    }
    r
}

fn run_file_in(path: &Path, out: &Path) -> Res {
    check_out("--out", out)?;
    let sc = Scenario::from_file(path)?;
    // No output may replace a file the run reads (the scenario in `--out` as `trace.csv`).
    let inputs = pneumatic_teleop::scenario::provenance::input_paths(path, &sc);
    let fixed = ["trace.csv", "summary.json", "trace_all.csv"].map(|f| out.join(f));
    pneumatic_teleop::output::refuse_inputs(fixed.iter().map(PathBuf::as_path), &inputs)?;
    // Every file staged under a temporary name (the traces streamed into theirs as the run
    // goes), renamed together once all are complete.
    let trace_path = out.join("trace.csv");
    let all = out.join("trace_all.csv");
    let staged = std::cell::RefCell::new(Vec::new());
    let mut sink = scenario::CsvSink::new(|f: scenario::TraceFile| {
        let p = match f {
            scenario::TraceFile::Scenario => trace_path.clone(),
            scenario::TraceFile::Channel(name) => out.join(format!("trace_{name}.csv")),
            scenario::TraceFile::Combined => all.clone(),
        };
        let s = Staged::new(&p);
        let file = std::fs::File::create(s.temp_path())
            .map_err(|e| std::io::Error::new(e.kind(), format!("writing {}: {e}", p.display())))?;
        staged.borrow_mut().push(s);
        Ok(std::io::BufWriter::new(file))
    });
    let r = scenario::run_to(&sc, &mut sink, progress_bar())?;
    drop(sink);
    let mut batch = Batch::new();
    for s in staged.into_inner() {
        batch.push(s);
    }
    let sum_path = out.join("summary.json");
    batch.write_bytes(&sum_path, serde_json::to_string_pretty(&r.summary)?)?;
    // A multi-axis rig's other channels: the same files, suffixed with the channel name (a
    // safe name, checked when the rig was loaded).
    let mut channel_files = Vec::new();
    for c in &r.channels {
        let t = out.join(format!("trace_{}.csv", c.name));
        let s = out.join(format!("summary_{}.json", c.name));
        batch.write_bytes(&s, serde_json::to_string_pretty(&c.summary)?)?;
        channel_files.push((t, s));
    }
    pneumatic_teleop::output::refuse_inputs(batch.targets(), &inputs)?;
    batch.commit()?;
    print_summary(&r.summary);
    for (c, (t, s)) in r.channels.iter().zip(&channel_files) {
        println!();
        println!("channel `{}`", c.name);
        print_summary(&c.summary);
        println!("wrote                 {} and {}", t.display(), s.display());
    }
    if let Some(v) = &r.summary.vector {
        let f = |a: [f64; 3]| format!("({:.4}, {:.4}, {:.4}) N", a[0], a[1], a[2]);
        println!();
        println!("world vectors         channels {}", v.channels.join(", "));
        println!("steady felt force     {}", f(v.steady_felt_n));
        println!("steady contact force  {}", f(v.steady_contact_n));
        match v.transparency_error {
            Some(e) => println!("vector transparency   {:.4} %", 100.0 * e),
            None => println!("vector transparency   n/a"),
        }
        println!("wrote                 {}", all.display());
    }
    println!(
        "wrote                 {} and {}",
        trace_path.display(),
        sum_path.display()
    );
    if let Some(d) = &r.summary.divergence {
        return Err(format!(
            "{}: the run diverged at t = {} s: {} = {:e} (bound: {}); likely cause: {}",
            path.display(),
            d.t_s,
            d.quantity,
            d.value,
            d.bound,
            d.likely_cause
        )
        .into());
    }
    Ok(())
}
