//! The one output-path guard: every command that reads inputs and writes
//! outputs checks them here first, before it reads or writes anything.
//!
//! Refused, naming both paths:
//! - an output that is an input: the same path, a symbolic link to it, or
//!   a hard link (the same file by device and inode);
//! - an output directory that holds an input, at any depth, or whose own
//!   files (the `.partial` ones written first too) are links to an input;
//! - an output file whose `.partial` sibling is a link to an input.
//!
//! And the kind of `--out` ([`OutputKind`]): a directory output is refused
//! when it is an existing file or named like one (`.csv`, `.json`), a file
//! output when it is an existing directory.

use std::fmt;
use std::path::{Component, Path, PathBuf};

use super::PARTIAL_SUFFIX;

/// File names a directory output may not end in: what the commands with a
/// file output write.
pub(crate) const FILE_EXTENSIONS: [&str; 2] = ["csv", "json"];

/// What an output path names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputKind {
    /// A directory the files go into.
    Dir,
    /// One file.
    File,
}

/// An input path given on the command line, and the flag that gave it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Input<'a> {
    /// The flag, e.g. `--goals` (or `FILE` for a positional argument).
    pub flag: &'static str,
    /// The path, if the flag was given.
    pub path: Option<&'a Path>,
}

impl<'a> Input<'a> {
    /// The input of `flag`, if given.
    pub fn new(flag: &'static str, path: impl Into<Option<&'a Path>>) -> Self {
        Input {
            flag,
            path: path.into(),
        }
    }
}

/// An output path, its flag and what it names.
#[derive(Clone, Copy, Debug)]
pub struct Output<'a> {
    /// The flag, e.g. `--out`.
    pub flag: &'static str,
    /// The path.
    pub path: &'a Path,
    /// Directory or file.
    pub kind: OutputKind,
}

impl<'a> Output<'a> {
    /// A directory output.
    pub fn dir(flag: &'static str, path: &'a Path) -> Self {
        Output {
            flag,
            path,
            kind: OutputKind::Dir,
        }
    }

    /// A file output.
    pub fn file(flag: &'static str, path: &'a Path) -> Self {
        Output {
            flag,
            path,
            kind: OutputKind::File,
        }
    }
}

/// How an output and an input (or the output's kind) clash.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Clash {
    /// The output is the input (the same path, or a link to it).
    Same,
    /// The output directory holds the input.
    Holds,
    /// A file in the output directory, or the `.partial` file the output
    /// is first written as, is a link to the input.
    Link(PathBuf),
    /// A directory output that is an existing file.
    NotADir,
    /// A directory output named like a file (`.csv`, `.json`).
    FileName,
    /// A file output that is an existing directory.
    NotAFile,
}

/// An output path refused before anything was written.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OutputClash {
    /// The output's flag.
    pub output_flag: &'static str,
    /// The output path.
    pub output: PathBuf,
    /// The input's flag and path, for a clash with an input.
    pub input: Option<(&'static str, PathBuf)>,
    /// How.
    pub clash: Clash,
}

impl fmt::Display for OutputClash {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (flag, out) = (self.output_flag, self.output.display());
        let (in_flag, input) = match &self.input {
            Some((flag, p)) => (*flag, p.display().to_string()),
            None => ("", String::new()),
        };
        match &self.clash {
            Clash::Same => write!(
                f,
                "{flag} {out} is the input {in_flag} {input}: writing it would destroy the input; choose another output path"
            ),
            Clash::Holds => write!(
                f,
                "{flag} {out} is a directory that holds the input {in_flag} {input}: an output directory may hold no input; choose another output path"
            ),
            Clash::Link(p) => write!(
                f,
                "{flag} {out}: {} is a link to the input {in_flag} {input}: writing it would destroy the input; remove the link or choose another output path",
                p.display()
            ),
            Clash::NotADir => write!(
                f,
                "{flag} {out} is a file; {flag} names a directory here (the files go inside it)"
            ),
            Clash::FileName => write!(
                f,
                "{flag} {out} ends in a file name extension ({}); {flag} names a directory here (the files go inside it): give a directory name",
                FILE_EXTENSIONS.map(|e| format!(".{e}")).join(", ")
            ),
            Clash::NotAFile => write!(
                f,
                "{flag} {out} is a directory; {flag} names a file here"
            ),
        }
    }
}

impl std::error::Error for OutputClash {}

/// Checks every output against every input and its own kind (see the
/// module); call it before reading or writing anything.
pub(crate) fn check_outputs(
    inputs: &[Input<'_>],
    outputs: &[Output<'_>],
) -> Result<(), OutputClash> {
    for out in outputs {
        check_kind(out)?;
        for (flag, path) in inputs.iter().filter_map(|i| Some((i.flag, i.path?))) {
            if let Some(clash) = clash(out, path) {
                return Err(OutputClash {
                    output_flag: out.flag,
                    output: out.path.to_path_buf(),
                    input: Some((flag, path.to_path_buf())),
                    clash,
                });
            }
        }
    }
    Ok(())
}

fn check_kind(out: &Output<'_>) -> Result<(), OutputClash> {
    let path = out.path;
    let is_dir = path.is_dir();
    let clash = match out.kind {
        OutputKind::Dir if path.exists() && !is_dir => Some(Clash::NotADir),
        OutputKind::Dir
            if !is_dir
                && path.extension().and_then(|e| e.to_str()).is_some_and(|e| {
                    FILE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str())
                }) =>
        {
            Some(Clash::FileName)
        }
        OutputKind::File if is_dir => Some(Clash::NotAFile),
        _ => None,
    };
    match clash {
        Some(clash) => Err(OutputClash {
            output_flag: out.flag,
            output: path.to_path_buf(),
            input: None,
            clash,
        }),
        None => Ok(()),
    }
}

/// How `out` clashes with the input at `input`, if it does.
fn clash(out: &Output<'_>, input: &Path) -> Option<Clash> {
    let (o, i) = (resolved(out.path), resolved(input));
    if o == i || same_file(out.path, input) {
        return Some(Clash::Same);
    }
    if i.starts_with(&o) {
        return Some(Clash::Holds);
    }
    let linked = |p: PathBuf| same_file(&p, input).then_some(Clash::Link(p));
    match out.kind {
        OutputKind::Dir => std::fs::read_dir(out.path)
            .into_iter()
            .flatten()
            .flatten()
            .find_map(|entry| linked(entry.path())),
        OutputKind::File => {
            let mut partial = out.path.as_os_str().to_owned();
            partial.push(PARTIAL_SUFFIX);
            linked(PathBuf::from(partial))
        }
    }
}

/// Whether both paths exist and are one file: the same device and inode,
/// from their metadata (opening them, as the `same-file` crate does, would
/// block on a FIFO).
#[cfg(unix)]
fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(a), Ok(b)) => (a.dev(), a.ino()) == (b.dev(), b.ino()),
        _ => false,
    }
}

/// Elsewhere only the resolved paths are compared.
#[cfg(not(unix))]
fn same_file(_: &Path, _: &Path) -> bool {
    false
}

/// `path` absolute, its links resolved as far as it exists, the rest
/// (to be created) with `.` and `..` taken lexically.
fn resolved(path: &Path) -> PathBuf {
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let mut out = PathBuf::new();
    let mut exists = true;
    for c in absolute.components() {
        match c {
            Component::CurDir => continue,
            Component::ParentDir if !exists => {
                out.pop();
                continue;
            }
            c => out.push(c),
        }
        if exists {
            match out.canonicalize() {
                Ok(p) => out = p,
                Err(_) => exists = false,
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn aliases_of_an_input_are_refused_and_other_paths_pass() {
        let dir = std::env::temp_dir().join(format!("loopy-paths-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("d")).unwrap();
        let input = dir.join("d/g.csv");
        std::fs::write(&input, "t\n").unwrap();
        std::fs::hard_link(&input, dir.join("hard.csv")).unwrap();
        #[cfg(unix)]
        std::os::unix::fs::symlink(&input, dir.join("soft.csv")).unwrap();
        let inputs = [Input::new("--goals", input.as_path())];
        let check = |o: Output<'_>| check_outputs(&inputs, &[o]).map_err(|e| e.clash);
        let p = |s: &str| dir.join(s);
        assert_eq!(
            check(Output::file("--out", &p("d/../d/./g.csv"))),
            Err(Clash::Same)
        );
        assert_eq!(
            check(Output::file("--out", &p("hard.csv"))),
            Err(Clash::Same)
        );
        #[cfg(unix)]
        assert_eq!(
            check(Output::file("--out", &p("soft.csv"))),
            Err(Clash::Same)
        );
        assert_eq!(check(Output::dir("--out", &p("d"))), Err(Clash::Holds));
        assert_eq!(check(Output::dir("--out", &dir)), Err(Clash::Holds));
        assert_eq!(check(Output::dir("--out", &p("new/.."))), Err(Clash::Holds));
        assert_eq!(check(Output::file("--out", &p("d"))), Err(Clash::NotAFile));
        assert_eq!(
            check(Output::dir("--out", &p("x.CSV"))),
            Err(Clash::FileName)
        );
        assert_eq!(
            check(Output::dir("--out", &p("hard.csv"))),
            Err(Clash::NotADir)
        );
        assert_eq!(check(Output::file("--out", &p("d/trace.csv"))), Ok(()));
        assert_eq!(check(Output::dir("--out", &p("d/out"))), Ok(()));
        assert_eq!(check(Output::dir("--out", &p("runs/v1.2"))), Ok(()));
        // A partial file linked to the input would be truncated through it.
        std::fs::create_dir_all(p("o")).unwrap();
        std::fs::hard_link(&input, p("o/trace.csv.partial")).unwrap();
        assert_eq!(
            check(Output::dir("--out", &p("o"))),
            Err(Clash::Link(p("o/trace.csv.partial")))
        );
        assert_eq!(
            check(Output::file("--out", &p("o/trace.csv"))),
            Err(Clash::Link(p("o/trace.csv.partial")))
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
