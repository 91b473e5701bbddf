//! `accuracy`: accuracy per cost against a converged run.

use crate::{check_out, parse_shard, write_shard_part, Res};
use pneumatic_teleop::report::shard::check_count;
use pneumatic_teleop::scenario::provenance::Provenance;
use pneumatic_teleop::scenario::Scenario;
use std::path::Path;

pub(crate) fn accuracy(dir: &Path, out: &Path, shard: Option<&str>) -> Res {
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
    let mut provenance = Provenance::new(format!("command=accuracy steps={steps:?} subs={subs:?}"));
    for name in ["tracking_5m", "wall_5m"] {
        let file = dir.join(format!("{name}.toml"));
        let sc = Scenario::from_file(&file)?;
        if shard.is_some() {
            provenance.add_scenario(&format!("{name}.toml"), &file, &sc)?;
        }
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
    if let Some(s) = shard {
        check_count(s.count, total, "candidates")?;
    }
    // The output folder before any work (after the shard count: a refused count writes
    // nothing, not even the folder).
    check_out("--out", out)?;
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
        let part = AccuracyPart {
            shard: s.index,
            count: s.count,
            provenance,
            total,
            points,
        };
        let p = write_shard_part(out, "accuracy-", &s, &part)?;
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
