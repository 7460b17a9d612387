//! `recording` on the committed fixtures (tests/fixtures/mocap, written by
//! its generate.py from one 6 s motion of a real run): every format gives the
//! same positions to the precision it carries, and the generated gaps are
//! counted and excluded as generated.

use std::path::{Path, PathBuf};

use ring_emulator::recording::{
    invariants, read, Format, GapKind, LengthUnit, ReadOptions, Recording, SignedAxis, SourceInfo,
    VerticalChoice,
};

const MOCAP: [&str; 4] = [
    "vicon_zup.csv",
    "vicon_yup.csv",
    "c3d_zup.c3d",
    "c3d_yup.c3d",
];
const FRAMES: usize = 60;
const CELLS: usize = 36;
/// generate.py's GAPS, in marker order: (marker, first frame, frames, kind)
/// under the default maximum gap of 0.5 s = 5 frames at 10 Hz.
const GAPS: [(usize, usize, usize, GapKind); 5] = [
    (0, 0, 2, GapKind::Leading),
    (3, 10, 2, GapKind::Interpolated),
    (17, 30, 5, GapKind::Interpolated),
    (25, 40, 12, GapKind::TooLong),
    (35, 57, 3, GapKind::Trailing),
];

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/mocap")
        .join(name)
}

fn load(name: &str) -> Recording {
    read(&fixture(name), &ReadOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn in_gap(m: usize, f: usize) -> Option<GapKind> {
    GAPS.iter()
        .find(|g| g.0 == m && (g.1..g.1 + g.2).contains(&f))
        .map(|g| g.3)
}

/// Equal positions, NaN included.
fn same(a: &Recording, b: &Recording) -> bool {
    let bits = |r: &Recording| -> Vec<u64> {
        r.positions
            .iter()
            .flatten()
            .flatten()
            .map(|v| v.to_bits())
            .collect()
    };
    bits(a) == bits(b) && a.valid == b.valid
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[test]
fn all_formats_give_the_same_positions() {
    let trace = load("trace.csv");
    assert_eq!((trace.len(), trace.cells()), (FRAMES, CELLS));
    let c3d = load("c3d_zup.c3d");
    for name in MOCAP {
        let rec = load(name);
        assert_eq!((rec.len(), rec.cells()), (FRAMES, CELLS), "{name}");
        // The CSVs carry the trace's own 1 um decimals (as 3 decimals of mm);
        // C3D carries float32 mm, about 3e-5 mm at 600 mm.
        let tol = if name.ends_with(".csv") { 1e-12 } else { 1e-7 };
        for f in 0..FRAMES {
            assert!(
                (rec.times_s[f] - trace.times_s[f]).abs() < 1e-12,
                "{name} t[{f}]"
            );
            for m in 0..CELLS {
                let (p, q) = (rec.positions[f][m], trace.positions[f][m]);
                match in_gap(m, f) {
                    None => assert!(dist(p, q) <= tol, "{name} [{f}][{m}]: {p:?} vs {q:?}"),
                    // Up to 0.6 s of a slow ring: linear fill within 1 mm.
                    Some(GapKind::Interpolated) => {
                        assert!(
                            dist(p, q) < 1e-3,
                            "{name} [{f}][{m}] filled {p:?}, true {q:?}"
                        );
                        assert!(dist(p, c3d.positions[f][m]) <= 1e-7, "{name} [{f}][{m}]");
                    }
                    Some(_) => assert!(p[0].is_nan() && p[1].is_nan(), "{name} [{f}][{m}]"),
                }
            }
        }
    }
}

#[test]
fn gaps_are_counted_and_excluded_as_generated() {
    for name in MOCAP {
        let rec = load(name);
        let s = &rec.source;
        assert_eq!(s.max_gap_frames, 5, "{name}");
        let got: Vec<_> = s
            .gaps
            .iter()
            .map(|g| (g.marker_index, g.first, g.frames, g.kind))
            .collect();
        assert_eq!(got, GAPS, "{name}");
        assert_eq!(s.gaps[3].marker, "Loopy:C25");
        assert!((s.gaps[3].start_s - 4.0).abs() < 1e-12 && (s.gaps[3].end_s - 5.1).abs() < 1e-12);
        assert_eq!(s.interpolated_frames, 2 + 5, "{name}");
        assert_eq!(s.excluded_frames, 2 + 12 + 3, "{name}");
        assert_eq!(s.markers[17].interpolated_frames, 5);
        assert_eq!(s.markers[25].missing_frames, 12);
        assert_eq!(rec.valid_windows(), vec![2..40, 52..57], "{name}");
    }
    let trace = load("trace.csv");
    assert!(trace.source.gaps.is_empty() && trace.valid.iter().all(|v| *v));
}

#[test]
fn floor_of_each_fixture() {
    for (name, up, declared) in [
        ("vicon_zup.csv", SignedAxis::PlusZ, None),
        ("vicon_yup.csv", SignedAxis::PlusY, None),
        ("c3d_zup.c3d", SignedAxis::PlusZ, Some(SignedAxis::PlusZ)),
        ("c3d_yup.c3d", SignedAxis::PlusY, Some(SignedAxis::PlusY)),
    ] {
        let rec = load(name);
        let fl = rec.source.floor.as_ref().unwrap();
        assert_eq!(
            (fl.vertical, fl.declared, fl.chosen_by),
            (up, declared, VerticalChoice::Fit),
            "{name}"
        );
        assert!(fl.tilt_deg < 0.5 && fl.flatness < 0.01, "{name}: {fl:?}");
        assert!((fl.height_m - 0.045).abs() < 1e-3, "{name}: {fl:?}");
        assert_eq!(rec.source.units, LengthUnit::Millimetre);
        assert_eq!(rec.source.frame_rate_hz, 10.0);
        assert_eq!(rec.source.first_frame, 1);
    }
    assert_eq!(
        load("vicon_yup.csv").source.floor.unwrap().floor_axes,
        [SignedAxis::PlusX, SignedAxis::MinusZ]
    );
    assert!(load("trace.csv").source.floor.is_none());
}

#[test]
fn source_info_is_the_summary_source_block() {
    let s = load("c3d_zup.c3d").source;
    let v = serde_json::to_value(&s).unwrap();
    assert_eq!(v["format"], "c3d");
    assert_eq!(v["frame_rate_hz"], 10.0);
    assert_eq!(v["marker_count"], 36);
    assert_eq!(v["units"], "mm");
    assert_eq!(v["floor"]["vertical"], "+Z");
    assert_eq!(v["gaps"][3]["kind"], "too_long");
    assert_eq!(v["markers"][25]["missing_frames"], 12);
    assert!(v["file"].as_str().unwrap().ends_with("c3d_zup.c3d"));
    let back: SourceInfo = serde_json::from_value(v).unwrap();
    assert_eq!(back, s);
}

#[test]
fn the_content_not_the_name_decides_the_format() {
    let dir = std::env::temp_dir().join(format!("loopy-recording-it-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (from, to, format) in [
        ("vicon_zup.csv", "capture.c3d", Format::ViconCsv),
        ("c3d_zup.c3d", "capture.csv", Format::C3d),
        ("trace.csv", "capture.txt", Format::TraceCsv),
    ] {
        let path = dir.join(to);
        std::fs::copy(fixture(from), &path).unwrap();
        let rec = read(&path, &ReadOptions::default()).unwrap();
        assert_eq!(rec.source.format, format);
        assert!(same(&rec, &load(from)), "{from}");
    }
}

#[test]
fn bare_marker_names_reorder_every_format() {
    let reversed: Vec<String> = (0..CELLS).rev().map(|i| format!("C{i:02}")).collect();
    let opts = ReadOptions {
        markers: Some(reversed),
        ..ReadOptions::default()
    };
    for name in ["vicon_zup.csv", "c3d_yup.c3d"] {
        let base = load(name);
        let rec = read(&fixture(name), &opts).unwrap();
        assert_eq!(rec.source.markers[0].name, "Loopy:C35");
        for f in 0..FRAMES {
            for m in 0..CELLS {
                let (p, q) = (rec.positions[f][m], base.positions[f][CELLS - 1 - m]);
                assert!(
                    p == q || (p[0].is_nan() && q[0].is_nan()),
                    "{name} [{f}][{m}]"
                );
            }
        }
        // Marker 25 is now cell 10.
        assert!(rec
            .source
            .gaps
            .iter()
            .any(|g| g.marker_index == 10 && g.kind == GapKind::TooLong));
    }
}

/// The invariants of `recording::invariants` (the fuzz targets' checks) on
/// the crafted files, the generator's good files and random corruptions of
/// every fixture: no panic, a refusal names the file, an accepted file is
/// inside every bound with finite figures.
#[test]
fn the_fuzz_invariants_hold_on_crafted_and_corrupted_files() {
    let dir = std::env::temp_dir().join(format!("loopy-rec-inv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let opts = ReadOptions::default();
    for (name, bytes, _) in invariants::crafted() {
        let p = dir.join(name);
        std::fs::write(&p, &bytes).unwrap();
        let got = invariants::check_file(&p, &opts).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(got.is_none(), "{name} was accepted");
    }
    for (name, bytes) in invariants::accepted() {
        let p = dir.join(name);
        std::fs::write(&p, &bytes).unwrap();
        let got = invariants::check_file(&p, &opts).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(got.is_some(), "{name} was refused");
    }
    let mut rng = fastrand::Rng::with_seed(11);
    for name in ["trace.csv", "vicon_zup.csv", "c3d_zup.c3d"] {
        let good = std::fs::read(fixture(name)).unwrap();
        let p = dir.join(format!("mutated-{name}"));
        for i in 0..60 {
            let mut b = good.clone();
            match i % 3 {
                0 => b.truncate(rng.usize(0..good.len())),
                1 => {
                    for _ in 0..1 + i % 5 {
                        let at = rng.usize(0..b.len().min(3000));
                        b[at] = rng.u8(..);
                    }
                }
                _ => {
                    let at = rng.usize(0..b.len());
                    b[at] = *b"0123456789-.e,\n".get(rng.usize(0..15)).unwrap_or(&b'0');
                }
            }
            std::fs::write(&p, &b).unwrap();
            if let Err(e) = invariants::check_file(&p, &opts) {
                panic!("{name} mutation {i}: {e}");
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Found by the `c3d` fuzz target: a group id of -127 made c3dio number its
/// missing standard groups past 127 (an i8 overflow, a panic in debug
/// builds). The pre-scan refuses it first.
#[test]
fn regression_a_c3d_group_id_past_119_is_refused_before_c3dio() {
    let dir = std::env::temp_dir().join(format!("loopy-rec-gid-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut b = invariants::c3d(10.0, &invariants::ring(60, 36, 10.0), &[]);
    // The first group (POINT) is the first entry: its id byte at 512 + 4 + 1.
    assert_eq!(&b[512 + 6..512 + 11], b"POINT");
    b[512 + 5] = (-127i8) as u8;
    let p = dir.join("gid.c3d");
    std::fs::write(&p, &b).unwrap();
    let e = read(&p, &ReadOptions::default()).unwrap_err().to_string();
    assert!(e.contains("a group id is -127, expected -1 to -119"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
