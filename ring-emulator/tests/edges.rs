//! Trust at the edges: an output that would destroy an input, a fault at
//! the run's boundaries, an input file of any size and an `--out` of the
//! wrong kind are each refused before anything runs, with exit code 2, a
//! message naming the file, the field and the bound, and nothing written.

use std::path::{Path, PathBuf};
use std::process::Command;

fn loopy() -> Command {
    Command::new(env!("CARGO_BIN_EXE_loopy"))
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("loopy-edges-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The files under `dir`, sorted, to tell that nothing was written.
fn listing(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() && !p.is_symlink() {
            out.extend(listing(&p));
        }
        out.push(p);
    }
    out.sort();
    out
}

/// Runs `loopy args` in `dir`, which must stay as it was; returns stderr.
fn refused(dir: &Path, args: &[&str], needles: &[&str]) -> String {
    let before = listing(dir);
    let o = loopy().current_dir(dir).args(args).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: {n:?} not in {err}");
    }
    assert_eq!(listing(dir), before, "{args:?} wrote something: {err}");
    err
}

/// A goals.csv of 3 cells and two steps.
const GOALS: &str = "t,goal0,goal1,goal2,on0,on1,on2\n0.01,0,0,0,1,1,1\n0.02,0,0,0,1,1,1\n";

#[test]
fn an_output_that_is_an_input_is_refused_and_the_input_kept() {
    let d = scratch("alias");
    std::fs::write(d.join("g.csv"), GOALS).unwrap();
    std::fs::hard_link(d.join("g.csv"), d.join("hard.csv")).unwrap();
    std::os::unix::fs::symlink(d.join("g.csv"), d.join("soft.csv")).unwrap();
    for out in ["g.csv", "./g.csv", "hard.csv", "soft.csv"] {
        refused(
            &d,
            &["replay", "--goals", "g.csv", "--out", out],
            &[
                &format!("--out {out} is the input --goals g.csv"),
                "destroy",
            ],
        );
    }
    assert_eq!(std::fs::read_to_string(d.join("g.csv")).unwrap(), GOALS);
    // The body file is an input too.
    std::fs::write(d.join("body.json"), "{}").unwrap();
    refused(
        &d,
        &[
            "replay",
            "--goals",
            "g.csv",
            "--body",
            "body.json",
            "--out",
            "body.json",
        ],
        &["--out body.json is the input --body body.json"],
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn an_output_directory_holding_an_input_is_refused() {
    let d = scratch("holds");
    std::fs::create_dir_all(d.join("in")).unwrap();
    std::fs::write(d.join("in/f.txt"), "reboot:1@1\n").unwrap();
    std::fs::write(d.join("in/trace.csv"), "t\n").unwrap();
    for (args, needle) in [
        (
            vec![
                "run",
                "--seconds",
                "2",
                "--faults",
                "in/f.txt",
                "--out",
                "in",
            ],
            "--out in is a directory that holds the input --faults in/f.txt",
        ),
        (
            vec![
                "run",
                "--seconds",
                "2",
                "--faults",
                "in/f.txt",
                "--out",
                ".",
            ],
            "--out . is a directory that holds the input --faults in/f.txt",
        ),
        (
            vec![
                "run",
                "--seconds",
                "2",
                "--firmware",
                "in/f.txt",
                "--out",
                "in",
            ],
            "the input --firmware in/f.txt",
        ),
        (
            vec!["analyze", "in/trace.csv", "--out", "in"],
            "--out in is a directory that holds the input FILE in/trace.csv",
        ),
        (
            vec!["analyze", "in/trace.csv", "--json", "in/trace.csv"],
            "--json in/trace.csv is the input FILE in/trace.csv",
        ),
        (
            vec!["merge", "in", "--out", "in"],
            "--out in is the input SHARDS in",
        ),
    ] {
        refused(&d, &args, &[needle]);
    }
    // A partial file linked to an input would be truncated through it.
    std::fs::create_dir_all(d.join("out")).unwrap();
    std::fs::hard_link(d.join("in/f.txt"), d.join("out/trace.csv.partial")).unwrap();
    refused(
        &d,
        &[
            "run",
            "--seconds",
            "2",
            "--faults",
            "in/f.txt",
            "--out",
            "out",
        ],
        &["out/trace.csv.partial is a link to the input --faults in/f.txt"],
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn out_is_a_directory_or_a_file_as_each_command_says() {
    let d = scratch("kind");
    std::fs::create_dir_all(d.join("dir")).unwrap();
    std::fs::write(d.join("g.csv"), GOALS).unwrap();
    let dir_name = "names a directory here";
    for args in [
        vec!["serve-bus", "--wall-seconds", "1", "--out", "F.csv"],
        vec!["run", "--seconds", "2", "--out", "F.csv"],
        vec!["drive", "--port", "/dev/null", "--out", "F.json"],
        vec!["experiment", "wave-speed", "--out", "F.json"],
        vec!["morphospace", "--out", "F.json"],
    ] {
        refused(&d, &args, &["ends in a file name extension", dir_name]);
    }
    refused(
        &d,
        &["replay", "--goals", "g.csv", "--out", "dir"],
        &["--out dir is a directory; --out names a file here"],
    );
    refused(
        &d,
        &["export", "body", "--out", "dir"],
        &["--out dir is a directory; --out names a file here"],
    );
    refused(
        &d,
        &["run", "--seconds", "2", "--out", "g.csv"],
        &["--out g.csv is a file", dir_name],
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_fault_that_cannot_act_in_the_run_is_refused() {
    let d = scratch("late");
    for (fault, needle) in [
        // The run's last second: 2 s at dt = 1 ms has ticks 0 to 1999.
        (
            "reboot:3@2",
            "fault reboot:3@2 starts after the run ends: its time must be a number from 0 to 1.999, the run's last tick starting at 1.999 s",
        ),
        ("poison:3@1.9995", "the run's last tick starting at 1.999 s"),
        (
            "silent:3@1+1e17",
            "fault duration \"1e17\" must be a number > 0 and <= 100000 (seconds)",
        ),
        (
            "reboot:3@1e17",
            "fault time \"1e17\" must be a number from 0 to 100000 (seconds)",
        ),
    ] {
        refused(
            &d,
            &["run", "--seconds", "2", "--fault", fault, "--out", "out"],
            &[needle],
        );
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_fault_at_the_last_tick_and_one_past_the_end_are_reported() {
    let d = scratch("reported");
    let o = loopy()
        .current_dir(&d)
        .args(["run", "--seconds", "3", "--out", "out"])
        .args(["--fault", "poison:3@2.999", "--fault", "silent:5@1+100000"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("out/summary.json")).unwrap())
            .unwrap();
    let faults = s["faults"].as_array().unwrap();
    assert_eq!(faults.len(), 2, "{faults:?}");
    // The silence outlasts the run: not back, and it cost steps to the end.
    let silent = faults.iter().find(|f| f["kind"] == "silent").unwrap();
    assert!(silent["recovered_after_s"].is_null(), "{silent}");
    assert!(silent["steps_lost"].as_u64().unwrap() > 0, "{silent}");
    let poison = faults.iter().find(|f| f["kind"] == "poison").unwrap();
    assert_eq!(poison["at_s"], 2.999);
    assert!(poison["recovered_after_s"].is_null(), "{poison}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn input_files_are_read_within_their_bound() {
    let d = scratch("bounds");
    // An endless file.
    refused(
        &d,
        &["run", "--seconds", "2", "--faults", "/dev/zero", "--out", "out"],
        &[
            "/dev/zero",
            "too large for a --faults file: its size in bytes must be a whole number from 0 to 1000000",
        ],
    );
    // More faults than a schedule may hold, in a file within its size.
    std::fs::write(d.join("many.txt"), "poison:1@1\n".repeat(10_001)).unwrap();
    refused(
        &d,
        &["run", "--seconds", "2", "--faults", "many.txt", "--out", "out"],
        &["many.txt:10001: too many faults (at least 10001): the number of faults must be a whole number from 0 to 10000"],
    );
    // A shard file past its bound (sparse: nothing is really written).
    let shard = std::fs::File::create(d.join("big.json")).unwrap();
    shard.set_len(16_000_001).unwrap();
    drop(shard);
    refused(
        &d,
        &["merge", "big.json", "--out", "merged"],
        &["big.json", "too large for a shard file: its size in bytes must be a whole number from 0 to 16000000"],
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn summary_json_is_held_to_the_output_budget() {
    let d = scratch("budget");
    std::fs::write(d.join("f.txt"), "poison:1@1\n".repeat(10_000)).unwrap();
    refused(
        &d,
        &[
            "run", "--seconds", "2", "--faults", "f.txt", "--max-output-mb", "1", "--out", "out",
        ],
        &["summary.json would grow to about 3.8 MB (10000 rows of about 384 bytes), above the limit of 1.0 MB (--max-output-mb); schedule fewer faults"],
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_goals_line_is_read_within_its_bound() {
    let d = scratch("goals");
    let head = "t,goal0,goal1,goal2,on0,on1,on2\n";
    std::fs::write(d.join("g.csv"), format!("{head}{}\n", "0".repeat(70_000))).unwrap();
    refused(
        &d,
        &["replay", "--goals", "g.csv", "--out", "trace.csv"],
        &["g.csv", "too large for a goals.csv line: its size in bytes must be a whole number from 0 to 65536"],
    );
    refused(
        &d,
        &["replay", "--goals", "/dev/zero", "--out", "trace.csv"],
        &["/dev/zero", "too large for a goals.csv line"],
    );
    std::fs::remove_dir_all(&d).unwrap();
}
