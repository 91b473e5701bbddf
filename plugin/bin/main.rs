//! `pneumatic-teleop`: run teleoperation scenarios headlessly and inspect parameters.
//!
//! - `pneumatic-teleop` — the default scenario (5 m rig, slave pushed against a wall), printing
//!   what the operator feels next to what the wall pushes back with;
//! - `pneumatic-teleop run SCENARIO [--out DIR]` — writes `DIR/trace.csv` and
//!   `DIR/summary.json` and prints a short summary;
//! - `pneumatic-teleop params RIG_OR_SCENARIO [--json]` — every resolved parameter in SI with
//!   its source.

use clap::{Parser, Subcommand};
use pneumatic_teleop::rig::urdf::load_rig_file;
use pneumatic_teleop::scenario::{self, Scenario, Summary};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "pneumatic-teleop",
    version,
    about = "Passive pneumatic teleoperation on Rapier (Elmasry & Liermann, FPMC2013)"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario file and write trace.csv and summary.json.
    Run {
        /// Scenario TOML file.
        scenario: PathBuf,
        /// Output folder (created if missing).
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
    /// Print every resolved model parameter with its unit and source.
    Params {
        /// A rig (.urdf) or a scenario (.toml).
        file: PathBuf,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        None => run_default(),
        Some(Command::Run { scenario, out }) => run_file(&scenario, &out),
        Some(Command::Params { file, json }) => params(&file, json),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

type Res = Result<(), Box<dyn std::error::Error>>;

fn progress_bar() -> impl FnMut(f64) {
    use std::io::IsTerminal;
    let tty = std::io::stderr().is_terminal();
    let mut last = 0usize;
    move |f: f64| {
        if !tty {
            return;
        }
        let n = (f * 40.0) as usize;
        if n != last {
            last = n;
            eprint!(
                "\r[{}{}] {:3.0}%",
                "#".repeat(n),
                " ".repeat(40 - n.min(40)),
                f * 100.0
            );
            if n >= 40 {
                eprintln!();
            }
            let _ = std::io::stderr().flush();
        }
    }
}

fn print_summary(s: &Summary) {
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
    println!("bounded               {}", s.bounded);
}

fn run_default() -> Res {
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

fn run_file(path: &Path, out: &Path) -> Res {
    let sc = Scenario::from_file(path)?;
    let r = scenario::run(&sc, progress_bar())?;
    std::fs::create_dir_all(out)?;
    let trace_path = out.join("trace.csv");
    scenario::trace::write_csv(
        std::io::BufWriter::new(std::fs::File::create(&trace_path)?),
        &r.trace,
    )?;
    let sum_path = out.join("summary.json");
    std::fs::write(&sum_path, serde_json::to_string_pretty(&r.summary)?)?;
    print_summary(&r.summary);
    println!(
        "wrote                 {} and {}",
        trace_path.display(),
        sum_path.display()
    );
    Ok(())
}

fn params(path: &Path, json: bool) -> Res {
    let is_urdf = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("urdf"));
    let rows = if is_urdf {
        let rig = load_rig_file(path)?;
        // A minimal scenario around the rig resolves the hand parameters too.
        let text = format!(
            "rig = {:?}\nduration = 1.0\n[operator]\ndrive = \"rod_force\"\nprofile = {{ kind = \"hold\" }}\n",
            path.file_name().map(|f| f.to_string_lossy().to_string()).unwrap_or_default()
        );
        let base = path.parent().unwrap_or(Path::new("."));
        let _ = rig;
        Scenario::from_str(&text, &path.display().to_string(), base)?.param_rows()
    } else {
        Scenario::from_file(path)?.param_rows()
    };
    if json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        let w = rows.iter().map(|r| r.name.len()).max().unwrap_or(10);
        for r in rows {
            println!(
                "{:<w$}  {:>14.6e} {:<12} {}",
                r.name, r.value, r.unit, r.source
            );
        }
    }
    Ok(())
}
