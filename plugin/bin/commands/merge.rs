//! `merge`: the shards' parts of a suite, map, accuracy study or optimisation assembled.

use super::stability::write_map;
use super::suite::print_suite;
use crate::Res;
use pneumatic_teleop::analysis::{self, Timing};
use std::path::Path;

pub(crate) fn merge(out: &Path) -> Res {
    use pneumatic_teleop::report::performance::AccuracyPart;
    use pneumatic_teleop::report::shard::{parse_file_name, read_parts};
    let names: Vec<String> = std::fs::read_dir(out)
        .map_err(|e| format!("{}: {e}", out.display()))?
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .collect();
    let has = |prefix: &str| names.iter().any(|n| parse_file_name(n, prefix).is_some());
    // Every part is read and checked (its fields, one job, every shard once) before any output.
    let acc: Vec<AccuracyPart> = if has("accuracy-") {
        read_parts(out)?
    } else {
        Vec::new()
    };
    let map: Vec<analysis::map::MapPart> = if has("stability-") {
        read_parts(out)?
    } else {
        Vec::new()
    };
    use pneumatic_teleop::report::optimize::part::OptimizePart;
    let opt: Vec<OptimizePart> = if has("optimize-") {
        read_parts(out)?
    } else {
        Vec::new()
    };
    let suite = has("");
    if !suite && map.is_empty() && acc.is_empty() && opt.is_empty() {
        return Err(format!("{}: no shard parts to merge", out.display()).into());
    }
    // Every kind of part assembled and checked before any file is written.
    use pneumatic_teleop::report::performance::{assemble_accuracy, write_accuracy};
    let acc = (!acc.is_empty())
        .then(|| assemble_accuracy(&acc).map_err(|e| format!("{}: {e}", out.display())))
        .transpose()?;
    let suite = suite
        .then(|| pneumatic_teleop::report::suite::assemble_suite(out).map_err(|e| e.to_string()))
        .transpose()?;
    let whole = (!map.is_empty())
        .then(|| analysis::map::assemble_map(&map).map_err(|e| format!("{}: {e}", out.display())))
        .transpose()?;
    if let Some(all) = acc {
        let md = write_accuracy(&all, out).map_err(|e| e.to_string())?;
        println!("{md}");
        println!("wrote {}", out.join("accuracy.csv").display());
    }
    if let Some(r) = suite {
        pneumatic_teleop::report::suite::write_suite(&r, out).map_err(|e| e.to_string())?;
        print_suite(&r);
        println!("report: {}", out.join("suite.md").display());
    }
    if let Some(whole) = whole {
        let p = &map[0];
        let timing = if p.sampled {
            Timing::Sampled
        } else {
            Timing::Continuous
        };
        let contours = merged_contours(p, &whole, timing)?;
        write_map(out, &whole, &contours, p.operating_point, &p.source, timing)?;
    }
    if !opt.is_empty() {
        super::optimize::merge_parts(out, &opt)?;
    }
    Ok(())
}

/// The contours of a merged map: located by bisection on the rig the shards read (as an
/// unsharded `stability` does, so the figure is the same) when its files are still what the
/// parts' provenance records; else from the grid alone (linear interpolation, as
/// `stability --refine 0`), with a note.
fn merged_contours(
    p: &analysis::map::MapPart,
    map: &[Vec<analysis::map::MapPoint>],
    timing: Timing,
) -> Result<analysis::map::MapContours, Box<dyn std::error::Error>> {
    use pneumatic_teleop::scenario::provenance::Provenance;
    let levels = &analysis::map::MAP_LEVELS_DEG;
    let rig = || -> Result<analysis::StiffnessLoop, String> {
        let path = Path::new(&p.source);
        let sc = crate::scenario_or_rig(path).map_err(|e| e.to_string())?;
        let mut now = Provenance::new(p.provenance.options.clone());
        now.add_scenario(&p.source, path, &sc)
            .map_err(|e| e.to_string())?;
        if let Some((field, values)) = p.provenance.difference(&now) {
            return Err(format!("{field} changed since the shards ran ({values})"));
        }
        let (sc, _) = analysis::line_band::resolve(&sc, timing).map_err(|e| e.to_string())?;
        analysis::stiffness_loop(&sc).map_err(|e| e.to_string())
    };
    let t0 = std::time::Instant::now();
    Ok(match rig() {
        Ok(l) => {
            // The unsharded run's default: one map point timed at the parts' operating point.
            let t1 = std::time::Instant::now();
            let (kp, ks) = p.operating_point;
            analysis::map::phase_margin_map(&l, &[kp], &[ks], timing, &|_| {});
            let halvings = super::stability::default_refine(t1.elapsed().as_secs_f64());
            let c = analysis::map::map_contours(&l, map, timing, levels, halvings, &|_| {})?;
            super::stability::print_contours(&c, halvings, t0.elapsed().as_secs_f64());
            c
        }
        Err(why) => {
            println!("contours              from the grid alone (linear interpolation): {why}");
            analysis::map::map_contours_unrefined(map, levels)?
        }
    })
}
