//! `optimize`: the design optimisation of a spec (`pneumatic_teleop::report::optimize`).

use crate::{check_out, parse_shard, progress_bar, write_shard_part, Res};
use pneumatic_teleop::report::optimize::part::{assemble, provenance, run_shard, OptimizePart};
use pneumatic_teleop::report::optimize::write::write_outputs;
use pneumatic_teleop::report::optimize::Spec;
use pneumatic_teleop::report::shard::check_count;
use std::path::Path;

/// Most islands a sharded search takes.
const MAX_ISLANDS: usize = 1000;

pub(crate) fn optimize(path: &Path, out: &Path, shard: Option<&str>, verify: bool) -> Res {
    let shard = parse_shard(shard)?;
    let spec = Spec::from_file(path)?;
    if let Some(s) = shard {
        check_count(s.count, MAX_ISLANDS, "islands")?;
    }
    let prov = provenance(&spec, path)?;
    check_out("--out", out)?;
    let (k, n) = shard.map_or((0, 1), |s| (s.index, s.count));
    let bar = std::sync::Mutex::new(progress_bar());
    let t0 = std::time::Instant::now();
    let part = run_shard(&spec, k, n, prov, &|f| {
        if let Ok(mut b) = bar.lock() {
            b(f)
        }
    })?;
    if let Some(s) = shard {
        let p = write_shard_part(out, "optimize-", &s, &part)?;
        println!(
            "shard {}/{}: island of {} designs, {} sensitivity points in {:.1} s",
            s.index,
            s.count,
            part.population.len(),
            part.sensitivity.len(),
            t0.elapsed().as_secs_f64()
        );
        println!("wrote                 {}", p.display());
        return Ok(());
    }
    finish(&spec, &[part], out, t0, verify)
}

/// Assembles `parts`, verifies, writes every output into `out` and prints the summary.
fn finish(
    spec: &Spec,
    parts: &[OptimizePart],
    out: &Path,
    t0: std::time::Instant,
    verify: bool,
) -> Res {
    let outcome = assemble(spec, parts, verify)?;
    write_outputs(spec, &outcome, out, t0.elapsed().as_secs_f64())?;
    println!(
        "front                 {} non-dominated designs of {} ({} islands) in {:.1} s",
        outcome.front.len(),
        outcome.population,
        outcome.islands,
        t0.elapsed().as_secs_f64()
    );
    for (i, v) in &outcome.verifications {
        println!(
            "verified design {i:<5} linear stable {:<5} grows {:<5} agrees {}",
            v.linear_stable,
            v.grows,
            v.agrees()
        );
    }
    println!("report: {}", out.join("report.md").display());
    Ok(())
}

/// `merge` of optimisation parts: the spec each names loaded again, its provenance checked
/// against the parts', then as an unsharded run.
pub(crate) fn merge_parts(out: &Path, parts: &[OptimizePart]) -> Res {
    let first = parts.first().ok_or("no optimize parts")?;
    let path = Path::new(&first.spec);
    let spec = Spec::from_file(path)?;
    let now = provenance(&spec, path)?;
    if let Some((field, m)) = first.provenance.difference(&now) {
        return Err(format!(
            "{}: the spec's inputs changed since the shards ran: {field} ({m})",
            first.spec
        )
        .into());
    }
    finish(&spec, parts, out, std::time::Instant::now(), true)
}
