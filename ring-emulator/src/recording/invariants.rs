//! What every read of a recording must hold, written once for the tests
//! (`tests/recording.rs`, `tests/analyze.rs`) and the fuzz targets
//! (`crates/fuzz-recording`): no panic; a refusal names the file; an
//! accepted file is inside every bound of [`bounds`](super::bounds) and its
//! analysis prints finite figures. Also the generator of the hostile files
//! those tests and the fuzz seeds start from (no checked-in binaries).

use std::f64::consts::TAU;
use std::path::Path;

use super::bounds::{COORDINATE_M, FIGURE, FRAMES, LINK_M, MARKERS, RATE_HZ, TIME_S};
use super::{read, ReadOptions, Recording};
use crate::jobs::analyze::{analyze, AnalyzeSpec};
use crate::jobs::Stop;

/// Reads `path` with `opts` and checks the invariants; the recording if it
/// was accepted. `Err` names the broken invariant.
pub fn check_file(path: &Path, opts: &ReadOptions) -> Result<Option<Recording>, String> {
    let rec = match read(path, opts) {
        Ok(rec) => rec,
        Err(e) => {
            let msg = e.to_string();
            let name = path.display().to_string();
            return if msg.starts_with(&name) {
                Ok(None)
            } else {
                Err(format!("a refusal without the file's name: {msg}"))
            };
        }
    };
    check_recording(&rec)?;
    Ok(Some(rec))
}

/// An accepted recording is inside every bound, and its analysis (if it
/// succeeds) has finite figures.
pub fn check_recording(rec: &Recording) -> Result<(), String> {
    let s = &rec.source;
    let inside = |b: &super::RecordingBound, v: f64| {
        if b.bound.contains(v) {
            Ok(())
        } else {
            Err(format!(
                "accepted with {} = {v}, outside {}",
                b.field, b.bound
            ))
        }
    };
    inside(&RATE_HZ, s.frame_rate_hz)?;
    inside(&FRAMES, rec.len() as f64)?;
    inside(&MARKERS, rec.cells() as f64)?;
    inside(&LINK_M, rec.mean_link_m(rec.len()))?;
    for &t in &rec.times_s {
        inside(&TIME_S, t)?;
    }
    for (row, &valid) in rec.positions.iter().zip(&rec.valid) {
        for v in row.iter().flatten() {
            if valid || !v.is_nan() {
                inside(&COORDINATE_M, *v)?;
            }
        }
    }
    if rec.positions.iter().any(|row| row.len() != rec.cells()) || rec.valid.len() != rec.len() {
        return Err("rows of another width than the markers".into());
    }
    let spec = AnalyzeSpec {
        from: None,
        to: None,
        model: crate::output::MODEL_RECORDING.into(),
        params: Default::default(),
    };
    if let Ok(a) = analyze(rec, &spec, &Stop::default()) {
        let w = &a.window;
        let m = &a.measured.summary;
        for v in [
            w.t0,
            w.t1,
            w.measured_s,
            m.omega_ce,
            m.omega_me,
            m.omega_mc,
            m.turning_distance,
            m.physics.link_length_m,
            w.speed_tips_m_s,
            w.speed_valleys_m_s,
        ] {
            inside(&FIGURE, v)?;
        }
    }
    Ok(())
}

/// A ring of `cells` cells, radius 0.6 m, a 3-lobe wave turning at 0.5
/// rad/s: `positions[frame][cell]`, metres, one frame per `1 / rate_hz`.
pub fn ring(frames: usize, cells: usize, rate_hz: f64) -> Vec<Vec<[f64; 2]>> {
    (0..frames)
        .map(|f| {
            let t = f as f64 / rate_hz;
            (0..cells)
                .map(|c| {
                    let phi = TAU * c as f64 / cells as f64 + 0.05 * t;
                    let r = 0.6 * (1.0 + 0.1 * (3.0 * phi - 0.5 * t).cos());
                    [r * phi.cos(), r * phi.sin()]
                })
                .collect()
        })
        .collect()
}

/// A loopy `trace.csv` of `positions` at times `times` (theta 0).
pub fn trace_csv(times: &[f64], positions: &[Vec<[f64; 2]>]) -> Vec<u8> {
    let cells = positions.first().map_or(0, Vec::len);
    let mut s = String::from("t");
    for c in 0..cells {
        s.push_str(&format!(",x{c},y{c},theta{c}"));
    }
    s.push('\n');
    for (t, row) in times.iter().zip(positions) {
        s.push_str(&format!("{t}"));
        for p in row {
            s.push_str(&format!(",{},{},0", p[0], p[1]));
        }
        s.push('\n');
    }
    s.into_bytes()
}

/// A Vicon Nexus Trajectories CSV of `positions` (mm, z up at 45 mm),
/// markers named by `names`, frame 1 first.
pub fn vicon_csv(rate: &str, names: &[String], positions: &[Vec<[f64; 2]>]) -> Vec<u8> {
    let mut s = format!("Trajectories\n{rate}\n,");
    for n in names {
        s.push_str(&format!(",{n},,"));
    }
    s.push_str("\nFrame,Sub Frame");
    s.push_str(&",X,Y,Z".repeat(names.len()));
    s.push_str("\n,");
    s.push_str(&",mm,mm,mm".repeat(names.len()));
    s.push('\n');
    for (f, row) in positions.iter().enumerate() {
        s.push_str(&format!("{},0", f + 1));
        for p in row {
            s.push_str(&format!(",{},{},45", p[0] * 1e3, p[1] * 1e3));
        }
        s.push('\n');
    }
    s.into_bytes()
}

/// Names `Loopy:C00`, `Loopy:C01`, ...
pub fn marker_names(cells: usize) -> Vec<String> {
    (0..cells).map(|c| format!("Loopy:C{c:02}")).collect()
}

/// A C3D parameter: group, name and value.
#[derive(Clone, Debug)]
pub enum C3dValue {
    /// 16-bit integers (one value, or an array).
    Int(Vec<i16>),
    /// One 32-bit float.
    Float(f32),
    /// Strings of one length (padded with blanks).
    Chars(Vec<String>),
}

/// A minimal float-format Intel C3D of `positions` (mm, z up), with the
/// parameters c3dio needs plus `extra` (added or replacing, in order).
pub fn c3d(rate: f32, positions: &[Vec<[f64; 2]>], extra: &[(&str, &str, C3dValue)]) -> Vec<u8> {
    let frames = positions.len();
    let points = positions.first().map_or(0, Vec::len);
    let mut params: Vec<(String, String, C3dValue)> = vec![
        (
            "POINT".into(),
            "USED".into(),
            C3dValue::Int(vec![points as i16]),
        ),
        (
            "POINT".into(),
            "FRAMES".into(),
            C3dValue::Int(vec![frames as i16]),
        ),
        ("POINT".into(), "RATE".into(), C3dValue::Float(rate)),
        ("POINT".into(), "SCALE".into(), C3dValue::Float(-1.0)),
        (
            "POINT".into(),
            "UNITS".into(),
            C3dValue::Chars(vec!["mm".into()]),
        ),
        (
            "POINT".into(),
            "Y_SCREEN".into(),
            C3dValue::Chars(vec!["+Z".into()]),
        ),
        (
            "POINT".into(),
            "LABELS".into(),
            C3dValue::Chars(marker_names(points)),
        ),
        ("ANALOG".into(), "USED".into(), C3dValue::Int(vec![0])),
    ];
    for (g, n, v) in extra {
        match params.iter_mut().find(|p| p.0 == *g && p.1 == *n) {
            Some(p) => p.2 = v.clone(),
            None => params.push(((*g).into(), (*n).into(), v.clone())),
        }
    }
    let mut groups: Vec<String> = Vec::new();
    for p in &params {
        if !groups.contains(&p.0) {
            groups.push(p.0.clone());
        }
    }
    let mut section = vec![1, 0x50, 0, 0x54];
    for (i, g) in groups.iter().enumerate() {
        section.extend_from_slice(&[g.len() as u8, (-(i as i8 + 1)) as u8]);
        section.extend_from_slice(g.as_bytes());
        section.extend_from_slice(&3u16.to_le_bytes());
        section.push(0);
    }
    for (g, name, value) in &params {
        let id = groups.iter().position(|x| x == g).unwrap_or(0) as u8 + 1;
        let (kind, dims, data): (i8, Vec<u8>, Vec<u8>) = match value {
            C3dValue::Int(v) => (
                2,
                if v.len() == 1 {
                    vec![]
                } else {
                    vec![v.len() as u8]
                },
                v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            ),
            C3dValue::Float(x) => (4, vec![], x.to_le_bytes().to_vec()),
            C3dValue::Chars(v) => {
                let w = v.iter().map(String::len).max().unwrap_or(0);
                let bytes = v
                    .iter()
                    .flat_map(|s| format!("{s:<w$}").into_bytes())
                    .collect();
                (-1, vec![w as u8, v.len() as u8], bytes)
            }
        };
        section.extend_from_slice(&[name.len() as u8, id]);
        section.extend_from_slice(name.as_bytes());
        let offset = 2 + 1 + 1 + dims.len() + data.len() + 1;
        section.extend_from_slice(&(offset as u16).to_le_bytes());
        section.extend_from_slice(&[kind as u8, dims.len() as u8]);
        section.extend_from_slice(&dims);
        section.extend_from_slice(&data);
        section.push(0);
    }
    section.extend_from_slice(&[0, 0]);
    let blocks = section.len().div_ceil(512);
    section.resize(blocks * 512, 0);
    section[2] = blocks as u8;

    let mut header = vec![0u8; 512];
    let mut word = |n: usize, v: u16| header[2 * n - 2..2 * n].copy_from_slice(&v.to_le_bytes());
    word(2, points as u16);
    word(4, 1);
    word(5, frames as u16);
    word(6, 10);
    word(9, (2 + blocks) as u16);
    header[0] = 2;
    header[1] = 0x50;
    header[12..16].copy_from_slice(&(-1.0f32).to_le_bytes());
    header[20..24].copy_from_slice(&rate.to_le_bytes());

    let mut out = header;
    out.extend_from_slice(&section);
    for row in positions {
        for p in row {
            for v in [p[0] * 1e3, p[1] * 1e3, 45.0, 0.0] {
                out.extend_from_slice(&(v as f32).to_le_bytes());
            }
        }
    }
    out
}

/// The hostile files of the issue, each with what its refusal must say:
/// (file name, content, text of the message).
pub fn crafted() -> Vec<(&'static str, Vec<u8>, &'static str)> {
    let rate = 10.0;
    let pos = ring(60, 36, rate);
    let times: Vec<f64> = (0..60).map(|f| f as f64 / rate).collect();
    let names = marker_names(36);
    let scaled = |k: f64| times.iter().map(|t| t * k).collect::<Vec<_>>();
    let shifted = |d: f64| times.iter().map(|t| t + d).collect::<Vec<_>>();
    let one_point: Vec<Vec<[f64; 2]>> = pos.iter().map(|r| vec![[0.3, 0.2]; r.len()]).collect();
    let mut far = pos.clone();
    far[5][7][0] = 1e308;
    // 2^47 frames in a file of about 132 KB: c3dio's frames x bytes wraps.
    let mut big = ring(60, 36, rate);
    big.resize(229, big[0].clone());
    let long = C3dValue::Float(2f32.powi(47));
    let fields = |lo: i16, hi: i16| C3dValue::Int(vec![lo, hi]);
    vec![
        (
            "long-frames.c3d",
            c3d(rate as f32, &big, &[("POINT", "LONG_FRAMES", long)]),
            "POINT:LONG_FRAMES",
        ),
        (
            "frames.c3d",
            c3d(
                10.0,
                &pos,
                &[("POINT", "FRAMES", C3dValue::Int(vec![30000]))],
            ),
            "POINT:FRAMES",
        ),
        (
            "actual-fields.c3d",
            c3d(
                10.0,
                &pos,
                &[
                    ("TRIAL", "ACTUAL_START_FIELD", fields(1, 0)),
                    ("TRIAL", "ACTUAL_END_FIELD", fields(-1, 1)),
                ],
            ),
            "TRIAL:ACTUAL_END_FIELD",
        ),
        (
            "actual-backwards.c3d",
            c3d(
                10.0,
                &pos,
                &[
                    ("TRIAL", "ACTUAL_START_FIELD", fields(50, 0)),
                    ("TRIAL", "ACTUAL_END_FIELD", fields(3, 0)),
                ],
            ),
            "TRIAL:ACTUAL_END_FIELD",
        ),
        (
            "point-used.c3d",
            c3d(10.0, &pos, &[("POINT", "USED", C3dValue::Int(vec![-1]))]),
            "POINT:USED",
        ),
        (
            "analog-used.c3d",
            c3d(10.0, &pos, &[("ANALOG", "USED", C3dValue::Int(vec![16]))]),
            "ANALOG:USED",
        ),
        (
            "data-start.c3d",
            c3d(
                10.0,
                &pos,
                &[("POINT", "DATA_START", C3dValue::Int(vec![30000]))],
            ),
            "POINT:DATA_START",
        ),
        ("c3d-rate.c3d", c3d(1e9, &pos, &[]), "frame rate, Hz is 1e9"),
        (
            "rate.csv",
            vicon_csv("1e308", &names, &pos),
            "frame rate, Hz is 1e308",
        ),
        (
            "scaled.csv",
            trace_csv(&scaled(1e-12), &pos),
            "frame rate, Hz is",
        ),
        (
            "late.csv",
            trace_csv(&shifted(1e11), &pos),
            "frame time, s is 1e11",
        ),
        (
            "negative.csv",
            trace_csv(&shifted(-3.0), &pos),
            "frame time, s is -3",
        ),
        (
            "one-point.csv",
            trace_csv(&times, &one_point),
            "mean link length, m is 0",
        ),
        ("far.csv", trace_csv(&times, &far), "coordinate, m is 1e308"),
        (
            "same-names.csv",
            vicon_csv("10", &vec!["Loopy:C00".to_string(); 36], &pos),
            "\"Loopy:C00\" appears twice",
        ),
        (
            "two-rows.csv",
            trace_csv(&times[..2], &pos[..2]),
            "number of frames is 2",
        ),
    ]
}

/// Good files of the same generator: each must be accepted.
pub fn accepted() -> Vec<(&'static str, Vec<u8>)> {
    let pos = ring(60, 36, 10.0);
    let times: Vec<f64> = (0..60).map(|f| f as f64 / 10.0).collect();
    let mut bom = b"\xef\xbb\xbf".to_vec();
    bom.extend(trace_csv(&times, &pos));
    let mut vicon_bom = b"\xef\xbb\xbf".to_vec();
    vicon_bom.extend(vicon_csv("10", &marker_names(36), &pos));
    vec![
        ("ring.csv", trace_csv(&times, &pos)),
        ("bom.csv", bom),
        ("ring-vicon.csv", vicon_csv("10", &marker_names(36), &pos)),
        ("bom-vicon.csv", vicon_bom),
        ("ring.c3d", c3d(10.0, &pos, &[])),
    ]
}
