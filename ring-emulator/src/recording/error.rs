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
    UnknownFormat { found: String },

    /// `trace.csv` failed the emulator's own reader
    /// ([`read_trace`](crate::output::read_trace)).
    #[error("{at}: {message}")]
    Trace { at: Position, message: String },

    /// The file ends inside the Trajectories header.
    #[error("{at}: the file ends inside the Trajectories header; expected the {expected} row")]
    TruncatedHeader {
        at: Position,
        expected: &'static str,
    },

    /// A header row of the Trajectories section is malformed.
    #[error("{at}: {problem}")]
    Header {
        at: Position,
        problem: HeaderProblem,
    },

    /// A data row has the wrong number of fields.
    #[error(
        "{at}: {fields} fields, expected {expected} as in the header \
         (a truncated file or a broken row)"
    )]
    RowLength {
        at: Position,
        fields: usize,
        expected: usize,
    },

    /// A field that must be a number is not.
    #[error("{at}, column {column} ({what}): {field:?} is not a number")]
    NotANumber {
        at: Position,
        column: usize,
        what: String,
        field: String,
    },

    /// A position is NaN or infinite.
    #[error("{at}, {what}: {value} is not finite; positions must be finite numbers")]
    NotFinite {
        at: Position,
        what: String,
        value: f64,
    },

    /// A marker has some of X, Y, Z but not all.
    #[error(
        "{at}, marker {marker}: some of X, Y, Z are empty but not all; \
         an occluded marker leaves all three empty"
    )]
    PartialPoint { at: Position, marker: String },

    /// Frame numbers must go up by exactly 1 from row to row.
    #[error(
        "{at}: frame {found}, expected {expected} (frame numbers must increase by 1; \
         a missing or repeated frame)"
    )]
    FrameNumber {
        at: Position,
        found: i64,
        expected: i64,
    },

    /// Trajectories rows have sub frame 0.
    #[error("{at}: sub frame {found}, expected 0 (one Trajectories row per frame)")]
    SubFrame { at: Position, found: i64 },

    /// Time must increase, in equal steps, from sample to sample.
    #[error(
        "{at}: time step {step_s} s, expected {expected_s} s within 1 % \
         (time must increase in equal steps; a missing or repeated sample)"
    )]
    TimeStep {
        at: Position,
        step_s: f64,
        expected_s: f64,
    },

    /// The frame rate is absent, zero, negative or not a number.
    #[error("{at}: frame rate {found:?}; it must be a finite number of Hz > 0")]
    FrameRate { at: Position, found: String },

    /// The length unit is not one this reader converts.
    #[error("{at}: unknown length unit {found:?}; expected mm, cm or m")]
    Units { at: Position, found: String },

    /// Markers of one file use different units.
    #[error(
        "{at}: marker {marker} is in {found:?}, the first marker in {first:?}; expected one unit"
    )]
    MixedUnits {
        at: Position,
        marker: String,
        found: String,
        first: String,
    },

    /// Not a single frame of data.
    #[error("no frames of data; at least 1 is needed")]
    NoFrames,

    /// Fewer markers than a ring needs.
    #[error("{found} markers selected, at least {min} needed (one per cell)")]
    TooFewMarkers { found: usize, min: usize },

    /// A marker named in [`ReadOptions::markers`](super::ReadOptions::markers)
    /// is not in the file.
    #[error("marker {name:?} is not in the file; it has {available}")]
    MarkerNotFound { name: String, available: String },

    /// A bare marker name matches markers of several subjects.
    #[error("marker {name:?} matches {matches:?}; name one as Subject:Marker")]
    AmbiguousMarker { name: String, matches: Vec<String> },

    /// The same marker is selected twice.
    #[error("marker {name:?} is selected twice; each cell needs its own marker")]
    DuplicateMarker { name: String },

    /// A selected marker has no position in any frame.
    #[error("marker {marker} is missing in all {frames} frames")]
    MarkerNeverSeen { marker: String, frames: usize },

    /// Every frame has a marker in an uninterpolated gap.
    #[error(
        "no valid frame: each of the {frames} frames has a marker missing for more than \
         {max_gap_frames} frames or at an end of the recording"
    )]
    NoValidFrame {
        frames: usize,
        max_gap_frames: usize,
    },

    /// A C3D header field or parameter is out of its bounds (checked by
    /// `c3d_scan` before the file is handed to `c3dio`, whose parser would
    /// otherwise panic or over-allocate).
    #[error("C3D {at}: {field} is {}, {bound}", cell_firmware::Num(*.found))]
    C3dHeader {
        at: Position,
        field: &'static str,
        found: f64,
        bound: String,
    },

    /// A value is outside its entry of the bound table ([`super::bounds`]).
    #[error("{at}: {field} is {}, expected {bound} ({why})", cell_firmware::Num(*.value))]
    OutOfBound {
        at: String,
        field: &'static str,
        value: f64,
        bound: cell_firmware::Bound<f64>,
        why: &'static str,
    },

    /// Two markers have one name: the cells could not be told apart.
    #[error("marker {name:?} appears twice; expected a distinct name for every cell's marker")]
    DuplicateName { name: String },

    /// Fewer whole frames in the C3D data section than its header declares.
    #[error(
        "C3D data holds {frames} whole frames, the header declares {declared} \
         (a truncated file, or POINT:FRAMES disagrees with the header)"
    )]
    C3dFrames { frames: usize, declared: usize },

    /// POINT:LABELS has fewer labels than there are points.
    #[error("{at}: {labels} labels for {points} points; every point needs a label")]
    C3dLabels {
        at: Position,
        labels: usize,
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
        option: &'static str,
        value: String,
        bound: &'static str,
    },
}

/// What is wrong with a header row of a Vicon CSV.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum HeaderProblem {
    /// The component row must start with `Frame`.
    #[error("expected the component row Frame,Sub Frame,X,Y,Z,... but found {found:?}")]
    NotFrameRow { found: String },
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
        marker: String,
        axis: char,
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
    NotFlat { flatness: f64, max: f64 },
    /// All points on one line or one spot: no plane.
    #[error("the markers span no plane (all on one line or one spot)")]
    Degenerate,
    /// The fitted floor is tilted too far from the vertical axis.
    #[error(
        "the fitted floor normal is {tilt_deg:.1} degrees from {vertical}, at most \
         {max_deg} allowed; give the up axis with --vertical"
    )]
    Tilted {
        vertical: SignedAxis,
        tilt_deg: f64,
        max_deg: f64,
    },
    /// The fitted vertical axis is not the one the file declares.
    #[error(
        "the markers lie in the floor of a {fitted:?}-up frame, but the file declares \
         {declared} up; give the up axis with --vertical"
    )]
    Conflict {
        declared: SignedAxis,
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
