//! Short versions of the paper's four experiments (fast mode, short steps):
//! the output files and their schema, and the direction of each trend.

use std::path::PathBuf;

use ring_emulator::jobs::experiment::{
    run_experiment, ExperimentOutcome, ExperimentSpec, FailureOrder, Kind, StepResult,
};
use ring_emulator::jobs::sweep::RunArgs;

/// Enough for the 3-lobe pattern to grow out of the (test-sized) noise.
const WARMUP: f64 = 200.0;

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("loopy-exp-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn spec(kind: Kind, values: &[f64], step: f64) -> ExperimentSpec {
    let (f, s) = kind.default_physics();
    let base = RunArgs {
        cells: 36,
        preset: "calibrated-3-lobes".into(),
        mode: "fast".into(),
        friction: <&str>::from(f).into(),
        servo: <&str>::from(s).into(),
        seed: 1,
        // Larger initial noise than the cell's default, so that the
        // pattern forms in a short warm-up.
        noise: Some(0.05),
        ..RunArgs::default()
    };
    let mut sp = ExperimentSpec::new(kind, base);
    sp.values = Some(values.to_vec());
    sp.step_seconds = step;
    sp.warmup_seconds = WARMUP;
    sp.path_max_seconds = 0.0;
    sp
}

fn run(sp: &ExperimentSpec, tag: &str) -> (ExperimentOutcome, PathBuf) {
    let dir = tmp(tag);
    let t = std::time::Instant::now();
    let out = run_experiment(sp, &dir).expect("experiment");
    eprintln!("{tag}: {:.2} s wall", t.elapsed().as_secs_f64());
    for s in &out.steps {
        eprintln!(
            "{tag} {:?} {} = {}: mc {:+.4} me {:+.4} ce {:+.5} (σ {:.5}) lobes {} td {:.3}",
            s.mode,
            s.param,
            s.value,
            s.omega_mc,
            s.omega_me,
            s.omega_ce,
            s.omega_ce_std,
            s.lobes,
            s.turning_distance
        );
    }
    (out, dir)
}

const STEP_KEYS: [&str; 15] = [
    "step",
    "param",
    "value",
    "mode",
    "omega_mc",
    "omega_mc_std",
    "omega_me",
    "omega_me_std",
    "omega_ce",
    "omega_ce_std",
    "omega_mc_analytic",
    "lobes",
    "amplitude",
    "turning_distance",
    "t0",
];

/// steps.json is a list of objects with every key; the CSV has a header
/// and rows; the figures are PNGs.
fn check_files(dir: &std::path::Path, steps: usize, pngs: &[&str]) {
    let text = std::fs::read_to_string(dir.join("steps.json")).expect("steps.json");
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    let list = v.as_array().expect("a list");
    assert_eq!(list.len(), steps);
    for (i, o) in list.iter().enumerate() {
        for k in STEP_KEYS {
            assert!(o.get(k).is_some(), "step {i} lacks {k}: {o}");
        }
    }
    let csv = std::fs::read_to_string(dir.join("timeseries.csv")).expect("csv");
    let mut lines = csv.lines();
    let head = lines.next().expect("header");
    assert!(
        head.starts_with("run,phase,step,t,value,failed,omega_mc"),
        "{head}"
    );
    assert!(lines.count() > 10);
    let info = std::fs::read_to_string(dir.join("experiment.json")).expect("experiment.json");
    assert!(info.contains("\"physics\""));
    for p in pngs {
        let b = std::fs::read(dir.join(p)).unwrap_or_else(|e| panic!("{p}: {e}"));
        assert_eq!(&b[1..4], b"PNG", "{p}");
    }
    for e in std::fs::read_dir(dir).unwrap() {
        let name = e.unwrap().file_name().into_string().unwrap();
        assert!(!name.ends_with(".partial"), "{name} left behind");
    }
}

fn by_value(steps: &[StepResult], v: f64) -> &StepResult {
    steps.iter().find(|s| s.value == v).expect("step")
}

#[test]
fn wave_speed_rotation_grows_with_v_and_flips_sign() {
    let mut sp = spec(Kind::WaveSpeed, &[-2.0, -1.0, 0.0, 1.0, 2.0], 20.0);
    sp.path_max_seconds = 20.0;
    let (out, dir) = run(&sp, "wave");
    check_files(&dir, 5, &["omega.png", "omega_vs_v.png", "path.png"]);
    let s = &out.steps;
    for st in s {
        assert_eq!(st.lobes, 3, "{st:?}");
        assert!(st.mode.is_none());
    }
    let (m2, m1, z, p1, p2) = (&s[0], &s[1], &s[2], &s[3], &s[4]);
    // v = 0: nothing turns.
    assert!(z.omega_mc.abs() < 1e-3 && z.omega_ce.abs() < 1e-3, "{z:?}");
    for f in [
        |x: &StepResult| x.omega_mc,
        |x: &StepResult| x.omega_me,
        |x: &StepResult| x.omega_ce,
    ] {
        // |omega| grows with |v| and the sign of v sets the direction.
        assert!(f(p2).abs() > 1.5 * f(p1).abs(), "{p1:?} {p2:?}");
        assert!(f(m2).abs() > 1.5 * f(m1).abs(), "{m1:?} {m2:?}");
        assert!(f(p1) * f(m1) < 0.0 && f(p2) * f(m2) < 0.0);
    }
    // Our sign: omega_mc < 0 for v > 0; the cells turn against the pattern.
    assert!(
        p1.omega_mc < 0.0 && p1.omega_me < 0.0 && p1.omega_ce > 0.0,
        "{p1:?}"
    );
    // omega_mc follows the central difference, close to -2 pi v / (N s).
    let rel = (p2.omega_mc - p2.omega_mc_analytic).abs() / p2.omega_mc_analytic.abs();
    assert!(rel < 0.08, "{p2:?}");
    let path = out.path.as_ref().expect("path");
    assert!(path.xs.len() > 100 && path.seconds > 0.0);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn lobe_size_larger_lobes_turn_the_cells_more_and_a_circle_does_not_rotate() {
    let sp = spec(Kind::LobeSize, &[100.0, 225.0, 500.0], 60.0);
    let (out, dir) = run(&sp, "size");
    check_files(&dir, 3, &["omega.png", "omega_vs_beta.png"]);
    let (b100, b225, b500) = (
        by_value(&out.steps, 100.0),
        by_value(&out.steps, 225.0),
        by_value(&out.steps, 500.0),
    );
    assert!(b100.amplitude > b225.amplitude, "{b100:?} {b225:?}");
    assert!(b100.omega_ce > b225.omega_ce && b225.omega_ce > 0.0);
    // Less pattern rotation in the environment with larger lobes.
    assert!(b100.omega_me.abs() < b225.omega_me.abs());
    // beta = 500: the lobes fade (a faint pattern still travels along the
    // chain for a few hundred seconds), and the cells stop turning.
    assert!(
        b500.turning_distance < 0.1 * b225.turning_distance,
        "{b500:?}"
    );
    assert!(b500.omega_ce.abs() < 0.01 * b225.omega_ce, "{b500:?}");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn lobe_count_steps_change_the_lobe_size_not_omega_mc() {
    let sp = spec(Kind::LobeCount, &[0.4, 1.3], 60.0);
    let (out, dir) = run(&sp, "count");
    check_files(&dir, 2, &["omega.png", "omega_vs_gamma_act.png"]);
    let (lo, hi) = (by_value(&out.steps, 0.4), by_value(&out.steps, 1.3));
    // Lower gamma_act: larger lobes (a 60 s step is too short for the
    // extra lobe to form), and in this emulator more cell rotation; the
    // paper saw less cell rotation with more lobes (docs/reproduction.md).
    assert!(lo.amplitude > hi.amplitude, "{lo:?} {hi:?}");
    assert!(
        lo.omega_ce > hi.omega_ce && hi.omega_ce > 0.0,
        "{lo:?} {hi:?}"
    );
    // omega_mc is set by v alone, whatever the lobes.
    for st in [lo, hi] {
        let rel = (st.omega_mc - st.omega_mc_analytic).abs() / st.omega_mc_analytic.abs();
        assert!(rel < 0.15, "{st:?}");
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn failure_rotation_stops_and_the_shape_degrades() {
    let mut sp = spec(Kind::Failure, &[0.0, 18.0, 36.0], 30.0);
    sp.orders = vec![FailureOrder::Sequential, FailureOrder::Random];
    let (out, dir) = run(&sp, "failure");
    check_files(
        &dir,
        6,
        &[
            "omega_sequential.png",
            "omega_random.png",
            "failure_sequential.png",
            "failure_random.png",
        ],
    );
    assert!(out.info.physics.describe().contains("coulomb"));
    for order in ["sequential", "random"] {
        let s: Vec<&StepResult> = out
            .steps
            .iter()
            .filter(|s| s.mode.as_deref() == Some(order))
            .collect();
        assert_eq!(s.len(), 3);
        let (none, all) = (s[0], s[2]);
        assert!(none.omega_ce > 1e-3, "{none:?}");
        assert!(all.omega_ce.abs() < 0.1 * none.omega_ce, "{all:?}");
        assert!(s[1].turning_distance > none.turning_distance, "{s:?}");
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn bad_schedules_are_refused_before_running() {
    let dir = tmp("refused");
    let mut sp = spec(Kind::Failure, &[0.0, 40.0], 30.0);
    let e = run_experiment(&sp, &dir).unwrap_err().to_string();
    assert!(e.contains("0..=36"), "{e}");
    sp.values = Some(vec![3.0, 1.0]);
    assert!(run_experiment(&sp, &dir).is_err());
    let mut sp = spec(Kind::LobeSize, &[1e6], 30.0);
    let e = run_experiment(&sp, &dir).unwrap_err().to_string();
    assert!(e.contains("beta"), "{e}");
    sp.values = Some(vec![225.0]);
    sp.step_seconds = 1.0;
    assert!(run_experiment(&sp, &dir).is_err());
    sp.step_seconds = 30.0;
    sp.base.noise = Some(1.5);
    let e = run_experiment(&sp, &dir).unwrap_err().to_string();
    assert!(
        e.contains("noise must be a number from 0 to 1, got 1.5"),
        "{e}"
    );
    assert!(!dir.exists(), "nothing is written before the checks pass");
    assert_eq!("wave-speed".parse(), Ok(Kind::WaveSpeed));
    assert!("nope".parse::<Kind>().is_err());
}

/// The experiment is a built-in sweep: a run per order under `runs/`, a
/// table row per run with every step's numbers, and a restart runs only
/// the runs that are not finished, to the same files.
#[test]
fn an_experiment_is_a_sweep_that_resumes() {
    let mut sp = spec(Kind::Failure, &[0.0, 6.0], 5.0);
    sp.base.cells = 12;
    sp.warmup_seconds = 5.0;
    let (out, dir) = run(&sp, "resume");
    check_files(&dir, 4, &["omega_sequential.png", "failure_random.png"]);
    let read = |f: &str| std::fs::read(dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
    let csv = String::from_utf8(read("results.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&head[..3], ["run", "order", "error"], "{csv}");
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2, "{csv}");
    assert_eq!(rows[0][..2], ["run-0-sequential", "sequential"]);
    assert_eq!(rows[1][..2], ["run-1-random", "random"]);
    // The table holds each step's numbers as its run's summary.json does.
    let col = |k: &str| {
        head.iter()
            .position(|h| *h == k)
            .unwrap_or_else(|| panic!("{k}: {csv}"))
    };
    let steps: Vec<&StepResult> = out
        .steps
        .iter()
        .filter(|s| s.mode.as_deref() == Some("random"))
        .collect();
    let ce: f64 = rows[1][col("steps.1.omega_ce")].parse().unwrap();
    assert_eq!(ce, steps[1].omega_ce);
    assert_eq!(rows[1][col("steps.1.value")], "6.0");

    let before: Vec<Vec<u8>> = ["steps.json", "timeseries.csv", "results.csv"]
        .iter()
        .map(|f| read(f))
        .collect();
    let kept = dir.join("runs/run-0-sequential/summary.json");
    let stamp = std::fs::metadata(&kept).unwrap().modified().unwrap();
    std::fs::remove_dir_all(dir.join("runs/run-1-random")).unwrap();
    run_experiment(&sp, &dir).expect("resumed");
    for (f, b) in ["steps.json", "timeseries.csv", "results.csv"]
        .iter()
        .zip(&before)
    {
        assert!(read(f) == *b, "{f} changed on resume");
    }
    assert_eq!(
        std::fs::metadata(&kept).unwrap().modified().unwrap(),
        stamp,
        "run 0 ran again"
    );
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn the_cli_runs_an_experiment_on_the_paper_preset() {
    let dir = tmp("cli");
    let st = std::process::Command::new(env!("CARGO_BIN_EXE_loopy"))
        .args([
            "experiment",
            "wave-speed",
            "--preset",
            "paper",
            "--mode",
            "fast",
            "--step-seconds",
            "10",
            "--warmup-seconds",
            "300",
            "--path-max-seconds",
            "5",
            "--values=-1,1",
            "--out",
        ])
        .arg(&dir)
        .output()
        .expect("loopy");
    let text = String::from_utf8_lossy(&st.stdout);
    assert!(
        st.status.success(),
        "{text} {}",
        String::from_utf8_lossy(&st.stderr)
    );
    assert!(text.contains("preset paper"), "{text}");
    check_files(&dir, 2, &["omega.png", "omega_vs_v.png", "path.png"]);
    // The printed parameters form no pattern: nothing turns.
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("steps.json")).unwrap()).unwrap();
    for s in v.as_array().unwrap() {
        assert_eq!(s["lobes"], 0, "{s}");
        assert!(s["omega_ce"].as_f64().unwrap().abs() < 1e-6, "{s}");
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn morphospace_shards_merge_into_the_whole_sweep() {
    use ring_emulator::jobs::experiment::morphospace::{
        merge, read, sweep, write, MorphospaceSpec, Shard,
    };
    assert_eq!(Shard::parse("1/4"), Ok(Shard { k: 1, n: 4 }));
    assert!(Shard::parse("4/4").is_err() && Shard::parse("x").is_err());
    let mut sp = MorphospaceSpec {
        base: RunArgs {
            cells: 36,
            preset: "calibrated".into(),
            seed: 0,
            noise: Some(0.1),
            ..RunArgs::default()
        },
        betas: vec![100.0, 500.0],
        gamma_acts: vec![0.4, 1.3],
        seconds: 60.0,
        shard: Shard::ALL,
        jobs: 2,
        stop: Default::default(),
    };
    let whole_dir = tmp("morph-whole");
    let whole = sweep(&sp, &whole_dir).expect("sweep");
    assert!(whole.complete());
    // A built-in sweep: a run per point, and its table.
    let csv = std::fs::read_to_string(whole_dir.join("results.csv")).expect("results.csv");
    assert!(csv.starts_with("run,beta,gamma_act,error,"), "{csv}");
    assert_eq!(csv.lines().count(), 5, "{csv}");
    assert!(whole_dir.join("runs/point-3/summary.json").is_file());
    // Resumed: a deleted point runs again, to the same map.
    std::fs::remove_dir_all(whole_dir.join("runs/point-2")).unwrap();
    let resumed = sweep(&sp, &whole_dir).expect("resumed");
    let text = |m: &ring_emulator::jobs::experiment::morphospace::Morphospace| {
        serde_json::to_string(m).unwrap()
    };
    assert_eq!(text(&resumed), text(&whole));
    let _ = std::fs::remove_dir_all(&whole_dir);
    let mut parts = Vec::new();
    for k in 0..3 {
        sp.shard = Shard { k, n: 3 };
        sp.jobs = 1;
        let dir = tmp(&format!("shard{k}"));
        let part = sweep(&sp, &dir).expect("shard");
        write(&dir, &part, "test").expect("write");
        parts.push(read(&dir).expect("read"));
        let _ = std::fs::remove_dir_all(dir);
    }
    assert_eq!(parts.iter().map(|p| p.points.len()).sum::<usize>(), 4);
    let merged = merge(&parts).expect("merge");
    assert!(merged.complete());
    let json = |m: &ring_emulator::jobs::experiment::morphospace::Morphospace| {
        serde_json::to_string(&m.points).unwrap()
    };
    assert_eq!(json(&merged), json(&whole));
    // Linear theory beside it: beta = 100 is unstable, (1.3, 500) a circle.
    let at = |b: f64, g: f64| {
        whole
            .points
            .iter()
            .find(|p| p.beta == b && p.gamma_act == g)
            .unwrap()
    };
    assert!(at(100.0, 0.4).theory_lobes.is_some());
    assert_eq!(at(500.0, 1.3).theory_lobes, None);
    assert!(at(100.0, 0.4).amplitude > at(500.0, 1.3).amplitude);
    // Shards of another sweep are refused.
    let mut other = parts[1].clone();
    other.seconds = 1.0;
    assert!(merge(&[parts[0].clone(), other]).is_err());
    let dir = tmp("merged");
    write(&dir, &merged, "test").expect("write");
    for f in [
        "morphospace.json",
        "morphospace.png",
        "morphospace_theory.png",
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    let _ = std::fs::remove_dir_all(dir);
}
