//! The one error type of `recording`: the file, and what is wrong where.

use std::fmt;
use std::io;
use std::path::PathBuf;

use super::types::SignedAxis;

/// Reading a recording failed. `Display` gives `path: position: problem`.
#[derive(Debug)]
pub struct RecordingError {
    /// The file as it was given to [`read`](super::read).
    pub path: PathBuf,
    /// What is wrong, and where in the file.
    pub kind: ErrorKind,
}

impl fmt::Display for RecordingError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.kind)
    }
}

impl std::error::Error for RecordingError {
    // The kind is this error's own text; its cause (if any) is the source.
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        std::error::Error::source(&self.kind)
    }
}

/// A place in the input file, as the messages name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Position {
    /// A 1-based text line.
    Line(usize),
    /// A 1-based data row of a `trace.csv` (blank lines not counted).
    Row(usize),
    /// A 0-based byte offset.
    Byte(u64),
    /// A C3D parameter, e.g. `POINT:RATE`.
    Parameter(&'static str),
}

impl fmt::Display for Position {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Position::Line(n) => write!(f, "line {n}"),
            Position::Row(n) => write!(f, "data row {n}"),
            Position::Byte(n) => write!(f, "byte {n}"),
            Position::Parameter(p) => write!(f, "parameter {p}"),
        }
    }
}

/// What is wrong. Every message names the position and the bound it broke.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The file could not be read.
    #[error("cannot read")]
    Io(#[source] io::Error),

    /// The content matches none of the formats.
    #[error(
        "unknown format ({found}); expected a C3D file (byte 2 = 0x50), a Vicon Nexus CSV \
         with a Trajectories section, or a loopy trace.csv (header t,x0,y0,theta0,...)"
    )]
    UnknownFormat {
        /// What the content looks like instead, e.g. "an empty file".
        found: String,
    },

    /// `trace.csv` failed the emulator's own reader
    /// ([`read_trace`](crate::output::read_trace)).
    #[error("{at}: {message}")]
    Trace {
        /// Where in the file.
        at: Position,
        /// The reader's own message.
        message: String,
    },

    /// `trace.parquet` failed the emulator's own reader
    /// ([`read_parquet_trace`](crate::output::read_parquet_trace)).
    #[error("{message}")]
    TraceParquet {
        /// The reader's own message, with its causes.
        message: String,
    },

    /// The file ends inside the Trajectories header.
    #[error("{at}: the file ends inside the Trajectories header; expected the {expected} row")]
    TruncatedHeader {
        /// Where in the file.
        at: Position,
        /// The header row that is missing.
        expected: &'static str,
    },

    /// A header row of the Trajectories section is malformed.
    #[error("{at}: {problem}")]
    Header {
        /// Where in the file.
        at: Position,
        /// What is wrong with the row.
        problem: HeaderProblem,
    },

    /// A data row has the wrong number of fields.
    #[error(
        "{at}: {fields} fields, expected {expected} as in the header \
         (a truncated file or a broken row)"
    )]
    RowLength {
        /// Where in the file.
        at: Position,
        /// Fields in the row.
        fields: usize,
        /// Fields the header gives a row.
        expected: usize,
    },

    /// A field that must be a number is not.
    #[error("{at}, column {column} ({what}): {field:?} is not a number")]
    NotANumber {
        /// Where in the file.
        at: Position,
        /// The field's 1-based column.
        column: usize,
        /// What the column holds, e.g. `Frame` or `Loopy:C07 X`.
        what: String,
        /// The field as written.
        field: String,
    },

    /// A position is NaN or infinite.
    #[error("{at}, {what}: {value} is not finite; positions must be finite numbers")]
    NotFinite {
        /// Where in the file.
        at: Position,
        /// The coordinate, e.g. `x3` or `Loopy:C07 X`.
        what: String,
        /// The value read (NaN or infinite).
        value: f64,
    },

    /// A marker has some of X, Y, Z but not all.
    #[error(
        "{at}, marker {marker}: some of X, Y, Z are empty but not all; \
         an occluded marker leaves all three empty"
    )]
    PartialPoint {
        /// Where in the file.
        at: Position,
        /// The marker's name.
        marker: String,
    },

    /// Frame numbers must go up by exactly 1 from row to row.
    #[error(
        "{at}: frame {found}, expected {expected} (frame numbers must increase by 1; \
         a missing or repeated frame)"
    )]
    FrameNumber {
        /// Where in the file.
        at: Position,
        /// The row's frame number.
        found: i64,
        /// The previous row's frame number + 1.
        expected: i64,
    },

    /// Trajectories rows have sub frame 0.
    #[error("{at}: sub frame {found}, expected 0 (one Trajectories row per frame)")]
    SubFrame {
        /// Where in the file.
        at: Position,
        /// The row's sub frame.
        found: i64,
    },

    /// Time must increase, in equal steps, from sample to sample.
    #[error(
        "{at}: time step {step_s} s, expected {expected_s} s within 1 % \
         (time must increase in equal steps; a missing or repeated sample)"
    )]
    TimeStep {
        /// Where in the file.
        at: Position,
        /// Time from the previous sample, s.
        step_s: f64,
        /// The median step of the file, s.
        expected_s: f64,
    },

    /// The frame rate is absent, zero, negative or not a number.
    #[error("{at}: frame rate {found:?}; it must be a finite number of Hz > 0")]
    FrameRate {
        /// Where in the file.
        at: Position,
        /// The rate as written.
        found: String,
    },

    /// The length unit is not one this reader converts.
    #[error("{at}: unknown length unit {found:?}; expected mm, cm or m")]
    Units {
        /// Where in the file.
        at: Position,
        /// The unit as written.
        found: String,
    },

    /// Markers of one file use different units.
    #[error(
        "{at}: marker {marker} is in {found:?}, the first marker in {first:?}; expected one unit"
    )]
    MixedUnits {
        /// Where in the file.
        at: Position,
        /// The marker whose unit differs.
        marker: String,
        /// Its unit as written.
        found: String,
        /// The first marker's unit as written.
        first: String,
    },

    /// Not a single frame of data.
    #[error("no frames of data; at least 1 is needed")]
    NoFrames,

    /// Fewer markers than a ring needs.
    #[error("{found} markers selected, at least {min} needed (one per cell)")]
    TooFewMarkers {
        /// Markers selected.
        found: usize,
        /// Markers a ring needs ([`MIN_MARKERS`](super::MIN_MARKERS)).
        min: usize,
    },

    /// A marker named in [`ReadOptions::markers`](super::ReadOptions::markers)
    /// is not in the file.
    #[error("marker {name:?} is not in the file; it has {available}")]
    MarkerNotFound {
        /// The name as given.
        name: String,
        /// The markers the file has, as the message lists them.
        available: String,
    },

    /// A bare marker name matches markers of several subjects.
    #[error("marker {name:?} matches {matches:?}; name one as Subject:Marker")]
    AmbiguousMarker {
        /// The name as given.
        name: String,
        /// The full names it matches.
        matches: Vec<String>,
    },

    /// The same marker is selected twice.
    #[error("marker {name:?} is selected twice; each cell needs its own marker")]
    DuplicateMarker {
        /// The name as given.
        name: String,
    },

    /// A selected marker has no position in any frame.
    #[error("marker {marker} is missing in all {frames} frames")]
    MarkerNeverSeen {
        /// The marker's name.
        marker: String,
        /// Frames in the file.
        frames: usize,
    },

    /// Every frame has a marker in an uninterpolated gap.
    #[error(
        "no valid frame: each of the {frames} frames has a marker missing for more than \
         {max_gap_frames} frames or at an end of the recording"
    )]
    NoValidFrame {
        /// Frames in the file.
        frames: usize,
        /// The longest gap that is interpolated, frames.
        max_gap_frames: usize,
    },

    /// A C3D header field or parameter is out of its bounds (checked by
    /// `c3d_scan` before the file is handed to `c3dio`, whose parser would
    /// otherwise panic or over-allocate).
    #[error("C3D {at}: {field} is {}, {bound}", cell_firmware::Num(*.found))]
    C3dHeader {
        /// Where in the file.
        at: Position,
        /// What the field holds, e.g. "a group id".
        field: &'static str,
        /// The value read.
        found: f64,
        /// The bound it broke, as the message words it.
        bound: String,
    },

    /// A value is outside its entry of the bound table ([`super::bounds`]).
    #[error("{at}: {field} is {}, expected {bound} ({why})", cell_firmware::Num(*.value))]
    OutOfBound {
        /// Where the value was found, e.g. "the file".
        at: String,
        /// The quantity, with its unit, e.g. "frame rate, Hz".
        field: &'static str,
        /// The value found, in the unit of `field`.
        value: f64,
        /// The bound it broke.
        bound: cell_firmware::Bound<f64>,
        /// Why the bound is accepted, one line.
        why: &'static str,
    },

    /// Two markers have one name: the cells could not be told apart.
    #[error("marker {name:?} appears twice; expected a distinct name for every cell's marker")]
    DuplicateName {
        /// The name the two markers share.
        name: String,
    },

    /// Fewer whole frames in the C3D data section than its header declares.
    #[error(
        "C3D data holds {frames} whole frames, the header declares {declared} \
         (a truncated file, or POINT:FRAMES disagrees with the header)"
    )]
    C3dFrames {
        /// Whole frames in the data section.
        frames: usize,
        /// Frames the header declares.
        declared: usize,
    },

    /// POINT:LABELS has fewer labels than there are points.
    #[error("{at}: {labels} labels for {points} points; every point needs a label")]
    C3dLabels {
        /// Where in the file.
        at: Position,
        /// Labels in POINT:LABELS.
        labels: usize,
        /// Points the header declares.
        points: usize,
    },

    /// `c3dio` rejected the file.
    #[error("not a readable C3D file")]
    C3d(#[source] Box<c3dio::C3dParseError>),

    /// `c3dio` panicked on the file (caught); the file is corrupt.
    #[error("not a readable C3D file: the C3D parser failed on its content")]
    C3dPanicked,

    /// The floor plane could not be found or checked.
    #[error("floor plane: {0}")]
    Floor(FloorProblem),

    /// An option is out of its bounds.
    #[error("option {option} = {value}: {bound}")]
    InvalidOption {
        /// The option's name.
        option: &'static str,
        /// The value as given.
        value: String,
        /// The bound it broke, as the message words it.
        bound: &'static str,
    },
}

/// What is wrong with a header row of a Vicon CSV.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum HeaderProblem {
    /// The component row must start with `Frame`.
    #[error("expected the component row Frame,Sub Frame,X,Y,Z,... but found {found:?}")]
    NotFrameRow {
        /// The row as found.
        found: String,
    },
    /// Fields are separated by `,` (or `;` or a tab, as the component row
    /// shows right after `Frame`).
    #[error("no field separator after Frame (expected , or ; or a tab)")]
    NoSeparator,
    /// The marker-name row has no name.
    #[error("the marker-name row names no marker")]
    NoMarkers,
    /// A marker's columns lack X, Y or Z, or have one twice.
    #[error("marker {marker} has {count} {axis} columns, expected exactly 1")]
    Component {
        /// The marker's name.
        marker: String,
        /// The component, `X`, `Y` or `Z`.
        axis: char,
        /// Columns of that component the marker has.
        count: usize,
    },
}

/// Why the floor plane could not be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FloorProblem {
    /// The markers do not lie in a plane and the file declares no axis.
    #[error(
        "the markers do not lie in one plane (spread off the best plane is {flatness:.3} of \
         the smaller in-plane spread, at most {max} allowed) and the file declares no \
         vertical axis; give the up axis with --vertical"
    )]
    NotFlat {
        /// Spread off the best plane over the smaller in-plane spread.
        flatness: f64,
        /// The largest flatness accepted ([`MAX_FLATNESS`](super::MAX_FLATNESS)).
        max: f64,
    },
    /// All points on one line or one spot: no plane.
    #[error("the markers span no plane (all on one line or one spot)")]
    Degenerate,
    /// The fitted floor is tilted too far from the vertical axis.
    #[error(
        "the fitted floor normal is {tilt_deg:.1} degrees from {vertical}, at most \
         {max_deg} allowed; give the up axis with --vertical"
    )]
    Tilted {
        /// The up axis the floor is checked against.
        vertical: SignedAxis,
        /// Angle of the fitted floor normal from it, degrees.
        tilt_deg: f64,
        /// The largest angle accepted, degrees.
        max_deg: f64,
    },
    /// The fitted vertical axis is not the one the file declares.
    #[error(
        "the markers lie in the floor of a {fitted:?}-up frame, but the file declares \
         {declared} up; give the up axis with --vertical"
    )]
    Conflict {
        /// The up axis the file declares.
        declared: SignedAxis,
        /// The axis normal to the fitted floor.
        fitted: super::types::Axis,
    },
}

impl ErrorKind {
    /// This problem in the file `path`.
    pub fn at(self, path: &std::path::Path) -> RecordingError {
        RecordingError {
            path: path.to_path_buf(),
            kind: self,
        }
    }
}
