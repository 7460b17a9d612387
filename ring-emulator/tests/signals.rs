//! Ctrl-C (SIGINT) and SIGTERM end every long command cleanly: `run`,
//! `experiment` and `morphospace` give up with exit code 128 + the signal
//! and leave no file (no `.partial`, no directory they made, earlier
//! results untouched); `serve-bus` (and `drive`, see tests/hardware.rs)
//! finish their outputs and exit 0.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use ring_emulator::jobs::run::{run, RunSpec, TRACE_DT};
use ring_emulator::jobs::{Guard, JobError};
use ring_emulator::sim::{Mode, RingConfig};

fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("loopy-signals-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn start(args: &[&str], out: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_loopy"))
        .args(args)
        .arg("--out")
        .arg(out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Waits up to 60 s for `ready`, failing with the child's stderr if it
/// ended first.
fn wait_until(child: &mut Child, what: &str, ready: impl Fn() -> bool) {
    let t0 = Instant::now();
    while !ready() {
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            if let Some(e) = child.stderr.as_mut() {
                let _ = std::io::Read::read_to_string(e, &mut err);
            }
            panic!("ended ({status}) before {what}: {err}");
        }
        assert!(t0.elapsed() < Duration::from_secs(60), "never {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn signal(child: &Child, name: &str) {
    let st = Command::new("kill")
        .args([&format!("-{name}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
}

/// Waits up to 60 s for the child to end; its exit code and stderr.
fn finish(mut child: Child) -> (Option<i32>, String) {
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("did not stop within 60 s of the signal");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let o = child.wait_with_output().unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Every file (not directory) under `dir`.
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(files_under(&p));
        } else {
            out.push(p);
        }
    }
    out
}

fn partials(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.ends_with(".partial"))
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn run_stopped_by_sigint_or_sigterm_leaves_nothing_and_exits_128_plus_the_signal() {
    for (sig, code) in [("INT", 130), ("TERM", 143)] {
        let out = scratch(&format!("run-{sig}"));
        let mut child = start(&["run", "--seconds", "100000", "--trace-every", "10"], &out);
        let partial = out.join("trace.csv.partial");
        wait_until(&mut child, "trace.csv.partial appeared", || {
            partial.exists()
        });
        std::thread::sleep(Duration::from_millis(300));
        signal(&child, sig);
        let (got, err) = finish(child);
        assert_eq!(got, Some(code), "SIG{sig}: {err}");
        assert!(err.contains(&format!("interrupted by SIG{sig}")), "{err}");
        assert!(err.contains("no results written"), "{err}");
        // The run made the directory, so it goes too.
        assert!(!out.exists(), "SIG{sig} left {:?}", partials(&out));
    }
}

#[test]
fn a_stopped_run_keeps_the_results_of_an_earlier_one() {
    let out = scratch("earlier");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("summary.json"), "{\"earlier\": true}\n").unwrap();
    let mut child = start(
        &[
            "run",
            "--mode",
            "fast",
            "--seconds",
            "100000",
            "--trace-every",
            "10",
        ],
        &out,
    );
    let partial = out.join("trace.csv.partial");
    wait_until(&mut child, "trace.csv.partial appeared", || {
        partial.exists()
    });
    signal(&child, "TERM");
    let (got, err) = finish(child);
    assert_eq!(got, Some(143), "{err}");
    assert!(partials(&out).is_empty(), "{:?}", partials(&out));
    assert_eq!(
        std::fs::read_to_string(out.join("summary.json")).unwrap(),
        "{\"earlier\": true}\n"
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn experiment_and_morphospace_stopped_leave_nothing() {
    let out = scratch("exp");
    let mut child = start(&["experiment", "wave-speed", "--mode", "fast"], &out);
    // The directory exists from the start; the files come at the end. The
    // experiment is a sweep: a stop keeps the runs that finished (none
    // here, within a second) and no part of the others.
    wait_until(&mut child, "the output directory appeared", || out.exists());
    std::thread::sleep(Duration::from_millis(500));
    signal(&child, "INT");
    let (got, err) = finish(child);
    assert_eq!(got, Some(130), "{err}");
    assert_eq!(files_under(&out), Vec::<PathBuf>::new());
    let _ = std::fs::remove_dir_all(&out);

    let out = scratch("morph");
    let child = start(&["morphospace", "--seconds", "100000", "--jobs", "2"], &out);
    std::thread::sleep(Duration::from_millis(1500));
    signal(&child, "TERM");
    let (got, err) = finish(child);
    assert_eq!(got, Some(143), "{err}");
    assert_eq!(files_under(&out), Vec::<PathBuf>::new());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn serve_bus_stopped_by_sigterm_writes_its_trace_and_no_partial() {
    let out = scratch("serve");
    let mut child = start(&["serve-bus", "--time-scale", "10"], &out);
    // The first stdout line is the pseudo-terminal: the robot is up.
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    assert!(line.starts_with("/dev/"), "{line}");
    std::thread::sleep(Duration::from_millis(500));
    signal(&child, "TERM");
    let (got, err) = finish(child);
    assert_eq!(got, Some(0), "{err}");
    assert!(partials(&out).is_empty(), "{:?}", partials(&out));
    let trace = ring_emulator::output::read_trace(out.join("trace.csv")).unwrap();
    assert!(!trace.is_empty());
    let _ = std::fs::remove_dir_all(&out);
}

/// The library side: a job whose Stop is set returns Interrupted and
/// writes nothing.
#[test]
fn a_stopped_job_returns_interrupted_and_writes_nothing() {
    let out = scratch("lib");
    let guard = Guard::default();
    guard.stop.request(15);
    let spec = RunSpec {
        ring: RingConfig::new(cell_firmware::Preset::Calibrated3Lobes.params(12)),
        mode: Mode::Fast,
        preset: "calibrated-3-lobes".into(),
        seconds: 60.0,
        fail: Vec::new(),
        progress: false,
        trace_every: TRACE_DT,
        trace_layout: Default::default(),
        guard,
        faults: Default::default(),
        goals: false,
    };
    match run(&spec, Some(&out)) {
        Err(JobError::Interrupted { signal: 15 }) => {}
        r => panic!("{:?}", r.map(|o| o.summary)),
    }
    assert!(!out.exists());
}
