//! `merge`: the shards' parts of a suite, map or accuracy study assembled.

use super::stability::write_map;
use super::suite::print_suite;
use crate::Res;
use pneumatic_teleop::analysis::{self, Timing};
use std::path::Path;

/// A shard's part file (TOML), its path named in the error.
pub(crate) fn read_part<T: serde::de::DeserializeOwned>(p: &Path) -> Result<T, String> {
    let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
    toml::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))
}

pub(crate) fn merge(out: &Path) -> Res {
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
