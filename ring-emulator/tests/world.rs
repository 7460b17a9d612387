//! `loopy run --world`: bad world files exit 2 naming the line and the key
//! and write nothing; a world that does not move the body changes no byte
//! of the trace; a wall is touched and not entered.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn loopy() -> Command {
    Command::new(env!("CARGO_BIN_EXE_loopy"))
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("loopy-world-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(world: Option<&Path>, out: &Path, seconds: &str) -> Output {
    let mut c = loopy();
    c.args(["run", "--mode", "fast", "--seconds", seconds, "--out"])
        .arg(out);
    if let Some(w) = world {
        c.arg("--world").arg(w);
    }
    c.output().unwrap()
}

/// `d/wall.toml`: a fixed box 0.2 m wide and 1 m high centred at (x, 0).
fn wall(d: &Path, x: f64) -> PathBuf {
    let w = d.join("wall.toml");
    let text = format!("[[obstacle]]\nshape = \"box\"\ncenter = [{x}, 0.0]\nsize = [0.2, 1.0]\n");
    std::fs::write(&w, text).unwrap();
    w
}

/// `text` as a world file is refused: exit 2, the line and `key` named on
/// stderr, no output directory.
fn refused(tag: &str, text: &str, line: usize, key: &str) {
    let d = tmp(tag);
    let w = d.join("world.toml");
    std::fs::write(&w, text).unwrap();
    let out = d.join("out");
    let o = run(Some(&w), &out, "1");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(&format!("world.toml:{line}:")), "{tag}: {err}");
    assert!(err.contains(key), "{tag}: {err}");
    assert!(!out.exists(), "{tag}: output written");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_file_that_does_not_parse_exits_2_naming_its_line() {
    refused(
        "parse",
        "[[obstacle]]\nshape = \"box\"\ncenter = [0.7, \n",
        3,
        "center",
    );
}

#[test]
fn an_unknown_key_exits_2() {
    refused("unknown", "[slope]\nangle_deg = 3\ntilt = 2\n", 3, "tilt");
}

#[test]
fn an_out_of_range_key_exits_2() {
    refused(
        "range",
        "[[obstacle]]\nshape = \"circle\"\ncenter = [2, 0]\nradius = 0.1\n\n[[obstacle]]\nshape = \"box\"\ncenter = [3, 0]\nsize = [0.2, 5000]\n",
        9,
        "obstacle[1].size",
    );
}

#[test]
fn a_polygon_with_two_points_exits_2() {
    refused(
        "polygon",
        "[[obstacle]]\nshape = \"polygon\"\npoints = [[1, 1], [2, 2]]\n",
        3,
        "obstacle[0].points",
    );
}

#[test]
fn an_obstacle_on_the_ring_at_the_start_exits_2() {
    refused(
        "overlap",
        "[[obstacle]]\nshape = \"circle\"\ncenter = [0.57, 0]\nradius = 0.05\n",
        1,
        "obstacle[0]",
    );
}

#[test]
fn a_negative_patch_coefficient_exits_2() {
    refused(
        "patch",
        "[[patch]]\npoints = [[0, 0], [1, 0], [1, 1]]\nfriction = \"coulomb\"\ncoefficient = -0.5\n",
        4,
        "patch[0].coefficient",
    );
}

#[test]
fn an_empty_world_and_a_light_alone_give_the_no_world_trace_byte_for_byte() {
    let d = tmp("same");
    let none = d.join("none");
    assert!(run(None, &none, "5").status.success());
    let want = std::fs::read(none.join("trace.csv")).unwrap();
    for (tag, text) in [
        ("empty", ""),
        (
            "light",
            "[light]\nposition = [2.0, 0.0]\nintensity = 1.0\nfalloff = \"inverse-square\"\n",
        ),
    ] {
        let w = d.join(format!("{tag}.toml"));
        std::fs::write(&w, text).unwrap();
        let out = d.join(tag);
        let o = run(Some(&w), &out, "5");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(
            std::fs::read(out.join("trace.csv")).unwrap() == want,
            "{tag}: trace differs"
        );
        assert!(!out.join("world.csv").exists());
        let trace = ring_emulator::output::read_trace(out.join("trace.csv")).unwrap();
        assert!(trace.sample_columns.is_empty(), "{tag}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_world_light_reaches_the_cells_through_k_light_in_both_modes() {
    let d = tmp("lit");
    let w = d.join("lamp.toml");
    std::fs::write(
        &w,
        "[light]\nposition = [0.8, 0.0]\nintensity = 1.0\nfalloff = \"inverse-square\"\nscale = 0.5\n",
    )
    .unwrap();
    let trace = |tag: &str, extra: &[&str]| {
        let out = d.join(tag);
        let o = loopy()
            .args(["run", "--cells", "12", "--seconds", "3"])
            .args(extra)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{tag}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        std::fs::read(out.join("trace.csv")).unwrap()
    };
    let lamp = w.to_str().unwrap();
    let dark = trace("dark", &["--mode", "fast", "--param", "k_light=0.004"]);
    let lit = trace(
        "lit",
        &[
            "--mode",
            "fast",
            "--param",
            "k_light=0.004",
            "--world",
            lamp,
        ],
    );
    assert!(lit != dark, "the light changed nothing");
    // Fidelity's cells read the same light: fast mode gives fidelity's
    // trace.
    let fid = [
        "--mode",
        "fidelity",
        "--param",
        "k_light=0.004",
        "--world",
        lamp,
    ];
    assert!(lit == trace("fid", &fid), "fidelity differs");
    let _ = std::fs::remove_dir_all(&d);
}

/// The wall, closer (x = 0.58) so that a short run reaches it.
#[test]
fn the_lobes_touch_a_wall_and_do_not_enter_it() {
    let d = tmp("wall");
    let w = wall(&d, 0.68);
    let out = d.join("out");
    let o = run(Some(&w), &out, "200");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let world = &s["world"];
    assert!(
        world["contacts"][0]["links"]
            .as_array()
            .is_some_and(|l| !l.is_empty()),
        "{world}"
    );
    assert!(
        world["max_penetration_m"].as_f64().unwrap() <= 1e-3,
        "{world}"
    );
    assert!(world["peak_force_n"].as_f64().unwrap() > 0.0, "{world}");
    assert!(
        world["still_turns"].is_boolean() && world["moved_away"].is_boolean(),
        "{world}"
    );
    assert!(s["physics"]["world"].is_string());
    // The contacts are in the trace, after the cells, at every row.
    let trace = ring_emulator::output::read_trace(out.join("trace.csv")).unwrap();
    let columns = [
        "contacts",
        "normal_force_n",
        "tangent_force_n",
        "peak_force_n",
        "penetration_m",
        "obstacle0_x",
        "obstacle0_y",
        "obstacle0_turn",
    ];
    assert_eq!(trace.sample_columns, columns);
    assert_eq!(trace.sample_values.len(), trace.len());
    let touched = trace.sample_values.iter().filter(|v| v[0] > 0.0).count();
    assert!(touched > 0, "no row with a contact");
    let peak = trace.sample_values.iter().map(|v| v[3]).fold(0.0, f64::max);
    assert!(peak > 0.0 && peak <= world["peak_force_n"].as_f64().unwrap() * (1.0 + 1e-12));
    assert!(trace
        .sample_values
        .iter()
        .all(|v| v[4] <= 1e-3 && v[5] == 0.68));
    assert!(!out.join("world.csv").exists());
    // `loopy analyze` reads it as any trace.
    let a = loopy()
        .arg("analyze")
        .arg(out.join("trace.csv"))
        .arg("--out")
        .arg(d.join("analysis"))
        .output()
        .unwrap();
    assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
    let _ = std::fs::remove_dir_all(&d);
}

/// Every world experiment runs (5 s per case here) and writes its figure
/// and its numbers.
#[test]
fn each_world_experiment_writes_its_figure() {
    for kind in ["obstacle", "push", "terrain", "slope"] {
        let d = tmp(kind);
        let out = d.join("out");
        let o = loopy()
            .args([
                "experiment",
                kind,
                "--mode",
                "fast",
                "--step-seconds",
                "5",
                "--out",
            ])
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{kind}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(
            std::fs::metadata(out.join(format!("{kind}.png")))
                .unwrap()
                .len()
                > 1000
        );
        let r: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join("world-experiment.json")).unwrap(),
        )
        .unwrap();
        let cases = r.as_array().map_or(0, |c| c.len());
        assert!(cases >= 3, "{kind}: {r}");
        // A built-in sweep: a run per case, the sweep's table, one row each.
        let table = std::fs::read_to_string(out.join("results.csv")).unwrap();
        assert!(table.starts_with("run,case,friction,error,"), "{kind}");
        assert_eq!(table.lines().count(), 1 + cases, "{kind}");
        assert!(out.join("results.parquet").is_file());
        let _ = std::fs::remove_dir_all(&d);
    }
}

/// A world experiment stopped and started again keeps its finished cases:
/// the second start runs none, and writes the same numbers and figure.
#[test]
fn a_world_experiment_resumes_from_its_finished_cases() {
    let d = tmp("resume");
    let out = d.join("out");
    let experiment = || {
        let o = loopy()
            .args([
                "experiment",
                "terrain",
                "--mode",
                "fast",
                "--step-seconds",
                "5",
                "--out",
            ])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        (
            std::fs::read(out.join("world-experiment.json")).unwrap(),
            std::fs::read(out.join("terrain.png")).unwrap(),
        )
    };
    let first = experiment();
    let run = out.join("runs").join("case-1-carpet-for-x---0");
    let summary = std::fs::metadata(run.join("summary.json"))
        .unwrap()
        .modified()
        .unwrap();
    // As if stopped after its second case: the third is to run again.
    std::fs::remove_dir_all(out.join("runs").join("case-2-carpet--mu-0-8-")).unwrap();
    assert_eq!(experiment(), first);
    let kept = std::fs::metadata(run.join("summary.json"))
        .unwrap()
        .modified()
        .unwrap();
    assert_eq!(kept, summary, "a finished case ran again");
    let _ = std::fs::remove_dir_all(&d);
}

/// `loopy export body --world` carries the world in body.json: `replay
/// --body` then runs in it, byte for byte as `replay --world` does; both
/// at once, or a bad carried world, exit 2 naming the file.
#[test]
fn a_body_file_carries_its_world_to_replay() {
    let d = tmp("body-world");
    let w = wall(&d, 0.68);
    let out = d.join("run");
    let mut c = loopy();
    c.args([
        "run",
        "--mode",
        "fast",
        "--seconds",
        "20",
        "--goals",
        "--out",
    ])
    .arg(&out)
    .arg("--world")
    .arg(&w);
    assert!(c.output().unwrap().status.success());
    let body = d.join("body.json");
    let o = loopy()
        .args(["export", "body", "--world"])
        .arg(&w)
        .arg("--out")
        .arg(&body)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&body).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(
        json["world"].as_str(),
        Some(std::fs::read_to_string(&w).unwrap().as_str())
    );
    let replay = |extra: &[&std::ffi::OsStr], trace: &Path| {
        let mut c = loopy();
        c.arg("replay")
            .arg("--goals")
            .arg(out.join("goals.csv"))
            .args(extra)
            .arg("--out")
            .arg(trace);
        c.output().unwrap()
    };
    let by_body = d.join("by-body.csv");
    let o = replay(&["--body".as_ref(), body.as_os_str()], &by_body);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let by_flag = d.join("by-flag.csv");
    let o = replay(&["--world".as_ref(), w.as_os_str()], &by_flag);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read(&by_body).unwrap(),
        std::fs::read(&by_flag).unwrap()
    );
    // Without the world the trace differs: the wall was met.
    let bare = d.join("bare.csv");
    assert!(replay(&[], &bare).status.success());
    assert_ne!(
        std::fs::read(&bare).unwrap(),
        std::fs::read(&by_body).unwrap()
    );

    let both = d.join("both.csv");
    let o = replay(
        &[
            "--body".as_ref(),
            body.as_os_str(),
            "--world".as_ref(),
            w.as_os_str(),
        ],
        &both,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--world: the --body file carries a world"),
        "{err}"
    );
    assert!(!both.exists());

    // A carried world that overlaps the ring, and one that does not parse.
    for (tag, world, want) in [
        (
            "overlap",
            "[[obstacle]]\nshape = \"circle\"\ncenter = [0.57, 0.0]\nradius = 0.1\n",
            "body.json[world]:1: `obstacle[0]`: overlaps the ring",
        ),
        ("parse", "[[obstacle]]\nshape = \n", "body.json[world]:2:"),
    ] {
        let mut v = json.clone();
        v["world"] = serde_json::Value::String(world.into());
        let bad = d.join(tag).join("body.json");
        std::fs::create_dir_all(bad.parent().unwrap()).unwrap();
        std::fs::write(&bad, serde_json::to_string_pretty(&v).unwrap()).unwrap();
        let t = d.join(tag).join("trace.csv");
        let o = replay(&["--body".as_ref(), bad.as_os_str()], &t);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{tag}: {err}");
        assert!(err.contains(want), "{tag}: {err}");
        assert!(!t.exists(), "{tag}");
    }
    // export refuses the same world before writing.
    let over = d.join("overlap.toml");
    std::fs::write(
        &over,
        "[[obstacle]]\nshape = \"circle\"\ncenter = [0.57, 0.0]\nradius = 0.1\n",
    )
    .unwrap();
    let none = d.join("none.json");
    let o = loopy()
        .args(["export", "body", "--world"])
        .arg(&over)
        .arg("--out")
        .arg(&none)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("overlap.toml:"));
    assert!(!none.exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// A world's trace columns are the same numbers in `trace.parquet` as in
/// `trace.csv`.
#[test]
fn parquet_carries_the_world_columns_of_the_csv() {
    let d = tmp("pq");
    let w = wall(&d, 0.7);
    let csv = d.join("csv");
    assert!(run(Some(&w), &csv, "2").status.success());
    let pq = d.join("pq");
    let o = loopy()
        .args([
            "run",
            "--mode",
            "fast",
            "--seconds",
            "2",
            "--trace-format",
            "parquet",
        ])
        .arg("--world")
        .arg(&w)
        .arg("--out")
        .arg(&pq)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let a = ring_emulator::output::read_trace(csv.join("trace.csv")).unwrap();
    let b = ring_emulator::output::read_parquet_trace(pq.join("trace.parquet")).unwrap();
    assert_eq!(a.sample_columns.len(), 8);
    assert_eq!(a, b);
    let _ = std::fs::remove_dir_all(&d);
}
