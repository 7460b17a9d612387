//! Unit tests: each format, each variant, each error. Files are written to a
//! per-process temporary folder; the fixture-based tests are in
//! `tests/recording.rs`.

use std::f64::consts::TAU;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use super::floor::{floor_axes, PlaneFit};
use super::*;
use crate::output::TraceWriter;

fn tmp(name: &str, bytes: &[u8]) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let dir = std::env::temp_dir().join(format!("loopy-recording-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{}-{name}", N.fetch_add(1, Ordering::Relaxed)));
    std::fs::write(&path, bytes).unwrap();
    path
}

fn kind(r: Result<Recording, RecordingError>) -> ErrorKind {
    match r {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.kind,
    }
}

fn read_str(name: &str, text: &str) -> Result<Recording, RecordingError> {
    read(&tmp(name, text.as_bytes()), &ReadOptions::default())
}

/// Floor position of marker `m` of `n` at frame `f`, metres: a ring of
/// radius 0.5 m, numbered counter-clockwise, translating at a constant
/// velocity (so linear interpolation is exact).
fn truth(m: usize, n: usize, f: usize) -> [f64; 2] {
    let a = TAU * m as f64 / n as f64;
    [
        0.5 * a.cos() + 0.002 * f as f64,
        0.5 * a.sin() - 0.001 * f as f64,
    ]
}

/// A synthetic Vicon Nexus Trajectories CSV.
#[derive(Clone)]
struct Csv {
    n: usize,
    frames: usize,
    first_frame: i64,
    rate: &'static str,
    unit: &'static str,
    per_mm: f64,
    sub_frame: bool,
    sep: char,
    subject: &'static str,
    yup: bool,
    derivatives: bool,
    missing: Vec<(usize, usize)>,
}

impl Default for Csv {
    fn default() -> Self {
        Csv {
            n: 4,
            frames: 12,
            first_frame: 1,
            rate: "100",
            unit: "mm",
            per_mm: 1.0,
            sub_frame: true,
            sep: ',',
            subject: "Loopy",
            yup: false,
            derivatives: false,
            missing: vec![],
        }
    }
}

impl Csv {
    fn name(&self, m: usize) -> String {
        format!("{}:C{m:02}", self.subject)
    }

    fn comps(&self) -> &'static [&'static str] {
        if self.derivatives {
            &["X", "Y", "Z", "X'", "Y'", "Z'"]
        } else {
            &["X", "Y", "Z"]
        }
    }

    fn header(&self) -> String {
        let s = self.sep.to_string();
        let lead = if self.sub_frame { 2 } else { 1 };
        let k = self.comps().len();
        let mut names = vec![String::new(); lead];
        let mut comps = vec!["Frame".to_string()];
        let mut units = vec![String::new(); lead];
        if self.sub_frame {
            comps.push("Sub Frame".into());
        }
        for m in 0..self.n {
            names.push(self.name(m));
            names.extend(std::iter::repeat_n(String::new(), k - 1));
            comps.extend(self.comps().iter().map(|c| c.to_string()));
            units.extend(std::iter::repeat_n(self.unit.to_string(), k));
        }
        format!(
            "Trajectories\n{}\n{}\n{}\n{}\n",
            self.rate,
            names.join(&s),
            comps.join(&s),
            units.join(&s)
        )
    }

    fn row(&self, f: usize) -> String {
        let mut fields = vec![(self.first_frame + f as i64).to_string()];
        if self.sub_frame {
            fields.push("0".into());
        }
        for m in 0..self.n {
            let extra = self.comps().len() - 3;
            if self.missing.contains(&(m, f)) {
                fields.extend(std::iter::repeat_n(String::new(), 3 + extra));
                continue;
            }
            let [x, y] = truth(m, self.n, f);
            let h = 0.045 + 0.0005 * (m as f64).sin();
            let xyz = if self.yup { [x, h, -y] } else { [x, y, h] };
            for v in xyz {
                fields.push(format!("{:.4}", v * 1000.0 * self.per_mm));
            }
            fields.extend(std::iter::repeat_n("0.1".to_string(), extra));
        }
        fields.join(&self.sep.to_string())
    }

    fn text(&self) -> String {
        let mut t = self.header();
        for f in 0..self.frames {
            t.push_str(&self.row(f));
            t.push('\n');
        }
        t
    }
}

fn assert_close(a: &Recording, b: &Recording, tol: f64) {
    assert_eq!(a.len(), b.len());
    assert_eq!(a.valid, b.valid);
    for (ta, tb) in a.times_s.iter().zip(&b.times_s) {
        assert!((ta - tb).abs() < 1e-12, "{ta} vs {tb}");
    }
    for (ra, rb) in a.positions.iter().zip(&b.positions) {
        for (pa, pb) in ra.iter().zip(rb) {
            for k in 0..2 {
                let same_nan = pa[k].is_nan() && pb[k].is_nan();
                assert!(same_nan || (pa[k] - pb[k]).abs() <= tol, "{pa:?} vs {pb:?}");
            }
        }
    }
}

// ---- detection -----------------------------------------------------------

#[test]
fn detects_formats_from_content() {
    let mut c3d = vec![0u8; 1024];
    c3d[0] = 2;
    c3d[1] = 0x50;
    assert_eq!(detect(&c3d), Some(Format::C3d));
    assert_eq!(detect(b"t,x0,y0,theta0\n0,1,2,3\n"), Some(Format::TraceCsv));
    assert_eq!(
        detect(Csv::default().text().as_bytes()),
        Some(Format::ViconCsv)
    );
    let sections = format!(
        "\n\nDevices\n1000\n,,Plate\nFrame,Sub Frame,Fx\n,,N\n1,0,2\n\n{}",
        Csv::default().text()
    );
    assert_eq!(detect(sections.as_bytes()), Some(Format::ViconCsv));
    assert_eq!(detect(b"time,a,b\n1,2,3\n"), None);
    // Text whose second byte is 'P' is not C3D.
    assert_eq!(detect(b"XPath,1\n"), None);
}

#[test]
fn unknown_format_says_what_it_saw() {
    let k = kind(read_str("notes.txt", "hello,world\n1,2\n"));
    let msg = k.to_string();
    assert!(matches!(k, ErrorKind::UnknownFormat { .. }));
    assert!(
        msg.contains("hello,world") && msg.contains("Trajectories"),
        "{msg}"
    );
    let k = kind(read(
        &tmp("fake.c3d", b"Frame,1,2\n"),
        &ReadOptions::default(),
    ));
    assert!(
        k.to_string()
            .contains("ends in .c3d but its byte 1 is 0x72"),
        "{k}"
    );
    // The first byte is the one that is wrong, and is named.
    let k = kind(read(
        &tmp("ff.c3d", &[0xff, 0x50, 0, 0]),
        &ReadOptions::default(),
    ));
    assert!(
        k.to_string()
            .contains("its byte 0 (the parameter block number) is 0xff, expected 0x01 to 0x1f"),
        "{k}"
    );
    let k = kind(read(&tmp("empty.csv", b""), &ReadOptions::default()));
    assert!(k.to_string().contains("empty file"), "{k}");
}

#[test]
fn missing_file_is_an_io_error_naming_the_path() {
    let e = read(Path::new("/nonexistent/x.c3d"), &ReadOptions::default()).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::Io(_)));
    assert!(
        e.to_string().starts_with("/nonexistent/x.c3d: cannot read"),
        "{e}"
    );
}

// ---- trace.csv -----------------------------------------------------------

mod c3d;
mod floor;
mod markers;
mod trace;
mod vicon;
