//! The emulator's own trace.csv.

use super::*;

fn trace_file(name: &str, rows: &[(f64, Vec<[f64; 2]>)]) -> PathBuf {
    let path = tmp(name, b"");
    let n = rows[0].1.len();
    let mut w = TraceWriter::create(&path, n).unwrap();
    for (t, p) in rows {
        w.push(*t, p, &vec![0.1; n]).unwrap();
    }
    w.finish().unwrap();
    path
}

fn ring_rows(frames: usize, dt: f64) -> Vec<(f64, Vec<[f64; 2]>)> {
    (0..frames)
        .map(|f| {
            (
                0.05 + f as f64 * dt,
                (0..5).map(|m| truth(m, 5, f)).collect(),
            )
        })
        .collect()
}

#[test]
fn trace_reads_through_read_trace() {
    let rows = ring_rows(10, 0.05);
    let rec = read(&trace_file("trace.csv", &rows), &ReadOptions::default()).unwrap();
    assert_eq!(rec.source.format, Format::TraceCsv);
    assert_eq!(rec.source.units, LengthUnit::Metre);
    assert!(rec.source.floor.is_none());
    assert_eq!(rec.source.first_frame, 0);
    assert!((rec.source.frame_rate_hz - 20.0).abs() < 1e-9);
    assert_eq!(rec.source.markers[4].name, "cell4");
    assert_eq!(rec.times_s[0], 0.05);
    for (f, (_, p)) in rows.iter().enumerate() {
        assert_eq!(&rec.positions[f], p);
    }
    assert!(rec.valid.iter().all(|v| *v));
    assert!(rec.source.gaps.is_empty());
}

#[test]
fn trace_nan_position_is_an_error() {
    let mut rows = ring_rows(6, 0.05);
    rows[3].1[2][1] = f64::NAN;
    let k = kind(read(&trace_file("nan.csv", &rows), &ReadOptions::default()));
    assert!(
        matches!(&k, ErrorKind::NotFinite { at: Position::Row(4), what, .. } if what == "y2"),
        "{k}"
    );
}

#[test]
fn trace_time_must_increase_evenly() {
    let mut rows = ring_rows(6, 0.05);
    rows.remove(3); // a missing sample
    let k = kind(read(&trace_file("gap.csv", &rows), &ReadOptions::default()));
    assert!(
        matches!(
            k,
            ErrorKind::TimeStep {
                at: Position::Row(4),
                ..
            }
        ),
        "{k}"
    );
    let mut rows = ring_rows(6, 0.05);
    rows[2].0 = rows[1].0; // repeated time
    let k = kind(read(&trace_file("rep.csv", &rows), &ReadOptions::default()));
    assert!(
        matches!(
            k,
            ErrorKind::TimeStep {
                at: Position::Row(3),
                ..
            }
        ),
        "{k}"
    );
    let k = kind(read(
        &trace_file("one.csv", &ring_rows(1, 0.05)),
        &ReadOptions::default(),
    ));
    assert!(
        matches!(
            k,
            ErrorKind::OutOfBound {
                field: "number of frames",
                ..
            }
        ),
        "{k}"
    );
}

#[test]
fn trace_format_errors_come_from_read_trace_with_line() {
    let k = kind(read_str(
        "short.csv",
        "t,x0,y0,theta0,x1,y1,theta1,x2,y2,theta2\n0,1,2,3,4,5,6,7,8,9\n0.1,1,2\n",
    ));
    assert!(
        matches!(
            k,
            ErrorKind::Trace {
                at: Position::Line(3),
                ..
            }
        ),
        "{k}"
    );
    let opts = ReadOptions {
        format: Some(Format::TraceCsv),
        ..ReadOptions::default()
    };
    let k = kind(read(&tmp("hdr.csv", b"t,x0,y1,theta0\n"), &opts));
    assert!(
        matches!(
            k,
            ErrorKind::Trace {
                at: Position::Line(1),
                ..
            }
        ),
        "{k}"
    );
}

// ---- Vicon CSV -----------------------------------------------------------
