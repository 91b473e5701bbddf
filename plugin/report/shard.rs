//! Shards' part files read back and checked before a merge: each part's own fields (shard index
//! and count against each other and against the file name, the provenance digest, the part's
//! indices), then the parts against each other (one job: same count, same provenance, same
//! grids or file list; every shard `0..N` exactly once). Every failure is a [`ShardError`]
//! naming the file (both files for a mismatch) and the field.

use crate::scenario::provenance::Provenance;
use std::path::Path;

/// The largest shard count accepted, in a part or on the command line (`--shard K/N`); a job
/// also refuses more shards than it has units of work.
pub const MAX_SHARDS: usize = 100_000;

/// The key of a part file's digest over its whole content (every field but this one: results
/// included, so an edited result is refused at merge).
pub const CONTENT_DIGEST: &str = "content_digest";

/// BLAKE3 (hex) of `table` without [`CONTENT_DIGEST`], in its TOML form.
fn content_digest(mut table: toml::Table) -> Result<String, String> {
    table.remove(CONTENT_DIGEST);
    let text = toml::to_string(&table).map_err(|e| e.to_string())?;
    Ok(blake3::hash(text.as_bytes()).to_hex().to_string())
}

/// The TOML text of a shard's `part` with its [`CONTENT_DIGEST`] (what [`parse_part`]
/// verifies).
///
/// # Errors
/// The serializer's message.
pub fn part_text<T: serde::Serialize>(part: &T) -> Result<String, String> {
    let mut table = toml::Table::try_from(part).map_err(|e| e.to_string())?;
    let digest = content_digest(table.clone())?;
    table.insert(CONTENT_DIGEST.into(), toml::Value::String(digest));
    toml::to_string(&table).map_err(|e| e.to_string())
}

/// Largest part file read [bytes].
const MAX_PART_BYTES: u64 = 1 << 30;

/// Why shards' parts cannot be merged.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ShardError {
    /// A part could not be read or is not a part of this kind (TOML syntax, a missing field).
    #[error("{file}: {message}")]
    Read {
        /// The part file.
        file: String,
        /// What went wrong.
        message: String,
    },
    /// A field of a part is malformed.
    #[error("{file}: field `{field}`: {message}")]
    Field {
        /// The part file.
        file: String,
        /// The field, as named in the file.
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// Two parts are not of one job.
    #[error("{file} and {other} are not parts of one job: field `{field}` differs ({message})")]
    Mismatch {
        /// The first part (in file-name order).
        file: String,
        /// The part that differs from it.
        other: String,
        /// The field that differs.
        field: String,
        /// Both values.
        message: String,
    },
    /// A shard of the job has no part.
    #[error("{dir}: shard {index}/{count} is missing")]
    Missing {
        /// The folder of the parts.
        dir: String,
        /// The missing shard.
        index: usize,
        /// Shards of the job.
        count: usize,
    },
    /// No part of this kind in the folder.
    #[error("{dir}: no {prefix}shard-K-of-N.toml parts to merge")]
    Empty {
        /// The folder.
        dir: String,
        /// The kind's file-name prefix.
        prefix: &'static str,
    },
}

/// A kind of shard part (suite, stability map, accuracy study, optimisation).
pub trait ShardPart: serde::de::DeserializeOwned {
    /// File-name prefix before `shard-K-of-N.toml`.
    const PREFIX: &'static str;
    /// `(index, count)` as the part says.
    fn shard(&self) -> (usize, usize);
    /// The part's provenance.
    fn provenance(&self) -> &Provenance;
    /// Checks the part's own fields: the first bad one as `(field, message)`.
    fn check(&self) -> Result<(), (String, String)>;
    /// Fields besides the provenance that all parts of one job share: `(field, value)`.
    fn identity(&self) -> Vec<(&'static str, String)>;
}

/// `(K, N)` of a file named `{prefix}shard-K-of-N.toml`, or `None`.
pub fn parse_file_name(name: &str, prefix: &str) -> Option<(usize, usize)> {
    let rest = name.strip_prefix(prefix)?.strip_prefix("shard-")?;
    let (k, n) = rest.strip_suffix(".toml")?.split_once("-of-")?;
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    (digits(k) && digits(n)).then(|| Some((k.parse().ok()?, n.parse().ok()?)))?
}

/// Parses `text` as a part of kind `T` from file `file` and checks its own fields.
pub fn parse_part<T: ShardPart>(text: &str, file: &str) -> Result<T, ShardError> {
    let read = |message: String| ShardError::Read {
        file: file.to_string(),
        message,
    };
    let table: toml::Table = toml::from_str(text).map_err(|e| read(e.to_string()))?;
    let field = |f: &str, m: String| ShardError::Field {
        file: file.to_string(),
        field: f.to_string(),
        message: m,
    };
    let stored = table
        .get(CONTENT_DIGEST)
        .and_then(toml::Value::as_str)
        .map(str::to_string);
    let part: T = toml::Value::Table(table.clone())
        .try_into()
        .map_err(|e: toml::de::Error| read(e.to_string()))?;
    let (index, count) = part.shard();
    if !(1..=MAX_SHARDS).contains(&count) {
        return Err(field(
            "count",
            format!("{count} is not in 1..={MAX_SHARDS}"),
        ));
    }
    if index >= count {
        return Err(field(
            "shard",
            format!("{index} is not below the count {count}"),
        ));
    }
    let name = Path::new(file)
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("");
    if let Some((k, n)) = parse_file_name(name, T::PREFIX) {
        if (k, n) != (index, count) {
            return Err(field(
                "shard",
                format!("the part says shard {index}/{count}, its file name {k}/{n}"),
            ));
        }
    }
    let p = part.provenance();
    if p.compute_digest() != p.digest {
        return Err(field(
            "provenance.digest",
            "does not match the provenance's fields (edited?)".into(),
        ));
    }
    part.check().map_err(|(f, m)| field(&f, m))?;
    // Last: the fields' own checks name the field an edit broke; this catches the rest.
    if stored.as_deref() != Some(content_digest(table).map_err(read)?.as_str()) {
        return Err(field(
            CONTENT_DIGEST,
            "missing or not the digest of the part's content (a field edited?)".into(),
        ));
    }
    Ok(part)
}

/// Reads every `{T::PREFIX}shard-K-of-N.toml` of `dir`, in file-name order, each checked by
/// [`parse_part`], and checks that they are the parts of one job, every shard once.
pub fn read_parts<T: ShardPart>(dir: &Path) -> Result<Vec<T>, ShardError> {
    let read_err = |file: &Path, e: std::io::Error| ShardError::Read {
        file: file.display().to_string(),
        message: e.to_string(),
    };
    let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| read_err(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            name.starts_with(&format!("{}shard-", T::PREFIX)) && name.ends_with(".toml")
        })
        .collect();
    files.sort();
    let mut parts = Vec::new();
    for f in &files {
        use std::io::Read;
        let mut text = String::new();
        std::fs::File::open(f)
            .and_then(|h| h.take(MAX_PART_BYTES).read_to_string(&mut text))
            .map_err(|e| read_err(f, e))?;
        parts.push(parse_part::<T>(&text, &f.display().to_string())?);
    }
    let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
    check_one_job(&parts, &names, &dir.display().to_string())?;
    Ok(parts)
}

/// Checks that `parts` (from files `names`) are of one job, every shard once.
pub fn check_one_job<T: ShardPart>(
    parts: &[T],
    names: &[String],
    dir: &str,
) -> Result<(), ShardError> {
    let Some(first) = parts.first() else {
        return Err(ShardError::Empty {
            dir: dir.to_string(),
            prefix: T::PREFIX,
        });
    };
    let mismatch = |i: usize, field: &str, message: String| ShardError::Mismatch {
        file: names[0].clone(),
        other: names[i].clone(),
        field: field.to_string(),
        message,
    };
    let count = first.shard().1;
    let mut seen: Vec<Option<usize>> = vec![None; count];
    for (i, p) in parts.iter().enumerate() {
        let (k, n) = p.shard();
        if n != count {
            return Err(mismatch(i, "count", format!("{count} against {n}")));
        }
        if let Some((field, m)) = first.provenance().difference(p.provenance()) {
            return Err(mismatch(i, &field, m));
        }
        for ((field, a), (_, b)) in first.identity().iter().zip(p.identity()) {
            if *a != b {
                return Err(mismatch(i, field, format!("`{a}` against `{b}`")));
            }
        }
        if let Some(j) = seen[k].replace(i) {
            return Err(ShardError::Mismatch {
                file: names[j].clone(),
                other: names[i].clone(),
                field: "shard".into(),
                message: format!("both are shard {k}/{count}"),
            });
        }
    }
    if let Some(k) = seen.iter().position(Option::is_none) {
        return Err(ShardError::Missing {
            dir: dir.to_string(),
            index: k,
            count,
        });
    }
    Ok(())
}

/// Refuses `count` shards for a job of `units` units of work (`what` names them), before the
/// job starts: every shard must have work.
pub fn check_count(count: usize, units: usize, what: &str) -> Result<(), String> {
    if count > units {
        return Err(format!(
            "--shard: {count} shards for {units} {what}: at most {units} (every shard needs work)"
        ));
    }
    Ok(())
}

/// The values of `v` in Rust's shortest form that reads back to the same bits (−0 and NaN
/// show), for comparisons and for messages a reader understands.
fn values(v: &[f64]) -> String {
    format!("{v:?}")
}

impl ShardPart for super::suite::SuitePart {
    const PREFIX: &'static str = "";
    fn shard(&self) -> (usize, usize) {
        (self.shard.index, self.shard.count)
    }
    fn provenance(&self) -> &Provenance {
        &self.provenance
    }
    fn check(&self) -> Result<(), (String, String)> {
        let n = self.files.len();
        for (i, s) in self.scenarios.iter().enumerate() {
            if s.index >= n {
                return Err((
                    format!("scenarios[{i}].index"),
                    format!("{} is beyond the suite's {n} scenario files", s.index),
                ));
            }
        }
        Ok(())
    }
    fn identity(&self) -> Vec<(&'static str, String)> {
        vec![
            ("files", format!("{:?}", self.files)),
            ("sweeps", self.sweeps.to_string()),
        ]
    }
}

impl ShardPart for crate::analysis::map::MapPart {
    const PREFIX: &'static str = "stability-";
    fn shard(&self) -> (usize, usize) {
        (self.shard, self.count)
    }
    fn provenance(&self) -> &Provenance {
        &self.provenance
    }
    fn check(&self) -> Result<(), (String, String)> {
        let (n, m) = (self.kps.len(), self.kss.len());
        for (i, (row, points)) in self.rows.iter().enumerate() {
            if *row >= n {
                return Err((
                    format!("rows[{i}]"),
                    format!("K_p row {row} is beyond the grid's {n}"),
                ));
            }
            if points.len() != m {
                return Err((
                    format!("rows[{i}]"),
                    format!("{} points for a K_s grid of {m}", points.len()),
                ));
            }
            // Every point at its grid coordinates (bit for bit: the grid computed them).
            let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
            for (j, p) in points.iter().enumerate() {
                if !same(p.kp, self.kps[*row]) || !same(p.ks, self.kss[j]) {
                    return Err((
                        format!("rows[{i}][{j}]"),
                        format!(
                            "point at (kp, ks) = ({:?}, {:?}), the grid's is ({:?}, {:?})",
                            p.kp, p.ks, self.kps[*row], self.kss[j]
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
    fn identity(&self) -> Vec<(&'static str, String)> {
        let (kp, ks) = self.operating_point;
        vec![
            ("kps", values(&self.kps)),
            ("kss", values(&self.kss)),
            ("operating_point", values(&[kp, ks])),
            ("source", self.source.clone()),
            ("sampled", self.sampled.to_string()),
        ]
    }
}

impl ShardPart for super::performance::AccuracyPart {
    const PREFIX: &'static str = "accuracy-";
    fn shard(&self) -> (usize, usize) {
        (self.shard, self.count)
    }
    fn provenance(&self) -> &Provenance {
        &self.provenance
    }
    fn check(&self) -> Result<(), (String, String)> {
        // The study is a few hundred candidates; a larger total is an edited field.
        if self.total > 1_000_000 {
            return Err((
                "total".into(),
                format!("{} is not a study's size", self.total),
            ));
        }
        for (i, (c, _)) in self.points.iter().enumerate() {
            if *c >= self.total {
                return Err((
                    format!("points[{i}]"),
                    format!("candidate {c} is beyond the study's {}", self.total),
                ));
            }
        }
        Ok(())
    }
    fn identity(&self) -> Vec<(&'static str, String)> {
        vec![("total", self.total.to_string())]
    }
}

/// Parses `text` as each kind of part in turn (as file `shard-0-of-2.toml` of its kind): the
/// fuzz target of the part parser. Returns whether any kind accepted it.
pub fn parse_any_part(text: &str) -> bool {
    let suite = parse_part::<super::suite::SuitePart>(text, "shard-0-of-2.toml").is_ok();
    let map = parse_part::<crate::analysis::map::MapPart>(text, "stability-shard-0-of-2.toml");
    let acc = parse_part::<super::performance::AccuracyPart>(text, "accuracy-shard-0-of-2.toml");
    let opt = parse_part::<super::optimize::part::OptimizePart>(text, "optimize-shard-0-of-2.toml");
    suite || map.is_ok() || acc.is_ok() || opt.is_ok()
}
