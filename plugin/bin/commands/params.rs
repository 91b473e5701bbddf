//! `params`: every resolved model parameter with its unit and source.

use crate::{scenario_or_rig, Res};
use std::path::Path;

pub(crate) fn params(path: &Path, json: bool) -> Res {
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
