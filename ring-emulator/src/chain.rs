//! An error with its causes, as one line: each error's own message, then
//! its [`source`](std::error::Error::source)'s, joined with ": ".

use std::error::Error;
use std::fmt;

/// Displays an error and every cause below it, e.g. `reading capture.c3d:
/// marker 'm3': 41 frames missing (at most 10)`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Chain<'a>(pub &'a (dyn Error + 'static));

impl fmt::Display for Chain<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)?;
        let mut cause = self.0.source();
        while let Some(e) = cause {
            write!(f, ": {e}")?;
            cause = e.source();
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::Chain;

    #[derive(Debug, thiserror::Error)]
    #[error("reading {file}")]
    struct Outer {
        file: &'static str,
        #[source]
        inner: Inner,
    }

    #[derive(Debug, thiserror::Error)]
    #[error("41 frames missing")]
    struct Inner;

    #[test]
    fn joins_every_cause() {
        let e = Outer {
            file: "capture.c3d",
            inner: Inner,
        };
        assert_eq!(
            Chain(&e).to_string(),
            "reading capture.c3d: 41 frames missing"
        );
    }
}
