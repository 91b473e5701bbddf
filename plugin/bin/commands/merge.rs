//! `merge`: the shards' parts of a suite, map or accuracy study assembled.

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
    let suite = has("");
    if !suite && map.is_empty() && acc.is_empty() {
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
        // The parts hold the grid only: the contours are the grid's (linear interpolation, as
        // `stability --refine 0`); the refined ones need the rig (an unsharded `stability`).
        let contours =
            analysis::map::map_contours_unrefined(&whole, &analysis::map::MAP_LEVELS_DEG)?;
        println!("contours              from the grid (linear interpolation; `stability` without --shard locates them by bisection)");
        write_map(out, &whole, &contours, p.operating_point, &p.source, timing)?;
    }
    Ok(())
}
