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
        write_map(out, &whole, p.operating_point, &p.source, timing)?;
    }
    Ok(())
}
