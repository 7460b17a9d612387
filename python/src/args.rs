//! Python values to `loopy`'s flags: each keyword becomes the flag's text,
//! so the command line's own parsers check it and word its errors. A value
//! of the wrong Python type is a `TypeError` before any parsing.

use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString};

/// A command line being built from keywords.
#[derive(Default)]
pub struct Argv(pub Vec<String>);

fn type_error(flag: &str, want: &str, value: &Bound<'_, PyAny>) -> PyErr {
    let got = value
        .get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".to_string());
    let shown = value
        .repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| "?".to_string());
    PyTypeError::new_err(format!(
        "invalid value {shown} for '{flag}': expected {want}, got {got}"
    ))
}

/// An int's text (a bool is refused: `True` is no cell count).
fn int_text(flag: &str, v: &Bound<'_, PyAny>) -> PyResult<String> {
    if v.is_instance_of::<PyBool>() || !v.is_instance_of::<PyInt>() {
        return Err(type_error(flag, "an int", v));
    }
    Ok(v.str()?.to_string())
}

/// A real number's text: an int as written, a float in the shortest form
/// that reads back to the same `f64`.
fn real_text(flag: &str, v: &Bound<'_, PyAny>) -> PyResult<String> {
    if v.is_instance_of::<PyBool>() {
        return Err(type_error(flag, "a number", v));
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(v.str()?.to_string());
    }
    if v.is_instance_of::<PyFloat>() {
        let x: f64 = v.extract()?;
        return Ok(format!("{x}"));
    }
    Err(type_error(flag, "a number", v))
}

fn str_text(flag: &str, v: &Bound<'_, PyAny>) -> PyResult<String> {
    if !v.is_instance_of::<PyString>() {
        return Err(type_error(flag, "a str", v));
    }
    v.extract()
}

/// A path's text: a str or an `os.PathLike`.
fn path_text(flag: &str, v: &Bound<'_, PyAny>) -> PyResult<String> {
    let os = v.py().import("os")?;
    let fspath = os.getattr("fspath")?;
    let p = fspath
        .call1((v,))
        .map_err(|_| type_error(flag, "a str or os.PathLike", v))?;
    str_text(flag, &p)
}

/// The items of a list or tuple.
fn items<'py>(flag: &str, v: &Bound<'py, PyAny>) -> PyResult<Vec<Bound<'py, PyAny>>> {
    let is_seq =
        v.is_instance_of::<pyo3::types::PyList>() || v.is_instance_of::<pyo3::types::PyTuple>();
    if !is_seq {
        return Err(type_error(flag, "a list", v));
    }
    v.try_iter()?.collect()
}

impl Argv {
    fn push(&mut self, flag: &str, text: String) {
        self.0.push(flag.to_string());
        self.0.push(text);
    }

    /// `flag INT`, if given.
    pub fn int(&mut self, flag: &str, v: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        if let Some(v) = v.filter(|v| !v.is_none()) {
            let t = int_text(flag, v)?;
            self.push(flag, t);
        }
        Ok(())
    }

    /// `flag NUMBER`, if given.
    pub fn real(&mut self, flag: &str, v: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        if let Some(v) = v.filter(|v| !v.is_none()) {
            let t = real_text(flag, v)?;
            self.push(flag, t);
        }
        Ok(())
    }

    /// `flag TEXT`, if given.
    pub fn text(&mut self, flag: &str, v: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        if let Some(v) = v.filter(|v| !v.is_none()) {
            let t = str_text(flag, v)?;
            self.push(flag, t);
        }
        Ok(())
    }

    /// `flag TEXT`, `default` when not given.
    pub fn text_or(
        &mut self,
        flag: &str,
        v: Option<&Bound<'_, PyAny>>,
        default: &str,
    ) -> PyResult<()> {
        match v.filter(|v| !v.is_none()) {
            Some(v) => self.text(flag, Some(v)),
            None => {
                self.push(flag, default.to_string());
                Ok(())
            }
        }
    }

    /// `flag PATH`, if given.
    pub fn path(&mut self, flag: &str, v: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        if let Some(v) = v.filter(|v| !v.is_none()) {
            let t = path_text(flag, v)?;
            self.push(flag, t);
        }
        Ok(())
    }

    /// `flag ID,ID,...` from a list of ints, if given.
    pub fn ids(&mut self, flag: &str, v: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        if let Some(v) = v.filter(|v| !v.is_none()) {
            let ids = items(flag, v)?
                .iter()
                .map(|i| int_text(flag, i))
                .collect::<PyResult<Vec<_>>>()?;
            self.push(flag, ids.join(","));
        }
        Ok(())
    }

    /// `flag TEXT` once per item of a list of str, if given.
    pub fn each(&mut self, flag: &str, v: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        if let Some(v) = v.filter(|v| !v.is_none()) {
            for item in items(flag, v)? {
                let t = str_text(flag, &item)?;
                self.push(flag, t);
            }
        }
        Ok(())
    }

    /// `flag NAME,...` from a list of str, if given.
    pub fn names(&mut self, flag: &str, v: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        if let Some(v) = v.filter(|v| !v.is_none()) {
            let names = items(flag, v)?
                .iter()
                .map(|i| str_text(flag, i))
                .collect::<PyResult<Vec<_>>>()?;
            self.push(flag, names.join(","));
        }
        Ok(())
    }

    /// `--param KEY=VALUE` per entry of a dict of numbers, if given.
    pub fn params(&mut self, v: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        for o in overrides(v)? {
            self.push("--param", o);
        }
        Ok(())
    }
}

/// How a keyword's Python value becomes its flag's text.
#[derive(Clone, Copy)]
pub enum Kind {
    Int,
    Real,
    Text,
    Path,
    /// A list of ints, one flag `ID,ID,...`.
    Ids,
    /// A list of str, the flag once per item.
    Each,
    /// A dict of str to numbers, `--param KEY=VALUE` per entry.
    Params,
}

/// A keyword argument and the flag it stands for: each is declared here
/// once, and the stubs (`loopy/__init__.pyi`) document it.
pub struct Keyword {
    pub name: &'static str,
    pub flag: &'static str,
    pub kind: Kind,
}

const fn kw(name: &'static str, flag: &'static str, kind: Kind) -> Keyword {
    Keyword { name, flag, kind }
}

/// The keywords of `loopy.run` and `loopy.Ring`: how the ring is built.
pub const RING_KEYWORDS: &[Keyword] = &[
    kw("friction", "--friction", Kind::Text),
    kw("servo", "--servo", Kind::Text),
    kw("sync", "--sync", Kind::Text),
    kw("fail", "--fail", Kind::Ids),
    kw("faults", "--fault", Kind::Each),
    kw("faults_file", "--faults", Kind::Path),
    kw("seed", "--seed", Kind::Int),
    kw("params", "--param", Kind::Params),
    kw("bit_flip_rate", "--bit-flip-rate", Kind::Real),
    kw("drop_rate", "--drop-rate", Kind::Real),
    kw("world", "--world", Kind::Path),
];

/// The keywords of `loopy.run` alone: its outputs.
pub const RUN_KEYWORDS: &[Keyword] = &[
    kw("trace_every", "--trace-every", Kind::Real),
    kw("max_output_mb", "--max-output-mb", Kind::Real),
    kw("out", "--out", Kind::Path),
];

impl Argv {
    /// The flags of the keywords in `given`, in the tables' order; a key in
    /// none of `tables` is Python's own `TypeError` for `func`.
    pub fn keywords(
        &mut self,
        func: &str,
        given: Option<&Bound<'_, PyDict>>,
        tables: &[&[Keyword]],
    ) -> PyResult<()> {
        let Some(given) = given else {
            return Ok(());
        };
        for key in given.keys() {
            let key = key.str()?.to_string();
            if !tables.iter().flat_map(|t| t.iter()).any(|k| k.name == key) {
                return Err(PyTypeError::new_err(format!(
                    "{func}() got an unexpected keyword argument '{key}'"
                )));
            }
        }
        for k in tables.iter().flat_map(|t| t.iter()) {
            let value = given.get_item(k.name)?;
            let v = value.as_ref();
            match k.kind {
                Kind::Int => self.int(k.flag, v)?,
                Kind::Real => self.real(k.flag, v)?,
                Kind::Text => self.text(k.flag, v)?,
                Kind::Path => self.path(k.flag, v)?,
                Kind::Ids => self.ids(k.flag, v)?,
                Kind::Each => self.each(k.flag, v)?,
                Kind::Params => self.params(v)?,
            }
        }
        Ok(())
    }
}

/// `KEY=VALUE` per entry of a dict of str to numbers (`None`: none).
pub fn overrides(v: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<String>> {
    let Some(v) = v.filter(|v| !v.is_none()) else {
        return Ok(Vec::new());
    };
    let dict = v
        .cast::<PyDict>()
        .map_err(|_| type_error("--param", "a dict of str to numbers", v))?;
    let mut out = Vec::with_capacity(dict.len());
    for (key, value) in dict.iter() {
        let key = str_text("--param", &key)?;
        let value = real_text(&format!("--param {key}"), &value)?;
        out.push(format!("{key}={value}"));
    }
    Ok(out)
}
