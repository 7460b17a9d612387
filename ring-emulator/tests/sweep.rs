//! `loopy sweep`: the example spec checked in runs; sharded and merged it
//! gives the local table byte for byte; a row holds its run's summary.json
//! numbers; a stopped or changed sweep resumes; bad specs exit 2 naming
//! the file, the line and the bound; `--slurm` writes its scripts.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn loopy() -> Command {
    Command::new(env!("CARGO_BIN_EXE_loopy"))
}

fn example() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/examples/beta-v.toml")
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("loopy-sweep-{tag}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

fn ok(mut c: Command) -> String {
    let o = c.output().unwrap();
    assert!(
        o.status.success(),
        "{:?}: {}",
        c,
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn sweep(spec: &Path, out: &Path, extra: &[&str]) -> String {
    let mut c = loopy();
    c.arg("sweep").arg(spec).arg("--out").arg(out).args(extra);
    ok(c)
}

/// The CSV's header and rows (the example has no quoted cells).
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = fs::read_to_string(path).unwrap();
    let mut lines = text
        .lines()
        .map(|l| l.split(',').map(String::from).collect());
    let header = lines.next().unwrap();
    (header, lines.collect())
}

/// The JSON value at a dotted path.
fn at<'a>(v: &'a serde_json::Value, path: &str) -> &'a serde_json::Value {
    path.split('.').fold(v, |v, k| &v[k])
}

#[test]
fn a_sharded_and_merged_sweep_gives_the_local_table_byte_for_byte() {
    let d = tmp("shards");
    sweep(&example(), &d.join("local"), &["--jobs", "2"]);
    sweep(&example(), &d.join("a"), &["--shard", "0/2", "--jobs", "1"]);
    sweep(&example(), &d.join("b"), &["--shard", "1/2"]);
    let mut m = loopy();
    m.arg("merge")
        .arg(d.join("b"))
        .arg(d.join("a"))
        .arg("--out")
        .arg(d.join("merged"));
    assert!(ok(m).contains("6 of 6 runs"));
    let local = fs::read(d.join("local/results.csv")).unwrap();
    assert_eq!(local, fs::read(d.join("merged/results.csv")).unwrap());
    // A shard alone holds only its runs.
    let (_, rows) = csv(&d.join("a/results.csv"));
    let ids: Vec<&str> = rows.iter().map(|r| r[0].as_str()).collect();
    assert_eq!(ids, ["0000", "0002", "0004"]);
    // Shards of another sweep are refused.
    let other = d.join("other.toml");
    let text = fs::read_to_string(example()).unwrap();
    fs::write(&other, text.replace("seconds = 6", "seconds = 5")).unwrap();
    sweep(&other, &d.join("c"), &["--shard", "1/2"]);
    let o = loopy()
        .arg("merge")
        .arg(d.join("a"))
        .arg(d.join("c"))
        .arg("--out")
        .arg(d.join("bad"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a shard of the same sweep"));
    let _ = fs::remove_dir_all(&d);
}

#[test]
fn a_row_holds_its_runs_parameters_and_the_numbers_of_its_summary() {
    let d = tmp("rows");
    sweep(&example(), &d, &[]);
    let (header, rows) = csv(&d.join("results.csv"));
    assert_eq!(header[..4], ["run", "beta", "v", "error"]);
    assert_eq!(rows.len(), 6);
    let beta: Vec<&str> = rows.iter().map(|r| r[1].as_str()).collect();
    let v: Vec<&str> = rows.iter().map(|r| r[2].as_str()).collect();
    assert_eq!(beta, ["200", "200", "200", "300", "300", "300"]);
    assert_eq!(v, ["-1.0", "0.0", "1.0", "-1.0", "0.0", "1.0"]);
    assert!(!header.iter().any(|h| h == "real_time_factor"));
    for row in &rows {
        let text = fs::read_to_string(d.join("runs").join(&row[0]).join("summary.json")).unwrap();
        let s: serde_json::Value = serde_json::from_str(&text).unwrap();
        let mut numbers = 0;
        for (h, cell) in header.iter().zip(row).skip(4) {
            let want = match at(&s, h) {
                serde_json::Value::String(t) => t.clone(),
                serde_json::Value::Null => String::new(),
                v => v.to_string(),
            };
            assert_eq!(cell, &want, "run {} column {h}", row[0]);
            numbers += usize::from(at(&s, h).is_number());
        }
        assert!(numbers > 20, "{numbers} numbers");
        assert_eq!(
            at(&s, "params.beta").as_f64().unwrap(),
            row[1].parse::<f64>().unwrap()
        );
        let args = fs::read_to_string(d.join("runs").join(&row[0]).join("args.json")).unwrap();
        assert!(args.contains("\"beta\""), "{args}");
    }
    // The Parquet table holds the same rows and columns.
    let f = fs::File::open(d.join("results.parquet")).unwrap();
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f)
        .unwrap()
        .build()
        .unwrap();
    let batches: Vec<_> = reader.map(Result::unwrap).collect();
    assert_eq!(batches.iter().map(|b| b.num_rows()).sum::<usize>(), 6);
    let schema = batches[0].schema();
    let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
    assert_eq!(names, header.iter().map(String::as_str).collect::<Vec<_>>());
    let omega = header.iter().position(|h| h == "omega_ce").unwrap();
    let col = batches[0]
        .column(omega)
        .as_any()
        .downcast_ref::<arrow_array::Float64Array>()
        .unwrap();
    assert_eq!(col.value(0).to_string(), {
        let x: f64 = rows[0][omega].parse().unwrap();
        x.to_string()
    });
    let _ = fs::remove_dir_all(&d);
}

#[test]
fn a_sweep_started_again_keeps_its_finished_runs_and_reruns_what_changed() {
    let d = tmp("resume");
    let spec = d.join("spec.toml");
    let text = fs::read_to_string(example()).unwrap();
    fs::write(&spec, &text).unwrap();
    let out = d.join("out");
    assert!(sweep(&spec, &out, &[]).contains("ran 6, kept 0"));
    let first = fs::read(out.join("results.csv")).unwrap();
    // What a killed run leaves: a partial directory, and a run whose
    // summary never got its final name.
    fs::create_dir_all(out.join("runs/0001.partial")).unwrap();
    fs::remove_file(out.join("runs/0004/summary.json")).unwrap();
    assert!(sweep(&spec, &out, &[]).contains("ran 1, kept 5"));
    assert!(!out.join("runs/0001.partial").exists());
    assert_eq!(first, fs::read(out.join("results.csv")).unwrap());
    // A changed value runs again only the runs it changes.
    fs::write(&spec, text.replace("[200, 300]", "[200, 250]")).unwrap();
    assert!(sweep(&spec, &out, &[]).contains("ran 3, kept 3"));
    let (_, rows) = csv(&out.join("results.csv"));
    assert_eq!(rows[3][1], "250");
    let args = fs::read_to_string(out.join("runs/0003/args.json")).unwrap();
    assert!(args.contains("250.0"), "{args}");
    let _ = fs::remove_dir_all(&d);
}

fn refused(tag: &str, text: &str) -> String {
    let d = tmp(tag);
    let spec = d.join(format!("{tag}.toml"));
    fs::write(&spec, text).unwrap();
    let out = d.join("out");
    let o: Output = loopy()
        .arg("sweep")
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{tag}");
    assert!(
        !out.exists(),
        "{tag}: a refused spec wrote {}",
        out.display()
    );
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    let _ = fs::remove_dir_all(&d);
    err
}

#[test]
fn an_unknown_key_is_refused_with_its_file_and_line() {
    let e = refused("unknown", "[base]\nseconds = 5\ncolour = \"red\"\n");
    assert!(e.contains("unknown.toml:3:"), "{e}");
    assert!(e.contains("colour"), "{e}");
    let e = refused("unknown-top", "[base]\nseconds = 5\n\n[grid]\nbeta = [1]\n");
    assert!(
        e.contains("unknown-top.toml:4:") && e.contains("grid"),
        "{e}"
    );
}

#[test]
fn an_empty_axis_is_refused_with_its_line() {
    let e = refused(
        "empty",
        "[base]\nseconds = 5\n\n[[axis]]\nkey = \"beta\"\nvalues = []\n",
    );
    assert!(e.contains("empty.toml:6:"), "{e}");
    assert!(e.contains("no values"), "{e}");
}

#[test]
fn an_axis_over_no_parameter_is_refused_with_its_line() {
    let e = refused("nokey", "[[axis]]\nkey = \"betta\"\nvalues = [1, 2]\n");
    assert!(e.contains("nokey.toml:2:"), "{e}");
    assert!(
        e.contains("unknown key \"betta\"") && e.contains("beta"),
        "{e}"
    );
    let e = refused("noparam", "[base.params]\ngama = 1\n");
    assert!(e.contains("noparam.toml:2:") && e.contains("gama"), "{e}");
}

#[test]
fn a_value_out_of_range_is_refused_with_its_line_and_bound() {
    let e = refused(
        "range",
        "[[axis]]\nkey = \"beta\"\nvalues = [\n  200,\n  -5,\n]\n",
    );
    assert!(e.contains("range.toml:5:"), "{e}");
    assert!(
        e.contains("beta must be a finite number > 0, got -5"),
        "{e}"
    );
    let e = refused("seconds", "[base]\nmode = \"fast\"\nseconds = 0\n");
    assert!(
        e.contains("seconds.toml:3: seconds must be a number > 0 and <= 100000"),
        "{e}"
    );
    let e = refused("mode", "[base]\nmode = \"quick\"\n");
    assert!(e.contains("mode.toml:2: mode must be one of"), "{e}");
    let e = refused(
        "fail",
        "[base]\ncells = 12\n\n[[axis]]\nkey = \"fail\"\nvalues = [[0], [20]]\n",
    );
    assert!(
        e.contains("fail.toml:6:") && e.contains("cell 20 does not exist"),
        "{e}"
    );
    let e = refused("noise", "[base]\nnoise = 1.5\n");
    assert!(e.contains("noise.toml:2: noise must be"), "{e}");
    let e = refused("slurm", "[slurm]\ncpus_per_task = 0\n");
    assert!(e.contains("slurm.toml:2: cpus_per_task must be"), "{e}");
}

#[test]
fn slurm_writes_an_array_of_shards_and_a_merge_and_says_when_sbatch_is_missing() {
    let d = tmp("slurm");
    let out = d.join("out");
    let text = sweep(
        &example(),
        &out,
        &["--slurm", "--mem", "300M", "--cpus-per-task", "2"],
    );
    assert!(text.contains("6 runs in 3 array tasks"), "{text}");
    let array = fs::read_to_string(out.join("slurm/sweep.sbatch")).unwrap();
    for want in [
        "#SBATCH --array=0-2",
        "#SBATCH --time=00:10:00",
        "#SBATCH --mem=300M",
        "#SBATCH --cpus-per-task=2",
        "--shard \"$SLURM_ARRAY_TASK_ID/3\"",
    ] {
        assert!(array.contains(want), "{want} not in {array}");
    }
    let merge = fs::read_to_string(out.join("slurm/merge.sbatch")).unwrap();
    assert!(
        merge.contains(" merge ") && merge.contains("/shards/2'"),
        "{merge}"
    );
    assert!(
        merge.contains("--out") && merge.contains("/merged'"),
        "{merge}"
    );
    // Without sbatch on the PATH, --submit says what to do.
    let o = loopy()
        .env("PATH", d.as_os_str())
        .arg("sweep")
        .arg(example())
        .arg("--out")
        .arg(&out)
        .args(["--slurm", "--submit"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("sbatch not found on PATH"), "{e}");
    let _ = fs::remove_dir_all(&d);
}

#[test]
fn every_example_spec_reads() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/examples");
    let failures = ring_emulator::jobs::sweep::read_spec(&dir.join("failures.toml")).unwrap();
    assert_eq!(failures.runs.len(), 9);
    assert_eq!(failures.varied, ["fail", "seed"]);
    assert_eq!(failures.runs[4].args.fail, [0]);
    assert_eq!(failures.runs[4].args.seed, 2);
    assert_eq!(failures.runs[4].args.servo, "torque-limited");
    let grid = ring_emulator::jobs::sweep::read_spec(&dir.join("beta-v.toml")).unwrap();
    assert_eq!(grid.runs.len(), 6);
    assert_eq!(grid.slurm.shards, Some(3));
    assert_eq!(grid.runs[5].args.params["v"], 1.0);
    let study = ring_emulator::jobs::sweep::read_spec(&dir.join("scale-study.toml")).unwrap();
    assert_eq!(study.runs.len(), 7);
    assert_eq!(study.runs[6].args.fail.len(), 334);
    let long = ring_emulator::jobs::sweep::read_spec(&dir.join("scale-study-long.toml")).unwrap();
    assert_eq!(long.runs.len(), 8);
    assert_eq!(long.runs[7].args.servo, "torque-limited");
    assert_eq!(long.runs[7].args.seconds, 1200.0);
}

const WALL: &str = "[[obstacle]]\nshape = \"box\"\ncenter = [0.7, 0.0]\nsize = [0.2, 1.0]\n";

#[test]
fn a_world_axis_runs_each_world_as_loopy_run_does() {
    let d = tmp("world");
    fs::write(d.join("wall.toml"), WALL).unwrap();
    let spec = d.join("spec.toml");
    fs::write(
        &spec,
        "[base]\ncells = 36\nmode = \"fast\"\ntrace_every = 1\n\n\
         [[run]]\nseconds = 20\n\n\
         [[axis]]\nkey = \"world\"\nvalues = [\"\", \"wall.toml\"]\n",
    )
    .unwrap();
    let out = d.join("out");
    sweep(&spec, &out, &[]);
    let (header, rows) = csv(&out.join("results.csv"));
    // `seconds` varies (a list entry), so the summary's own is not repeated.
    assert_eq!(header[1..3], ["seconds", "world"]);
    let mut unique = header.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(
        unique.len(),
        header.len(),
        "a column name twice: {header:?}"
    );
    assert_eq!(
        (rows[0][2].as_str(), rows[1][2].as_str()),
        ("", "wall.toml")
    );
    let summary = |dir: &Path| -> serde_json::Value {
        let mut s: serde_json::Value =
            serde_json::from_str(&fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
        s.as_object_mut().unwrap().remove("real_time_factor");
        // The file as named: the spec's name, the command line's path.
        if let Some(w) = s.get_mut("world") {
            w.as_object_mut().unwrap().remove("file");
        }
        s
    };
    let walled = summary(&out.join("runs/0001"));
    assert!(walled.get("world").is_some(), "{walled}");
    let named = fs::read_to_string(out.join("runs/0001/summary.json")).unwrap();
    assert!(named.contains("\"file\": \"wall.toml\""), "{named}");
    assert!(summary(&out.join("runs/0000")).get("world").is_none());
    // The same run from the command line gives the same summary.
    let cli = d.join("cli");
    let mut c = loopy();
    c.args(["run", "--cells", "36", "--seconds", "20", "--mode", "fast"])
        .args(["--trace-every", "1", "--world"])
        .arg(d.join("wall.toml"))
        .arg("--out")
        .arg(&cli);
    ok(c);
    assert_eq!(walled, summary(&cli));
    // A changed world file runs again the run it is in, and only that.
    fs::write(d.join("wall.toml"), WALL.replace("0.7", "0.75")).unwrap();
    assert!(sweep(&spec, &out, &[]).contains("ran 1, kept 1"));
    let _ = fs::remove_dir_all(&d);
}

#[test]
fn a_bad_world_file_is_refused_with_the_spec_line_and_its_own() {
    let d = tmp("badworld");
    fs::write(
        d.join("wall.toml"),
        WALL.replace("[0.2, 1.0]", "[0.2, -1.0]"),
    )
    .unwrap();
    let spec = d.join("spec.toml");
    fs::write(&spec, "[base]\nmode = \"fast\"\nworld = \"wall.toml\"\n").unwrap();
    let o = loopy()
        .arg("sweep")
        .arg(&spec)
        .arg("--out")
        .arg(d.join("out"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("spec.toml:3: world: wall.toml:4:"), "{err}");
    assert!(!d.join("out").exists());
    let _ = fs::remove_dir_all(&d);
}
