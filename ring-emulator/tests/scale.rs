//! Rings beyond one Dynamixel bus: fast mode takes them, a bus refuses
//! them naming its bound, a ring larger than memory is refused naming the
//! bytes, and a run's memory, fast or fidelity, grows about linearly in N
//! (a bounded number of bytes per cell). No timing is asserted.

use std::process::Command;

use ring_emulator::body::BodyConfig;
use ring_emulator::jobs::bench_scale::{scale_row, BodyModel};
use ring_emulator::jobs::memory::{available_bytes, run_bytes, run_bytes_per_cell};
use ring_emulator::sim::Mode;

fn loopy() -> Command {
    Command::new(env!("CARGO_BIN_EXE_loopy"))
}

fn scratch(tag: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("loopy-scale-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// `loopy run ARGS --out DIR`: exit code 2, `needle` on stderr, no DIR.
fn refused(args: &[&str], needle: &str) {
    let out = scratch("refused");
    let o = loopy()
        .arg("run")
        .args(args)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(err.contains(needle), "{args:?}: wanted {needle:?} in {err}");
    assert!(!out.exists(), "{args:?} left {}", out.display());
}

#[test]
fn a_fast_ring_beyond_one_bus_runs() {
    let out = scratch("fast");
    let o = loopy()
        .args([
            "run",
            "--mode",
            "fast",
            "--cells",
            "300",
            "--seconds",
            "0.2",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("\"cells\": 300"), "{summary}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_bus_refuses_more_cells_than_dynamixel_ids() {
    // A fidelity ring spreads over buses; each bus holds at most 253 servos.
    let bound = "--cells-per-bus must be a whole number from 1 to 253, got";
    for per_bus in ["0", "300"] {
        refused(
            &[
                "--mode",
                "fidelity",
                "--cells",
                "36",
                "--cells-per-bus",
                per_bus,
            ],
            bound,
        );
    }
    // serve-bus: one ID space holds 253; more need a bus layout.
    let o = loopy()
        .args(["serve-bus", "--cells", "254"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--cells must be 3 to 253 servos on one ID space (Dynamixel IDs 0..252); more over several buses with --cells-per-bus, got 254"),
        "{err}"
    );
}

#[test]
fn cells_outside_the_ring_bound_are_refused_naming_it() {
    let bound = "--cells must be a whole number from 3 to 16777215, got";
    for n in ["0", "2", "10000000000"] {
        refused(&["--mode", "fast", "--cells", n], bound);
    }
}

#[test]
fn a_ring_larger_than_memory_is_refused_naming_the_bytes() {
    for (mode, cells) in [(Mode::Fast, 16_777_215u32), (Mode::Fidelity, 4_000_000)] {
        let need = run_bytes(u64::from(cells), mode, &BodyConfig::default(), true);
        let mode: &str = mode.into();
        match available_bytes() {
            Some(available) if need > available => refused(
                &["--mode", mode, "--cells", &cells.to_string()],
                &format!("a {mode} run of {cells} cells needs about {need} bytes"),
            ),
            // A machine that holds it: nothing to refuse (the unit test of
            // jobs::memory covers the message).
            _ => eprintln!("{mode}: {need} bytes fit here; not refused"),
        }
    }
}

#[test]
fn a_runs_memory_grows_by_a_bounded_amount_per_cell() {
    // Fast mode's compliant Coulomb model, and fidelity (about 18 kB a
    // cell, most of it the virtual servos).
    for (model, cells) in [(BodyModel::ALL[3], 20_000), (BodyModel::FIDELITY, 4_000)] {
        let row = scale_row(model, cells, 0.02).unwrap();
        let (Some(before), Some(peak)) = (row.rss_before, row.peak_rss) else {
            eprintln!("no peak-RSS reset here; not measured");
            return;
        };
        let per_cell = peak.saturating_sub(before) / u64::from(cells);
        let estimate = run_bytes_per_cell(model.mode, &BodyConfig::default());
        assert!(
            per_cell <= estimate,
            "{}: {per_cell} bytes per cell measured, estimate {estimate}",
            model.mode_label()
        );
    }
}

/// `loopy run ARGS --out DIR` that must succeed; returns its trace.csv.
fn trace_of(tag: &str, args: &[&str]) -> Vec<u8> {
    let out = scratch(tag);
    let o = loopy()
        .arg("run")
        .args(args)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let trace = std::fs::read(out.join("trace.csv")).unwrap();
    let _ = std::fs::remove_dir_all(&out);
    trace
}

#[test]
fn a_two_bus_fidelity_ring_is_fast_mode() {
    // 506 cells on two buses: the trace is the same bytes at 1 and 2
    // threads, and the same as fast mode's.
    let ring = ["--cells", "506", "--seconds", "0.5"];
    let fid1 = trace_of("fid1", &[&ring[..], &["--threads", "1"]].concat());
    let fid2 = trace_of("fid2", &[&ring[..], &["--threads", "2"]].concat());
    let fast = trace_of("fast", &[&ring[..], &["--mode", "fast"]].concat());
    assert!(fid1 == fid2, "--threads 1 and 2 differ");
    assert!(fid1 == fast, "fast mode differs from fidelity");
}
