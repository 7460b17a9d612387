//! `goals.csv`: what the body was told, one row per body step.
//!
//! Format: the header `t,goal0,...,goal{N-1},on0,...,on{N-1}`, then one line
//! per body step. `t` is robot time in seconds at the end of the step;
//! `goal{i}` is servo i's goal in radians (0 = straight, counter-clockwise
//! positive), after the servo's tick quantisation; `on{i}` is 1 when its
//! torque is enabled, 0 when it is limp. Numbers are the shortest form that
//! reads back to the same `f64`, so a schedule replays exactly. Lines end
//! with `\n`.
//!
//! The reader streams (constant memory) and checks each value: the header,
//! 3 to [`CELLS_MAX`] cells, finite times that increase, goals within
//! +-[`MAX_GOAL_RAD`] (the servo's range), `on` 0 or 1. Each error names the
//! line, the column and the bound.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{self, BufReader, Write};
use std::path::{Path, PathBuf};

use cell_firmware::params::CELLS_MAX;

use super::budget::{check_rows, Remedy, TooLarge};
use super::error::OutputError;
use crate::bounded::{lines_within, LinesWithin};

/// Longest line of a goals file read, bytes: a written row of the most
/// cells is about 7 kB ([`goals_row_bytes`]); a goal log may pad it.
pub(crate) const MAX_LINE_BYTES: u64 = 65_536;

/// The largest goal magnitude, rad: a Dynamixel position covers one turn.
pub const MAX_GOAL_RAD: f64 = core::f64::consts::PI;

/// Bytes of one `goals.csv` row at most: `t` and each goal in at most 26
/// bytes with its separator (Rust's `{:?}` form of an `f64`: at most 17
/// digits, a sign, a point and a 5-byte exponent), each `on` 2. So the
/// estimate of [`check_goals`] is an upper bound.
pub(crate) fn goals_row_bytes(cells: usize) -> u64 {
    26 * (1 + cells as u64) + 2 * cells as u64
}

/// The header line (with `\n`) for `cells` cells.
pub(crate) fn goals_header(cells: usize) -> String {
    let mut h = String::from("t");
    for i in 0..cells {
        let _ = write!(h, ",goal{i}");
    }
    for i in 0..cells {
        let _ = write!(h, ",on{i}");
    }
    h.push('\n');
    h
}

/// Streams body steps to `goals.csv` (one reused line buffer).
pub struct GoalsWriter<W: Write> {
    out: W,
    cells: usize,
    line: String,
    rows: u64,
}

impl<W: Write> GoalsWriter<W> {
    /// Wraps `out` and writes the header for `cells` cells.
    pub fn new(mut out: W, cells: usize) -> io::Result<Self> {
        out.write_all(goals_header(cells).as_bytes())?;
        Ok(GoalsWriter {
            out,
            cells,
            line: String::with_capacity(goals_row_bytes(cells) as usize),
            rows: 0,
        })
    }

    /// Appends one step: time `t` (s), the goals (rad) and the torque flags.
    /// Both slices must have one entry per cell, else `InvalidInput`.
    pub fn push(&mut self, t: f64, goals: &[f64], on: &[bool]) -> io::Result<()> {
        if goals.len() != self.cells || on.len() != self.cells {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "goals row has {} goals and {} flags, expected {} of each",
                    goals.len(),
                    on.len(),
                    self.cells
                ),
            ));
        }
        self.line.clear();
        // `{:?}` is the shortest round-trip form, with an exponent for tiny
        // and huge values, so a row has a bounded length.
        let _ = write!(self.line, "{t:?}");
        for g in goals {
            let _ = write!(self.line, ",{g:?}");
        }
        for &e in on {
            self.line.push_str(if e { ",1" } else { ",0" });
        }
        self.line.push('\n');
        self.out.write_all(self.line.as_bytes())?;
        self.rows += 1;
        Ok(())
    }

    /// Rows written so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Flushes and returns the inner writer (dropping a `BufWriter` hides
    /// write errors).
    pub fn finish(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

/// One row of a goals file, as read.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GoalRow {
    /// The 1-based line it came from.
    pub line: usize,
    /// Robot time at the end of the step, s.
    pub t: f64,
    /// Goal per servo, rad.
    pub goals: Vec<f64>,
    /// Torque enabled per servo.
    pub on: Vec<bool>,
}

/// Reads a goals file row by row, checking every value.
pub struct GoalsReader {
    path: PathBuf,
    lines: LinesWithin<BufReader<File>>,
    line: usize,
    cells: usize,
    prev_t: f64,
}

impl GoalsReader {
    /// Opens `path` and checks its header.
    pub fn open(path: impl AsRef<Path>) -> Result<GoalsReader, OutputError> {
        let path = path.as_ref().to_path_buf();
        let f = File::open(&path).map_err(|e| OutputError::io("open", &path, e))?;
        let mut lines = lines_within(BufReader::new(f), MAX_LINE_BYTES, "a goals.csv line");
        let head = match lines.next() {
            Some(l) => l.map_err(|e| OutputError::io("read", &path, e))?,
            None => {
                return Err(format_error(
                    &path,
                    1,
                    "empty file, expected the goals header t,goal0,...,on0,...".into(),
                ))
            }
        };
        let head = head.trim_end();
        let fields = head.split(',').count();
        // t, then as many goals as flags.
        let cells = fields.saturating_sub(1) / 2;
        if fields < 7 || fields % 2 == 0 || !(3..=CELLS_MAX as usize).contains(&cells) {
            return Err(format_error(
                &path,
                1,
                format!(
                    "not a goals header ({fields} columns): expected t,goal0..goal{{N-1}},on0..on{{N-1}} \
                     for 3 to {CELLS_MAX} cells"
                ),
            ));
        }
        if head != goals_header(cells).trim_end() {
            return Err(format_error(
                &path,
                1,
                format!(
                    "header columns must be t,goal0..goal{},on0..on{} in order",
                    cells - 1,
                    cells - 1
                ),
            ));
        }
        Ok(GoalsReader {
            path,
            lines,
            line: 1,
            cells,
            prev_t: 0.0,
        })
    }

    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.cells
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Reads the next row into `row`; false at the end of the file. Blank
    /// lines are skipped.
    pub fn next_row(&mut self, row: &mut GoalRow) -> Result<bool, OutputError> {
        let text = loop {
            let Some(l) = self.lines.next() else {
                return Ok(false);
            };
            self.line += 1;
            let l = l.map_err(|e| OutputError::io("read", &self.path, e))?;
            if !l.trim().is_empty() {
                break l;
            }
        };
        let n = self.cells;
        let line = self.line;
        let err = |message: String| format_error(&self.path, line, message);
        row.line = line;
        row.goals.clear();
        row.on.clear();
        let fields: Vec<&str> = text.trim_end().split(',').collect();
        if fields.len() != 1 + 2 * n {
            return Err(err(format!(
                "{} fields, expected {} as in the header (a truncated file or a broken row)",
                fields.len(),
                1 + 2 * n
            )));
        }
        let number = |col: &str, f: &str| -> Result<f64, OutputError> {
            let v: f64 = f
                .trim()
                .parse()
                .map_err(|_| err(format!("{col}: {f:?} is not a number")))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(err(format!("{col}: {v} is not finite")))
            }
        };
        let t = number("t", fields[0])?;
        // t is finite here, so this comparison has no NaN case.
        if t <= self.prev_t {
            return Err(err(format!(
                "t = {t} s, expected more than {} s (time starts after 0 and increases row by row)",
                self.prev_t
            )));
        }
        self.prev_t = t;
        row.t = t;
        for (i, f) in fields[1..=n].iter().enumerate() {
            let g = number(&format!("goal{i}"), f)?;
            if g.abs() > MAX_GOAL_RAD {
                return Err(err(format!(
                    "goal{i} = {g} rad, outside -pi..pi (a servo goal is a position within one turn)"
                )));
            }
            row.goals.push(g);
        }
        for (i, f) in fields[1 + n..].iter().enumerate() {
            row.on.push(match f.trim() {
                "1" => true,
                "0" => false,
                other => {
                    return Err(err(format!(
                        "on{i}: {other:?}, expected 1 (torque on) or 0 (limp)"
                    )))
                }
            });
        }
        Ok(true)
    }
}

fn format_error(path: &Path, line: usize, message: String) -> OutputError {
    OutputError::Format {
        path: path.to_path_buf(),
        line,
        message,
    }
}

/// Checks a `goals.csv` of `cells` cells with `rows` rows (one per body
/// step) against `limit` bytes. Its row estimate is an upper bound
/// ([`goals_row_bytes`]).
pub(crate) fn check_goals(cells: usize, rows: u64, limit: u64) -> Result<u64, TooLarge> {
    let header = goals_header(cells).len() as u64;
    let row = goals_row_bytes(cells);
    check_rows("goals.csv", header, rows, row, limit, Remedy::Shorter)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(name: &str, text: &str) -> PathBuf {
        let p = std::env::temp_dir().join(format!("loopy-goals-{}-{name}.csv", std::process::id()));
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn rows_round_trip_exactly() {
        let goals = [0.1745329251994329, -1.0e-17, std::f64::consts::PI];
        let mut w = GoalsWriter::new(Vec::new(), 3).unwrap();
        w.push(0.01, &goals, &[true, false, true]).unwrap();
        w.push(0.020000000000000004, &goals, &[true; 3]).unwrap();
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        assert!(
            text.starts_with("t,goal0,goal1,goal2,on0,on1,on2\n0.01,0.1745329251994329,-1e-17,")
        );
        let p = write("round-trip", &text);
        let mut r = GoalsReader::open(&p).unwrap();
        let mut row = GoalRow::default();
        assert!(r.next_row(&mut row).unwrap());
        assert_eq!((row.line, row.t), (2, 0.01));
        assert_eq!(row.goals, goals);
        assert_eq!(row.on, [true, false, true]);
        assert!(r.next_row(&mut row).unwrap());
        assert_eq!(row.t, 0.020000000000000004);
        assert!(!r.next_row(&mut row).unwrap());
        assert!(text
            .lines()
            .skip(1)
            .all(|l| (l.len() as u64) < goals_row_bytes(3)));
        let _ = std::fs::remove_file(p);
    }

    #[test]
    fn every_bad_value_names_its_line_and_bound() {
        let head = "t,goal0,goal1,goal2,on0,on1,on2\n";
        let cases = [
            ("", ":1: empty file"),
            ("t,goal0,on0\n", ":1: not a goals header (3 columns)"),
            (
                "t,goal0,goal2,goal1,on0,on1,on2\n",
                ":1: header columns must be",
            ),
            ("0.01,0,0,0,1,1\n", ":2: 6 fields, expected 7"),
            ("0.01,0,x,0,1,1,1\n", ":2: goal1: \"x\" is not a number"),
            ("0.01,0,NaN,0,1,1,1\n", ":2: goal1: NaN is not finite"),
            (
                "0.01,0,0,3.2,1,1,1\n",
                ":2: goal2 = 3.2 rad, outside -pi..pi",
            ),
            (
                "0.01,0,0,0,1,2,1\n",
                ":2: on1: \"2\", expected 1 (torque on) or 0 (limp)",
            ),
            ("0,0,0,0,1,1,1\n", ":2: t = 0 s, expected more than 0 s"),
            (
                "0.02,0,0,0,1,1,1\n\n0.01,0,0,0,1,1,1\n",
                ":4: t = 0.01 s, expected more than 0.02 s",
            ),
        ];
        for (i, (body, want)) in cases.iter().enumerate() {
            let text = if i < 3 {
                body.to_string()
            } else {
                format!("{head}{body}")
            };
            let p = write(&format!("bad{i}"), &text);
            let got = GoalsReader::open(&p).and_then(|mut r| {
                let mut row = GoalRow::default();
                while r.next_row(&mut row)? {}
                Ok(())
            });
            let msg = got.expect_err(want).to_string();
            assert!(msg.contains(want), "{msg:?} should contain {want:?}");
            let _ = std::fs::remove_file(p);
        }
    }
}
