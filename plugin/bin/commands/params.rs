//! `params`: every resolved model parameter with its unit and source.

use crate::{scenario_or_rig, Res};
use std::path::Path;

/// Widest name column of the listing \[characters\]: names are padded to the longest name up to
/// this; a longer name is printed whole and pushes its row's other columns right. Without the
/// cap a name longer than `u16::MAX` characters overflowed the formatter's width (a panic).
const MAX_NAME_COLUMN: usize = 60;

pub(crate) fn params(path: &Path, json: bool) -> Res {
    let rows = scenario_or_rig(path)?.param_rows();
    if json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        let w = rows
            .iter()
            .map(|r| r.name.chars().count())
            .max()
            .unwrap_or(10)
            .min(MAX_NAME_COLUMN);
        for r in rows {
            println!(
                "{:<w$}  {:>14.6e} {:<12} {}",
                r.name, r.value, r.unit, r.source
            );
        }
    }
    Ok(())
}
