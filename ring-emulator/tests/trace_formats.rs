//! `loopy run --trace-format parquet` and `--trace-cells`: the Parquet
//! trace of a short run holds the numbers of its CSV trace, `loopy
//! analyze` gives the same summary on either, pandas reads it (when
//! pyarrow is installed), and bad input is refused with a clear error.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use ring_emulator::output::{read_parquet_trace, read_trace, Summary};

fn loopy() -> Command {
    Command::new(env!("CARGO_BIN_EXE_loopy"))
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("loopy-trace-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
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

/// `loopy run --mode fast --seconds 4 ARGS --out DIR`.
fn run(args: &[&str], out: &Path) {
    ok(loopy()
        .args(["run", "--mode", "fast", "--seconds", "4"])
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap());
}

/// `loopy ARGS`, which must fail with exit code 2; its stderr.
fn refused(args: &[&str]) -> String {
    let o = loopy().args(args).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn a_parquet_trace_holds_the_numbers_of_the_csv_trace() {
    let (a, b) = (scratch("csv"), scratch("parquet"));
    run(&[], &a);
    run(&["--trace-format", "parquet"], &b);
    assert!(!b.join("trace.csv").exists());
    let csv = read_trace(a.join("trace.csv")).unwrap();
    let pq = read_parquet_trace(b.join("trace.parquet")).unwrap();
    assert_eq!((pq.cells, pq.len()), (36, 201));
    assert_eq!(csv, pq);
    // The same run otherwise.
    let (sa, sb) = (
        Summary::read(a.join("summary.json")).unwrap(),
        Summary::read(b.join("summary.json")).unwrap(),
    );
    assert_eq!(sa.omega_mc.to_bits(), sb.omega_mc.to_bits());
    assert_eq!(
        std::fs::read(a.join("ring.html")).unwrap(),
        std::fs::read(b.join("ring.html")).unwrap()
    );

    // analyze: the same summary from either file.
    let analyzed = |file: PathBuf, tag: &str| {
        let out = scratch(tag);
        ok(loopy()
            .arg("analyze")
            .arg(&file)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap());
        let s = Summary::read(out.join("summary.json")).unwrap();
        let _ = std::fs::remove_dir_all(out);
        s
    };
    let (x, y) = (
        analyzed(a.join("trace.csv"), "an-csv"),
        analyzed(b.join("trace.parquet"), "an-parquet"),
    );
    let figures =
        |s: &Summary| [s.omega_mc, s.omega_me, s.omega_ce, s.turning_distance].map(f64::to_bits);
    assert_eq!(figures(&x), figures(&y));
    assert_eq!(x.lobes, y.lobes);

    pandas_reads(&a.join("trace.csv"), &b.join("trace.parquet"));
    let _ = std::fs::remove_dir_all(a);
    let _ = std::fs::remove_dir_all(b);
}

/// pandas (through pyarrow) reads the Parquet trace to the CSV's numbers;
/// skipped, and said so, when pyarrow is not installed.
fn pandas_reads(csv: &Path, parquet: &Path) {
    let have = Command::new("python3")
        .args(["-c", "import pyarrow, pandas"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !have {
        eprintln!("pyarrow or pandas not installed: the pandas check is skipped");
        return;
    }
    let script = r#"
import sys
import numpy as np
import pandas as pd
csv = pd.read_csv(sys.argv[1])
pq = pd.read_parquet(sys.argv[2])
assert list(pq.columns) == ["t", "cell", "x", "y", "theta"], list(pq.columns)
assert str(pq["cell"].dtype) == "uint32"
wide = pq.pivot(index="t", columns="cell")
assert np.array_equal(wide.index.to_numpy(), csv["t"].to_numpy())
for q in ["x", "y", "theta"]:
    for c in range(36):
        assert np.array_equal(wide[q][c].to_numpy(), csv[f"{q}{c}"].to_numpy()), (q, c)
print(len(pq))
"#;
    let o = ok(Command::new("python3")
        .args(["-c", script])
        .arg(csv)
        .arg(parquet)
        .output()
        .unwrap());
    assert_eq!(String::from_utf8_lossy(&o.stdout).trim(), "7236");
}

#[test]
fn trace_cells_keeps_every_kth_cell_in_either_format() {
    let (a, b) = (scratch("csv-k"), scratch("parquet-k"));
    run(&["--trace-cells", "4"], &a);
    run(&["--trace-cells", "4", "--trace-format", "parquet"], &b);
    let csv = read_trace(a.join("trace.csv")).unwrap();
    let pq = read_parquet_trace(b.join("trace.parquet")).unwrap();
    assert_eq!(csv, pq);
    assert_eq!(pq.cell_ids, [0, 4, 8, 12, 16, 20, 24, 28, 32]);
    let _ = std::fs::remove_dir_all(a);
    let _ = std::fs::remove_dir_all(b);
}

#[test]
fn bad_trace_flags_and_files_are_refused_clearly() {
    let e = refused(&["run", "--trace-cells", "0"]);
    assert!(
        e.contains("--trace-cells") && e.contains("1 to 1000000"),
        "{e}"
    );
    let e = refused(&["run", "--trace-format", "json"]);
    assert!(e.contains("csv") && e.contains("parquet"), "{e}");
    let out = scratch("refused");
    let o = out.to_str().unwrap();
    let e = refused(&[
        "run",
        "--mode",
        "fast",
        "--seconds",
        "1",
        "--trace-cells",
        "18",
        "--out",
        o,
    ]);
    assert!(
        e.contains("--trace-cells must be a whole number from 1 to 17 for a ring of 36 cells"),
        "{e}"
    );
    let e = refused(&[
        "run",
        "--mode",
        "fast",
        "--trace-format",
        "parquet",
        "--max-output-mb",
        "1",
        "--out",
        o,
    ]);
    assert!(e.contains("trace.parquet would grow to about"), "{e}");
    assert!(!out.exists(), "nothing written");

    // A cut Parquet trace: analyze says what is wrong, exit code 2.
    let good = scratch("good");
    run(&["--trace-format", "parquet"], &good);
    let bytes = std::fs::read(good.join("trace.parquet")).unwrap();
    let cut = std::env::temp_dir().join(format!("loopy-trace-cut-{}.parquet", std::process::id()));
    std::fs::write(&cut, &bytes[..bytes.len() - 100]).unwrap();
    let e = refused(&["analyze", cut.to_str().unwrap(), "--out", o]);
    assert!(e.contains("not a readable Parquet file"), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    let _ = std::fs::remove_file(cut);
    let _ = std::fs::remove_dir_all(good);
}
