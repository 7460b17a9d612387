//! `loopy analyze`: a run's own trace gives the run's summary to the bit;
//! the motion-capture fixtures (tests/fixtures/mocap, one motion in every
//! format) give the trace's metrics to the precision each format carries;
//! bad input is refused with exit code 2 and nothing written.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use ring_emulator::jobs::analyze::{analyze, AnalyzeSpec};
use ring_emulator::jobs::Stop;
use ring_emulator::output::Summary;
use ring_emulator::recording::{
    invariants, read, ErrorKind, GapKind, Position, ReadOptions, Recording,
};

fn loopy() -> Command {
    Command::new(env!("CARGO_BIN_EXE_loopy"))
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("loopy-analyze-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/mocap")
        .join(name)
}

fn ok(o: Output) -> Output {
    assert!(
        o.status.success(),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// `loopy analyze FILE ARGS --out DIR`, its summary.
fn analyzed(file: &Path, args: &[&str], out: &Path) -> Summary {
    ok(loopy()
        .arg("analyze")
        .arg(file)
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap());
    Summary::read(out.join("summary.json")).unwrap()
}

/// omega_mc, omega_me, omega_ce, turning distance.
fn figures(s: &Summary) -> [f64; 4] {
    [s.omega_mc, s.omega_me, s.omega_ce, s.turning_distance]
}

fn largest_difference(a: &Summary, b: &Summary) -> f64 {
    figures(a)
        .iter()
        .zip(figures(b))
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Runs `loopy run ARGS`, analyzes its trace, and checks the metrics agree
/// to 1e-9 (they are the same samples, so they agree to the bit).
fn reproduces(tag: &str, args: &[&str]) {
    let run = scratch(&format!("{tag}-run"));
    let out = scratch(&format!("{tag}-out"));
    ok(loopy()
        .arg("run")
        .args(args)
        .arg("--out")
        .arg(&run)
        .output()
        .unwrap());
    let want = Summary::read(run.join("summary.json")).unwrap();
    let got = analyzed(&run.join("trace.csv"), &[], &out);
    assert_eq!(got.lobes, want.lobes, "{tag}");
    let d = largest_difference(&got, &want);
    assert!(
        d <= 1e-9,
        "{tag}: {:?} against {:?}",
        figures(&got),
        figures(&want)
    );
    assert_eq!(
        figures(&got).map(f64::to_bits),
        figures(&want).map(f64::to_bits),
        "{tag}"
    );
    assert_eq!(got.seconds, want.seconds);
    assert_eq!(
        (got.mode.as_str(), got.physics.model.as_str()),
        ("recording", "recording")
    );
    assert_eq!(got.physics.friction, "none");
    assert!((got.physics.link_length_m - 0.1).abs() < 1e-6);
    let src = got.source.as_ref().expect("a source block");
    assert_eq!(src["format"], "trace_csv");
    assert_eq!(src["frame_rate_hz"], 50.0);
    assert_eq!(src["marker_count"], 36);
    assert!(out.join("omega.png").is_file() && out.join("ring.html").is_file());
    let _ = std::fs::remove_dir_all(&run);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_default_runs_trace_gives_its_own_summary() {
    reproduces("default", &["--mode", "fast"]);
}

#[test]
fn a_coulomb_run_with_limp_cells_gives_its_own_summary() {
    // Limp cells make the dominant mode jump: every sample must be the same.
    reproduces(
        "coulomb",
        &[
            "--mode",
            "fast",
            "--seconds",
            "200",
            "--friction",
            "coulomb",
            "--servo",
            "torque-limited",
            "--fail",
            "0,1,2,3,4,5,6,7,8,9,10,11",
        ],
    );
}

#[test]
fn json_alone_writes_only_the_json_with_the_window() {
    let dir = scratch("json");
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("a.json");
    ok(loopy()
        .arg("analyze")
        .arg(fixture("trace.csv"))
        .args([
            "--from",
            "1",
            "--to",
            "5",
            "--model",
            "mujoco-test",
            "--param",
            "v=1",
            "--param",
            "s=0.75",
            "--json",
        ])
        .arg(&json)
        .current_dir(&dir)
        .output()
        .unwrap());
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["a.json"]);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let w = &v["window"];
    assert_eq!((w["t0"].as_f64(), w["t1"].as_f64()), (Some(1.0), Some(5.0)));
    assert!(w["omega_ce_std"].as_f64().is_some());
    assert_eq!(v["summary"]["physics"]["model"], "mujoco-test");
    assert_eq!(v["summary"]["params"]["v"], 1.0);
    // With v and s the analytic omega_mc is given: -2 pi v / (N s).
    let a = v["summary"]["omega_mc_analytic"].as_f64().unwrap();
    assert!(
        (a + std::f64::consts::TAU / (36.0 * 0.75)).abs() < 1e-6,
        "{a}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The mocap fixtures: 10 Hz, 60 frames, generate.py's gaps (recording.rs).
const MOCAP: [&str; 4] = [
    "vicon_zup.csv",
    "vicon_yup.csv",
    "c3d_zup.c3d",
    "c3d_yup.c3d",
];

/// How far a format's metrics may be from the trace's. The CSVs carry the
/// trace's own 1 um (3 decimals of mm): measured 1e-14 rad/s. C3D carries
/// float32 mm (about 3e-5 mm at 600 mm), and the fixture's young pattern
/// deviates from the circle by only about 0.4 mm (amplitude 0.0036 rad), so
/// its phase and rates move more: measured 1.2e-6 rad/s.
fn tolerance(name: &str) -> f64 {
    if name.ends_with(".csv") {
        1e-9
    } else {
        1e-5
    }
}

#[test]
fn every_format_gives_the_traces_metrics_where_no_marker_is_missing() {
    // Frames 12 to 29 (1.2 to 2.9 s) have every marker in every file.
    let window = ["--from", "1.2", "--to", "2.9"];
    let base = scratch("mocap-window");
    let trace = analyzed(&fixture("trace.csv"), &window, &base.join("trace"));
    for name in MOCAP {
        let s = analyzed(&fixture(name), &window, &base.join(format!("{name}.out")));
        let d = largest_difference(&s, &trace);
        assert!(
            d <= tolerance(name),
            "{name}: {d:e}: {:?} against {:?}",
            figures(&s),
            figures(&trace)
        );
        assert_eq!(s.lobes, trace.lobes, "{name}");
    }
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn gaps_are_counted_and_every_format_agrees_over_the_whole_recording() {
    let base = scratch("mocap-gaps");
    let first = analyzed(&fixture(MOCAP[0]), &[], &base.join("first"));
    let src = first.source.as_ref().unwrap();
    assert_eq!(src["format"], "vicon_csv");
    assert_eq!(src["frame_rate_hz"], 10.0);
    assert_eq!(src["gaps"].as_array().unwrap().len(), 5);
    assert_eq!(src["interpolated_frames"], 7);
    // Frames 0-1 (leading), 40-51 (too long), 57-59 (trailing).
    assert_eq!(src["excluded_frames"], 17);
    assert!(src["floor"]["tilt_deg"].as_f64().unwrap() < 1.0);
    for name in &MOCAP[1..] {
        let s = analyzed(&fixture(name), &[], &base.join(format!("{name}.out")));
        let d = largest_difference(&s, &first);
        assert!(d <= tolerance(name), "{name}: {d:e}");
        assert_eq!(s.source.as_ref().unwrap()["excluded_frames"], 17, "{name}");
    }
    let _ = std::fs::remove_dir_all(&base);
}

/// The trace's recording with the gaps of `mocap` made in it: the frames it
/// excludes excluded, the marker-frames it interpolates taken from it.
fn with_gaps_of(mut trace: Recording, mocap: &Recording) -> Recording {
    trace.valid.clone_from(&mocap.valid);
    for g in &mocap.source.gaps {
        if g.kind == GapKind::Interpolated {
            for f in g.first..g.first + g.frames {
                trace.positions[f][g.marker_index] = mocap.positions[f][g.marker_index];
            }
        }
    }
    trace
}

#[test]
fn with_the_same_gaps_every_format_gives_the_traces_metrics() {
    let spec = AnalyzeSpec {
        from: None,
        to: None,
        model: "recording".into(),
        params: Default::default(),
    };
    let stop = Stop::default();
    let trace = read(&fixture("trace.csv"), &ReadOptions::default()).unwrap();
    let full = analyze(&trace, &spec, &stop).unwrap().window;
    for name in MOCAP {
        let mocap = read(&fixture(name), &ReadOptions::default()).unwrap();
        let got = analyze(&mocap, &spec, &stop).unwrap().window;
        let want = analyze(&with_gaps_of(trace.clone(), &mocap), &spec, &stop)
            .unwrap()
            .window;
        let pairs = [
            (got.omega_ce, want.omega_ce),
            (got.omega_me, want.omega_me),
            (got.omega_mc, want.omega_mc),
            (got.turning_distance, want.turning_distance),
            (got.measured_s, want.measured_s),
            (got.speed_tips_m_s, want.speed_tips_m_s),
            (got.speed_valleys_m_s, want.speed_valleys_m_s),
        ];
        for (g, w) in pairs {
            assert!(
                (g - w).abs() <= tolerance(name),
                "{name}: {got:?} against {want:?}"
            );
        }
        assert_eq!(
            (got.lobes, got.excluded_frames),
            (want.lobes, want.excluded_frames)
        );
        // The window runs from 3.0 to 5.6 s (the last valid frame); the
        // frames 40-51 excluded leave 3.9 to 5.2 s out of the means.
        assert!((got.measured_s - 1.3).abs() < 1e-9, "{got:?}");
        assert!(full.measured_s > got.measured_s);
    }
}

#[test]
fn a_rigidly_turning_ring_has_each_cells_speed_omega_r_at_tips_and_valleys() {
    use ring_emulator::measure::{centroid, exterior_angles};
    let mut rec = read(&fixture("trace.csv"), &ReadOptions::default()).unwrap();
    let n = rec.cells();
    let first: Vec<_> = rec.positions[0]
        .iter()
        .map(|p| nalgebra::Point2::new(p[0], p[1]))
        .collect();
    let c = centroid(&first);
    let omega = 0.1;
    for (row, &t) in rec.positions.iter_mut().zip(&rec.times_s) {
        let (sin, cos) = (omega * t).sin_cos();
        for (q, p) in row.iter_mut().zip(&first) {
            let (dx, dy) = (p.x - c.x, p.y - c.y);
            *q = [c.x + cos * dx - sin * dy, c.y + sin * dx + cos * dy];
        }
    }
    // The shape does not change, so the tips and valleys are the same cells
    // throughout, each moving at omega r along its chord.
    let mut angles = vec![0.0; n];
    exterior_angles(&first, &mut angles);
    let mut sorted = angles.clone();
    sorted.sort_by(f64::total_cmp);
    let dt = rec.times_s[1] - rec.times_s[0];
    let chord = 2.0 * (omega * dt / 2.0).sin() / dt;
    let mean_speed = |pick: &dyn Fn(f64) -> bool| {
        let r: Vec<f64> = (0..n)
            .filter(|&i| pick(angles[i]))
            .map(|i| chord * (first[i] - c).norm())
            .collect();
        r.iter().sum::<f64>() / r.len() as f64
    };
    let (lo, hi) = (sorted[n / 4], sorted[3 * n / 4]);
    let spec = AnalyzeSpec {
        from: None,
        to: None,
        model: "recording".into(),
        params: Default::default(),
    };
    let w = analyze(&rec, &spec, &Stop::default()).unwrap().window;
    let tips = mean_speed(&|a| a >= hi);
    let valleys = mean_speed(&|a| a <= lo && a < hi);
    assert!(
        (w.speed_tips_m_s - tips).abs() < 1e-9 * tips,
        "{w:?} {tips}"
    );
    assert!(
        (w.speed_valleys_m_s - valleys).abs() < 1e-9 * valleys,
        "{w:?} {valleys}"
    );
    assert!((w.omega_ce - omega).abs() < 1e-6, "{w:?}");
}

/// Runs `loopy analyze FILE ARGS --out DIR --json DIR.json` and checks it
/// fails with exit code 2, `needle` on stderr, and writes nothing.
fn refused(file: &Path, args: &[&str], needle: &str) {
    let out = scratch("refused");
    let json = out.with_extension("json");
    let o = loopy()
        .arg("analyze")
        .arg(file)
        .args(args)
        .arg("--out")
        .arg(&out)
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{}: {err}", file.display());
    assert!(
        err.contains(needle),
        "{}: wanted {needle:?} in {err}",
        file.display()
    );
    assert!(
        !out.exists() && !json.exists(),
        "{} wrote output",
        file.display()
    );
}

#[test]
fn bad_input_is_refused_with_exit_code_2_and_nothing_written() {
    let dir = scratch("bad-input");
    std::fs::create_dir_all(&dir).unwrap();
    let write = |name: &str, bytes: &[u8]| {
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    };
    let trace = std::fs::read(fixture("trace.csv")).unwrap();
    let vicon = std::fs::read(fixture("vicon_zup.csv")).unwrap();
    let c3d = std::fs::read(fixture("c3d_zup.c3d")).unwrap();
    let cut = |b: &[u8], at: f64| b[..(b.len() as f64 * at) as usize].to_vec();

    refused(
        &write("cut.csv", &cut(&trace, 0.5)),
        &[],
        "fields, expected 109",
    );
    refused(
        &write("cut-vicon.csv", &cut(&vicon, 0.5)),
        &[],
        "fields, expected",
    );
    refused(&write("cut.c3d", &cut(&c3d, 0.7)), &[], "C3D");
    let nan = String::from_utf8(trace.clone())
        .unwrap()
        .replacen("-0.051913", "NaN", 1);
    refused(&write("nan.csv", nan.as_bytes()), &[], "is not finite");
    let nan = String::from_utf8(vicon.clone())
        .unwrap()
        .replacen("48.077", "NaN", 1);
    refused(
        &write("nan-vicon.csv", nan.as_bytes()),
        &[],
        "Loopy:C01 X: NaN is not finite",
    );
    refused(
        &fixture("vicon_zup.csv"),
        &["--markers", "C01,C02"],
        "2 markers selected, at least 3",
    );
    refused(
        &fixture("c3d_zup.c3d"),
        &["--markers", "C01,C02,C99"],
        "marker \"C99\" is not in the file",
    );
    refused(
        &write("notes.txt", b"frame,x,y\n1,2,3\n"),
        &[],
        "unknown format",
    );
    refused(
        &write("empty.c3d", b""),
        &[],
        "unknown format (an empty file",
    );
    refused(
        &fixture("trace.csv"),
        &["--from", "7"],
        "no valid frame from 7 s",
    );
    refused(
        &fixture("trace.csv"),
        &["--from", "-1"],
        "--from must be a number from 0 to 100000",
    );
    refused(
        &fixture("trace.csv"),
        &["--param", "beta=3"],
        "analyze takes only v=VALUE and s=VALUE",
    );
    refused(&dir.join("missing.csv"), &[], "cannot read");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The hostile files of the issue (made by `recording::invariants`, not
/// checked in): each is refused with exit code 2, a message that names the
/// file, the field and the bound, and nothing written.
#[test]
fn crafted_recordings_are_refused_naming_the_file_field_and_bound() {
    let dir = scratch("crafted");
    std::fs::create_dir_all(&dir).unwrap();
    for (name, bytes, needle) in invariants::crafted() {
        let p = dir.join(name);
        std::fs::write(&p, &bytes).unwrap();
        refused(&p, &[], needle);
        refused(&p, &[], &p.display().to_string());
        refused(&p, &[], "expected");
    }
    for (name, bytes) in invariants::accepted() {
        let p = dir.join(name);
        std::fs::write(&p, &bytes).unwrap();
        ok(loopy()
            .arg("analyze")
            .arg(&p)
            .arg("--out")
            .arg(dir.join(format!("{name}.out")))
            .output()
            .unwrap());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The C3D that claims 2^47 frames is refused by the pre-scan, before c3dio
/// allocates anything: the error is the scan's, naming the parameter.
#[test]
fn a_c3d_claiming_2_pow_47_frames_is_refused_before_c3dio() {
    let dir = scratch("long-frames");
    std::fs::create_dir_all(&dir).unwrap();
    let (name, bytes, _) = invariants::crafted().remove(0);
    assert_eq!(name, "long-frames.c3d");
    assert!((130_000..140_000).contains(&bytes.len()), "{}", bytes.len());
    let p = dir.join(name);
    std::fs::write(&p, &bytes).unwrap();
    let e = read(&p, &ReadOptions::default()).unwrap_err();
    assert!(
        matches!(
            e.kind,
            ErrorKind::C3dHeader {
                at: Position::Parameter("POINT:LONG_FRAMES"),
                ..
            }
        ),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A 2-row trace is a reading error with its bound, not a writing one.
#[test]
fn a_two_row_trace_is_refused_while_reading() {
    let dir = scratch("two-rows");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("two.csv");
    let rows = invariants::ring(2, 5, 10.0);
    std::fs::write(&p, invariants::trace_csv(&[0.0, 0.1], &rows)).unwrap();
    refused(
        &p,
        &[],
        "two.csv: the data rows: number of frames is 2, expected a whole number from 4",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The floor messages name the flag, not the library option.
#[test]
fn floor_messages_name_the_vertical_flag() {
    let dir = scratch("tilted");
    std::fs::create_dir_all(&dir).unwrap();
    let vicon = String::from_utf8(std::fs::read(fixture("vicon_zup.csv")).unwrap()).unwrap();
    // Markers raised with x: a floor tilted about 45 degrees.
    let tilted: String = vicon
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let numbers = f.len() > 4 && f[0].parse::<u32>().is_ok();
            if !numbers {
                return format!("{l}\n");
            }
            let mut out: Vec<String> = f.iter().map(|s| s.to_string()).collect();
            for m in (2..f.len()).step_by(3) {
                if let (Ok(x), Ok(_)) = (f[m].parse::<f64>(), f[m + 2].parse::<f64>()) {
                    out[m + 2] = format!("{}", x);
                }
            }
            out.join(",") + "\n"
        })
        .collect();
    let p = dir.join("tilted.csv");
    std::fs::write(&p, tilted).unwrap();
    refused(&p, &[], "give the up axis with --vertical");
    let _ = std::fs::remove_dir_all(&dir);
}
