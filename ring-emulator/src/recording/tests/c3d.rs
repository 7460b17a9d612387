//! C3D files.

use super::*;

fn fixture(name: &str) -> Vec<u8> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/mocap");
    std::fs::read(dir.join(name)).unwrap()
}

fn read_bytes(name: &str, bytes: &[u8]) -> Result<Recording, RecordingError> {
    read(&tmp(name, bytes), &ReadOptions::default())
}

#[test]
fn c3d_reads_rate_units_labels_and_invalid_points() {
    let rec = read_bytes("z.c3d", &fixture("c3d_zup.c3d")).unwrap();
    let s = &rec.source;
    assert_eq!(s.format, Format::C3d);
    assert_eq!(
        (s.frame_rate_hz, s.units, s.first_frame),
        (10.0, LengthUnit::Millimetre, 1)
    );
    assert_eq!(s.markers[7].name, "Loopy:C07");
    assert_eq!(s.floor.as_ref().unwrap().declared, Some(SignedAxis::PlusZ));
    assert!(s
        .gaps
        .iter()
        .any(|g| g.marker_index == 25 && g.kind == GapKind::TooLong));
}

fn find(bytes: &[u8], what: &[u8]) -> usize {
    bytes.windows(what.len()).position(|w| w == what).unwrap()
}

#[test]
fn c3d_unknown_units_and_zero_rate_are_errors() {
    let mut b = fixture("c3d_zup.c3d");
    let at = find(&b, b"UNITS");
    let mm = at + find(&b[at..], b"mm");
    b[mm..mm + 2].copy_from_slice(b"in");
    let k = kind(read_bytes("in.c3d", &b));
    assert!(
        matches!(&k, ErrorKind::Units { at: Position::Parameter("POINT:UNITS"), found } if found == "in"),
        "{k}"
    );

    let mut b = fixture("c3d_zup.c3d");
    b[20..24].copy_from_slice(&0f32.to_le_bytes()); // header rate
    let at = find(&b, b"RATE");
    let ten = at + find(&b[at..], &10f32.to_le_bytes());
    b[ten..ten + 4].copy_from_slice(&0f32.to_le_bytes()); // POINT:RATE
    let k = kind(read_bytes("rate.c3d", &b));
    assert!(
        matches!(
            k,
            ErrorKind::FrameRate {
                at: Position::Parameter("POINT:RATE"),
                ..
            }
        ),
        "{k}"
    );
}

#[test]
fn c3d_header_bounds_are_checked_before_c3dio() {
    let good = fixture("c3d_zup.c3d");
    let patched = |at: usize, bytes: &[u8]| {
        let mut b = good.clone();
        b[at..at + bytes.len()].copy_from_slice(bytes);
        kind(read(
            &tmp("h.c3d", &b),
            &ReadOptions {
                format: Some(Format::C3d),
                ..ReadOptions::default()
            },
        ))
    };
    let k = patched(0, &[0]);
    assert!(
        matches!(
            k,
            ErrorKind::C3dHeader {
                field: "the parameter block number",
                found: 0.0,
                ..
            }
        ),
        "{k}"
    );
    let k = patched(16, &1u16.to_le_bytes());
    assert!(
        matches!(
            k,
            ErrorKind::C3dHeader {
                field: "the data start block",
                ..
            }
        ),
        "{k}"
    );
    let k = patched(8, &0u16.to_le_bytes());
    assert!(
        matches!(
            k,
            ErrorKind::C3dHeader {
                field: "the last frame",
                ..
            }
        ),
        "{k}"
    );
    let k = patched(512 + 3, &[0x99]);
    assert!(
        matches!(
            k,
            ErrorKind::C3dHeader {
                field: "the processor type",
                found: 153.0,
                ..
            }
        ),
        "{k}"
    );
    // Truncated: whole frames missing, or the last frame cut.
    for cut in [good.len() / 2, good.len() - 300] {
        let k = kind(read_bytes("cut.c3d", &good[..cut]));
        assert!(
            matches!(
                k,
                ErrorKind::C3dHeader {
                    field: "the file length" | "the frame range (last - first + 1)",
                    ..
                } | ErrorKind::C3dFrames { .. }
            ),
            "{k}"
        );
        assert!(k.to_string().contains("60"), "{k}");
    }
    let k = kind(read_bytes("tiny.c3d", &good[..100]));
    assert!(
        matches!(
            k,
            ErrorKind::C3dHeader {
                field: "the file length",
                ..
            }
        ),
        "{k}"
    );
}

#[test]
fn corrupt_c3d_never_panics() {
    let good = fixture("c3d_zup.c3d");
    let opts = ReadOptions {
        format: Some(Format::C3d),
        ..ReadOptions::default()
    };
    let path = tmp("fuzz.c3d", b"");
    let mut rng = fastrand::Rng::with_seed(7);
    let mut log = String::new();
    for i in 0..300 {
        let mut b = good.clone();
        if i % 3 == 0 {
            b.truncate(rng.usize(0..good.len()));
        } else {
            // Flip bytes in the header and parameter blocks.
            for _ in 0..1 + i % 4 {
                let at = rng.usize(0..2048.min(b.len()));
                b[at] = rng.u8(..);
            }
        }
        std::fs::write(&path, &b).unwrap();
        if let Err(e) = read(&path, &opts) {
            let _ = writeln!(log, "{e}");
        }
    }
    assert!(!log.is_empty());
}
