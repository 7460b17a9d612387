//! The `loopy` binary: the main job end to end, and clear refusals.

use std::path::{Path, PathBuf};
use std::process::Command;

use ring_emulator::output::{read_trace, Summary};

fn loopy() -> Command {
    Command::new(env!("CARGO_BIN_EXE_loopy"))
}

fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("loopy-cli-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

#[test]
fn a_36_cell_fidelity_run_writes_every_output() {
    let out = scratch("e2e");
    let o = loopy()
        .args(["run", "--seconds", "20", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    for word in [
        "lobes",
        "omega_mc",
        "omega_me",
        "omega_ce",
        "real-time factor",
        "link errors",
    ] {
        assert!(stdout.contains(word), "{word} missing from {stdout}");
    }
    assert_eq!(
        files(&out),
        ["omega.png", "ring.html", "summary.json", "trace.csv"]
    );
    let s = Summary::read(out.join("summary.json")).unwrap();
    assert_eq!(s.cells, 36);
    assert_eq!(s.mode, "fidelity");
    assert_eq!(s.preset, "calibrated-3-lobes");
    assert_eq!(s.params["v"], 1.0);
    assert_eq!(s.link_errors.crc + s.link_errors.framing, 0);
    assert!(s.real_time_factor > 0.0);
    let trace = read_trace(out.join("trace.csv")).unwrap();
    assert_eq!(trace.cells, 36);
    assert!(trace.len() >= 390, "{}", trace.len());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bad_flags_and_values_fail_clearly_and_leave_nothing() {
    let cases: &[(&[&str], &str)] = &[
        (&["--preset", "nope"], "unknown preset"),
        (&["--param", "beta"], "key=value"),
        (&["--param", "gamma_foo=1"], "unknown parameter"),
        (&["--param", "dt=0.01"], "largest dt allowed"),
        (
            &["--param", "gamma_act=-1"],
            "gamma_act must be a finite number > 0, got -1",
        ),
        (&["--fail", "3,99"], "does not exist"),
        (
            &["--bit-flip-rate", "2"],
            "--bit-flip-rate must be a number from 0 to 1, got 2",
        ),
        (
            &["--seconds", "0"],
            "--seconds must be a number > 0 and <= 100000, got 0",
        ),
        (
            &["--cells", "2"],
            "--cells must be a whole number from 3 to 16777215, got 2",
        ),
        (&["--frobnicate"], "unexpected argument"),
    ];
    for (args, needle) in cases {
        let out = scratch("bad");
        let o = loopy()
            .arg("run")
            .args(*args)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(
            !out.join("summary.json").exists(),
            "{args:?} left a summary"
        );
        assert!(files(&out).is_empty(), "{args:?} left {:?}", files(&out));
        let _ = std::fs::remove_dir_all(&out);
    }
}

#[test]
fn dispersion_reports_the_band_and_presets_list() {
    let o = loopy()
        .args(["dispersion", "--preset", "paper"])
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("no unstable mode"));
    let o = loopy().args(["dispersion"]).output().unwrap();
    let s = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(s.contains("predicted lobes: 3"), "{s}");
    let o = loopy().arg("presets").output().unwrap();
    assert!(String::from_utf8_lossy(&o.stdout).contains("calibrated-3-lobes"));
}
