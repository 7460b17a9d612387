//! `trace.parquet`: round trips, row groups, the size limit, bad files.

use super::*;
use crate::output::plot::test_util::tmpdir;
use crate::output::{read_trace, TraceWriter};

/// Sample `k` of a ring of `n` cells: positions and angles.
fn sample(n: usize, k: usize) -> (f64, Vec<[f64; 2]>, Vec<f64>) {
    let t = k as f64 * 0.05;
    let p = (0..n)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / n as f64 + 0.01 * t;
            [0.6 * a.cos() + t / 3.0, 0.6 * a.sin() - 1e-7 * i as f64]
        })
        .collect();
    let th = (0..n).map(|i| (i as f64 * 0.37 + t).sin() / 7.0).collect();
    (t, p, th)
}

fn write_both(dir: &Path, cells: TraceCells, samples: usize) -> (Trace, Trace) {
    let csv = dir.join("trace.csv");
    let pq = dir.join("trace.parquet");
    let mut a = TraceWriter::create_cells(&csv, cells).unwrap();
    let mut b = ParquetTraceWriter::create(&pq, cells).unwrap();
    for k in 0..samples {
        let (t, p, th) = sample(cells.ring(), k);
        a.push(t, &p, &th).unwrap();
        b.push(t, &p, &th).unwrap();
    }
    a.finish().unwrap();
    b.finish().unwrap();
    (read_trace(&csv).unwrap(), read_parquet_trace(&pq).unwrap())
}

#[test]
fn parquet_holds_the_numbers_of_the_csv_to_the_bit() {
    let dir = tmpdir("pq-same");
    let (csv, pq) = write_both(&dir, TraceCells::all(36), 50);
    assert_eq!(pq.cells, 36);
    assert_eq!(pq.cell_ids, (0..36).collect::<Vec<_>>());
    assert_eq!(pq.len(), 50);
    assert_eq!(csv, pq);
    let bytes = std::fs::read(dir.join("trace.parquet")).unwrap();
    assert!(bytes.starts_with(PARQUET_MAGIC) && bytes.ends_with(PARQUET_MAGIC));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn sample_columns_follow_the_cells_in_both_formats() {
    let dir = tmpdir("pq-columns");
    let cells = TraceCells::every(36, 5).unwrap();
    let names: Vec<String> = ["contacts", "normal_force_n", "obstacle0_x"]
        .map(String::from)
        .to_vec();
    let (csv, pq) = (dir.join("trace.csv"), dir.join("trace.parquet"));
    let mut a = TraceWriter::create_with_columns(&csv, cells, &names).unwrap();
    let mut b = ParquetTraceWriter::create_with_columns(&pq, cells, &names).unwrap();
    for k in 0..20 {
        let (t, p, th) = sample(36, k);
        let v = [(k % 3) as f64, 0.1 * k as f64 + 1e-13, 0.7];
        a.push_with(t, &p, &th, &v).unwrap();
        b.push_with(t, &p, &th, &v).unwrap();
    }
    let (t, p, th) = sample(36, 20);
    let short = a.push_with(t, &p, &th, &[1.0]).unwrap_err();
    assert_eq!(short.kind(), io::ErrorKind::InvalidInput);
    assert!(b.push(t, &p, &th).is_err(), "a sample without its values");
    a.finish().unwrap();
    b.finish().unwrap();
    let head = std::fs::read_to_string(&csv).unwrap();
    assert!(head.starts_with("t,x0,y0,theta0,x5,"));
    assert!(head
        .lines()
        .next()
        .unwrap()
        .ends_with(",theta35,contacts,normal_force_n,obstacle0_x"));
    let (c, q) = (read_trace(&csv).unwrap(), read_parquet_trace(&pq).unwrap());
    assert_eq!(c.cell_ids, [0, 5, 10, 15, 20, 25, 30, 35]);
    assert_eq!(c.sample_columns, names);
    assert_eq!(c.sample_values.len(), 20);
    assert_eq!(c.sample_values[7], [1.0, 0.1 * 7.0 + 1e-13, 0.7]);
    assert_eq!(c, q);
    // Values sit on each sample's cell-0 row, null on the others.
    let rows = ParquetRecordBatchReaderBuilder::try_new(File::open(&pq).unwrap())
        .unwrap()
        .build()
        .unwrap()
        .next()
        .unwrap()
        .unwrap();
    assert_eq!(rows.num_columns(), 8);
    assert_eq!(rows.column(5).null_count(), 20 * 7);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_header_with_a_broken_cell_or_a_repeated_column_is_refused() {
    let dir = tmpdir("csv-columns");
    for (tag, head) in [
        ("half", "t,x0,y0,theta0,x1,y1\n"),
        ("twice", "t,x0,y0,theta0,contacts,contacts\n"),
        ("empty", "t,x0,y0,theta0,,contacts\n"),
    ] {
        let p = dir.join(format!("{tag}.csv"));
        std::fs::write(&p, head).unwrap();
        let e = read_trace(&p).unwrap_err().to_string();
        assert!(e.contains(":1"), "{tag}: {e}");
    }
    let p = dir.join("short.csv");
    std::fs::write(&p, "t,x0,y0,theta0,contacts\n0,1,2,3\n").unwrap();
    let e = read_trace(&p).unwrap_err().to_string();
    assert!(e.contains("4 fields, expected 5"), "{e}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_cell_stride_keeps_every_kth_cell_in_both_formats() {
    let dir = tmpdir("pq-stride");
    let cells = TraceCells::every(36, 5).unwrap();
    assert_eq!(cells.recorded(), 8);
    let (csv, pq) = write_both(&dir, cells, 10);
    assert_eq!(csv, pq);
    assert_eq!(pq.cell_ids, [0, 5, 10, 15, 20, 25, 30, 35]);
    let (_, p, th) = sample(36, 3);
    assert_eq!(pq.positions[3][2], p[10]);
    assert_eq!(pq.thetas[3][7], th[35]);
    let head = std::fs::read_to_string(dir.join("trace.csv")).unwrap();
    assert!(
        head.starts_with("t,x0,y0,theta0,x5,y5,theta5,x10,"),
        "{head:.40}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn strides_that_leave_fewer_than_three_cells_are_refused() {
    assert_eq!(TraceCells::max_stride(36), 17);
    assert!(TraceCells::every(36, 17).is_some());
    assert!(TraceCells::every(36, 18).is_none());
    assert!(TraceCells::every(36, 0).is_none());
    let layout = crate::output::TraceLayout {
        format: crate::output::TraceFormat::Parquet,
        cell_stride: 18,
    };
    let msg = layout.cells(36).unwrap_err().to_string();
    assert!(
        msg.contains("--trace-cells must be a whole number from 1 to 17 for a ring of 36 cells"),
        "{msg}"
    );
}

#[test]
fn a_large_ring_is_written_a_row_group_at_a_time() {
    let dir = tmpdir("pq-groups");
    // 2 samples of 400,000 cells per row group of at most 2^20 rows.
    let n = 400_000;
    let p = dir.join("trace.parquet");
    let mut w = ParquetTraceWriter::create(&p, TraceCells::all(n)).unwrap();
    assert_eq!(w.per_group, 2);
    for k in 0..5 {
        let (t, pos, th) = sample(n, k);
        w.push(t, &pos, &th).unwrap();
        // Never more than one row group in memory.
        assert!(w.buffered < 2);
    }
    w.finish().unwrap();
    let f = File::open(&p).unwrap();
    let meta = ParquetRecordBatchReaderBuilder::try_new(f).unwrap();
    let groups: Vec<i64> = meta
        .metadata()
        .row_groups()
        .iter()
        .map(|g| g.num_rows())
        .collect();
    assert_eq!(groups, [800_000, 800_000, 400_000]);
    let tr = read_parquet_trace(&p).unwrap();
    assert_eq!((tr.len(), tr.cells), (5, n));
    assert_eq!(tr.positions[4][n - 1], sample(n, 4).1[n - 1]);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn the_size_limit_leaves_out_whole_samples_and_keeps_the_file_readable() {
    let dir = tmpdir("pq-limit");
    let p = dir.join("trace.parquet");
    let limit = 40_000;
    let mut w = ParquetTraceWriter::create(&p, TraceCells::all(36))
        .unwrap()
        .with_limit(limit);
    for k in 0..100 {
        let (t, pos, th) = sample(36, k);
        w.push(t, &pos, &th).unwrap();
    }
    let stopped = w.stopped_at().expect("100 samples of 36 cells pass 40 kB");
    let kept = w.rows();
    w.finish().unwrap();
    assert!(std::fs::metadata(&p).unwrap().len() <= limit);
    let tr = read_parquet_trace(&p).unwrap();
    assert_eq!(tr.len() as u64, kept);
    assert_eq!(stopped, kept as f64 * 0.05);
    std::fs::remove_dir_all(dir).unwrap();
}

/// Writes `columns` (name, array) as a Parquet file at `path`.
fn write_columns(path: &Path, columns: Vec<(&str, arrow_array::ArrayRef)>) {
    let batch = RecordBatch::try_from_iter(columns).unwrap();
    let mut w = ArrowWriter::try_new(File::create(path).unwrap(), batch.schema(), None).unwrap();
    w.write(&batch).unwrap();
    w.close().unwrap();
}

fn f64s(v: &[f64]) -> arrow_array::ArrayRef {
    Arc::new(Float64Array::from(v.to_vec()))
}

fn u32s(v: &[u32]) -> arrow_array::ArrayRef {
    Arc::new(UInt32Array::from(v.to_vec()))
}

#[test]
fn bad_files_get_a_clear_error() {
    let dir = tmpdir("pq-bad");
    let good = dir.join("good.parquet");
    let (csv, _) = write_both(&dir, TraceCells::all(5), 20);
    drop(csv);
    std::fs::rename(dir.join("trace.parquet"), &good).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let err = |name: &str, data: &[u8]| {
        let p = dir.join(name);
        std::fs::write(&p, data).unwrap();
        read_parquet_trace(&p).unwrap_err()
    };
    // Truncated: the footer is gone.
    let e = err("cut.parquet", &bytes[..bytes.len() / 2]);
    assert!(matches!(e, OutputError::Parquet { .. }), "{e:?}");
    assert!(e.to_string().contains("not a readable Parquet file"), "{e}");
    // Only the magic.
    let e = err("magic.parquet", b"PAR1PAR1");
    assert!(matches!(e, OutputError::Parquet { .. }), "{e:?}");
    // Every byte of the data pages overwritten: an error or a panic
    // caught, never a crash.
    let mut junk = bytes.clone();
    let footer = bytes.len()
        - 8
        - u32::from_le_bytes(bytes[bytes.len() - 8..][..4].try_into().unwrap()) as usize;
    for b in &mut junk[4..footer] {
        *b = 0xff;
    }
    let e = err("junk.parquet", &junk);
    assert!(
        matches!(e, OutputError::Parquet { .. } | OutputError::Format { .. }),
        "{e:?}"
    );

    let p = dir.join("other.parquet");
    write_columns(&p, vec![("a", f64s(&[1.0])), ("b", f64s(&[2.0]))]);
    let e = read_parquet_trace(&p).unwrap_err().to_string();
    assert!(
        e.contains(
            "not a loopy trace: columns a: Float64, b: Float64, expected t: Float64, cell: UInt32"
        ),
        "{e}"
    );

    let cols = |t: &[f64], cell: &[u32]| {
        let z = vec![0.0; t.len()];
        vec![
            ("t", f64s(t)),
            ("cell", u32s(cell)),
            ("x", f64s(&z)),
            ("y", f64s(&z)),
            ("theta", f64s(&z)),
        ]
    };
    let case = |name: &str, t: &[f64], cell: &[u32]| {
        let p = dir.join(name);
        write_columns(&p, cols(t, cell));
        read_parquet_trace(&p).unwrap_err().to_string()
    };
    let e = case("order.parquet", &[0.0; 6], &[0, 1, 2, 0, 2, 1]);
    assert!(e.contains("row 5: cell 2, expected 1"), "{e}");
    let e = case("start.parquet", &[0.0, 0.0, 0.0, 1.0], &[1, 2, 3, 0]);
    assert!(
        e.contains("row 1: a sample starts at cell 1, expected 0"),
        "{e}"
    );
    let e = case("uneven.parquet", &[0.0; 3], &[0, 2, 3]);
    assert!(
        e.contains("must be 0, K, 2K, ... in order, got 0, 2, 3"),
        "{e}"
    );
    let e = case(
        "time.parquet",
        &[0.0, 0.0, 0.5, 1.0, 1.0, 1.0],
        &[0, 1, 2, 0, 1, 2],
    );
    assert!(
        e.contains("row 3: t = 0.5 within the sample of t = 0"),
        "{e}"
    );
    let e = case(
        "short.parquet",
        &[0.0, 0.0, 0.0, 1.0, 1.0],
        &[0, 1, 2, 0, 1],
    );
    assert!(e.contains("the last sample has 2 of its 3 cells"), "{e}");
    std::fs::remove_dir_all(dir).unwrap();
}
