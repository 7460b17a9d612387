//! Faults in `loopy run`: noisy links keep the pace, each scheduled fault
//! is applied, counted and recovered from, and bad schedules are refused.

use std::process::Command;

use cell_firmware::Preset;
use ring_emulator::jobs::run::{run, RunSpec, TRACE_DT};
use ring_emulator::jobs::Guard;
use ring_emulator::output::Summary;
use ring_emulator::sim::faults::{Fault, FaultSchedule};
use ring_emulator::sim::{Mode, RingConfig};

fn summary(seconds: f64, faults: &[&str], edit: impl FnOnce(&mut RingConfig)) -> Summary {
    let mut ring = RingConfig::new(Preset::Calibrated3Lobes.params(36));
    edit(&mut ring);
    let faults: Vec<Fault> = faults.iter().map(|f| f.parse().unwrap()).collect();
    let spec = RunSpec {
        ring,
        mode: Mode::Fidelity,
        preset: "calibrated-3-lobes".into(),
        seconds,
        fail: Vec::new(),
        progress: false,
        trace_every: TRACE_DT,
        trace_layout: Default::default(),
        guard: Guard::default(),
        faults: FaultSchedule::new(faults),
        goals: false,
    };
    run(&spec, None).expect("run").summary
}

#[test]
fn at_1e_3_bit_flips_every_tick_advances_and_the_run_equals_the_clean_one() {
    let clean = summary(60.0, &[], |_| {});
    let noisy = summary(60.0, &[], |r| r.neighbour_line.bit_flip_rate = 1e-3);
    let c = noisy.chemistry.unwrap();
    assert!(c.advanced_share >= 0.95, "{c:?}");
    let e = noisy.link_errors;
    // About a quarter of the 36-byte frames are hit; each one is counted.
    assert!(e.corrected > 1_000_000, "{e:?}");
    assert!(e.crc + e.framing < e.corrected / 1000, "{e:?}");
    // Every frame arrived in its tick: the same trajectory, bit for bit.
    assert_eq!(noisy.omega_mc, clean.omega_mc);
    assert_eq!(noisy.omega_ce, clean.omega_ce);
}

#[test]
fn at_1e_2_bit_flips_most_ticks_advance() {
    let noisy = summary(20.0, &[], |r| r.neighbour_line.bit_flip_rate = 1e-2);
    let c = noisy.chemistry.unwrap();
    assert!(c.advanced_share >= 0.5, "{c:?}");
}

#[test]
fn each_fault_is_counted_and_recovered_from() {
    let s = summary(
        320.0,
        &[
            "reboot:5@300",
            "poison:20@301",
            "silent:10@302+0.5",
            "servo-alert:30@303",
            "servo-silent:31@304+0.3",
        ],
        |_| {},
    );
    assert_eq!(s.faults.len(), 5, "{:?}", s.faults);
    for f in &s.faults {
        assert!(f.recovered_after_s.is_finite(), "{f:?}");
    }
    // The poisoned frame went both ways and was refused both times.
    assert_eq!(s.link_errors.bad_values, 2, "{:?}", s.link_errors);
    let alert = &s.faults.iter().find(|f| f.kind == "servo-alert").unwrap();
    assert!(alert.steps_lost > 0, "{alert:?}");
    assert_eq!(s.chemistry.unwrap().self_resets, 0);
}

#[test]
fn a_dead_cell_stays_down_and_the_ring_goes_on_without_it() {
    let s = summary(330.0, &["dead:7@300"], |_| {});
    let f = &s.faults[0];
    assert!(f.recovered_after_s.is_nan(), "{f:?}");
    assert!(f.steps_lost > 0, "{f:?}");
    // Its neighbours mirror it; everyone else keeps stepping.
    assert!(s.link_errors.timeouts > 0);
    assert!(s.chemistry.unwrap().advanced_share > 0.99);
}

fn loopy() -> Command {
    Command::new(env!("CARGO_BIN_EXE_loopy"))
}

#[test]
fn bad_fault_schedules_are_refused_before_anything_runs() {
    let dir = std::env::temp_dir().join(format!("loopy-faults-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("faults.txt");
    std::fs::write(&file, "# three reboots\nreboot:1@1\nreboot:2@x\n").unwrap();
    let out = dir.join("out");
    for (args, message) in [
        (
            vec!["--fault", "explode:1@1"],
            "unknown fault kind \"explode\"",
        ),
        (vec!["--fault", "cut:36@1+1"], "link 36 is not in the ring"),
        (vec!["--fault", "silent:3@1"], "give its duration"),
        (vec!["--fault", "reboot:3@100"], "after the run ends"),
        (
            vec!["--mode", "fast", "--fault", "reboot:3@1"],
            "need --mode fidelity",
        ),
        (
            vec!["--faults", file.to_str().unwrap()],
            "faults.txt:3: fault time \"x\"",
        ),
    ] {
        let o = loopy()
            .args(["run", "--seconds", "2", "--out", out.to_str().unwrap()])
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(message), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
