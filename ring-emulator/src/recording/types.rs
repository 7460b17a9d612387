//! The public data of `recording`: options in, a recording and its source
//! description out.

use std::fmt;
use std::ops::Range;

use serde::{Deserialize, Serialize};

/// A file format this module reads. Its strum names are `--format`'s,
/// its serde names `summary.json`'s, its `Display` the messages'.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Serialize,
    Deserialize,
    strum::EnumString,
    strum::IntoStaticStr,
    strum::VariantArray,
    strum::EnumMessage,
)]
#[serde(rename_all = "snake_case")]
pub enum Format {
    /// The emulator's own `trace.csv` (2-D, metres, robot seconds).
    #[strum(serialize = "trace", message = "The emulator's trace.csv.")]
    TraceCsv,
    /// A Vicon Nexus CSV export with a Trajectories section.
    #[strum(serialize = "vicon", message = "Vicon Nexus CSV.")]
    ViconCsv,
    /// A C3D file (Vicon, Qualisys, OptiTrack, ...).
    #[strum(serialize = "c3d", message = "C3D.")]
    C3d,
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Format::TraceCsv => "loopy trace.csv",
            Format::ViconCsv => "Vicon Nexus CSV",
            Format::C3d => "C3D",
        })
    }
}

/// The length unit a file declares. Positions are always converted to metres.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum LengthUnit {
    /// `mm`, 1e-3 m.
    #[serde(rename = "mm")]
    Millimetre,
    /// `cm`, 1e-2 m.
    #[serde(rename = "cm")]
    Centimetre,
    /// `m`.
    #[serde(rename = "m")]
    Metre,
}

impl LengthUnit {
    /// Parses `mm`, `cm` or `m` (ASCII case and surrounding blanks ignored).
    pub fn parse(s: &str) -> Option<LengthUnit> {
        let s = s.trim_matches(|c: char| c.is_whitespace() || c == '\0');
        match s.to_ascii_lowercase().as_str() {
            "mm" => Some(LengthUnit::Millimetre),
            "cm" => Some(LengthUnit::Centimetre),
            "m" => Some(LengthUnit::Metre),
            _ => None,
        }
    }

    /// Metres per unit.
    pub fn metres(self) -> f64 {
        match self {
            LengthUnit::Millimetre => 1e-3,
            LengthUnit::Centimetre => 1e-2,
            LengthUnit::Metre => 1.0,
        }
    }
}

/// A coordinate axis of the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Axis {
    /// The file's first coordinate.
    X,
    /// The file's second coordinate.
    Y,
    /// The file's third coordinate.
    Z,
}

impl Axis {
    /// 0, 1, 2 for X, Y, Z.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }

    /// The axis of index 0, 1 or 2.
    pub fn from_index(i: usize) -> Option<Axis> {
        [Axis::X, Axis::Y, Axis::Z].get(i).copied()
    }
}

/// A signed coordinate axis of the file, e.g. `+Z` (z-up) or `+Y` (y-up).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SignedAxis {
    /// `+X`: along X, increasing.
    #[serde(rename = "+X")]
    PlusX,
    /// `-X`: along X, decreasing.
    #[serde(rename = "-X")]
    MinusX,
    /// `+Y`: along Y, increasing.
    #[serde(rename = "+Y")]
    PlusY,
    /// `-Y`: along Y, decreasing.
    #[serde(rename = "-Y")]
    MinusY,
    /// `+Z`: along Z, increasing.
    #[serde(rename = "+Z")]
    PlusZ,
    /// `-Z`: along Z, decreasing.
    #[serde(rename = "-Z")]
    MinusZ,
}

impl SignedAxis {
    /// The axis and its sign.
    pub fn new(axis: Axis, positive: bool) -> SignedAxis {
        match (axis, positive) {
            (Axis::X, true) => SignedAxis::PlusX,
            (Axis::X, false) => SignedAxis::MinusX,
            (Axis::Y, true) => SignedAxis::PlusY,
            (Axis::Y, false) => SignedAxis::MinusY,
            (Axis::Z, true) => SignedAxis::PlusZ,
            (Axis::Z, false) => SignedAxis::MinusZ,
        }
    }

    /// The unsigned axis.
    pub fn axis(self) -> Axis {
        match self {
            SignedAxis::PlusX | SignedAxis::MinusX => Axis::X,
            SignedAxis::PlusY | SignedAxis::MinusY => Axis::Y,
            SignedAxis::PlusZ | SignedAxis::MinusZ => Axis::Z,
        }
    }

    /// True for `+X`, `+Y`, `+Z`.
    pub fn is_positive(self) -> bool {
        matches!(
            self,
            SignedAxis::PlusX | SignedAxis::PlusY | SignedAxis::PlusZ
        )
    }

    /// Parses `+Z`, `-y`, `Z` (no sign means `+`), as C3D's POINT:X_SCREEN
    /// and POINT:Y_SCREEN write them.
    pub fn parse(s: &str) -> Option<SignedAxis> {
        let s = s.trim_matches(|c: char| c.is_whitespace() || c == '\0');
        let (positive, rest) = match s.as_bytes().first()? {
            b'+' => (true, &s[1..]),
            b'-' => (false, &s[1..]),
            _ => (true, s),
        };
        let axis = match rest.to_ascii_uppercase().as_str() {
            "X" => Axis::X,
            "Y" => Axis::Y,
            "Z" => Axis::Z,
            _ => return None,
        };
        Some(SignedAxis::new(axis, positive))
    }
}

impl fmt::Display for SignedAxis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let sign = if self.is_positive() { '+' } else { '-' };
        write!(f, "{sign}{:?}", self.axis())
    }
}

/// The longest gap that is interpolated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MaxGap {
    /// At most this many consecutive missing frames.
    Frames(usize),
    /// At most `floor(seconds * frame rate)` consecutive missing frames.
    Seconds(f64),
}

/// How to read a file. `Default` is what `loopy analyze` uses.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadOptions {
    /// The format; `None` detects it from the content.
    pub format: Option<Format>,
    /// The markers of the cells in ring order, as `Subject:Marker` or a bare
    /// marker name. `None`: every labelled marker in the order of the file
    /// (C3D model outputs and unlabelled `*N` trajectories left out).
    pub markers: Option<Vec<String>>,
    /// The longest gap that is interpolated; longer ones exclude their
    /// frames. Default 0.5 s.
    pub max_gap: MaxGap,
    /// The file's up axis; `None` finds it (see the module docs).
    pub vertical: Option<SignedAxis>,
    /// The most the fitted floor may tilt from the vertical axis, degrees.
    /// Default 10.
    pub max_tilt_deg: f64,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            format: None,
            markers: None,
            max_gap: MaxGap::Seconds(0.5),
            vertical: None,
            max_tilt_deg: 10.0,
        }
    }
}

/// How the vertical axis was chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VerticalChoice {
    /// [`ReadOptions::vertical`].
    Option,
    /// The least-variance axis of the marker points (sign from the file's
    /// declaration when it names the same axis, else `+`).
    Fit,
    /// The file's declared axis (C3D POINT:Y_SCREEN), the points being too
    /// far from a plane to fit one.
    Declared,
}

/// How the 3-D points were put on the floor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FloorInfo {
    /// The file's up axis.
    pub vertical: SignedAxis,
    /// The file axes that became floor x and floor y.
    pub floor_axes: [SignedAxis; 2],
    /// How `vertical` was chosen.
    pub chosen_by: VerticalChoice,
    /// What the file declares (C3D POINT:Y_SCREEN), if anything.
    pub declared: Option<SignedAxis>,
    /// The unit normal of the least-squares plane through all points, file
    /// axes, sign chosen towards `vertical`.
    pub fitted_normal: [f64; 3],
    /// Angle between `fitted_normal` and `vertical`, degrees.
    pub tilt_deg: f64,
    /// RMS distance from the fitted plane over the smaller RMS in-plane
    /// spread (0 for a perfectly flat ring).
    pub flatness: f64,
    /// Mean marker coordinate along `vertical`, metres.
    pub height_m: f64,
}

/// Why a gap was or was not filled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GapKind {
    /// Short and interior: filled by linear interpolation.
    Interpolated,
    /// Longer than the maximum gap: its frames are excluded.
    TooLong,
    /// At the start: nothing to interpolate from, frames excluded.
    Leading,
    /// At the end: nothing to interpolate to, frames excluded.
    Trailing,
}

/// One run of consecutive frames where one marker has no position.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Gap {
    /// The marker's name.
    pub marker: String,
    /// Its index in [`SourceInfo::markers`] (the cell).
    pub marker_index: usize,
    /// Index of the first missing frame in [`Recording::times_s`].
    pub first: usize,
    /// Number of missing frames.
    pub frames: usize,
    /// Time of the first missing frame, s.
    pub start_s: f64,
    /// Time of the last missing frame, s.
    pub end_s: f64,
    /// Filled or excluded.
    pub kind: GapKind,
}

/// One selected marker and what its gaps did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MarkerInfo {
    /// The name as the file gives it (e.g. `Loopy:C07`).
    pub name: String,
    /// Frames filled by interpolation.
    pub interpolated_frames: usize,
    /// Frames where it stays missing (those frames are excluded).
    pub missing_frames: usize,
}

/// Where a recording came from and what was done to it: the `source` block
/// of `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SourceInfo {
    /// The path as given.
    pub file: String,
    /// The format it was read as.
    pub format: Format,
    /// Frames per second of the file, Hz.
    pub frame_rate_hz: f64,
    /// Number of frames read.
    pub frames: usize,
    /// The file's own number of the first frame (Vicon Frame column, C3D
    /// header; 0 for trace.csv).
    pub first_frame: i64,
    /// The length unit the file declares.
    pub units: LengthUnit,
    /// Number of markers selected, one per cell.
    pub marker_count: usize,
    /// The cells' markers in ring order.
    pub markers: Vec<MarkerInfo>,
    /// How 3-D points were put on the floor; `None` for 2-D sources.
    pub floor: Option<FloorInfo>,
    /// Gaps up to this many frames were interpolated.
    pub max_gap_frames: usize,
    /// Every gap of every marker, in marker then frame order.
    pub gaps: Vec<Gap>,
    /// Marker-frames filled by interpolation, all markers.
    pub interpolated_frames: usize,
    /// Frames excluded (`valid == false`).
    pub excluded_frames: usize,
}

/// A clean recording of 2-D cell positions on the floor.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// Where it came from and what was done to it.
    pub source: SourceInfo,
    /// Time of each frame, s. Mocap files: `(frame number - 1) / rate`, so
    /// frame 1 is at 0 s; trace.csv: its `t` column.
    pub times_s: Vec<f64>,
    /// `positions[frame][cell]` = floor `[x, y]`, metres, right-handed seen
    /// from above (counter-clockwise stays counter-clockwise). A marker in an
    /// excluded gap is NaN.
    pub positions: Vec<Vec<[f64; 2]>>,
    /// False for excluded frames; metrics skip them.
    pub valid: Vec<bool>,
}

impl Recording {
    /// Number of frames.
    pub fn len(&self) -> usize {
        self.times_s.len()
    }

    /// True if there are no frames.
    pub fn is_empty(&self) -> bool {
        self.times_s.is_empty()
    }

    /// Number of cells (markers).
    pub fn cells(&self) -> usize {
        self.source.marker_count
    }

    /// Mean distance between neighbouring cells over the valid frames of
    /// `0..end`, m (NaN without a valid frame).
    pub fn mean_link_m(&self, end: usize) -> f64 {
        let (mut sum, mut count) = (0.0, 0usize);
        let frames = self.positions.iter().zip(&self.valid).take(end);
        for (row, _) in frames.filter(|(_, v)| **v) {
            let n = row.len();
            for i in 0..n {
                let (a, b) = (row[i], row[(i + 1) % n]);
                sum += (a[0] - b[0]).hypot(a[1] - b[1]);
                count += 1;
            }
        }
        if count == 0 {
            f64::NAN
        } else {
            sum / count as f64
        }
    }

    /// The maximal runs of consecutive valid frames, in order.
    pub fn valid_windows(&self) -> Vec<Range<usize>> {
        let mut out = Vec::new();
        let mut start = None;
        for (i, &v) in self.valid.iter().enumerate() {
            match (v, start) {
                (true, None) => start = Some(i),
                (false, Some(s)) => {
                    out.push(s..i);
                    start = None;
                }
                _ => {}
            }
        }
        if let Some(s) = start {
            out.push(s..self.valid.len());
        }
        out
    }
}
