//! Every bad value on the command line is refused with exit code 2 and a
//! message that names the flag (or parameter), the value and the bound, and
//! nothing is written to `--out`.

use std::path::{Path, PathBuf};
use std::process::Command;

fn loopy() -> Command {
    Command::new(env!("CARGO_BIN_EXE_loopy"))
}

fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("loopy-bounds-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Runs `loopy SUB ARGS [--out DIR]`; checks exit code 2, `needle` on
/// stderr, and that DIR was not even created.
fn refused(sub: &str, args: &[&str], needle: &str, out: Option<&Path>) {
    let mut c = loopy();
    c.arg(sub).args(args);
    if let Some(o) = out {
        c.arg("--out").arg(o);
    }
    let o = c.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{sub} {args:?}: {err}");
    assert!(
        err.contains(needle),
        "{sub} {args:?}: wanted {needle:?} in {err}"
    );
    assert!(
        !err.contains("unexpected argument"),
        "{sub} {args:?}: {err}"
    );
    if let Some(o) = out {
        assert!(!o.exists(), "{sub} {args:?} left {}", o.display());
    }
}

const CELLS: &str = "--cells must be a whole number from 3 to 16777215, got";

#[test]
fn run_refuses_numbers_outside_their_range() {
    let out = scratch("run");
    let cases: &[(&[&str], &str)] = &[
        (
            &["--cells", "-5"],
            "--cells must be a whole number from 3 to 16777215, got -5",
        ),
        (&["--cells", "0"], CELLS),
        (&["--cells", "2"], CELLS),
        (&["--cells", "16777216"], CELLS),
        (&["--cells", "10000000000"], CELLS),
        (&["--cells", "3.5"], CELLS),
        (
            &["--seed", "-5"],
            "--seed must be a whole number from 0 to 18446744073709551615, got -5",
        ),
        (&["--seconds", "-1"], "--seconds must be"),
        (&["--seconds", "0"], "--seconds must be"),
        (&["--seconds", "nan"], "--seconds must be"),
        (&["--seconds", "inf"], "--seconds must be"),
        (
            &["--bit-flip-rate", "-0.1"],
            "--bit-flip-rate must be a number from 0 to 1, got -0.1",
        ),
        (
            &["--drop-rate", "2"],
            "--drop-rate must be a number from 0 to 1, got 2",
        ),
    ];
    for (args, needle) in cases {
        refused("run", args, needle, Some(&out));
    }
}

#[test]
fn run_refuses_parameters_outside_their_meaning() {
    let out = scratch("param");
    let cases: &[(&str, &str)] = &[
        (
            "cells=2",
            "cells must be a whole number from 3 to 16777215, got 2",
        ),
        ("beta=-1", "beta must be a finite number > 0, got -1"),
        ("beta=0", "beta must be a finite number > 0, got 0"),
        ("alpha=1e30", "alpha must be a number from 0 to 1, got 1e30"),
        ("alpha=-0.1", "alpha must be a number from 0 to 1, got -0.1"),
        (
            "gamma_inh=0",
            "gamma_inh must be a finite number > 0, got 0",
        ),
        (
            "gamma_pas=-1",
            "gamma_pas must be a finite number >= 0, got -1",
        ),
        ("s=0", "s must be a finite number > 0, got 0"),
        ("v=1000", "v must be a number from -100 to 100, got 1000"),
        ("dt=1e-7", "dt must be a finite number >= 1e-6, got 1e-7"),
        ("dt=0.01", "largest dt allowed"),
        ("beta=nan", "finite"),
    ];
    for (kv, needle) in cases {
        refused("run", &["--param", kv], needle, Some(&out));
    }
}

#[test]
fn the_two_ways_to_set_cells_state_one_bound() {
    let msg = |args: &[&str]| {
        let o = loopy().arg("dispersion").args(args).output().unwrap();
        assert_eq!(o.status.code(), Some(2));
        let e = String::from_utf8_lossy(&o.stderr).into_owned();
        let (_, tail) = e.split_once(" must be ").expect("a bound");
        let line = tail.lines().next().unwrap_or("");
        // The value as given ("20000000") and as an f32 prints ("2e7").
        let (bound, _) = line.split_once(", got").expect("the value");
        bound.to_string()
    };
    assert_eq!(
        msg(&["--cells", "20000000"]),
        msg(&["--param", "cells=20000000"])
    );
}

#[test]
fn id_lists_refuse_empty_entries_duplicates_and_missing_cells() {
    let out = scratch("ids");
    for flag in ["--fail", "--qemu-cells"] {
        let cases: &[(&str, &str)] = &[
            (",", "empty entry"),
            ("1,,2", "empty entry"),
            ("4,", "empty entry"),
            ("3,3", "listed twice"),
            ("-1", "is not a cell ID"),
            ("x", "is not a cell ID"),
            (
                "16777215",
                "is not a cell ID (a whole number from 0 to 16777214)",
            ),
            ("253", "does not exist in a ring of 36 cells"),
            ("36", "does not exist in a ring of 36 cells"),
        ];
        for (list, needle) in cases {
            refused("run", &[flag, list], needle, Some(&out));
        }
    }
}

#[test]
fn experiment_and_morphospace_refuse_bad_values() {
    let out = scratch("exp");
    let exp: &[(&[&str], &str)] = &[
        (&["wave-speed", "--cells", "-5"], CELLS),
        (
            &["wave-speed", "--step-seconds", "1"],
            "--step-seconds must be a finite number >= 5, got 1",
        ),
        (
            &["wave-speed", "--warmup-seconds", "-1"],
            "--warmup-seconds must be",
        ),
        (
            &["wave-speed", "--path-max-seconds", "-1"],
            "--path-max-seconds must be",
        ),
        (&["wave-speed", "--seed", "-1"], "--seed must be"),
        (&["wave-speed", "--values", "1,x"], "\"x\" is not a number"),
        (
            &["wave-speed", "--values", "1,200"],
            "v must be a number from -100 to 100, got 200",
        ),
        (
            &["lobe-size", "--values", "-1"],
            "beta must be a finite number > 0, got -1",
        ),
        (&["failure", "--values", "0,-2"], "failure steps"),
    ];
    for (args, needle) in exp {
        refused("experiment", args, needle, Some(&out));
    }
    let morph: &[(&[&str], &str)] = &[
        (
            &["--betas", "100,-1"],
            "--betas: beta must be a finite number > 0, got -1",
        ),
        (
            &["--gamma-acts", "0"],
            "--gamma-acts: gamma_act must be a finite number > 0, got 0",
        ),
        (
            &["--jobs", "-1"],
            "--jobs must be a whole number from 0 to 256, got -1",
        ),
        (&["--seconds", "-1"], "--seconds must be"),
        (&["--seed", "-1"], "--seed must be"),
        (&["--shard", "-1/4"], "\"-1\" is not a whole number"),
        (&["--shard", "4/4"], "shard K/N needs 0 <= K < N, got 4/4"),
    ];
    for (args, needle) in morph {
        refused("morphospace", args, needle, Some(&out));
    }
    refused("bench", &["--seconds", "-1"], "--seconds must be", None);
    refused("dispersion", &["--cells", "-5"], CELLS, None);
}

#[test]
fn serve_bus_and_drive_refuse_bad_values_before_touching_a_port() {
    let out = scratch("hw");
    let serve: &[(&[&str], &str)] = &[
        (
            &["--cells", "-5"],
            "--cells must be a whole number from 3 to 4048, got -5 (at most 16 Dynamixel buses of IDs 0..=252; above 253 give --cells-per-bus)",
        ),
        (
            &["--cells", "254"],
            "--cells must be 3 to 253 servos on one ID space (Dynamixel IDs 0..252); more over several buses with --cells-per-bus, got 254",
        ),
        (
            &["--cells", "300", "--cells-per-bus", "0"],
            "--cells-per-bus must be a whole number from 1 to 253, got 0",
        ),
        (
            &["--cells", "300", "--cells-per-bus", "10"],
            "--cells must be on at most 16 buses of --cells-per-bus servos, got 300",
        ),
        (&["--split", "--cells-per-bus", "18"], "cannot be used with"),
        (
            &["--return-delay-us", "600"],
            "--return-delay-us must be a whole number from 0 to 508, got 600",
        ),
        (
            &["--time-scale", "0"],
            "--time-scale must be a number > 0 and <= 1000, got 0",
        ),
        (&["--wall-seconds", "-1"], "--wall-seconds must be"),
        (&["--unplug-at", "-1"], "--unplug-at must be"),
        (&["--unplug-for", "-1"], "--unplug-for must be"),
    ];
    for (args, needle) in serve {
        refused("serve-bus", args, needle, Some(&out));
    }
    let drive: &[(&[&str], &str)] = &[
        (
            &["--baud", "-1"],
            "--baud must be a whole number from 9600 to 10500000, got -1",
        ),
        (&["--cells", "-5"], CELLS),
        (
            &["--cells", "254"],
            "254 cells: one ID space holds 253 servos (Dynamixel IDs 0..252); --cells-per-bus spreads up to 4048 over 16 buses, a --port each",
        ),
        (
            &["--cells", "300", "--cells-per-bus", "150"],
            "300 cells at --cells-per-bus 150 make 2 buses: give a --port for each (got 1; at most 16 buses)",
        ),
        (&["--cells-per-bus", "300"], "--cells-per-bus must be a whole number from 1 to 253, got 300"),
        (&["--seconds", "-1"], "--seconds must be"),
        (&["--prerun", "-1"], "--prerun must be"),
        (
            &["--noise", "2"],
            "--noise must be a number from 0 to 1, got 2",
        ),
        (&["--seed", "-1"], "--seed must be"),
        (&["--fail", ","], "empty entry"),
        (
            &["--step", "-5:v=2"],
            "step time -5 must be zero or positive",
        ),
        (&["--step", "5:fail="], "names no servo"),
        (&["--step", "5:fail=1,,2"], "empty entry"),
        (
            &["--step", "5:v=1000"],
            "v must be a number from -100 to 100, got 1000",
        ),
        (&["--step-seconds", "-1"], "--step-seconds must be"),
        (&["--warmup", "-1"], "--warmup must be"),
        (&["--ramp", "-1"], "--ramp must be"),
        (
            &["--cycle-ms", "-5"],
            "--cycle-ms must be a number from 0 to 1000, got -5",
        ),
        (
            &["--profile-velocity", "40000"],
            "--profile-velocity must be a whole number from 0 to 32767, got 40000",
        ),
        (
            &["--joint-limit", "-1"],
            "--joint-limit must be a number > 0 and <= 3.1, got -1",
        ),
        (&["--margin-us", "-1"], "--margin-us must be"),
        (&["--retries", "-1"], "--retries must be"),
        (&["--time-scale", "2000"], "--time-scale must be"),
    ];
    for (args, needle) in drive {
        let mut a = vec!["--port", "/nonexistent/loopy-port"];
        a.extend_from_slice(args);
        refused("drive", &a, needle, Some(&out));
    }
}

#[test]
fn long_runs_and_large_outputs_are_refused_up_front() {
    let out = scratch("size");
    let grow = "would grow to about";
    refused(
        "run",
        &["--seconds", "1e12"],
        "--seconds must be a number > 0 and <= 100000, got 1e12",
        Some(&out),
    );
    refused(
        "run",
        &["--mode", "fast", "--seconds", "1e5"],
        "trace.csv would grow to about 13080 MB",
        Some(&out),
    );
    refused(
        "run",
        &["--mode", "fast", "--seconds", "1e5"],
        "thin it with --trace-every 0.27 or more",
        Some(&out),
    );
    refused(
        "run",
        &["--seconds", "20", "--max-output-mb", "0.01"],
        grow,
        Some(&out),
    );
    refused(
        "run",
        &["--trace-every", "-1"],
        "--trace-every must be",
        Some(&out),
    );
    refused(
        "run",
        &["--max-output-mb", "0"],
        "--max-output-mb must be",
        Some(&out),
    );
    refused(
        "experiment",
        &["wave-speed", "--max-output-mb", "0.001"],
        "timeseries.csv would grow to about",
        Some(&out),
    );
    refused(
        "experiment",
        &["wave-speed", "--step-seconds", "1e6"],
        "--step-seconds must be",
        Some(&out),
    );
    let betas: Vec<String> = (1..=101).map(|i| (i * 2).to_string()).collect();
    let betas = betas.join(",");
    let gammas: Vec<String> = (1..=100).map(|i| format!("{}", i as f64 / 50.0)).collect();
    let gammas = gammas.join(",");
    refused(
        "morphospace",
        &["--betas", &betas, "--gamma-acts", &gammas],
        "at most 10000 points, got 10100",
        Some(&out),
    );
    refused(
        "drive",
        &["--port", "/nonexistent/loopy-port", "--seconds", "1e5"],
        "trace.csv would grow to about",
        Some(&out),
    );
    refused(
        "serve-bus",
        &["--wall-seconds", "1e5", "--time-scale", "100"],
        "trace.csv would grow to about",
        Some(&out),
    );
}

#[test]
fn trace_every_thins_the_trace() {
    let out = scratch("every");
    let o = loopy()
        .args([
            "run",
            "--mode",
            "fast",
            "--seconds",
            "20",
            "--trace-every",
            "0.5",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let trace = ring_emulator::output::read_trace(out.join("trace.csv")).unwrap();
    // The initial pose at t = 0, then a row every 0.5 s.
    assert_eq!(trace.len(), 41);
    assert_eq!(trace.t[0], 0.0);
    assert!(
        (trace.t[2] - trace.t[1] - 0.5).abs() < 1e-6,
        "{:?}",
        &trace.t[..3]
    );
    let _ = std::fs::remove_dir_all(&out);
}
