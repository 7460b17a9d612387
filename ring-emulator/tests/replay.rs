//! `loopy run --goals`, `loopy export body` and `loopy replay`: a run's own
//! goal schedule replayed with its own body gives its trace byte for byte,
//! body.json holds the contract's keys (validation/mujoco/README.md), and
//! every bad value in either file is refused with its line and bound; a
//! body file that is not one whole object of every key is refused too.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn loopy() -> Command {
    Command::new(env!("CARGO_BIN_EXE_loopy"))
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("loopy-replay-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn ok(o: Output) -> Output {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

fn run(args: &[&str], out: &Path) {
    ok(loopy()
        .arg("run")
        .args(args)
        .arg("--goals")
        .arg("--out")
        .arg(out)
        .output()
        .unwrap());
}

fn export(models: &[&str], out: &Path) {
    ok(loopy()
        .args(["export", "body"])
        .args(models)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap());
}

fn replay(goals: &Path, body: &Path, out: &Path) -> Output {
    loopy()
        .arg("replay")
        .arg("--goals")
        .arg(goals)
        .arg("--body")
        .arg(body)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

fn same_trace(tag: &str, models: &[&str], extra: &[&str]) {
    let d = scratch(tag);
    let mut args = models.to_vec();
    args.extend_from_slice(extra);
    run(&args, &d.join("run"));
    export(models, &d.join("body.json"));
    ok(replay(
        &d.join("run/goals.csv"),
        &d.join("body.json"),
        &d.join("replayed.csv"),
    ));
    let a = std::fs::read(d.join("run/trace.csv")).unwrap();
    let b = std::fs::read(d.join("replayed.csv")).unwrap();
    assert!(a == b, "{tag}: the replayed trace differs from the run's");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_replayed_schedule_gives_the_runs_trace_byte_for_byte() {
    same_trace(
        "viscous-stiff",
        &["--friction", "viscous", "--servo", "stiff"],
        &["--mode", "fast", "--seconds", "60"],
    );
}

#[test]
fn a_replayed_coulomb_schedule_with_limp_cells_gives_the_runs_trace_byte_for_byte() {
    same_trace(
        "coulomb-tl",
        &["--friction", "coulomb", "--servo", "torque-limited"],
        &["--mode", "fast", "--seconds", "60", "--fail", "0,1,2,3,4,5"],
    );
}

#[test]
fn a_fidelity_schedule_replays_as_its_run_moved() {
    // Fidelity mode: the goals come out of the servos' control tables.
    same_trace(
        "fidelity",
        &["--friction", "viscous", "--servo", "stiff"],
        &["--seconds", "5", "--mode", "fidelity"],
    );
}

#[test]
fn goals_csv_has_a_row_per_body_step_with_quantised_goals() {
    let d = scratch("goals");
    run(
        &["--mode", "fast", "--seconds", "2", "--fail", "3"],
        &d.join("run"),
    );
    let text = std::fs::read_to_string(d.join("run/goals.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(head.len(), 73);
    assert_eq!((head[0], head[1], head[37]), ("t", "goal0", "on0"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|f| f.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 200);
    assert_eq!(rows[0][0], 0.01);
    let tick = std::f64::consts::TAU / 4096.0;
    for r in &rows {
        for g in &r[1..37] {
            assert!(
                ((g / tick) - (g / tick).round()).abs() < 1e-9,
                "{g} is not a whole tick"
            );
        }
        assert_eq!(r[37 + 3], 0.0);
        assert_eq!(r[37 + 4], 1.0);
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn export_body_writes_the_contracts_keys() {
    let d = scratch("export");
    export(
        &["--friction", "coulomb", "--servo", "torque-limited"],
        &d.join("body.json"),
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("body.json")).unwrap()).unwrap();
    let keys: Vec<&String> = v.as_object().unwrap().keys().collect();
    let mut want = vec![
        "cells",
        "link_length_m",
        "mass_per_cell_kg",
        "friction",
        "servo",
        "stiffness_nm_per_rad",
        "torque_limit_nm",
        "servo_damping_nms_per_rad",
        "friction_points_per_link",
        "viscous_coeff_ns_per_m2",
        "coulomb_force_n",
        "joint_limit_rad",
        "limit_stiffness_nm_per_rad",
        "gravity_m_s2",
        "coulomb_eps_speed_m_s",
        "coulomb_iterations",
        "max_substep_s",
        "max_goal_step_rad",
    ];
    want.sort_unstable();
    assert_eq!(keys, want);
    assert_eq!(
        (v["friction"].as_str(), v["servo"].as_str()),
        (Some("coulomb"), Some("torque-limited"))
    );
    assert_eq!(
        (v["mass_per_cell_kg"].as_f64(), v["cells"].as_u64()),
        (Some(0.12), Some(36))
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// The body.json of `loopy export body` with `args`.
fn exported(args: &[&str]) -> String {
    let d = scratch(&format!("exported{}", args.concat()));
    export(args, &d.join("body.json"));
    let text = std::fs::read_to_string(d.join("body.json")).unwrap();
    let _ = std::fs::remove_dir_all(&d);
    text
}

/// `loopy replay` with these files fails with exit code 2 and `needle`,
/// writing no trace.
fn refused(goals: &str, body: &str, needle: &str) {
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let d = scratch(&format!("refused{call}"));
    std::fs::write(d.join("body.json"), body).unwrap();
    refused_body(goals, &d.join("body.json"), needle);
    let _ = std::fs::remove_dir_all(&d);
}

/// `loopy replay` with these goals and the body file `body` fails with
/// exit code 2 and `needle`, writing no trace.
fn refused_body(goals: &str, body: &Path, needle: &str) {
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let d = scratch(&format!("refused-body{call}"));
    std::fs::write(d.join("goals.csv"), goals).unwrap();
    let o = replay(&d.join("goals.csv"), body, &d.join("out/trace.csv"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(needle), "wanted {needle:?} in {err}");
    assert!(
        !d.join("out").exists(),
        "a refused replay left its output directory"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_schedules_and_bodies_are_refused_with_line_and_bound() {
    let head = "t,goal0,goal1,goal2,on0,on1,on2\n";
    let good = format!("{head}0.01,0.5,0.5,0.5,1,1,1\n");
    let body3 = &exported(&["--cells", "3"]);
    refused(
        &format!("{head}0.01,0.5,4,0.5,1,1,1\n"),
        body3,
        "goals.csv:2: goal1 = 4 rad, outside -pi..pi",
    );
    refused(
        &format!("{good}0.01,0.5,0.5,0.5,1,1,1\n"),
        body3,
        "goals.csv:3: t = 0.01 s, expected more than 0.01 s",
    );
    refused(
        &format!("{good}2.5,0.5,0.5,0.5,1,1,1\n"),
        body3,
        "goals.csv:3: a step of 2.49 s from the row before, expected 1 ns to 1 s",
    );
    refused(
        &format!("{good}0.02,0.5,0.5\n"),
        body3,
        "goals.csv:3: 3 fields, expected 7",
    );
    refused(
        &format!("{head}1e6,0.5,0.5,0.5,1,1,1\n"),
        body3,
        "above the longest run of 100000 s",
    );
    refused(head, body3, "no rows after the header");
    refused(
        &good,
        &exported(&[]),
        "the goal schedule has 3 cells, the body file 36",
    );
    refused(
        &good,
        &body3.replace("\"torque_limit_nm\": 1.5", "\"torque_limit_nm\": -1"),
        "body.json:8: torque_limit_nm = -1: must be a finite number > 0",
    );
}

#[test]
fn a_body_file_that_is_not_one_whole_object_of_every_key_is_refused() {
    // Each of these once replayed with the default body and exited 0.
    let good = "t,goal0,goal1,goal2,on0,on1,on2\n0.01,0.5,0.5,0.5,1,1,1\n";
    let body3 = exported(&["--cells", "3"]);
    refused(good, "[]", "body.json: not a JSON object");
    refused(good, "{}", "body.json: missing field `cells`");
    let without_servo: String = body3
        .lines()
        .filter(|l| !l.contains("\"servo\""))
        .map(|l| format!("{l}\n"))
        .collect();
    refused(good, &without_servo, "body.json: missing field `servo`");
    refused(
        good,
        &body3.replacen('{', "{\"mass\": 1,", 1),
        "body.json: unknown field `mass`",
    );
    refused(good, "{\"cells\": 3, \"mass\": 1}", "unknown field `mass`");
    let bound = ring_emulator::body::file::MAX_BODY_FILE_BYTES;
    let padded = format!("{}{body3}", " ".repeat(bound as usize));
    refused(
        good,
        &padded,
        &format!("body.json: more than {bound} bytes"),
    );
    #[cfg(unix)]
    refused_body(
        good,
        Path::new("/dev/zero"),
        &format!("/dev/zero: more than {bound} bytes"),
    );
}
