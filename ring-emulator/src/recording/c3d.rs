//! C3D, parsed by the `c3dio` crate.
//!
//! Read: the header frame rate (c3dio checks it against POINT:RATE),
//! POINT:UNITS, POINT:LABELS, the header's first frame, POINT:Y_SCREEN as
//! the declared up axis. A point is missing when its residual word is
//! negative (the C3D convention for an invalid point) or when a coordinate
//! is not finite (what ezc3d writes for NaN input). Labels listed in
//! POINT:ANGLES, FORCES, MOMENTS, POWERS, SCALARS or REACTIONS are model
//! outputs, not markers, and are left out unless named.

use std::panic::{catch_unwind, AssertUnwindSafe};

use super::error::{ErrorKind, Position};
use super::raw::Raw;
use super::types::{Format, LengthUnit, SignedAxis};
use super::vicon::is_unlabelled;

pub(super) use super::c3d_scan::KEY;

/// Groups of POINT whose labels are model outputs.
const NOT_MARKERS: [&str; 6] = [
    "ANGLES",
    "FORCES",
    "MOMENTS",
    "POWERS",
    "SCALARS",
    "REACTIONS",
];

/// True if the first bytes are a C3D header: a parameter block number
/// (a control byte, never text) and the key 0x50.
pub(super) fn looks_like(bytes: &[u8]) -> bool {
    bytes.len() >= 2
        && bytes[1] == KEY
        && (1..0x20).contains(&bytes[0])
        && !matches!(bytes[0], b'\t' | b'\n' | b'\r')
}

pub(super) fn parse(bytes: &[u8]) -> Result<Raw, ErrorKind> {
    let declared_frames = super::c3d_scan::scan(bytes)?;
    // c3dio indexes unchecked in places; a corrupt file must give an error,
    // not take the caller down.
    let c3d = catch_unwind(AssertUnwindSafe(|| {
        c3dio::C3d::from_bytes(bytes).map_err(|e| ErrorKind::C3d(Box::new(e)))
    }))
    .map_err(|_| ErrorKind::C3dPanicked)??;
    let pts = &c3d.points;
    let frames = pts.rows();
    let count = pts.cols();
    if frames < declared_frames {
        return Err(ErrorKind::C3dFrames {
            frames,
            declared: declared_frames,
        });
    }
    if frames == 0 {
        return Err(ErrorKind::NoFrames);
    }
    if pts.labels.len() < count {
        return Err(ErrorKind::C3dLabels {
            at: Position::Parameter("POINT:LABELS"),
            labels: pts.labels.len(),
            points: count,
        });
    }
    let rate = f64::from(pts.frame_rate);
    if !(rate.is_finite() && rate > 0.0) {
        return Err(ErrorKind::FrameRate {
            at: Position::Parameter("POINT:RATE"),
            found: rate.to_string(),
        });
    }
    let unit_text: String = pts.units.iter().collect();
    let units = LengthUnit::parse(&unit_text).ok_or_else(|| ErrorKind::Units {
        at: Position::Parameter("POINT:UNITS"),
        found: unit_text
            .trim_matches(|c: char| c.is_whitespace() || c == '\0')
            .to_string(),
    })?;
    let declared_up = pts
        .y_screen
        .and_then(|c| SignedAxis::parse(&c.iter().collect::<String>()));

    let labels: Vec<String> = pts.labels[..count].to_vec();
    let outputs: Vec<String> = NOT_MARKERS
        .iter()
        .filter_map(|g| c3d.parameters.get("POINT", g))
        .filter_map(|p| Vec::<String>::try_from(p).ok())
        .flatten()
        .collect();
    let skip_by_default = labels
        .iter()
        .map(|l| is_unlabelled(l) || outputs.contains(l))
        .collect();

    let mut points = Vec::with_capacity(frames);
    for f in 0..frames {
        let mut row = Vec::with_capacity(count);
        for m in 0..count {
            row.push(pts.points.get(f, m).and_then(|p| {
                let xyz = p.point.map(f64::from);
                let ok = !p.residual.is_sign_negative() && xyz.iter().all(|v| v.is_finite());
                ok.then_some(xyz)
            }));
        }
        points.push(row);
    }
    let first_frame = i64::from(pts.first_frame);
    Ok(Raw {
        format: Format::C3d,
        labels,
        skip_by_default,
        frame_rate_hz: rate,
        first_frame,
        times_s: (0..frames)
            .map(|i| (first_frame - 1 + i as i64) as f64 / rate)
            .collect(),
        units,
        declared_up,
        planar: false,
        points,
    })
}
