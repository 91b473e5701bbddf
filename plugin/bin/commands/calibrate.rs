//! `calibrate`: parameters fitted to target figures.

use crate::{check_out, scenario_or_rig, Res};
use pneumatic_teleop::analysis::{self, Timing};
use std::path::Path;

pub(crate) fn calibrate(
    path: &Path,
    fit: &[String],
    targets: &[String],
    timing: Timing,
    write: Option<&Path>,
    json: bool,
) -> Res {
    use analysis::calibrate as cal;
    if let Some(w) = write {
        // The file's folder checked before the fit runs.
        let dir = w.parent().filter(|d| !d.as_os_str().is_empty());
        check_out("--write", dir.unwrap_or(Path::new(".")))?;
        if w.is_dir() {
            return Err(format!("--write {}: is a directory", w.display()).into());
        }
    }
    let sc = scenario_or_rig(path)?;
    if let Some(w) = write {
        // `--write` may not replace the rig or scenario it fits.
        let inputs = pneumatic_teleop::scenario::provenance::input_paths(path, &sc);
        pneumatic_teleop::output::refuse_inputs([w], &inputs)?;
    }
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
