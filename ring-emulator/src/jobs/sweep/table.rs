//! The results table of a sweep: one row per run, its varied values, its
//! error if it failed, and every number and name of its `summary.json`
//! (nested keys joined by `.`, e.g. `params.beta`; lists left out; a key
//! that a varied column already names is not repeated), in the same text
//! as the JSON. `real_time_factor` is left out: it measures the
//! machine, not the run, and would make two sweeps of one spec differ.
//!
//! Written as `results.csv` (RFC 4180 quoting) and `results.parquet`
//! (Arrow types: Int64 for columns of whole numbers, Float64 for other
//! numbers, Boolean, Utf8; empty cells are nulls).

use std::path::Path;
use std::sync::Arc;

use arrow_array::builder::{BooleanBuilder, Float64Builder, Int64Builder, StringBuilder};
use arrow_array::{ArrayRef, RecordBatch};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use serde_json::Value;

use super::{SweepError, SweepRun};

/// Summary keys the table leaves out (see the module's doc).
pub const LEFT_OUT: [&str; 1] = ["real_time_factor"];

/// One run's entry.
pub struct Record<'a> {
    /// The run.
    pub run: &'a SweepRun,
    /// Why it failed.
    pub error: Option<String>,
    /// Its `summary.json`, if it finished.
    pub summary: Option<Value>,
}

/// The table: column names and cells (JSON scalars, `Null` for empty).
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// The column names.
    pub columns: Vec<String>,
    /// The rows, each as long as `columns`.
    pub rows: Vec<Vec<Value>>,
}

/// The scalar leaves of `v` under `prefix`, in the JSON's key order.
fn leaves(prefix: &str, v: &Value, out: &mut Vec<(String, Value)>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                if prefix.is_empty() && LEFT_OUT.contains(&k.as_str()) {
                    continue;
                }
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                leaves(&key, x, out);
            }
        }
        Value::Array(_) => {}
        scalar => out.push((prefix.to_string(), scalar.clone())),
    }
}

impl Table {
    /// The table of `records`, with the `varied` keys' columns first.
    pub fn build(varied: &[String], records: &[Record<'_>]) -> Table {
        let mut columns: Vec<String> = vec!["run".to_string()];
        columns.extend(varied.iter().cloned());
        columns.push("error".to_string());
        let fixed = columns.len();
        let per_run: Vec<Vec<(String, Value)>> = records
            .iter()
            .map(|r| {
                let mut out = Vec::new();
                if let Some(s) = &r.summary {
                    leaves("", s, &mut out);
                }
                out
            })
            .collect();
        // A summary key the fixed columns already name (`cells`, `seconds`,
        // `mode`, `preset` when varied) holds the run's own value: not
        // repeated, so that every column name is unique.
        for (k, _) in per_run.iter().flatten() {
            if !columns.contains(k) {
                columns.push(k.clone());
            }
        }
        let rows = records
            .iter()
            .zip(&per_run)
            .map(|(r, summary)| {
                let mut row = vec![Value::Null; columns.len()];
                row[0] = Value::String(r.run.id.clone());
                for (k, v) in &r.run.varied {
                    if let Some(i) = columns[..fixed].iter().position(|c| c == k) {
                        row[i] = v.clone();
                    }
                }
                if let Some(e) = &r.error {
                    row[fixed - 1] = Value::String(e.clone());
                }
                for (k, v) in summary {
                    if let Some(i) = columns[fixed..].iter().position(|c| c == k) {
                        row[fixed + i] = v.clone();
                    }
                }
                row
            })
            .collect();
        Table { columns, rows }
    }

    /// `results.csv`: a header, then one line per run.
    pub fn to_csv(&self) -> String {
        let mut s = String::new();
        let line = |cells: Vec<String>, s: &mut String| {
            s.push_str(&cells.join(","));
            s.push('\n');
        };
        line(self.columns.iter().map(|c| quote(c)).collect(), &mut s);
        for row in &self.rows {
            line(row.iter().map(|v| quote(&cell_text(v))).collect(), &mut s);
        }
        s
    }

    /// Writes `results.parquet` to `path`.
    pub fn write_parquet(&self, path: &Path) -> Result<(), SweepError> {
        let mut fields = Vec::with_capacity(self.columns.len());
        let mut arrays: Vec<ArrayRef> = Vec::with_capacity(self.columns.len());
        for (i, name) in self.columns.iter().enumerate() {
            let cells: Vec<&Value> = self.rows.iter().map(|r| &r[i]).collect();
            let (ty, array) = column(&cells);
            fields.push(Field::new(name, ty, true));
            arrays.push(array);
        }
        let schema = Arc::new(Schema::new(fields));
        let batch = RecordBatch::try_new(schema.clone(), arrays).map_err(SweepError::Arrow)?;
        let file = std::fs::File::create(path).map_err(super::io("create", path))?;
        let mut w = ArrowWriter::try_new(file, schema, None).map_err(SweepError::Parquet)?;
        w.write(&batch).map_err(SweepError::Parquet)?;
        w.close().map_err(SweepError::Parquet)?;
        Ok(())
    }
}

/// A cell's text: JSON's for numbers, the text itself for strings.
pub fn cell_text(v: &Value) -> String {
    match v {
        Value::Null => String::new(),
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// RFC 4180: quoted when it holds a comma, a quote or a line break.
fn quote(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The Arrow column of `cells`, typed by what they hold.
fn column(cells: &[&Value]) -> (DataType, ArrayRef) {
    let present = || cells.iter().filter(|v| !v.is_null());
    if present().all(|v| v.is_i64()) && present().next().is_some() {
        let mut b = Int64Builder::new();
        cells.iter().for_each(|v| b.append_option(v.as_i64()));
        (DataType::Int64, Arc::new(b.finish()))
    } else if present().all(|v| v.is_number()) && present().next().is_some() {
        let mut b = Float64Builder::new();
        cells.iter().for_each(|v| b.append_option(v.as_f64()));
        (DataType::Float64, Arc::new(b.finish()))
    } else if present().all(|v| v.is_boolean()) && present().next().is_some() {
        let mut b = BooleanBuilder::new();
        cells.iter().for_each(|v| b.append_option(v.as_bool()));
        (DataType::Boolean, Arc::new(b.finish()))
    } else {
        let mut b = StringBuilder::new();
        for v in cells {
            match v {
                Value::Null => b.append_null(),
                v => b.append_value(cell_text(v)),
            }
        }
        (DataType::Utf8, Arc::new(b.finish()))
    }
}
