//! An output directory whose files appear only when the whole run succeeded.
//!
//! Every file is first written as `<name>.partial` and renamed to `<name>` by
//! [`OutputDir::commit`]. If the run fails (an error is returned, or a panic
//! unwinds) the [`OutputDir`] is dropped uncommitted: its partial files are
//! removed, and so are the directories it created if they are left empty.
//! Files of an earlier run in the same directory are left untouched until a
//! commit replaces them. A killed process can leave `*.partial` files, but
//! never a file with a final name from an unfinished run.
//!
//! Commit order: all files are renamed in the order they were registered,
//! except `summary.json`, which goes last; an older `summary.json` is removed
//! before the first rename. So `summary.json` exists only beside a complete
//! set of files from the same run, even if a rename fails half way.

use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::error::OutputError;
use super::trace::{TraceLayout, TraceWriter};
use super::trace_file::TraceFile;

/// The suffix of files that are not committed yet.
pub const PARTIAL_SUFFIX: &str = ".partial";

/// The file whose presence marks a complete run; renamed last on commit.
pub const SUMMARY_FILE: &str = "summary.json";

/// An output directory with atomic commit.
///
/// Every file is first written as `<name>.partial` and renamed to `<name>`
/// by [`commit`](Self::commit). Dropped uncommitted (an error was returned,
/// or a panic unwinds), it removes its partial files and the directories it
/// created if they are left empty; files of an earlier run stay untouched.
/// On commit `summary.json` is renamed last and an older one is removed
/// first, so `summary.json` only ever sits beside a complete set of files
/// from the same run.
#[derive(Debug)]
pub struct OutputDir {
    root: PathBuf,
    /// Directories this value created, outermost first.
    created_dirs: Vec<PathBuf>,
    /// Registered final file names, in registration order.
    names: Vec<String>,
    committed: bool,
}

impl OutputDir {
    /// Opens `path` as an output directory, creating it (and missing parents)
    /// if needed. Fails if `path` exists and is not a directory.
    pub fn create(path: impl AsRef<Path>) -> Result<OutputDir, OutputError> {
        let root = path.as_ref().to_path_buf();
        if root.as_os_str().is_empty() {
            return Err(OutputError::data(&root, "empty output directory path"));
        }
        if let Ok(meta) = fs::metadata(&root) {
            if !meta.is_dir() {
                return Err(OutputError::Format {
                    path: root,
                    line: 0,
                    message: "exists and is not a directory".into(),
                });
            }
        }
        // Remember which ancestors do not exist yet, so that a failed run can
        // remove exactly the directories it made.
        let mut missing = Vec::new();
        let mut cur: Option<&Path> = Some(&root);
        while let Some(p) = cur {
            if p.as_os_str().is_empty() || p.exists() {
                break;
            }
            missing.push(p.to_path_buf());
            cur = p.parent();
        }
        missing.reverse();
        fs::create_dir_all(&root)
            .map_err(|e| OutputError::io("create output directory", &root, e))?;
        Ok(OutputDir {
            root,
            created_dirs: missing,
            names: Vec::new(),
            committed: false,
        })
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.root
    }

    /// Where `name` will be after [`commit`](Self::commit).
    pub(crate) fn final_path(&self, name: &str) -> PathBuf {
        self.root.join(name)
    }

    /// Registers `name` and returns the path to write it to now,
    /// `<dir>/<name>.partial`. Use this to hand a path to a writer
    /// (e.g. [`plot::omega_png`](super::plot::omega_png)). Registering a
    /// name twice is allowed and returns the same path.
    ///
    /// `name` must be a plain file name: not empty, no path separators, not
    /// `.` or `..`, and not ending in `.partial`.
    pub fn partial_path(&mut self, name: &str) -> Result<PathBuf, OutputError> {
        let bad = name.is_empty()
            || name == "."
            || name == ".."
            || name.contains('/')
            || name.contains('\\')
            || name.ends_with(PARTIAL_SUFFIX);
        if bad {
            return Err(OutputError::data(
                &self.root.join(name),
                "not a plain output file name",
            ));
        }
        if !self.names.iter().any(|n| n == name) {
            self.names.push(name.to_string());
        }
        Ok(self.partial_of(name))
    }

    /// Writes `bytes` to `name` (as a partial file until commit).
    pub fn write(&mut self, name: &str, bytes: &[u8]) -> Result<(), OutputError> {
        let p = self.partial_path(name)?;
        fs::write(&p, bytes).map_err(|e| OutputError::io("write", &p, e))
    }

    /// Writes `value` as pretty JSON with a trailing newline.
    pub fn write_json<T: serde::Serialize>(
        &mut self,
        name: &str,
        value: &T,
    ) -> Result<(), OutputError> {
        let p = self.partial_path(name)?;
        let mut text = serde_json::to_string_pretty(value).map_err(|source| OutputError::Json {
            path: p.clone(),
            source,
        })?;
        text.push('\n');
        fs::write(&p, text).map_err(|e| OutputError::io("write", &p, e))
    }

    /// Creates `name` for streaming writes. Flush it (or drop it after a
    /// successful `flush`) before [`commit`](Self::commit).
    pub(crate) fn create_file(&mut self, name: &str) -> Result<BufWriter<File>, OutputError> {
        let p = self.partial_path(name)?;
        let f = File::create(&p).map_err(|e| OutputError::io("create", &p, e))?;
        Ok(BufWriter::new(f))
    }

    /// A [`TraceWriter`] for `name` (usually `trace.csv`) with `cells` cells.
    /// Call [`TraceWriter::finish`] before [`commit`](Self::commit).
    pub fn trace_writer(
        &mut self,
        name: &str,
        cells: usize,
    ) -> Result<TraceWriter<BufWriter<File>>, OutputError> {
        let p = self.partial_path(name)?;
        TraceWriter::create(&p, cells).map_err(|e| OutputError::io("create", &p, e))
    }

    /// The trace of a run of `ring` cells written as `layout` asks
    /// (`trace.csv` or `trace.parquet`), held to `limit` bytes. Call
    /// [`TraceFile::finish`] before [`commit`](Self::commit).
    pub fn trace_file(
        &mut self,
        layout: &TraceLayout,
        ring: usize,
        sample_columns: &[String],
        limit: u64,
    ) -> Result<TraceFile, OutputError> {
        let cells = layout.cells(ring)?;
        let p = self.partial_path(layout.format.file_name())?;
        TraceFile::create(&p, layout.format, cells, sample_columns, limit)
            .map_err(|e| OutputError::io("create", &p, e))
    }

    /// Renames every registered partial file to its final name and returns
    /// the final paths in commit order. A registered file that was never
    /// written is an error (and the run counts as failed: nothing more is
    /// renamed and the remaining partial files are removed).
    pub fn commit(mut self) -> Result<Vec<PathBuf>, OutputError> {
        let mut order: Vec<String> = self
            .names
            .iter()
            .filter(|n| n.as_str() != SUMMARY_FILE)
            .cloned()
            .collect();
        let has_summary = self.names.iter().any(|n| n == SUMMARY_FILE);
        if has_summary {
            order.push(SUMMARY_FILE.to_string());
        }
        for name in &order {
            let p = self.partial_of(name);
            if !p.is_file() {
                return Err(OutputError::Format {
                    path: p,
                    line: 0,
                    message: "registered output file was never written".into(),
                });
            }
        }
        if has_summary {
            let old = self.final_path(SUMMARY_FILE);
            match fs::remove_file(&old) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(OutputError::io("remove old", &old, e)),
            }
        }
        let mut done = Vec::with_capacity(order.len());
        for name in &order {
            let from = self.partial_of(name);
            let to = self.final_path(name);
            fs::rename(&from, &to).map_err(|e| OutputError::io("rename", &from, e))?;
            done.push(to);
        }
        // Best effort: make the renames durable where the platform allows it.
        if let Ok(d) = File::open(&self.root) {
            let _ = d.sync_all();
        }
        self.committed = true;
        Ok(done)
    }

    /// Gives up: removes the partial files now (the same as dropping).
    pub fn abandon(self) {}

    fn partial_of(&self, name: &str) -> PathBuf {
        self.root.join(format!("{name}{PARTIAL_SUFFIX}"))
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        if self.committed {
            return;
        }
        for name in &self.names {
            let _ = fs::remove_file(self.partial_of(name));
        }
        // Only empty directories go; remove_dir refuses the others.
        for d in self.created_dirs.iter().rev() {
            let _ = fs::remove_dir(d);
        }
    }
}

/// Writes `bytes` to a fresh file, syncing nothing; helper for writers that
/// take a path.
pub(crate) fn write_file(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let mut f = File::create(path).map_err(|e| OutputError::io("create", path, e))?;
    f.write_all(bytes)
        .and_then(|_| f.flush())
        .map_err(|e| OutputError::io("write", path, e))
}
