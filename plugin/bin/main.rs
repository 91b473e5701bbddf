//! `pneumatic-teleop`: run teleoperation scenarios headlessly and inspect parameters.
//!
//! - `pneumatic-teleop` — the default scenario (5 m rig, slave pushed against a wall), printing
//!   what the operator feels next to what the wall pushes back with;
//! - `pneumatic-teleop run SCENARIO [--out DIR]` — writes `DIR/trace.csv` and
//!   `DIR/summary.json` and prints a short summary;
//! - `pneumatic-teleop params RIG_OR_SCENARIO [--json]` — every resolved parameter in SI with
//!   its source;
//! - `pneumatic-teleop linearize RIG_OR_SCENARIO [--json]` — the linear model (A, B, C, D, named
//!   states with units, operating point) and its margins;
//! - `pneumatic-teleop stability RIG_OR_SCENARIO --kp MIN:MAX:N --ks MIN:MAX:N [--out DIR]` —
//!   the phase-margin map (paper Fig. 7): `stability.csv` and `stability.png`;
//! - `pneumatic-teleop calibrate RIG_OR_SCENARIO [--fit ..] [--target METRIC=VALUE]` — least
//!   squares fit of unknown parameters to reported figures, with sensitivities;
//! - `pneumatic-teleop reproduce [--out DIR]` — `DIR/reproduction.md` with its figures.
//! - `pneumatic-teleop suite` — every contact scenario with the transparency report;
//! - `pneumatic-teleop accuracy` — error against a converged run versus cost;
//! - `pneumatic-teleop coupling` — the coupling-accuracy table against the Rapier-free reference
//!   (docs/coupling.md).

use clap::{Parser, Subcommand};
use pneumatic_teleop::analysis::{self, Timing};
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
    /// Linearise the rig about its equilibrium and print (or export) the model and margins.
    Linearize {
        /// A rig (.urdf) or a scenario (.toml).
        file: PathBuf,
        /// Export A, B, C, D, state names and units, operating point as JSON.
        #[arg(long)]
        json: bool,
        /// Controller timing of the exported model and margins.
        #[arg(long, value_enum, default_value = "sampled")]
        timing: TimingArg,
    },
    /// Recompute every claim of the paper and write reproduction.md with its figures.
    Reproduce {
        /// Output folder: `DIR/reproduction.md`, figures in `DIR/figures/`.
        #[arg(long, default_value = "docs")]
        out: PathBuf,
    },
    /// Run every scenario of a folder with the transparency metrics, the felt-stiffness sweep
    /// and the Z-width analysis; write suite.md with PNG figures and summary.json.
    Suite {
        /// Folder of scenario TOML files.
        #[arg(long, default_value = "assets/scenarios")]
        dir: PathBuf,
        /// Output folder: suite.md, summary.json, figures/, and NAME/trace.csv per scenario.
        #[arg(long, default_value = "out/suite")]
        out: PathBuf,
        /// Do not write per-scenario traces.
        #[arg(long)]
        no_traces: bool,
        /// Skip the felt-stiffness sweep and the Z-width analysis.
        #[arg(long)]
        no_sweeps: bool,
        /// Run only shard K of N (K in 0..N) and write OUT/shard-K-of-N.toml; `merge` then
        /// writes the report (for a Slurm array or a Kubernetes indexed Job; README).
        #[arg(long, value_name = "K/N")]
        shard: Option<String>,
    },
    /// Assemble the shards' parts in a folder: a suite's shard-K-of-N.toml (`suite --shard`)
    /// into suite.md, summary.json and figures, a map's stability-shard-K-of-N.toml
    /// (`stability --shard`) into stability.csv and stability.png, an accuracy study's
    /// accuracy-shard-K-of-N.toml (`accuracy --shard`) into accuracy.csv and its figures, as an
    /// unsharded run writes them.
    Merge {
        /// The folder the shards wrote to (their --out).
        #[arg(long, default_value = "out/suite")]
        out: PathBuf,
    },
    /// Accuracy per cost: tracking and wall scenarios at physics steps 0.25 ms … 1/60 s and
    /// several pneumatic sub-steps against a converged run; accuracy.csv, PNGs, a table.
    Accuracy {
        /// Folder of the scenario files (tracking_5m.toml, wall_5m.toml).
        #[arg(long, default_value = "assets/scenarios")]
        dir: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "out/performance")]
        out: PathBuf,
        /// Run only the candidates i with i mod N = K (K in 0..N) and write
        /// OUT/accuracy-shard-K-of-N.toml; `merge` then writes accuracy.csv and the figures.
        #[arg(long, value_name = "K/N")]
        shard: Option<String>,
    },
    /// Coupling accuracy against the Rapier-free reference: every scheme, joint kind, physics
    /// step (1/60 s … 0.5 ms) and drive; prints the markdown table of docs/coupling.md.
    Coupling,
    /// Phase-margin map over (K_p, K_s): stability.csv and stability.png.
    Stability {
        /// A rig (.urdf) or a scenario (.toml).
        file: PathBuf,
        /// K_p grid in V/bar: MIN:MAX:N.
        #[arg(long, default_value = "0.5:6:50")]
        kp: String,
        /// K_s grid in N/mm: MIN:MAX:N.
        #[arg(long, default_value = "0.2:6:50")]
        ks: String,
        /// Output folder (created if missing).
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Controller timing.
        #[arg(long, value_enum, default_value = "sampled")]
        timing: TimingArg,
        /// Compute only the K_p rows i with i mod N = K and write OUT/stability-shard-K-of-N.toml;
        /// `merge` then writes stability.csv and stability.png.
        #[arg(long, value_name = "K/N")]
        shard: Option<String>,
    },
    /// Fit model parameters to target figures (Levenberg–Marquardt) and print the report.
    Calibrate {
        /// A rig (.urdf) or a scenario (.toml).
        file: PathBuf,
        /// Parameters to fit, dotted names (`*` = one segment); default: supply pressure and
        /// dead volume (`reservoir.supply.pressure,cylinder.*.dead_volume.value`).
        #[arg(long, value_delimiter = ',', value_name = "NAME[,NAME..]")]
        fit: Vec<String>,
        /// Target, repeatable, in the metric's unit (N/mm, deg, dB, Hz, bar); metrics:
        /// passive_stiffness_n_per_mm, closed_loop_stiffness_n_per_mm, phase_margin_deg,
        /// gain_margin_db, crossover_hz, bandwidth_hz, p_eq_bar. Default: the paper's
        /// passive_stiffness_n_per_mm=0.29 and phase_margin_deg=80. SIGMA defaults to |VALUE|.
        #[arg(long = "target", value_name = "METRIC=VALUE[@SIGMA]")]
        targets: Vec<String>,
        /// Controller timing of the metrics.
        #[arg(long, value_enum, default_value = "sampled")]
        timing: TimingArg,
        /// Write the fitted values as a TOML [parameters] table to this file.
        #[arg(long, value_name = "FILE")]
        write: Option<PathBuf>,
        /// Print the report as JSON instead of Markdown.
        #[arg(long)]
        json: bool,
    },
}

/// Controller timing on the command line.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum TimingArg {
    /// Continuous-time controller.
    Continuous,
    /// Sampled at the control period with zero-order hold (as simulated).
    Sampled,
}

impl From<TimingArg> for Timing {
    fn from(t: TimingArg) -> Self {
        match t {
            TimingArg::Continuous => Timing::Continuous,
            TimingArg::Sampled => Timing::Sampled,
        }
    }
}

/// Restores the default action of SIGPIPE (Rust ignores it, so a write to a closed pipe
/// returns an error that `println!` turns into a panic): output piped into `head` or `true`
/// then ends the process quietly with status 141, as for standard Unix tools.
fn quiet_on_closed_pipe() {
    #[cfg(unix)]
    // SAFETY: `signal` with a valid signal number and `SIG_DFL` is async-signal-safe and
    // called once, before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> ExitCode {
    quiet_on_closed_pipe();
    let cli = Cli::parse();
    let result = match cli.command {
        None => run_default(),
        Some(Command::Run { scenario, out }) => run_file(&scenario, &out),
        Some(Command::Params { file, json }) => params(&file, json),
        Some(Command::Reproduce { out }) => reproduce(&out),
        Some(Command::Linearize { file, json, timing }) => linearize(&file, json, timing.into()),
        Some(Command::Accuracy { dir, out, shard }) => accuracy(&dir, &out, shard.as_deref()),
        Some(Command::Coupling) => coupling(),
        Some(Command::Suite {
            dir,
            out,
            no_traces,
            no_sweeps,
            shard,
        }) => suite(&dir, &out, !no_traces, !no_sweeps, shard.as_deref()),
        Some(Command::Merge { out }) => merge(&out),
        Some(Command::Stability {
            file,
            kp,
            ks,
            out,
            timing,
            shard,
        }) => stability(&file, &kp, &ks, &out, timing.into(), shard.as_deref()),
        Some(Command::Calibrate {
            file,
            fit,
            targets,
            timing,
            write,
            json,
        }) => calibrate(&file, &fit, &targets, timing.into(), write.as_deref(), json),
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

fn coupling() -> Res {
    use pneumatic_teleop::report::coupling::{
        iterations_markdown, markdown, measure, measure_iterations,
    };
    eprintln!("coupling: Rapier runs against the reference ...");
    let rows = measure()?;
    println!("{}", markdown(&rows));
    eprintln!("coupling: Rapier sub-steps per step (solver iterations) ...");
    println!("{}", iterations_markdown(&measure_iterations()?));
    Ok(())
}

/// A `--shard K/N` argument, with the flag named in its error.
fn parse_shard(
    arg: Option<&str>,
) -> Result<Option<pneumatic_teleop::report::suite::Shard>, String> {
    arg.map(pneumatic_teleop::report::suite::Shard::parse)
        .transpose()
        .map_err(|e| format!("--shard: {e}"))
}

fn accuracy(dir: &Path, out: &Path, shard: Option<&str>) -> Res {
    use pneumatic_teleop::report::performance::{
        accuracy_per_cost_selected, candidates, write_accuracy, AccuracyPart,
    };
    let shard = parse_shard(shard)?;
    let steps = [2.5e-4, 5e-4, 1e-3, 2e-3, 4e-3, 1.0 / 120.0, 1.0 / 60.0];
    let subs = [5e-5, 1e-4, 2.5e-4, 5e-4, 1e-3];
    // The groups in study order: each scenario on impulse joints with every sub-step, then on
    // multibody joints (Rapier's cheaper representation) at the default sub-step, each against
    // its own reference. Candidate i of the study goes to shard i mod N.
    let mut groups = Vec::new();
    for name in ["tracking_5m", "wall_5m"] {
        let sc = Scenario::from_file(&dir.join(format!("{name}.toml")))?;
        let mut mb = sc.clone();
        mb.config.joints = pneumatic_teleop::rig::build::JointMode::Multibody;
        groups.push((sc, name.to_string(), candidates(&steps, &subs)));
        groups.push((
            mb,
            format!("{name}_multibody"),
            candidates(&steps, &[2.5e-4]),
        ));
    }
    let total: usize = groups.iter().map(|g| g.2.len()).sum();
    let mut points = Vec::new();
    let mut offset = 0;
    for (sc, label, cands) in &groups {
        let keep = |i: usize| shard.is_none_or(|s| (offset + i) % s.count == s.index);
        let n = (0..cands.len()).filter(|&i| keep(i)).count();
        eprintln!(
            "{label}: reference run and {n} of {} candidates ...",
            cands.len()
        );
        points.extend(
            accuracy_per_cost_selected(sc, label, cands, &keep)
                .map_err(|e| e.to_string())?
                .into_iter()
                .map(|(i, p)| (offset + i, p)),
        );
        offset += cands.len();
    }
    if let Some(s) = shard {
        std::fs::create_dir_all(out)?;
        let part = AccuracyPart {
            shard: s.index,
            count: s.count,
            total,
            points,
        };
        let p = out.join(format!("accuracy-shard-{}-of-{}.toml", s.index, s.count));
        std::fs::write(&p, toml::to_string(&part)?)?;
        println!(
            "shard {}/{}: {} candidates, wrote {}",
            s.index,
            s.count,
            part.points.len(),
            p.display()
        );
        return Ok(());
    }
    let all: Vec<_> = points.into_iter().map(|(_, p)| p).collect();
    let md = write_accuracy(&all, out).map_err(|e| e.to_string())?;
    println!("{md}");
    println!("wrote {}", out.join("accuracy.csv").display());
    Ok(())
}

fn suite(dir: &Path, out: &Path, traces: bool, sweeps: bool, shard: Option<&str>) -> Res {
    use pneumatic_teleop::report::suite::{run_suite, SuiteOptions};
    let shard = parse_shard(shard)?;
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

/// A shard's part file (TOML), its path named in the error.
fn read_part<T: serde::de::DeserializeOwned>(p: &Path) -> Result<T, String> {
    let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
    toml::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))
}

fn merge(out: &Path) -> Res {
    let names: Vec<String> = std::fs::read_dir(out)
        .map_err(|e| format!("{}: {e}", out.display()))?
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .collect();
    let (mut suite, mut map, mut acc) = (false, Vec::new(), Vec::new());
    for n in &names {
        if n.starts_with("accuracy-shard-") && n.ends_with(".toml") {
            acc.push(read_part::<
                pneumatic_teleop::report::performance::AccuracyPart,
            >(&out.join(n))?);
        } else if n.starts_with("stability-shard-") && n.ends_with(".toml") {
            map.push(read_part::<analysis::map::MapPart>(&out.join(n))?);
        } else if n.starts_with("shard-") && n.ends_with(".toml") {
            suite = true;
        }
    }
    if !suite && map.is_empty() && acc.is_empty() {
        return Err(format!("{}: no shard parts to merge", out.display()).into());
    }
    if !acc.is_empty() {
        use pneumatic_teleop::report::performance::{assemble_accuracy, write_accuracy};
        let all = assemble_accuracy(&acc).map_err(|e| format!("{}: {e}", out.display()))?;
        let md = write_accuracy(&all, out).map_err(|e| e.to_string())?;
        println!("{md}");
        println!("wrote {}", out.join("accuracy.csv").display());
    }
    if suite {
        let r = pneumatic_teleop::report::suite::merge_suite(out).map_err(|e| e.to_string())?;
        print_suite(&r);
        println!("report: {}", out.join("suite.md").display());
    }
    if !map.is_empty() {
        let whole =
            analysis::map::assemble_map(&map).map_err(|e| format!("{}: {e}", out.display()))?;
        let p = &map[0];
        let timing = if p.sampled {
            Timing::Sampled
        } else {
            Timing::Continuous
        };
        write_map(out, &whole, p.operating_point, &p.source, timing)?;
    }
    Ok(())
}

fn print_suite(r: &pneumatic_teleop::report::suite::SuiteReport) {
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
    // A multi-axis rig's other channels: the same files, suffixed with the channel name.
    for c in &r.channels {
        let t = out.join(format!("trace_{}.csv", c.name));
        scenario::trace::write_csv(
            std::io::BufWriter::new(std::fs::File::create(&t)?),
            &c.trace,
        )?;
        let s = out.join(format!("summary_{}.json", c.name));
        std::fs::write(&s, serde_json::to_string_pretty(&c.summary)?)?;
        println!();
        println!("channel `{}`", c.name);
        print_summary(&c.summary);
        println!("wrote                 {} and {}", t.display(), s.display());
    }
    if let Some(v) = &r.summary.vector {
        let all = out.join("trace_all.csv");
        scenario::vector::write_csv(
            std::io::BufWriter::new(std::fs::File::create(&all)?),
            &r.channel_traces(),
        )?;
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

/// A scenario file, or a rig wrapped in a minimal scenario (hand-held master, free slave) so
/// that the hand parameters resolve too.
fn scenario_or_rig(path: &Path) -> Result<Scenario, Box<dyn std::error::Error>> {
    let is_urdf = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("urdf"));
    if is_urdf {
        load_rig_file(path)?;
        let text = format!(
            "rig = {:?}\nduration = 1.0\n[operator]\ndrive = \"hand_position\"\nprofile = {{ kind = \"hold\" }}\n",
            path.file_name().map(|f| f.to_string_lossy().to_string()).unwrap_or_default()
        );
        let base = path.parent().unwrap_or(Path::new("."));
        Ok(Scenario::from_str(
            &text,
            &path.display().to_string(),
            base,
        )?)
    } else {
        Ok(Scenario::from_file(path)?)
    }
}

fn params(path: &Path, json: bool) -> Res {
    let rows = scenario_or_rig(path)?.param_rows();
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

fn linearize(path: &Path, json: bool, timing: Timing) -> Res {
    let sc = scenario_or_rig(path)?;
    let mut bar = progress_bar();
    let lin = analysis::export::linearization_with(&sc, timing, &mut |f, _| bar(f))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&lin)?);
        return Ok(());
    }
    println!(
        "linear model          {} ({} states, {:?})",
        lin.source,
        lin.states.len(),
        timing
    );
    if let Some(b) = &lin.line_band {
        print_band(b);
    }
    println!(
        "operating point       P_eq {:.4} bar abs, residual {:.2e} 1/s",
        lin.p_eq_pa * 1e-5,
        lin.residual
    );
    println!(
        "gains                 K_p {:.3} V/bar, K_s {:.3} N/mm, period {:.3} ms",
        lin.kp_v_per_pa * 1e5,
        lin.ks_n_per_m * 1e-3,
        lin.period_s * 1e3
    );
    println!(
        "phase margin          {:.2} deg at {:.3} Hz",
        lin.margins.phase_margin_deg, lin.margins.crossover_hz
    );
    println!(
        "gain margin           {:.2} dB at {:.3} Hz",
        lin.margins.gain_margin_db, lin.margins.phase_crossover_hz
    );
    println!("closed loop stable    {}", lin.closed_loop_stable);
    println!(
        "held stiffness        closed loop {:.4} N/mm, passive (K_p = 0) {:.4} N/mm",
        lin.closed_loop_stiffness_n_per_m * 1e-3,
        lin.passive_stiffness_n_per_m * 1e-3
    );
    println!("tracking bandwidth    {:.3} Hz", lin.bandwidth_hz);
    println!("states:");
    for (s, v) in lin.states.iter().zip(&lin.operating_point) {
        println!("  {:<24} {:>14.6e} {}", s.name, v, s.unit);
    }
    Ok(())
}

/// What `analysis::line_band` chose for lines whose rig leaves `max_frequency` out.
fn print_band(b: &analysis::line_band::BandChoice) {
    println!(
        "line band             {:.2} Hz chosen for {} ({} states): margins within {:.4} deg and {:.4} dB of {:.2} Hz (set max_frequency in the rig to decide it)",
        b.band_hz,
        b.lines.join(", "),
        b.states,
        b.phase_margin_change_deg,
        b.gain_margin_change_db,
        b.previous_band_hz
    );
}

/// Parses `MIN:MAX:N`.
fn parse_range(s: &str, what: &str) -> Result<(f64, f64, usize), String> {
    let parts: Vec<&str> = s.split(':').collect();
    let bad = || format!("--{what} {s:?}: expected MIN:MAX:N (N >= 1, MIN <= MAX, finite, > 0)");
    if parts.len() != 3 {
        return Err(bad());
    }
    let lo: f64 = parts[0].trim().parse().map_err(|_| bad())?;
    let hi: f64 = parts[1].trim().parse().map_err(|_| bad())?;
    let n: usize = parts[2].trim().parse().map_err(|_| bad())?;
    if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi >= lo && (1..=10_000).contains(&n)) {
        return Err(bad());
    }
    Ok((lo, hi, n))
}

fn stability(
    path: &Path,
    kp: &str,
    ks: &str,
    out: &Path,
    timing: Timing,
    shard: Option<&str>,
) -> Res {
    let shard = parse_shard(shard)?;
    let sc = scenario_or_rig(path)?;
    let (kp_lo, kp_hi, kp_n) = parse_range(kp, "kp")?;
    let (ks_lo, ks_hi, ks_n) = parse_range(ks, "ks")?;
    let (sc, band) = analysis::line_band::resolve(&sc, timing)?;
    if let Some(b) = &band {
        print_band(b);
    }
    let l = analysis::stiffness_loop(&sc)?;
    // Command line: V/bar and N/mm; model: V/Pa and N/m.
    let kps: Vec<f64> = analysis::map::linspace(kp_lo, kp_hi, kp_n)
        .iter()
        .map(|v| v * 1e-5)
        .collect();
    let kss: Vec<f64> = analysis::map::linspace(ks_lo, ks_hi, ks_n)
        .iter()
        .map(|v| v * 1e3)
        .collect();
    let bar = std::sync::Mutex::new(progress_bar());
    let t0 = std::time::Instant::now();
    let rows: Vec<usize> = match shard {
        Some(s) => analysis::map::shard_rows(kps.len(), s.index, s.count),
        None => (0..kps.len()).collect(),
    };
    let my_kps: Vec<f64> = rows.iter().map(|&i| kps[i]).collect();
    let map = analysis::map::phase_margin_map(&l, &my_kps, &kss, timing, &|f| {
        if let Ok(mut b) = bar.lock() {
            b(f)
        }
    });
    let wall = t0.elapsed().as_secs_f64();
    std::fs::create_dir_all(out)?;
    let ctrl = &l.plant.network.controllers()[l.controller];
    if let Some(s) = shard {
        let part = analysis::map::MapPart {
            shard: s.index,
            count: s.count,
            kps: kps.clone(),
            kss: kss.clone(),
            operating_point: (ctrl.kp, ctrl.ks),
            source: sc.file.clone(),
            sampled: timing == Timing::Sampled,
            rows: rows.into_iter().zip(map).collect(),
        };
        let path = out.join(format!("stability-shard-{}-of-{}.toml", s.index, s.count));
        std::fs::write(&path, toml::to_string(&part)?)?;
        println!(
            "shard {}/{}: {} rows in {wall:.3} s",
            s.index,
            s.count,
            part.rows.len()
        );
        println!("wrote                 {}", path.display());
        return Ok(());
    }
    write_map(out, &map, (ctrl.kp, ctrl.ks), &sc.file, timing)?;
    let stable = analysis::map::stable_count(&map);
    println!(
        "map                   {} x {} points in {:.3} s ({} stable)",
        kp_n, ks_n, wall, stable
    );
    Ok(())
}

/// Writes `stability.csv` and `stability.png` of `map` into `out`.
fn write_map(
    out: &Path,
    map: &[Vec<analysis::map::MapPoint>],
    op: (f64, f64),
    source: &str,
    timing: Timing,
) -> Res {
    let csv = out.join("stability.csv");
    analysis::export::write_map_csv(&csv, map)?;
    let png = out.join("stability.png");
    pneumatic_teleop::report::map_figure::plot_map(&png, map, op, source, timing)?;
    println!(
        "wrote                 {} and {}",
        csv.display(),
        png.display()
    );
    Ok(())
}

fn reproduce(out: &Path) -> Res {
    use pneumatic_teleop::analysis::calibrate;
    use pneumatic_teleop::report::reproduce;
    let figs = out.join("figures");
    let t0 = std::time::Instant::now();
    let mut say = |what: &str| eprintln!("[{:6.1} s] {what}", t0.elapsed().as_secs_f64());
    let doc = reproduce::compute("documented", &Default::default(), &figs, "", &mut say)?;
    // Calibrated set: the supply pressure (unknown in the paper; it sets P_eq by eq. 17)
    // fitted to the paper's open-loop stiffness 0.29 N/mm. Fitting supply and dead volume to
    // both paper targets (0.29 N/mm and 80°) drives the dead volume to its bound (0): this
    // model cannot reach 80° through the volumes, so the margin is left as an outcome.
    say("calibration");
    let base = Scenario::default_wall()?;
    let fit = ["reservoir.supply.pressure".to_string()];
    let targets: Vec<_> = calibrate::paper_targets()
        .into_iter()
        .filter(|t| t.metric == calibrate::Metric::PassiveStiffness)
        .collect();
    let cal = calibrate::calibrate(&base, &fit, &targets, Timing::Sampled);
    let md = match &cal {
        Ok(rep) => {
            let set: reproduce::ParamSet = rep
                .params
                .iter()
                .map(|p| (p.name.clone(), p.value))
                .collect();
            let c = reproduce::compute("calibrated", &set, &figs, "calibrated_", &mut say)?;
            let how = format!(
                "supply pressure fitted by least squares to the paper's open-loop stiffness \
                 0.29 N/mm (`pneumatic-teleop calibrate --fit reservoir.supply.pressure \
                 --target passive_stiffness_n_per_mm=0.29`, {} iterations, final cost {:.2e}, \
                 converged: {}). Fitting supply pressure and dead volume to both 0.29 N/mm and \
                 80° drives the dead volume to its lower bound (0) and still ends at ≈ 72°: \
                 with this model the two figures are not jointly reachable through the volumes",
                rep.iterations, rep.final_cost, rep.converged
            );
            let mut md = reproduce::markdown(&doc, Some((&c, &how)), "figures");
            md.push_str("\n## Calibration report\n\n");
            md.push_str(&rep.to_markdown());
            md
        }
        Err(e) => {
            let mut md = reproduce::markdown(&doc, None, "figures");
            md.push_str(&format!(
                "\n## Calibration\n\nThe calibration failed: {e}\n"
            ));
            md
        }
    };
    let exp = reproduce::identify(&mut say)?;
    let md = md + &reproduce::experiment_markdown(&exp);
    std::fs::create_dir_all(out)?;
    let path = out.join("reproduction.md");
    std::fs::write(&path, md)?;
    println!(
        "wrote                 {} and {}",
        path.display(),
        figs.display()
    );
    Ok(())
}

fn calibrate(
    path: &Path,
    fit: &[String],
    targets: &[String],
    timing: Timing,
    write: Option<&Path>,
    json: bool,
) -> Res {
    use analysis::calibrate as cal;
    let sc = scenario_or_rig(path)?;
    let fit: Vec<String> = if fit.is_empty() {
        cal::PAPER_FIT_PARAMS.map(String::from).to_vec()
    } else {
        fit.to_vec()
    };
    let targets: Vec<cal::Target> = if targets.is_empty() {
        cal::paper_targets()
    } else {
        targets
            .iter()
            .map(|t| cal::Target::parse(t))
            .collect::<Result<_, _>>()?
    };
    // Progress on stderr (a terminal only): one line per Levenberg–Marquardt step.
    let tty = {
        use std::io::IsTerminal;
        std::io::stderr().is_terminal()
    };
    let t0 = std::time::Instant::now();
    let report = cal::calibrate_with(&sc, &fit, &targets, timing, &mut |k, cost| {
        if tty {
            eprintln!(
                "[{:6.1} s] step {k:2}/{}  cost {cost:.3e}",
                t0.elapsed().as_secs_f64(),
                cal::MAX_ITERATIONS
            );
        }
    })?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", report.to_markdown());
    }
    if let Some(w) = write {
        cal::write_parameter_file(w, &report, &sc.file)?;
        // Keep stdout pure JSON with --json.
        let msg = format!("wrote                 {} ([parameters] table)", w.display());
        if json {
            eprintln!("{msg}");
        } else {
            println!("\n{msg}");
        }
    }
    Ok(())
}
