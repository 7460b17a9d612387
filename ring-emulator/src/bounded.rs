//! The one reader of input files read whole (`--faults`, `merge`'s shard
//! files, `summary.json`), and of the lines of those read line by line
//! (`goals.csv`): it reads at most one byte past the bound of the file or
//! line, so a file of any size, or `/dev/zero`, is refused at its bound
//! instead of filling memory.

use std::fmt;
use std::fs::File;
use std::io::{self, BufRead, Read};
use std::path::Path;

/// A file larger than the bound of its kind; the `io::Error` the readers
/// wrap carries it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct InputTooLarge {
    /// The kind of file, e.g. "a --faults file".
    pub what: &'static str,
    /// The bound, bytes.
    pub max_bytes: u64,
}

impl fmt::Display for InputTooLarge {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "too large for {}: its size in bytes must be {}",
            self.what,
            cell_firmware::Bound::whole(0, self.max_bytes)
        )
    }
}

impl std::error::Error for InputTooLarge {}

/// The bytes of `path`, refused past `max_bytes` (`what` names the kind of
/// file in the message).
pub(crate) fn read_within(path: &Path, max_bytes: u64, what: &'static str) -> io::Result<Vec<u8>> {
    let mut bytes = Vec::new();
    File::open(path)?
        .take(max_bytes.saturating_add(1))
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max_bytes {
        return Err(io::Error::new(
            io::ErrorKind::FileTooLarge,
            InputTooLarge { what, max_bytes },
        ));
    }
    Ok(bytes)
}

/// [`read_within`] as UTF-8 text.
pub(crate) fn read_to_string_within(
    path: &Path,
    max_bytes: u64,
    what: &'static str,
) -> io::Result<String> {
    String::from_utf8(read_within(path, max_bytes, what)?)
        .map_err(|e| io::Error::new(io::ErrorKind::InvalidData, e))
}

/// The lines of a reader, without their `\n` or `\r\n`, each refused past
/// `max_bytes` (`what` names the kind of line in the message).
pub(crate) fn lines_within<R: BufRead>(
    reader: R,
    max_bytes: u64,
    what: &'static str,
) -> LinesWithin<R> {
    LinesWithin {
        reader,
        max_bytes,
        what,
    }
}

/// The iterator of [`lines_within`].
#[derive(Debug)]
pub(crate) struct LinesWithin<R> {
    reader: R,
    max_bytes: u64,
    what: &'static str,
}

impl<R: BufRead> Iterator for LinesWithin<R> {
    type Item = io::Result<String>;

    fn next(&mut self) -> Option<io::Result<String>> {
        let mut line = String::new();
        let limit = self.max_bytes.saturating_add(1);
        match (&mut self.reader).take(limit).read_line(&mut line) {
            Ok(0) => None,
            Ok(_) => {
                let content = line.strip_suffix('\n').unwrap_or(&line);
                let content = content.strip_suffix('\r').unwrap_or(content);
                // Cut at the limit before its end of line: longer.
                if !line.ends_with('\n') && line.len() as u64 == limit {
                    return Some(Err(io::Error::new(
                        io::ErrorKind::FileTooLarge,
                        InputTooLarge {
                            what: self.what,
                            max_bytes: self.max_bytes,
                        },
                    )));
                }
                Some(Ok(content.to_string()))
            }
            Err(e) => Some(Err(e)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_past_its_bound_is_refused_after_one_byte_more() {
        let dir = std::env::temp_dir().join(format!("loopy-bounded-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("f.txt");
        std::fs::write(&p, "0123456789").unwrap();
        assert_eq!(
            read_to_string_within(&p, 10, "a test file").unwrap(),
            "0123456789"
        );
        let e = read_to_string_within(&p, 9, "a test file").unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::FileTooLarge);
        assert_eq!(
            e.to_string(),
            "too large for a test file: its size in bytes must be a whole number from 0 to 9"
        );
        // An endless file stops at the bound too.
        let zero = Path::new("/dev/zero");
        if zero.exists() {
            assert!(read_within(zero, 1000, "a test file").is_err());
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_line_past_its_bound_is_refused() {
        let text = "abc\r\n12345\nxy";
        let lines: Vec<_> = lines_within(text.as_bytes(), 5, "a line").collect();
        let lines: Vec<String> = lines.into_iter().map(Result::unwrap).collect();
        assert_eq!(lines, ["abc", "12345", "xy"]);
        let mut long = lines_within("abc\n123456\n".as_bytes(), 5, "a line");
        assert_eq!(long.next().unwrap().unwrap(), "abc");
        let e = long.next().unwrap().unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::FileTooLarge);
        let zero = Path::new("/dev/zero");
        if zero.exists() {
            let f = io::BufReader::new(File::open(zero).unwrap());
            assert!(lines_within(f, 1000, "a line").next().unwrap().is_err());
        }
    }
}
