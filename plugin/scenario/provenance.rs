//! Provenance of a shard's part: what exactly the job read and was asked, so that `merge`
//! refuses parts of different jobs (issue 27). A part records the program version, the job's
//! options (grid, flags) as one canonical line, every input file by the name the job used for
//! it with the BLAKE3 digest of its bytes, and a digest over all of these (edits to the record
//! show as a digest that no longer matches its fields).
//!
//! The files of a scenario are the scenario file, its rig file (unless `builtin:`) and its mesh
//! obstacles' OBJ files, named as the job reaches them (the scenario by its name in the job, the
//! others by that name's folder joined with the reference as written). Parameter overrides are
//! in the scenario file's bytes. The files are read again for the digest, after the scenario
//! loaded: a file edited in between the two reads is not detected (a race of milliseconds
//! against one of hours between shards, which is what this guards against).

use super::config::Obstacle;
use super::{Scenario, ScenarioError};
use std::path::Path;

/// The program that wrote a part: crate name and version.
pub const PROGRAM: &str = concat!(env!("CARGO_PKG_NAME"), " ", env!("CARGO_PKG_VERSION"));

/// One input file: its name in the job and the BLAKE3 digest of its bytes (hex).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct InputFile {
    /// Name as the job reached it (relative to the job's folder or as given on the command line).
    pub name: String,
    /// BLAKE3 of the file's bytes, 64 hex digits.
    pub blake3: String,
}

/// What a shard's job read and was asked (see the module doc).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Provenance {
    /// Program name and version ([`PROGRAM`]).
    pub program: String,
    /// The job's options that shape its results, one canonical line (`key=value` pairs).
    pub options: String,
    /// Every input file, sorted by name, each once.
    pub files: Vec<InputFile>,
    /// BLAKE3 over `program`, `options` and `files` (hex), from [`Provenance::compute_digest`].
    pub digest: String,
}

impl Provenance {
    /// A record for this program with `options` and no files yet.
    pub fn new(options: impl Into<String>) -> Self {
        let mut p = Self {
            program: PROGRAM.to_string(),
            options: options.into(),
            files: Vec::new(),
            digest: String::new(),
        };
        p.digest = p.compute_digest();
        p
    }

    /// Adds the file at `path` under `name` (`file` names the error's origin).
    pub fn add_file(&mut self, name: &str, path: &Path) -> Result<(), ScenarioError> {
        let bytes = std::fs::read(path).map_err(|e| ScenarioError::Io {
            file: path.display().to_string(),
            message: e.to_string(),
        })?;
        let file = InputFile {
            name: name.to_string(),
            blake3: blake3::hash(&bytes).to_hex().to_string(),
        };
        if !self.files.contains(&file) {
            self.files.push(file);
            self.files.sort_by(|a, b| a.name.cmp(&b.name));
        }
        self.digest = self.compute_digest();
        Ok(())
    }

    /// Adds scenario `sc`, loaded from `path` and named `name` in the job, with its rig and mesh
    /// files (a `.urdf` path is a rig alone).
    pub fn add_scenario(
        &mut self,
        name: &str,
        path: &Path,
        sc: &Scenario,
    ) -> Result<(), ScenarioError> {
        self.add_file(name, path)?;
        if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("urdf"))
        {
            return Ok(());
        }
        let base = path.parent().unwrap_or(Path::new(""));
        let named = Path::new(name).parent().unwrap_or(Path::new(""));
        for r in references(sc) {
            let shown = named.join(r).display().to_string();
            self.add_file(&shown, &base.join(r))?;
        }
        Ok(())
    }

    /// BLAKE3 over the record's fields (length-prefixed, so no two records share an encoding).
    pub fn compute_digest(&self) -> String {
        let mut h = blake3::Hasher::new();
        let mut put = |s: &str| {
            h.update(&(s.len() as u64).to_le_bytes());
            h.update(s.as_bytes());
        };
        put(&self.program);
        put(&self.options);
        for f in &self.files {
            put(&f.name);
            put(&f.blake3);
        }
        h.finalize().to_hex().to_string()
    }

    /// The first field in which `other` differs from `self`, named as in the part file
    /// (`provenance.program`, `provenance.options`, `provenance.files[NAME]`), with both values.
    pub fn difference(&self, other: &Self) -> Option<(String, String)> {
        if self.program != other.program {
            return Some((
                "provenance.program".into(),
                pair(&self.program, &other.program),
            ));
        }
        if self.options != other.options {
            return Some((
                "provenance.options".into(),
                pair(&self.options, &other.options),
            ));
        }
        let find = |p: &Self, n: &str| {
            p.files
                .iter()
                .find(|f| f.name == n)
                .map(|f| f.blake3.clone())
        };
        let names = self
            .files
            .iter()
            .chain(&other.files)
            .map(|f| f.name.as_str());
        for n in names {
            let (a, b) = (find(self, n), find(other, n));
            if a != b {
                let show = |d: Option<String>| d.unwrap_or_else(|| "not read".into());
                return Some((format!("provenance.files[`{n}`]"), pair(&show(a), &show(b))));
            }
        }
        (self.digest != other.digest).then(|| {
            (
                "provenance.digest".into(),
                pair(&self.digest, &other.digest),
            )
        })
    }
}

fn pair(a: &str, b: &str) -> String {
    format!("`{a}` against `{b}`")
}

/// The files scenario `sc` (loaded from `path`) reads as written in it: its rig (unless
/// `builtin:`) and its mesh obstacles' OBJ files, relative to the scenario's folder.
fn references(sc: &Scenario) -> Vec<&str> {
    let mut refs: Vec<&str> = Vec::new();
    if !sc.config.rig.starts_with("builtin:") {
        refs.push(&sc.config.rig);
    }
    for o in &sc.config.slave.obstacles {
        if let Obstacle::Mesh(m) = o {
            refs.push(&m.file);
        }
    }
    refs
}

/// Every file a job on scenario `sc`, loaded from `path`, reads: `path` itself, and unless it
/// is a `.urdf` rig, the rig and mesh files it references (as [`Provenance::add_scenario`]
/// lists them), for refusing outputs that would replace an input.
pub fn input_paths(path: &Path, sc: &Scenario) -> Vec<std::path::PathBuf> {
    let mut v = vec![path.to_path_buf()];
    if !path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("urdf"))
    {
        let base = path.parent().unwrap_or(Path::new(""));
        v.extend(references(sc).into_iter().map(|r| base.join(r)));
    }
    v
}
