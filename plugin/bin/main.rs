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
//! - `pneumatic-teleop optimize SPEC.toml [--out DIR] [--shard K/N]` — Pareto front, sensitivity
//!   and nonlinear verification of a design spec (docs/optimization.md);
//! - `pneumatic-teleop reproduce [--out DIR]` — `DIR/reproduction.md` with its figures.
//! - `pneumatic-teleop suite` — every contact scenario with the transparency report;
//! - `pneumatic-teleop accuracy` — error against a converged run versus cost;
//! - `pneumatic-teleop coupling` — the coupling-accuracy table against the Rapier-free reference
//!   (docs/coupling.md).

use clap::{Parser, Subcommand};
use pneumatic_teleop::analysis::Timing;
use pneumatic_teleop::scenario::Scenario;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

mod commands;
use commands::{
    accuracy::accuracy,
    calibrate::calibrate,
    coupling::coupling,
    linearize::linearize,
    merge::merge,
    optimize::optimize,
    params::params,
    reproduce::reproduce,
    run::{run_default, run_file},
    stability::stability,
    suite::suite,
};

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
    /// Phase-margin map over (K_p, K_s): stability.csv, stability.png and contours.csv.
    Stability {
        /// A rig (.urdf) or a scenario (.toml).
        file: PathBuf,
        /// K_p grid in V/bar: MIN:MAX:N (2 ≤ N ≤ 10000, 0 < MIN < MAX).
        #[arg(long, default_value = "0.5:6:50")]
        kp: String,
        /// K_s grid in N/mm: MIN:MAX:N (2 ≤ N ≤ 10000, 0 < MIN < MAX).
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
        /// Bisection halvings per crossed grid edge locating the stability boundary and the
        /// phase-margin iso-lines of stability.png and contours.csv (0 to 40; each costs one
        /// closed-loop evaluation per crossed edge, 0: linear interpolation of the grid).
        /// Default: 20 where a map point costs under 5 ms (lumped lines), else 0 (the
        /// distributed rigs, where 20 would cost several times the map); the command says which.
        #[arg(long, value_parser = clap::value_parser!(u8).range(0..=40))]
        refine: Option<u8>,
    },
    /// Design optimisation (docs/optimization.md): NSGA-II over a spec's variables on the
    /// linear model, global sensitivity, the best designs verified on Rapier; writes
    /// pareto.csv, pareto.png, sensitivity.csv, sensitivity.png and report.md.
    Optimize {
        /// The spec (TOML).
        spec: PathBuf,
        /// Output folder (created if missing).
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Run island K of N (NSGA-II seeded for K, every N-th sensitivity point) and write
        /// OUT/optimize-shard-K-of-N.toml; `merge` then takes the union's front and verifies.
        #[arg(long, value_name = "K/N")]
        shard: Option<String>,
        /// Skip the nonlinear verification on Rapier.
        #[arg(long)]
        no_verify: bool,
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
            refine,
        }) => stability(
            &file,
            &kp,
            &ks,
            &out,
            (timing.into(), refine.map(usize::from)),
            shard.as_deref(),
        ),
        Some(Command::Optimize {
            spec,
            out,
            shard,
            no_verify,
        }) => optimize(&spec, &out, shard.as_deref(), !no_verify),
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

/// A `--shard K/N` argument, with the flag named in its error.
fn parse_shard(
    arg: Option<&str>,
) -> Result<Option<pneumatic_teleop::report::suite::Shard>, String> {
    arg.map(pneumatic_teleop::report::suite::Shard::parse)
        .transpose()
        .map_err(|e| format!("--shard: {e}"))
}

/// Writes a shard's part as `out/{prefix}shard-K-of-N.toml` and returns its path.
fn write_shard_part<T: serde::Serialize>(
    out: &Path,
    prefix: &str,
    s: &pneumatic_teleop::report::suite::Shard,
    part: &T,
) -> Result<PathBuf, Box<dyn std::error::Error>> {
    let p = out.join(format!("{prefix}shard-{}-of-{}.toml", s.index, s.count));
    let text = pneumatic_teleop::report::shard::part_text(part)
        .map_err(|e| format!("{}: {e}", p.display()))?;
    pneumatic_teleop::output::write_bytes(&p, text)?;
    Ok(p)
}

/// Checks (creating it if missing) the output folder of `flag` before any work is done, so
/// that a bad one fails at once with its path (`--out: output folder /x/y: not a directory`).
fn check_out(flag: &str, dir: &Path) -> Result<(), String> {
    pneumatic_teleop::output::check_dir(dir).map_err(|e| format!("{flag}: {e}"))
}

/// A scenario file, or a rig wrapped in a minimal scenario (hand-held master, free slave) so
/// that the hand parameters resolve too ([`Scenario::from_rig_or_scenario_file`]).
pub(crate) fn scenario_or_rig(path: &Path) -> Result<Scenario, Box<dyn std::error::Error>> {
    Ok(Scenario::from_rig_or_scenario_file(path)?)
}
