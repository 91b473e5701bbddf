//! Output files: the output folder checked before any work, and files written atomically.
//!
//! Every file the library's report writers and the CLI produce goes through here:
//! - [`check_dir`] creates the output folder if missing and proves it is a writable folder
//!   (a probe file created and removed), so a bad `--out` fails before a simulation runs;
//! - [`write_file`] / [`write_bytes`] write to a temporary name in the same folder
//!   (`.NAME.tmp-PID-K`) and rename it over `NAME` only when complete: on error the temporary is
//!   removed and an existing `NAME` is untouched;
//! - a [`Batch`] stages several files that way and renames them together in [`Batch::commit`],
//!   after checking that none of the targets is a folder, so a job whose later file fails
//!   leaves the earlier ones as they were;
//! - every I/O error is an [`OutputError`] naming its path and what was being done.
//!
//! Rename is atomic within one file system (POSIX `rename`); the temporary lives beside its
//! target for that reason. Limitation: a rename that fails half-way through a batch (a disk
//! removed between two renames) leaves the batch's earlier files renamed.
//!
//! Layer: beside `numeric` (no physics, no Rapier): the scenario, analysis and report layers
//! and the CLI use it.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// What was being done when an I/O error happened.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op {
    /// Checking an output folder (it exists as a file, cannot be created or is not writable).
    CheckDir,
    /// Creating a folder.
    CreateDir,
    /// Writing a file (its temporary).
    Write,
    /// Renaming a complete temporary over its file.
    Rename,
    /// Refusing to replace a file the job read (the error's message names that input).
    OverwriteInput,
}

impl std::fmt::Display for Op {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Op::CheckDir => "output folder",
            Op::CreateDir => "creating folder",
            Op::Write => "writing",
            Op::Rename => "replacing",
            Op::OverwriteInput => "refusing to write",
        })
    }
}

/// An I/O error with the path it concerns: `writing /x/trace.csv: Permission denied (os error
/// 13)`.
#[derive(Debug, thiserror::Error)]
#[error("{op} {}: {source}", path.display())]
pub struct OutputError {
    /// The file or folder concerned (the target, not its temporary).
    pub path: PathBuf,
    /// What was being done.
    pub op: Op,
    /// The operating system's error.
    #[source]
    pub source: std::io::Error,
}

impl OutputError {
    fn new(path: &Path, op: Op, source: std::io::Error) -> Self {
        Self {
            path: path.to_path_buf(),
            op,
            source,
        }
    }
}

/// Creates `dir` if missing and checks that it is a folder this process can write in (a probe
/// file is created there and removed).
///
/// # Errors
/// [`Op::CheckDir`] if `dir` (or a parent) exists as something else than a folder or is not
/// writable, [`Op::CreateDir`] if it cannot be created.
pub fn check_dir(dir: &Path) -> Result<(), OutputError> {
    let not_dir = || {
        OutputError::new(
            dir,
            Op::CheckDir,
            std::io::Error::new(std::io::ErrorKind::NotADirectory, "not a directory"),
        )
    };
    match std::fs::metadata(dir) {
        Ok(m) if !m.is_dir() => return Err(not_dir()),
        Ok(_) => {}
        Err(_) => std::fs::create_dir_all(dir).map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotADirectory {
                not_dir()
            } else {
                OutputError::new(dir, Op::CreateDir, e)
            }
        })?,
    }
    let probe = dir.join(format!(".write-check-{}", std::process::id()));
    File::create(&probe).map_err(|e| OutputError::new(dir, Op::CheckDir, e))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Creates `dir` and its parents if missing ([`Op::CreateDir`] naming it otherwise).
///
/// # Errors
/// [`Op::CreateDir`].
pub fn create_dir(dir: &Path) -> Result<(), OutputError> {
    std::fs::create_dir_all(dir).map_err(|e| OutputError::new(dir, Op::CreateDir, e))
}

/// A file being written under a temporary name beside its target; removed on drop unless
/// committed.
#[derive(Debug)]
pub struct Staged {
    target: PathBuf,
    temp: PathBuf,
    live: bool,
}

impl Staged {
    /// A temporary name for `target` (`.NAME.tmp-PID-K` in the same folder); nothing is
    /// created yet.
    pub fn new(target: &Path) -> Self {
        Self::make(target, None)
    }

    /// A temporary for `target` in `temp_dir` (an existing folder on the same file system), for
    /// a target whose folder does not exist yet: [`Staged::commit`] creates that folder, so a
    /// job that fails before committing leaves no empty folder.
    pub fn in_dir(target: &Path, temp_dir: &Path) -> Self {
        Self::make(target, Some(temp_dir))
    }

    fn make(target: &Path, temp_dir: Option<&Path>) -> Self {
        static NEXT: AtomicUsize = AtomicUsize::new(0);
        let k = NEXT.fetch_add(1, Ordering::Relaxed);
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let temp_name = format!(".{name}.tmp-{}-{k}", std::process::id());
        let temp = match temp_dir {
            Some(d) => d.join(temp_name),
            None => target.with_file_name(temp_name),
        };
        Self {
            target: target.to_path_buf(),
            temp,
            live: true,
        }
    }

    /// The temporary path, for writers that take a path (PNG encoders).
    pub fn temp_path(&self) -> &Path {
        &self.temp
    }

    /// The file it will become.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Writes the temporary with `f` through a buffered writer (flushed and synced here).
    ///
    /// # Errors
    /// [`Op::Write`] naming the target.
    pub fn write_with(
        &self,
        f: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
    ) -> Result<(), OutputError> {
        let err = |e| OutputError::new(&self.target, Op::Write, e);
        let mut w = BufWriter::new(File::create(&self.temp).map_err(err)?);
        f(&mut w).map_err(err)?;
        let file = w.into_inner().map_err(|e| err(e.into_error()))?;
        file.sync_all().map_err(err)
    }

    /// Checks that the target is not a folder (which `rename` could not replace).
    fn check_target(&self) -> Result<(), OutputError> {
        match std::fs::symlink_metadata(&self.target) {
            Ok(m) if m.is_dir() => Err(OutputError::new(
                &self.target,
                Op::Rename,
                std::io::Error::new(std::io::ErrorKind::IsADirectory, "is a directory"),
            )),
            _ => Ok(()),
        }
    }

    /// Renames the temporary over the target (creating the target's folder if missing).
    ///
    /// # Errors
    /// [`Op::CreateDir`] naming the folder, [`Op::Rename`] naming the target (the temporary is
    /// then removed).
    pub fn commit(mut self) -> Result<(), OutputError> {
        self.check_target()?;
        if let Some(dir) = self.target.parent().filter(|d| !d.as_os_str().is_empty()) {
            if !dir.is_dir() {
                create_dir(dir)?;
            }
        }
        std::fs::rename(&self.temp, &self.target)
            .map_err(|e| OutputError::new(&self.target, Op::Rename, e))?;
        self.live = false;
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if self.live {
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}

/// Writes `path` atomically with `f` (module docs).
///
/// # Errors
/// [`OutputError`] naming `path`; an existing `path` is then untouched.
pub fn write_file(
    path: &Path,
    f: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> Result<(), OutputError> {
    let s = Staged::new(path);
    s.write_with(f)?;
    s.commit()
}

/// Writes `bytes` to `path` atomically (module docs).
///
/// # Errors
/// [`OutputError`] naming `path`; an existing `path` is then untouched.
pub fn write_bytes(path: &Path, bytes: impl AsRef<[u8]>) -> Result<(), OutputError> {
    write_file(path, |w| w.write_all(bytes.as_ref()))
}

/// Refuses to write any of `outputs` that is the same file as one of `inputs` (compared as
/// canonical paths; an output that does not exist yet is no input).
///
/// # Errors
/// [`Op::OverwriteInput`] naming the output, its message the input it would replace.
pub fn refuse_inputs<'a>(
    outputs: impl IntoIterator<Item = &'a Path>,
    inputs: &[PathBuf],
) -> Result<(), OutputError> {
    let inputs: Vec<(PathBuf, &PathBuf)> = inputs
        .iter()
        .filter_map(|p| Some((std::fs::canonicalize(p).ok()?, p)))
        .collect();
    for out in outputs {
        let Ok(c) = std::fs::canonicalize(out) else {
            continue;
        };
        if let Some((_, input)) = inputs.iter().find(|(i, _)| *i == c) {
            return Err(OutputError::new(
                out,
                Op::OverwriteInput,
                std::io::Error::new(
                    std::io::ErrorKind::AlreadyExists,
                    format!("it is the input {} of this job", input.display()),
                ),
            ));
        }
    }
    Ok(())
}

/// Files staged under temporary names and renamed together by [`Batch::commit`]; dropping an
/// uncommitted batch removes its temporaries.
#[derive(Debug, Default)]
pub struct Batch {
    files: Vec<Staged>,
}

impl Batch {
    /// An empty batch.
    pub fn new() -> Self {
        Self::default()
    }

    /// Stages `path` written by `f`.
    ///
    /// # Errors
    /// [`Op::Write`] naming `path`.
    pub fn write(
        &mut self,
        path: &Path,
        f: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
    ) -> Result<(), OutputError> {
        let s = Staged::new(path);
        s.write_with(f)?;
        self.files.push(s);
        Ok(())
    }

    /// Stages `path` written by `f` with its temporary in `temp_dir` ([`Staged::in_dir`]: the
    /// folder of `path` is created only at commit).
    ///
    /// # Errors
    /// [`Op::Write`] naming `path`.
    pub fn write_in(
        &mut self,
        path: &Path,
        temp_dir: &Path,
        f: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
    ) -> Result<(), OutputError> {
        let s = Staged::in_dir(path, temp_dir);
        s.write_with(f)?;
        self.files.push(s);
        Ok(())
    }

    /// Stages `path` with `bytes`.
    ///
    /// # Errors
    /// [`Op::Write`] naming `path`.
    pub fn write_bytes(&mut self, path: &Path, bytes: impl AsRef<[u8]>) -> Result<(), OutputError> {
        self.write(path, |w| w.write_all(bytes.as_ref()))
    }

    /// Adds a file already written to its temporary (a [`Staged`] whose temporary path a
    /// writer filled).
    pub fn push(&mut self, staged: Staged) {
        self.files.push(staged);
    }

    /// Adds every file of `other`.
    pub fn extend(&mut self, other: Batch) {
        self.files.extend(other.files);
    }

    /// The targets staged so far, in order.
    pub fn targets(&self) -> impl Iterator<Item = &Path> {
        self.files.iter().map(Staged::target)
    }

    /// Checks every target (none may be a folder), then renames every temporary over its
    /// target, in staging order.
    ///
    /// # Errors
    /// [`Op::Rename`] naming the target; if the check fails, no file is renamed.
    pub fn commit(self) -> Result<(), OutputError> {
        for s in &self.files {
            s.check_target()?;
        }
        for s in self.files {
            s.commit()?;
        }
        Ok(())
    }
}

/// A CSV writer (the `csv` crate) as every CSV output of the crate uses: `,` separated, `\n`
/// terminated, a field quoted only where needed (a comma, quote or line break in it).
pub fn csv_writer<W: Write>(w: W) -> csv::Writer<W> {
    csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(w)
}

/// Channel names that would make a per-channel output (`trace_NAME.csv`, `summary_NAME.json`)
/// the name of another output (`trace_all.csv`, the multi-axis trace).
pub const RESERVED_CHANNEL_NAMES: &[&str] = &["all"];

/// Suite scenario file stems whose per-scenario outputs (`NAME/`, `figures/NAME.png`) would
/// collide with the suite's own (`summary.json`, `suite.md`, `figures/`).
pub const RESERVED_SUITE_STEMS: &[&str] = &["summary", "suite", "figures"];

/// Longest name accepted by [`check_name`], in bytes.
pub const MAX_NAME_LEN: usize = 128;

/// Checks a name that becomes part of a file name or a CSV header (a channel, a scenario's
/// file stem): 1 to [`MAX_NAME_LEN`] characters of `A–Z a–z 0–9 _ . -`, not starting with
/// `.` and without `..` (no hidden files, no parent folder). The error says which rule it breaks.
///
/// # Errors
/// A message for the caller's typed error, which names file, element and field.
pub fn check_name(name: &str) -> Result<(), String> {
    let bad = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '-')));
    if name.is_empty() {
        Err("an empty name cannot name a file".into())
    } else if name.len() > MAX_NAME_LEN {
        Err(format!(
            "`{}…` is {} bytes long (at most {MAX_NAME_LEN})",
            name.chars().take(24).collect::<String>(),
            name.len()
        ))
    } else if let Some(c) = bad {
        Err(format!(
            "`{name}` has {c:?}: names that reach file names and CSV headers may hold only \
             A-Z a-z 0-9 _ . -"
        ))
    } else if name.starts_with('.') || name.contains("..") {
        Err(format!(
            "`{name}` starts with `.` or holds `..` (a hidden or parent folder)"
        ))
    } else {
        Ok(())
    }
}
