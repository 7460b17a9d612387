//! Tests of the output layer. All fast: small data, no simulation.

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::fs;
use std::path::Path;

use super::plot::test_util::{assert_png, tmpdir};
use super::plot::{
    self, colors, Heatmap, LinePlot, OmegaPlot, OmegaSeries, PathPlot, RightAxis, Series,
    StepWindow,
};
use super::*;

fn sample_summary() -> Summary {
    let mut params = BTreeMap::new();
    params.insert("beta".to_string(), 225.0);
    params.insert("gamma_act".to_string(), 0.9);
    params.insert("v".to_string(), 1.0);
    Summary {
        cells: 36,
        preset: "calibrated".into(),
        params,
        seconds: 600.0,
        mode: summary::MODE_FIDELITY.into(),
        lobes: 3,
        omega_mc_analytic: 2.0 * PI / 36.0,
        omega_mc_discrete: (2.0 * PI * 3.0 / 36.0).sin() / 3.0,
        omega_mc: 0.1661,
        omega_me: 0.021,
        omega_ce: -0.0123,
        turning_distance: 0.04,
        real_time_factor: 351.5,
        link_errors: LinkErrors {
            crc: 1,
            framing: 2,
            bad_values: 3,
            dropped_bytes: 4,
            timeouts: 5,
            corrected: 6,
        },
        physics: PhysicsInfo {
            friction: "viscous".into(),
            servo: "compliant".into(),
            link_length_m: 0.1,
            model: "emulator".into(),
            world: None,
        },
        closure_offset_rad: 1e-3,
        schema_version: SCHEMA_VERSION,
        servo_bus: Default::default(),
        servo_alerts: Default::default(),
        notes: vec![],
        chemistry: None,
        faults: Vec::new(),
        source: None,
        world: None,
    }
}

/// Top-level keys of a JSON object in document order (serde_json's map is
/// sorted, so scan the text).
fn top_keys(json: &str) -> Vec<String> {
    let mut keys = Vec::new();
    let mut depth = 0i32;
    let mut in_str = false;
    let mut esc = false;
    let mut cur = String::new();
    let mut last_str = String::new();
    for ch in json.chars() {
        if in_str {
            if esc {
                esc = false;
                cur.push(ch);
            } else if ch == '\\' {
                esc = true;
            } else if ch == '"' {
                in_str = false;
                last_str = std::mem::take(&mut cur);
            } else {
                cur.push(ch);
            }
            continue;
        }
        match ch {
            '"' => in_str = true,
            '{' | '[' => depth += 1,
            '}' | ']' => depth -= 1,
            ':' if depth == 1 => keys.push(last_str.clone()),
            _ => {}
        }
    }
    keys
}

#[test]
fn summary_round_trip_and_key_order() {
    let s = sample_summary();
    let json = s.to_json_pretty();
    assert!(json.ends_with("}\n"));
    let back = Summary::from_json(&json).unwrap();
    assert_eq!(back, s);
    assert_eq!(
        top_keys(&json),
        [
            "cells",
            "preset",
            "params",
            "seconds",
            "mode",
            "lobes",
            "omega_mc_analytic",
            "omega_mc_discrete",
            "omega_mc",
            "omega_me",
            "omega_ce",
            "turning_distance",
            "real_time_factor",
            "link_errors",
            "physics",
            "closure_offset_rad",
            "schema_version",
        ]
    );
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let le: Vec<&String> = v["link_errors"].as_object().unwrap().keys().collect();
    assert_eq!(le.len(), 6);
    assert!(json.contains(
        "\"link_errors\": {\n    \"crc\": 1,\n    \"framing\": 2,\n    \"bad_values\": 3,\n    \"dropped_bytes\": 4,\n    \"timeouts\": 5,\n    \"corrected\": 6\n  }"
    ));
    assert!(json.contains(
        "\"physics\": {\n    \"friction\": \"viscous\",\n    \"servo\": \"compliant\",\n    \"link_length_m\": 0.1,\n    \"model\": \"emulator\"\n  }"
    ));
    assert_eq!(v["schema_version"], 4);
    // A schema-3 file (no physics.model) reads as the emulator's.
    let old = json.replace(",\n    \"model\": \"emulator\"", "");
    assert_eq!(Summary::from_json(&old).unwrap().physics.model, "emulator");
    // A recording's source block comes last.
    let mut rec = s.clone();
    rec.source = Some(serde_json::json!({"file": "x.c3d", "format": "c3d"}));
    let json = rec.to_json_pretty();
    assert_eq!(top_keys(&json).last().unwrap(), "source");
    assert_eq!(Summary::from_json(&json).unwrap(), rec);
}

#[test]
fn summary_notes_and_non_finite() {
    let mut s = sample_summary();
    s.omega_me = f64::NAN;
    s.params.insert("bad".into(), f64::INFINITY);
    s.notes = vec!["calibrated preset".into()];
    let json = s.to_json_pretty();
    assert!(json.contains("\"omega_me\": null"));
    assert!(json.contains("\"bad\": null"));
    assert_eq!(top_keys(&json).last().unwrap(), "notes");
    let back = Summary::from_json(&json).unwrap();
    assert!(back.omega_me.is_nan());
    assert!(back.params["bad"].is_nan());
    assert_eq!(back.notes, s.notes);
    // Unknown keys from a later version are ignored.
    let newer = json.replacen("\"cells\"", "\"future_key\": 7,\n  \"cells\"", 1);
    assert!(Summary::from_json(&newer).is_ok());
}

#[test]
fn output_dir_commit_renames() {
    let base = tmpdir("commit");
    let root = base.join("a/b/out");
    let mut d = OutputDir::create(&root).unwrap();
    d.write_json("summary.json", &sample_summary()).unwrap();
    let mut tw = d.trace_writer("trace.csv", 2).unwrap();
    tw.push(0.0, &[[0.0, 0.0], [0.1, 0.0]], &[PI, PI]).unwrap();
    tw.finish().unwrap();
    let png = d.partial_path("omega.png").unwrap();
    assert!(png.to_string_lossy().ends_with("omega.png.partial"));
    fs::write(&png, b"x").unwrap();
    // Nothing with a final name before commit.
    assert!(!root.join("summary.json").exists());
    let done = d.commit().unwrap();
    assert_eq!(done.last().unwrap(), &root.join("summary.json"));
    let mut names: Vec<String> = fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["omega.png", "summary.json", "trace.csv"]);
    assert_eq!(
        Summary::read(root.join("summary.json")).unwrap(),
        sample_summary()
    );
    fs::remove_dir_all(base).unwrap();
}

#[test]
fn output_dir_failure_leaves_nothing() {
    let base = tmpdir("fail");
    let root = base.join("new/out");
    {
        let mut d = OutputDir::create(&root).unwrap();
        d.write("trace.csv", b"t\n").unwrap();
        d.write_json("summary.json", &sample_summary()).unwrap();
        assert!(root.join("summary.json.partial").exists());
        // The run fails here: d is dropped without commit.
    }
    assert!(!base.join("new").exists(), "created directories removed");
    assert_eq!(fs::read_dir(&base).unwrap().count(), 0);

    // A panic in the middle of a run cleans up too.
    let r = root.clone();
    let res = std::panic::catch_unwind(move || {
        let mut d = OutputDir::create(&r).unwrap();
        d.write("a.txt", b"1").unwrap();
        panic!("simulated failure");
    });
    assert!(res.is_err());
    assert!(!base.join("new").exists());
    fs::remove_dir_all(base).unwrap();
}

#[test]
fn output_dir_keeps_old_run_on_failure_and_replaces_on_commit() {
    let base = tmpdir("old");
    let mut d = OutputDir::create(&base).unwrap();
    d.write("summary.json", b"old").unwrap();
    d.write("keep.txt", b"old").unwrap();
    d.commit().unwrap();
    {
        let mut d = OutputDir::create(&base).unwrap();
        d.write("summary.json", b"new").unwrap();
    }
    assert_eq!(fs::read(base.join("summary.json")).unwrap(), b"old");
    assert!(base.exists(), "pre-existing directory kept");
    let mut d = OutputDir::create(&base).unwrap();
    d.write("summary.json", b"new").unwrap();
    d.commit().unwrap();
    assert_eq!(fs::read(base.join("summary.json")).unwrap(), b"new");
    assert_eq!(fs::read(base.join("keep.txt")).unwrap(), b"old");
    fs::remove_dir_all(base).unwrap();
}

#[test]
fn output_dir_errors_name_the_path() {
    let base = tmpdir("err");
    let file = base.join("plain-file");
    fs::write(&file, b"").unwrap();
    let e = OutputDir::create(&file).unwrap_err();
    assert!(e.to_string().contains("plain-file"), "{e}");
    let e = OutputDir::create(file.join("sub")).unwrap_err();
    assert!(e.to_string().contains("plain-file"), "{e}");
    assert!(
        e.to_string().starts_with("cannot create output directory"),
        "{e}"
    );

    let mut d = OutputDir::create(base.join("o")).unwrap();
    for bad in ["", "a/b", "..", "x.partial"] {
        assert!(d.partial_path(bad).is_err(), "{bad:?}");
    }
    // Registered but never written: the commit fails and cleans up.
    d.write("a.txt", b"1").unwrap();
    d.partial_path("never.png").unwrap();
    let e = d.commit().unwrap_err();
    assert!(e.to_string().contains("never.png"), "{e}");
    assert!(!base.join("o").exists());
    fs::remove_dir_all(base).unwrap();
}

#[test]
fn a_trace_stops_at_its_limit_and_says_when() {
    let head = trace::header(1).len() as u64;
    // Each row "k,0.5,0.25,1\n" is 13 bytes for k < 10.
    let mut w = TraceWriter::new(Vec::new(), 1)
        .unwrap()
        .with_limit(head + 3 * 13 + 5);
    for k in 0..6 {
        w.push(k as f64, &[[0.5, 0.25]], &[1.0]).unwrap();
    }
    assert_eq!(w.rows(), 3);
    assert_eq!(w.stopped_at(), Some(3.0));
    assert_eq!(w.bytes(), head + 39);
    let out = w.finish().unwrap();
    assert_eq!(out.len() as u64, head + 39);
    let mut w = TraceWriter::new(Vec::new(), 1).unwrap();
    w.push(0.0, &[[0.5, 0.25]], &[1.0]).unwrap();
    assert_eq!(w.stopped_at(), None);
}

#[test]
fn trace_header_and_round_trip() {
    assert_eq!(trace::header(2), "t,x0,y0,theta0,x1,y1,theta1\n");
    let base = tmpdir("trace");
    let p = base.join("trace.csv");
    let mut w = TraceWriter::create(&p, 3).unwrap();
    let mut rows = Vec::new();
    for k in 0..50 {
        let t = k as f64 * 0.1;
        let pos: Vec<[f64; 2]> = (0..3)
            .map(|i| [(t + i as f64).cos() / 3.0, -(t * i as f64).sin() * 1e-7])
            .collect();
        let th: Vec<f64> = (0..3)
            .map(|i| 2.0 * PI / 3.0 + 0.01 * (t + i as f64))
            .collect();
        w.push(t, &pos, &th).unwrap();
        rows.push((t, pos, th));
    }
    assert!(w.push(0.0, &[[0.0; 2]; 2], &[0.0; 3]).is_err());
    assert_eq!(w.rows(), 50);
    w.finish().unwrap();
    let text = fs::read_to_string(&p).unwrap();
    assert!(text.starts_with("t,x0,y0,theta0,x1,y1,theta1,x2,y2,theta2\n"));
    let tr = read_trace(&p).unwrap();
    assert_eq!(tr.cells, 3);
    assert_eq!(tr.len(), 50);
    for (k, (t, pos, th)) in rows.iter().enumerate() {
        assert_eq!(tr.t[k], *t);
        assert_eq!(&tr.positions[k], pos, "exact round trip");
        assert_eq!(&tr.thetas[k], th);
    }
    let (xs, _) = tr.cell_path(1);
    assert_eq!(xs.len(), 50);

    // Fixed decimals.
    let mut w = TraceWriter::new(Vec::new(), 1).unwrap().with_decimals(3);
    w.push(1.0, &[[0.123456, f64::NAN]], &[-1.0]).unwrap();
    let out = String::from_utf8(w.finish().unwrap()).unwrap();
    assert_eq!(out, "t,x0,y0,theta0\n1.000,0.123,NaN,-1.000\n");

    // Bad files name the file and line.
    fs::write(&p, "t,x0,y0\n").unwrap();
    let e = read_trace(&p).unwrap_err();
    assert!(e.to_string().contains("trace.csv:1"), "{e}");
    fs::write(&p, "t,x0,y0,theta0\n0,1,2\n").unwrap();
    let e = read_trace(&p).unwrap_err();
    assert!(e.to_string().contains("trace.csv:2"), "{e}");
    fs::remove_dir_all(base).unwrap();
}

/// Where the test figures go: `LOOPY_FIGURE_DIR` to keep them for a look,
/// else a temporary directory that is removed.
fn figure_dir(tag: &str) -> (std::path::PathBuf, bool) {
    match std::env::var_os("LOOPY_FIGURE_DIR") {
        Some(d) => {
            fs::create_dir_all(&d).unwrap();
            (d.into(), true)
        }
        None => (tmpdir(tag), false),
    }
}

fn done(dir: &Path, keep: bool) {
    if !keep {
        fs::remove_dir_all(dir).unwrap();
    }
}

/// A synthetic 3-step run of the wave-speed experiment.
fn synthetic_omega() -> OmegaPlot {
    let n = 900;
    let t: Vec<f64> = (0..n).map(|i| i as f64).collect();
    let v_of = |t: f64| {
        if t < 300.0 {
            -1.0
        } else if t < 600.0 {
            0.0
        } else {
            1.0
        }
    };
    let wobble = |t: f64, a: f64| a * (t / 17.0).sin();
    let mc: Vec<f64> = t
        .iter()
        .map(|&t| 0.1667 * v_of(t) + wobble(t, 0.004))
        .collect();
    let ce: Vec<f64> = t
        .iter()
        .map(|&t| -0.0123 * v_of(t) + wobble(t, 0.002))
        .collect();
    let me: Vec<f64> = mc.iter().zip(&ce).map(|(a, b)| a + b).collect();
    let sig = |s: f64| {
        t.iter()
            .map(|&t| s * (1.0 + 0.5 * (t / 40.0).cos()))
            .collect::<Vec<_>>()
    };
    OmegaPlot {
        title: "wave speed: 36 cells, preset calibrated (fast)".into(),
        caption: "physics: viscous friction, compliant servos, link 0.100 m".into(),
        omega_mc: OmegaSeries::with_sigma(mc, sig(0.01)),
        omega_me: OmegaSeries::with_sigma(me, sig(0.012)),
        omega_ce: OmegaSeries::with_sigma(ce, sig(0.006)),
        omega_mc_analytic: t.iter().map(|&t| 2.0 * PI * v_of(t) / 36.0).collect(),
        analytic_label: "ω_mc analytic 2πv/(Ns)".into(),
        steps: vec![
            StepWindow {
                t0: 0.0,
                t1: 300.0,
                label: "v = -1".into(),
            },
            StepWindow {
                t0: 300.0,
                t1: 600.0,
                label: "v = 0".into(),
            },
            StepWindow {
                t0: 600.0,
                t1: 900.0,
                label: "v = 1".into(),
            },
        ],
        t,
        ..OmegaPlot::default()
    }
}

#[test]
fn omega_png_writes_png() {
    let (dir, keep) = figure_dir("omega");
    let p = dir.join("omega.png");
    plot::omega_png(&p, &synthetic_omega()).unwrap();
    assert_png(&p);
    // Plain, no bands, no steps, with a gap.
    let mut o = synthetic_omega();
    o.steps.clear();
    o.omega_mc.sigma = None;
    o.omega_me = OmegaSeries::default();
    o.omega_ce.values[100] = f64::NAN;
    plot::omega_png(dir.join("omega-plain.png"), &o).unwrap();
    assert_png(&dir.join("omega-plain.png"));
    // Mismatched lengths: error naming the file, no file written.
    o.omega_ce.values.pop();
    let e = plot::omega_png(dir.join("bad.png"), &o).unwrap_err();
    assert!(e.to_string().contains("bad.png"), "{e}");
    assert!(!dir.join("bad.png").exists());
    done(&dir, keep);
}

#[test]
fn line_png_fits_and_right_axis() {
    let (dir, keep) = figure_dir("line");
    let v = vec![-2.0, -1.0, 0.0, 1.0, 2.0];
    let mk = |label: &str, k: f64, c| {
        let mut s = Series::new(
            label,
            v.clone(),
            v.iter().map(|x| k * x + 0.001 * x * x).collect(),
            c,
        );
        s.y_err = Some(vec![0.01, 0.008, 0.005, 0.008, 0.012]);
        s.fit = true;
        s.line = false;
        s
    };
    let plot = LinePlot {
        title: "angular velocity against wave speed v".into(),
        caption: "physics: viscous friction, compliant servos, link 0.100 m".into(),
        x_label: "wave speed v (chain units per s)".into(),
        y_label: "ω (rad/s, CCW +)".into(),
        series: vec![
            mk("ω_mc", 0.1667, colors::OMEGA_MC),
            mk("ω_me", 0.154, colors::OMEGA_ME),
            mk("ω_ce", -0.0123, colors::OMEGA_CE),
        ],
        ..LinePlot::default()
    };
    let p = dir.join("omega-vs-v.png");
    plot::line_png(&p, &plot).unwrap();
    assert_png(&p);

    let failed: Vec<f64> = (0..=36).map(|k| k as f64).collect();
    let ce: Vec<f64> = failed.iter().map(|k| -0.0123 * (1.0 - k / 36.0)).collect();
    let td: Vec<f64> = failed.iter().map(|k| 0.02 + 0.5 * k / 36.0).collect();
    let mut seq = Series::new(
        "ω_ce sequential",
        failed.clone(),
        ce.clone(),
        colors::OMEGA_CE,
    );
    seq.y_err = Some(vec![0.001; 37]);
    let mut rnd = Series::new(
        "ω_ce random",
        failed.clone(),
        ce.iter().map(|x| x * 0.8).collect(),
        colors::PALETTE[3],
    );
    rnd.dashed = true;
    let mut tds = Series::new("turning distance", failed.clone(), td, colors::PALETTE[7]);
    tds.markers = false;
    let plot = LinePlot {
        title: "actuator failure".into(),
        x_label: "failed motors".into(),
        y_label: "ω_ce (rad/s)".into(),
        series: vec![seq, rnd],
        right: Some(RightAxis {
            y_label: "turning distance (rad)".into(),
            series: vec![tds],
        }),
        ..LinePlot::default()
    };
    let p = dir.join("failure.png");
    plot::line_png(&p, &plot).unwrap();
    assert_png(&p);
    assert!(plot::line_png(dir.join("empty.png"), &LinePlot::default()).is_err());
    done(&dir, keep);
}

#[test]
fn path_png_writes_png() {
    let (dir, keep) = figure_dir("path");
    let n = 2000;
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    let mut sp = Vec::new();
    for i in 0..n {
        let t = i as f64 / n as f64 * 2.0 * PI;
        let r = 0.55 + 0.08 * (3.0 * t * 6.0).cos();
        xs.push(r * t.cos() + 0.05 * t);
        ys.push(r * t.sin());
        sp.push(0.01 + 0.008 * (3.0 * t * 6.0).sin().abs());
    }
    let ring: Vec<[f64; 2]> = (0..36)
        .map(|i| {
            let a = 2.0 * PI * i as f64 / 36.0;
            let r = 0.55 + 0.08 * (3.0 * a).cos();
            [r * a.cos(), r * a.sin()]
        })
        .collect();
    let plot = PathPlot {
        title: "path of cell 0 over one turn".into(),
        caption: "physics: viscous friction, compliant servos, link 0.100 m".into(),
        ring: Some(ring),
        ..PathPlot::default()
    };
    let p = dir.join("path.png");
    plot::path_png(&p, &xs, &ys, &sp, &plot).unwrap();
    assert_png(&p);
    assert!(plot::path_png(dir.join("bad.png"), &xs, &ys[1..], &sp, &plot).is_err());
    done(&dir, keep);
}

#[test]
fn heatmap_png_writes_png() {
    let (dir, keep) = figure_dir("heat");
    let betas = vec![100.0, 225.0, 300.0, 500.0];
    let gammas = vec![0.4, 0.9, 1.3];
    let values: Vec<Vec<f64>> = gammas
        .iter()
        .map(|g| {
            betas
                .iter()
                .map(|b| (g * 0.5) * (1.0 - b / 600.0))
                .collect()
        })
        .collect();
    let mut values = values;
    values[0][3] = f64::NAN;
    let labels = gammas
        .iter()
        .enumerate()
        .map(|(r, _)| {
            (0..4)
                .map(|c| {
                    if r == 0 && c == 3 {
                        "–".into()
                    } else {
                        format!("{}", r + 2)
                    }
                })
                .collect()
        })
        .collect();
    let map = Heatmap {
        title: "morphology space: lobe count and amplitude".into(),
        caption: "physics: viscous friction, compliant servos, link 0.100 m".into(),
        x_label: "β".into(),
        y_label: "γ_act".into(),
        xs: betas,
        ys: gammas,
        values,
        labels: Some(labels),
        value_label: "lobe amplitude (rad)".into(),
        ..Heatmap::default()
    };
    let p = dir.join("morphospace.png");
    plot::heatmap_png(&p, &map).unwrap();
    assert_png(&p);
    let mut bad = map.clone();
    bad.values.pop();
    assert!(plot::heatmap_png(dir.join("bad.png"), &bad).is_err());
    done(&dir, keep);
}

#[test]
fn viridis_ends() {
    assert_eq!(plot::viridis(0.0), plot::Rgb(68, 1, 84));
    assert_eq!(plot::viridis(1.0), plot::Rgb(253, 231, 37));
    assert_eq!(plot::viridis(7.0), plot::Rgb(253, 231, 37));
}

#[test]
fn captions_name_the_model() {
    let mut p = sample_summary().physics;
    assert_eq!(
        p.describe(),
        "viscous friction, compliant servos, link 0.100 m"
    );
    p.friction = "none".into();
    p.servo = "none".into();
    p.model = "recording".into();
    assert_eq!(
        p.describe(),
        "recorded motion, no body model, link 0.100 m measured"
    );
    p.model = "mujoco-contacts".into();
    assert_eq!(
        p.describe(),
        "mujoco-contacts (recorded motion, link 0.100 m measured)"
    );
}
