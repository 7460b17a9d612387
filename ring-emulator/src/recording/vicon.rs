//! Vicon Nexus CSV export, Trajectories section.
//!
//! Layout (Nexus writes sections such as Devices, Joints, Model Outputs,
//! Trajectories, each ended by a blank line; only Trajectories is read):
//!
//! ```text
//! Trajectories
//! 100                                   frame rate, Hz
//! ,,Loopy:C00,,,Loopy:C01,,,            one name over each marker's X column
//! Frame,Sub Frame,X,Y,Z,X,Y,Z           component row
//! ,,mm,mm,mm,mm,mm,mm                   units row
//! 1,0,-391.888,-618.001,45.2,,,         data; an occluded marker is empty
//! ```
//!
//! Accepted variants: no `Sub Frame` column, `\r\n` line endings, a UTF-8
//! byte-order mark, trailing separators, `;` or tab as the separator (seen
//! right after `Frame`), extra components per marker (`X'`, `X''`, ...: only
//! X, Y, Z are read), other sections before or after. Lines are split by hand:
//! Nexus never quotes, and sections end at blank lines, which CSV readers skip.

use super::error::{ErrorKind, HeaderProblem, Position};
use super::raw::Raw;
use super::types::{Format, LengthUnit};

const SECTION: &str = "Trajectories";

/// A marker's columns in the data rows.
struct Columns {
    name: String,
    xyz: [usize; 3],
}

/// The section's header as parsed: separator, columns, markers, units.
struct Header {
    sep: char,
    width: usize,
    has_sub: bool,
    frame_rate_hz: f64,
    markers: Vec<Columns>,
    units: LengthUnit,
}

/// A numbered line of the file.
type Line<'a> = (usize, &'a str);

/// One row's points, by marker (`None` where occluded).
type Points = Vec<Option<[f64; 3]>>;

/// Parses a Nexus "Trajectories" export.
pub(super) fn parse(text: &str) -> Result<Raw, ErrorKind> {
    let text = crate::output::strip_bom(text);
    // A final line end does not start another line.
    let text = text.strip_suffix('\n').unwrap_or(text);
    let mut lines = text
        .split('\n')
        .map(|l| l.strip_suffix('\r').unwrap_or(l))
        .enumerate()
        .map(|(i, l)| (i + 1, l));
    let mut last_line = 0;
    let mut found = false;
    for (n, line) in lines.by_ref() {
        last_line = n;
        if first_field(line) == SECTION {
            found = true;
            break;
        }
    }
    if !found {
        return Err(ErrorKind::UnknownFormat {
            found: "a text file without a Trajectories section".into(),
        });
    }
    let mut next = |expected: &'static str| match lines.next() {
        Some(l) => {
            last_line = l.0;
            Ok(l)
        }
        None => Err(ErrorKind::TruncatedHeader {
            at: Position::Line(last_line + 1),
            expected,
        }),
    };
    let rate = next("frame rate")?;
    let names = next("marker name")?;
    let comps = next("Frame,Sub Frame,X,Y,Z")?;
    let units = next("units")?;
    let header = parse_header(rate, names, comps, units)?;
    let mut points = Vec::new();
    let mut first_frame = None;
    for (no, line) in lines {
        match parse_row(&header, no, line, first_frame, points.len())? {
            Some((frame, row)) => {
                first_frame.get_or_insert(frame);
                points.push(row);
            }
            None => break, // the blank line that ends the section
        }
    }
    let Some(first_frame) = first_frame else {
        return Err(ErrorKind::NoFrames);
    };
    let times_s = (0..points.len())
        .map(|i| (first_frame - 1 + i as i64) as f64 / header.frame_rate_hz)
        .collect();
    let labels: Vec<String> = header.markers.into_iter().map(|m| m.name).collect();
    Ok(Raw {
        format: Format::ViconCsv,
        skip_by_default: labels.iter().map(|l| is_unlabelled(l)).collect(),
        labels,
        frame_rate_hz: header.frame_rate_hz,
        first_frame,
        times_s,
        units: header.units,
        declared_up: None,
        planar: false,
        points,
    })
}

/// The four header rows: frame rate, marker names, components, units.
fn parse_header(
    (rate_no, rate_line): Line<'_>,
    (names_no, names_line): Line<'_>,
    (comp_no, comp_line): Line<'_>,
    units: Line<'_>,
) -> Result<Header, ErrorKind> {
    let comp_at = Position::Line(comp_no);
    let Some(after) = comp_line.trim_start().strip_prefix("Frame") else {
        return Err(ErrorKind::Header {
            at: comp_at,
            problem: HeaderProblem::NotFrameRow {
                found: snippet(comp_line),
            },
        });
    };
    let sep = match after.chars().next() {
        Some(c @ (',' | ';' | '\t')) => c,
        _ => {
            return Err(ErrorKind::Header {
                at: comp_at,
                problem: HeaderProblem::NoSeparator,
            })
        }
    };
    let comps: Vec<&str> = comp_line.split(sep).map(str::trim).collect();
    let width = comps
        .iter()
        .rposition(|c| !c.is_empty())
        .map_or(0, |i| i + 1);
    let has_sub = comps.get(1) == Some(&"Sub Frame");
    let rate_field = rate_line.split(sep).next().unwrap_or("").trim();
    let frame_rate_hz = match rate_field.parse::<f64>() {
        Ok(r) if r.is_finite() && r > 0.0 => r,
        _ => {
            return Err(ErrorKind::FrameRate {
                at: Position::Line(rate_no),
                found: rate_field.to_string(),
            })
        }
    };
    let names: Vec<&str> = names_line.split(sep).map(str::trim).collect();
    let first_col = if has_sub { 2 } else { 1 };
    let markers = marker_columns(&names, names_no, &comps, comp_at, first_col, width)?;
    let units = marker_units(&markers, units, sep)?;
    Ok(Header {
        sep,
        width,
        has_sub,
        frame_rate_hz,
        markers,
        units,
    })
}

/// Each marker's X, Y and Z columns: a name over its first column, the
/// components below it.
fn marker_columns(
    names: &[&str],
    names_no: usize,
    comps: &[&str],
    comp_at: Position,
    first_col: usize,
    width: usize,
) -> Result<Vec<Columns>, ErrorKind> {
    let starts: Vec<usize> = (first_col..names.len().min(width))
        .filter(|&i| !names[i].is_empty())
        .collect();
    if starts.is_empty() {
        return Err(ErrorKind::Header {
            at: Position::Line(names_no),
            problem: HeaderProblem::NoMarkers,
        });
    }
    let mut markers = Vec::with_capacity(starts.len());
    for (k, &start) in starts.iter().enumerate() {
        let end = starts.get(k + 1).copied().unwrap_or(width);
        let name = names[start].to_string();
        let mut xyz = [0; 3];
        for (a, axis) in ['X', 'Y', 'Z'].into_iter().enumerate() {
            let want = axis.to_string();
            let found: Vec<usize> = (start..end).filter(|&i| comps[i] == want).collect();
            if found.len() != 1 {
                return Err(ErrorKind::Header {
                    at: comp_at,
                    problem: HeaderProblem::Component {
                        marker: name,
                        axis,
                        count: found.len(),
                    },
                });
            }
            xyz[a] = found[0];
        }
        markers.push(Columns { name, xyz });
    }
    Ok(markers)
}

/// The one length unit of every marker column.
fn marker_units(
    markers: &[Columns],
    (units_no, units_line): Line<'_>,
    sep: char,
) -> Result<LengthUnit, ErrorKind> {
    let unit_fields: Vec<&str> = units_line.split(sep).map(str::trim).collect();
    let units_at = Position::Line(units_no);
    let unit_of = |c: usize| unit_fields.get(c).copied().unwrap_or("");
    let first_unit = unit_of(markers[0].xyz[0]);
    let units = LengthUnit::parse(first_unit).ok_or_else(|| ErrorKind::Units {
        at: units_at,
        found: first_unit.to_string(),
    })?;
    for m in markers {
        for &c in &m.xyz {
            let u = unit_of(c);
            if LengthUnit::parse(u) != Some(units) {
                return Err(if LengthUnit::parse(u).is_none() {
                    ErrorKind::Units {
                        at: units_at,
                        found: u.to_string(),
                    }
                } else {
                    ErrorKind::MixedUnits {
                        at: units_at,
                        marker: m.name.clone(),
                        found: u.to_string(),
                        first: first_unit.to_string(),
                    }
                });
            }
        }
    }
    Ok(units)
}

/// One data row: its frame number and each marker's point (`None` where
/// occluded); `None` for the blank line that ends the section. `done` rows
/// came before, from `first_frame` on.
fn parse_row(
    h: &Header,
    no: usize,
    line: &str,
    first_frame: Option<i64>,
    done: usize,
) -> Result<Option<(i64, Points)>, ErrorKind> {
    let at = Position::Line(no);
    let fields: Vec<&str> = line.split(h.sep).map(str::trim).collect();
    if fields.iter().all(|f| f.is_empty()) {
        return Ok(None);
    }
    let used = fields
        .iter()
        .rposition(|f| !f.is_empty())
        .map_or(0, |i| i + 1);
    if fields.len() < h.width || used > h.width {
        return Err(ErrorKind::RowLength {
            at,
            fields: if used > h.width { used } else { fields.len() },
            expected: h.width,
        });
    }
    let int = |c: usize, what: &str| {
        fields[c].parse::<i64>().map_err(|_| ErrorKind::NotANumber {
            at,
            column: c + 1,
            what: what.to_string(),
            field: fields[c].to_string(),
        })
    };
    let frame = int(0, "Frame")?;
    let expected = first_frame.map_or(frame, |f0| f0 + done as i64);
    if frame != expected {
        return Err(ErrorKind::FrameNumber {
            at,
            found: frame,
            expected,
        });
    }
    if h.has_sub {
        let sub = int(1, "Sub Frame")?;
        if sub != 0 {
            return Err(ErrorKind::SubFrame { at, found: sub });
        }
    }
    let mut row = Vec::with_capacity(h.markers.len());
    for m in &h.markers {
        row.push(parse_point(m, &fields, at)?);
    }
    Ok(Some((frame, row)))
}

/// One marker's point of a row; `None` if all three fields are empty.
fn parse_point(m: &Columns, fields: &[&str], at: Position) -> Result<Option<[f64; 3]>, ErrorKind> {
    let f = m.xyz.map(|c| fields[c]);
    if f.iter().all(|s| s.is_empty()) {
        return Ok(None);
    }
    if f.iter().any(|s| s.is_empty()) {
        return Err(ErrorKind::PartialPoint {
            at,
            marker: m.name.clone(),
        });
    }
    let mut p = [0.0; 3];
    for a in 0..3 {
        let what = format!("{} {}", m.name, ['X', 'Y', 'Z'][a]);
        let v: f64 = f[a].parse().map_err(|_| ErrorKind::NotANumber {
            at,
            column: m.xyz[a] + 1,
            what: what.clone(),
            field: f[a].to_string(),
        })?;
        if !v.is_finite() {
            return Err(ErrorKind::NotFinite { at, what, value: v });
        }
        p[a] = v;
    }
    Ok(Some(p))
}

/// True if `text` has a line whose first field is `Trajectories`.
pub(super) fn looks_like(text: &str) -> bool {
    text.lines().any(|l| first_field(l) == SECTION)
}

/// Vicon names unlabelled trajectories `*0`, `*1`, ...
pub(super) fn is_unlabelled(name: &str) -> bool {
    let bare = name.rsplit(':').next().unwrap_or(name);
    bare.is_empty() || bare.starts_with('*')
}

fn first_field(line: &str) -> &str {
    line.split([',', ';', '\t']).next().unwrap_or("").trim()
}

fn snippet(line: &str) -> String {
    line.chars().take(40).collect()
}
