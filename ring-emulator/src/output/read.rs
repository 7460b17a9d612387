//! Reading back the files a run wrote: bounded in size, with the errors
//! naming the file.

use std::path::Path;

use serde::de::DeserializeOwned;

use super::error::OutputError;

/// `path` as text, refused past `max_bytes` (`what` names the kind of file
/// in that error).
pub(crate) fn read_text(
    path: &Path,
    max_bytes: u64,
    what: &'static str,
) -> Result<String, OutputError> {
    crate::bounded::read_to_string_within(path, max_bytes, what)
        .map_err(|e| OutputError::io("read", path, e))
}

/// `path` as JSON, refused past `max_bytes` as [`read_text`] does.
pub(crate) fn read_json<T: DeserializeOwned>(
    path: &Path,
    max_bytes: u64,
    what: &'static str,
) -> Result<T, OutputError> {
    parse_json(path, &read_text(path, max_bytes, what)?)
}

/// `text`, read from `path`, as JSON.
pub(crate) fn parse_json<T: DeserializeOwned>(path: &Path, text: &str) -> Result<T, OutputError> {
    serde_json::from_str(text).map_err(|source| OutputError::Json {
        path: path.to_path_buf(),
        source,
    })
}
