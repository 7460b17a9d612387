#![doc = include_str!("README.md")]
//!
//! ```no_run
//! use ring_emulator::recording::{read, ReadOptions};
//!
//! let rec = read("capture.c3d".as_ref(), &ReadOptions::default())?;
//! println!("{} cells, {} of {} frames valid", rec.cells(),
//!          rec.valid.iter().filter(|v| **v).count(), rec.len());
//! # Ok::<(), ring_emulator::recording::RecordingError>(())
//! ```

pub mod bounds;
mod c3d;
mod c3d_scan;
mod error;
mod floor;
mod gaps;
pub mod invariants;
mod markers;
mod raw;
mod trace;
mod types;
mod vicon;

use std::borrow::Cow;
use std::path::Path;

pub use bounds::RecordingBound;
pub use error::{ErrorKind, FloorProblem, HeaderProblem, Position, RecordingError};
pub use floor::MAX_FLATNESS;
pub use markers::MIN_MARKERS;
pub use types::{
    Axis, FloorInfo, Format, Gap, GapKind, LengthUnit, MarkerInfo, MaxGap, ReadOptions, Recording,
    SignedAxis, SourceInfo, VerticalChoice,
};

use crate::output::strip_bom;
use raw::Raw;

/// The format of a file's content, or `None` if it is none of them.
pub fn detect(bytes: &[u8]) -> Option<Format> {
    if bytes.starts_with(crate::output::trace_parquet::PARQUET_MAGIC) {
        return Some(Format::TraceCsv);
    }
    if c3d::looks_like(bytes) {
        return Some(Format::C3d);
    }
    let text = String::from_utf8_lossy(bytes);
    let text = strip_bom(&text);
    let first = text.lines().next().unwrap_or("").trim_end();
    if first == "t" || first.starts_with("t,x0,y0,theta0") {
        Some(Format::TraceCsv)
    } else if vicon::looks_like(text) {
        Some(Format::ViconCsv)
    } else {
        None
    }
}

/// The largest recording read, bytes. A recording is read whole; 4 GB
/// holds 36 markers at 100 Hz for 19 hours as C3D floats.
pub const MAX_RECORDING_BYTES: u64 = 4_000_000_000;

/// Reads `path` into a clean recording of floor positions in metres.
pub fn read(path: &Path, opts: &ReadOptions) -> Result<Recording, RecordingError> {
    read_inner(path, opts).map_err(|k| k.at(path))
}

fn read_inner(path: &Path, opts: &ReadOptions) -> Result<Recording, ErrorKind> {
    check_options(opts)?;
    let bytes = crate::bounded::read_within(path, MAX_RECORDING_BYTES, "a recording")
        .map_err(ErrorKind::Io)?;
    let format = match opts.format.or_else(|| detect(&bytes)) {
        Some(f) => f,
        None => {
            return Err(ErrorKind::UnknownFormat {
                found: describe_unknown(path, &bytes),
            })
        }
    };
    let raw = match format {
        Format::TraceCsv => trace::read(path, &bytes)?,
        Format::ViconCsv => vicon::parse(&String::from_utf8_lossy(&bytes))?,
        Format::C3d => c3d::parse(&bytes)?,
    };
    drop(bytes);
    assemble(path, raw, opts)
}

fn check_options(opts: &ReadOptions) -> Result<(), ErrorKind> {
    if let MaxGap::Seconds(s) = opts.max_gap {
        if !(s.is_finite() && s >= 0.0) {
            return Err(ErrorKind::InvalidOption {
                option: "max_gap",
                value: format!("{s} s"),
                bound: "must be a finite number of seconds >= 0",
            });
        }
    }
    let t = opts.max_tilt_deg;
    if !(t.is_finite() && t > 0.0 && t <= 90.0) {
        return Err(ErrorKind::InvalidOption {
            option: "max_tilt_deg",
            value: t.to_string(),
            bound: "must be in (0, 90] degrees",
        });
    }
    Ok(())
}

/// The shared steps after parsing: markers, units, floor, gaps.
fn assemble(path: &Path, raw: Raw, opts: &ReadOptions) -> Result<Recording, ErrorKind> {
    if raw.points.is_empty() {
        return Err(ErrorKind::NoFrames);
    }
    let chosen = markers::select(&raw.labels, &raw.skip_by_default, opts.markers.as_deref())?;
    let names: Vec<String> = chosen.iter().map(|&i| raw.labels[i].clone()).collect();
    check_bounds(&raw, &chosen, &names)?;
    let scale = raw.units.metres();
    let metres = |p: [f64; 3]| p.map(|v| v * scale);

    let floor = if raw.planar {
        None
    } else {
        let mut fit = floor::PlaneFit::default();
        for row in &raw.points {
            for &i in &chosen {
                if let Some(p) = row[i] {
                    fit.add(metres(p));
                }
            }
        }
        Some(
            fit.floor(opts.vertical, raw.declared_up, opts.max_tilt_deg)
                .map_err(ErrorKind::Floor)?,
        )
    };
    let tracks: Vec<Vec<Option<[f64; 2]>>> = chosen
        .iter()
        .map(|&i| {
            raw.points
                .iter()
                .map(|row| {
                    row[i].map(|p| {
                        let p = metres(p);
                        match &floor {
                            Some(fl) => fl.project(p),
                            None => [p[0], p[1]],
                        }
                    })
                })
                .collect()
        })
        .collect();

    let rate = raw.frame_rate_hz;
    let max_gap_frames = match opts.max_gap {
        MaxGap::Frames(n) => n,
        // The small epsilon keeps 0.5 s x 10 Hz at 5 frames despite rounding.
        MaxGap::Seconds(s) => (s * rate + 1e-9).floor() as usize,
    };
    let filled = gaps::fill(&names, &raw.times_s, tracks, max_gap_frames)?;
    let excluded_frames = filled.valid.iter().filter(|v| !**v).count();
    let interpolated_frames = filled.markers.iter().map(|m| m.interpolated_frames).sum();
    let rec = Recording {
        source: SourceInfo {
            file: path.display().to_string(),
            format: raw.format,
            frame_rate_hz: rate,
            frames: raw.times_s.len(),
            first_frame: raw.first_frame,
            units: raw.units,
            marker_count: names.len(),
            markers: filled.markers,
            floor: floor.map(|f| f.info),
            max_gap_frames,
            gaps: filled.gaps,
            interpolated_frames,
            excluded_frames,
        },
        times_s: raw.times_s,
        positions: filled.positions,
        valid: filled.valid,
    };
    bounds::LINK_M.check(rec.mean_link_m(rec.len()), "the valid frames")?;
    Ok(rec)
}

/// The bound table's checks on what the file claims: rate, frames, times,
/// marker count and names, coordinates (in metres).
fn check_bounds(raw: &Raw, chosen: &[usize], names: &[String]) -> Result<(), ErrorKind> {
    use bounds::{COORDINATE_M, FRAMES, MARKERS, RATE_HZ, TIME_S};
    RATE_HZ.check(raw.frame_rate_hz, "the file")?;
    FRAMES.check(raw.times_s.len() as f64, "the file")?;
    for (i, &t) in raw.times_s.iter().enumerate() {
        TIME_S.check(t, format!("frame {} of the file", i + 1))?;
    }
    MARKERS.check(chosen.len() as f64, "the markers selected")?;
    if let Some(name) = bounds::first_duplicate(names.iter().map(String::as_str)) {
        return Err(ErrorKind::DuplicateName { name: name.into() });
    }
    let scale = raw.units.metres();
    for (f, row) in raw.points.iter().enumerate() {
        for (&i, name) in chosen.iter().zip(names) {
            if let Some(p) = row[i] {
                for (v, axis) in p.iter().zip(["x", "y", "z"]) {
                    COORDINATE_M.check(
                        v * scale,
                        format!("frame {} of the file, marker {name} {axis}", f + 1),
                    )?;
                }
            }
        }
    }
    Ok(())
}

/// What the unknown content looks like, for the error message.
fn describe_unknown(path: &Path, bytes: &[u8]) -> String {
    let head = &bytes[..bytes.len().min(512)];
    let what = if bytes.is_empty() {
        "an empty file".to_string()
    } else if head.contains(&0) {
        let hex: Vec<String> = head.iter().take(4).map(|b| format!("{b:#04x}")).collect();
        format!("binary data starting {}", hex.join(" "))
    } else {
        let text: Cow<str> = String::from_utf8_lossy(head);
        let line = text.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
        format!(
            "text starting {:?}",
            line.chars().take(40).collect::<String>()
        )
    };
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("c3d") if bytes.len() >= 2 => {
            let wrong = if bytes[1] != c3d::KEY {
                format!(
                    "its byte 1 is {:#04x}, not the C3D key {:#04x}",
                    bytes[1],
                    c3d::KEY
                )
            } else {
                format!(
                    "its byte 0 (the parameter block number) is {:#04x}, expected 0x01 to 0x1f",
                    bytes[0]
                )
            };
            format!("{what}; the name ends in .c3d but {wrong}")
        }
        _ => what,
    }
}

#[cfg(test)]
mod tests;
