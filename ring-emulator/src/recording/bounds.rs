//! The one table of what a recording may claim, for every reader (trace,
//! Vicon, C3D) and for the figures `loopy analyze` prints. A value outside
//! its bound is refused with the field, the value and the bound.

use cell_firmware::Bound;

use super::error::ErrorKind;

/// One bounded quantity of a recording.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordingBound {
    /// What the messages call it, e.g. "frame rate, Hz".
    pub field: &'static str,
    /// The values accepted, in the unit of `field`.
    pub bound: Bound<f64>,
    /// Why a researcher would accept the bound, one line.
    pub why: &'static str,
}

impl RecordingBound {
    /// `value` if it is inside, else the error naming it.
    pub fn check(&self, value: f64, at: impl Into<String>) -> Result<f64, ErrorKind> {
        self.check_named(self.field, value, at)
    }

    /// As [`check`](Self::check), for a quantity of this bound named `field`.
    pub fn check_named(
        &self,
        field: &'static str,
        value: f64,
        at: impl Into<String>,
    ) -> Result<f64, ErrorKind> {
        if self.bound.contains(value) {
            Ok(value)
        } else {
            Err(ErrorKind::OutOfBound {
                at: at.into(),
                field,
                value,
                bound: self.bound,
                why: self.why,
            })
        }
    }
}

/// Frames per second.
pub const RATE_HZ: RecordingBound = RecordingBound {
    field: "frame rate, Hz",
    bound: Bound::closed(1.0, 1e5),
    why: "motion capture runs at 1 Hz (slow time-lapse) to 100 kHz (high-speed cameras)",
};

/// The time of every frame, s.
pub const TIME_S: RecordingBound = RecordingBound {
    field: "frame time, s",
    bound: Bound::closed(0.0, 1e5),
    why: "a recording starts at 0 s or later and lasts at most about a day, as --from and --to",
};

/// Number of frames.
pub const FRAMES: RecordingBound = RecordingBound {
    field: "number of frames",
    bound: Bound::whole(4.0, 1e10),
    why: "the settled half needs at least two frames to take a rate; 100 kHz for 100000 s at most",
};

/// Every coordinate of every point, in metres.
pub const COORDINATE_M: RecordingBound = RecordingBound {
    field: "coordinate, m",
    bound: Bound::closed(-1e5, 1e5),
    why: "a ring of 1e6 cells of 0.1 m (radius 16 km) fits; beyond, the units are wrong",
};

/// The mean distance between neighbouring cells, m.
pub const LINK_M: RecordingBound = RecordingBound {
    field: "mean link length, m",
    bound: Bound::closed(1e-3, 1e3),
    why: "cells are 1 mm to 1 km long; shorter, the markers sit at one point and are no ring",
};

/// Number of markers (cells).
pub const MARKERS: RecordingBound = RecordingBound {
    field: "number of markers",
    bound: Bound::whole(3.0, 1e6),
    why: "a ring has at least 3 cells, and at most a million",
};

/// Every figure `loopy analyze` prints (rad/s, m/s, rad, lobes).
pub const FIGURE: RecordingBound = RecordingBound {
    field: "figure",
    bound: Bound::closed(-1e12, 1e12),
    why: "every figure analyze prints is a finite measurement of the recording",
};

/// The table, in the order the README lists it.
pub const ALL: [RecordingBound; 7] = [
    RATE_HZ,
    TIME_S,
    FRAMES,
    COORDINATE_M,
    LINK_M,
    MARKERS,
    FIGURE,
];

/// The first name that two markers share, if any.
pub(super) fn first_duplicate<'a>(names: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let mut seen = std::collections::HashSet::new();
    names.into_iter().find(|n| !seen.insert(*n))
}
