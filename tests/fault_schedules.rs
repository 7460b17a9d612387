//! Random fault schedules on a formed pattern: reboots, silences, cuts and
//! poisoned frames, over links with byte noise. Whatever the schedule, no
//! cell's state is ever non-finite or outside its band, every cell keeps
//! stepping, and the ring is back in the pattern of a clean run with the
//! same seed soon after the last fault (`measure::recovery` defines
//! "back").

use cell_firmware::{Band, Preset};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use ring_emulator::measure::recovery::Recovery;
use ring_emulator::sim::faults::{Fault, FaultInjector, FaultKind, FaultSchedule};
use ring_emulator::sim::{Mode, Ring, RingConfig};

const CELLS: u32 = 12;
/// The pattern has formed by then (the fastest mode grows at about 0.02/s).
const WARM_UP_S: f64 = 500.0;
/// Faults start within this window after the warm-up.
const FAULT_WINDOW_S: f64 = 20.0;
/// Longest fault.
const LONGEST_S: f64 = 3.0;
/// The run goes on this long after the window: the bound on recovery.
/// Of 30 random schedules (`PROPTEST_CASES=30`) the slowest was back 27 s
/// after its last fault ended (a cut: the pattern's amplitude relaxes at
/// about the modes' growth rate, 0.02/s).
const AFTER_S: f64 = 90.0;
/// Every cell steps at least once in this many ticks (the neighbour
/// timeout is 50).
const PROGRESS_TICKS: u64 = 200;

fn fault() -> impl Strategy<Value = Fault> {
    (
        prop_oneof![
            Just(FaultKind::Reboot),
            Just(FaultKind::Silent),
            Just(FaultKind::Cut),
            Just(FaultKind::Poison),
        ],
        0..CELLS as usize,
        0.0..FAULT_WINDOW_S,
        0.1..LONGEST_S,
    )
        .prop_map(|(kind, target, at, d)| Fault {
            kind,
            target,
            at_s: WARM_UP_S + at,
            duration_s: if kind.lasts() { d } else { 0.0 },
        })
}

struct Run {
    /// From the end of the last fault until every fault had recovered, s.
    back_after_last_s: f64,
}

fn run(faults: Vec<Fault>, bit_flip_rate: f64) -> Result<Run, TestCaseError> {
    let mut cfg = RingConfig::new(Preset::Calibrated3Lobes.params(CELLS));
    cfg.seed = 3;
    cfg.neighbour_line.bit_flip_rate = bit_flip_rate;
    let seconds = WARM_UP_S + FAULT_WINDOW_S + LONGEST_S + AFTER_S;
    let mut ring = Ring::new(cfg.clone(), Mode::Fidelity).unwrap();
    let mut injector = FaultInjector::new(FaultSchedule::new(faults), &mut ring, seconds).unwrap();
    let mut recovery = Recovery::new(&ring);
    let band = Band::of(&cfg.params);
    let ticks = (seconds / f64::from(cfg.params.dt)).round() as u64;
    let n = ring.len();
    let mut last_steps: Vec<u32> = (0..n).map(|i| ring.step_number(i)).collect();
    for tick in 1..=ticks {
        for f in injector.apply_due(&mut ring).unwrap() {
            recovery.started(f, &ring);
        }
        ring.tick().unwrap();
        recovery.observe(&ring);
        for i in 0..n {
            let m = ring.morphogens(i);
            prop_assert!(band.contains(&m), "tick {tick}: cell {i} at {m:?}");
        }
        if tick % PROGRESS_TICKS == 0 {
            for (i, last) in last_steps.iter_mut().enumerate() {
                let now = ring.step_number(i);
                prop_assert!(now != *last, "tick {tick}: cell {i} stuck at step {now}");
                *last = now;
            }
        }
    }
    let outcomes = recovery.finish(&ring);
    let (mut last_end, mut last_back) = (0f64, 0f64);
    for o in &outcomes {
        prop_assert!(
            o.recovered_after_s.is_finite(),
            "{} not back by the end of the run: {outcomes:?}",
            o.fault
        );
        let end = o.at_s + o.duration_s;
        last_end = last_end.max(end);
        last_back = last_back.max(end + o.recovered_after_s);
    }
    Ok(Run {
        back_after_last_s: last_back - last_end,
    })
}

proptest! {
    // A fixed seed: the same schedules on every run. Three cases keep CI
    // short (each is 600 s of a 12-cell fidelity ring); PROPTEST_CASES=30
    // and PROPTEST_RNG_SEED explore more.
    #![proptest_config(ProptestConfig {
        cases: 3,
        rng_seed: proptest::test_runner::RngSeed::Fixed(13),
        // A test without a lib.rs beside it: name the file.
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "tests/fault_schedules.proptest-regressions"
        ))),
        ..ProptestConfig::default()
    })]

    #[test]
    fn any_fault_schedule_heals(
        faults in prop::collection::vec(fault(), 1..=4),
        bit_flip_rate in prop_oneof![Just(0.0), Just(1e-4), Just(1e-3)],
    ) {
        let r = run(faults.clone(), bit_flip_rate)?;
        eprintln!(
            "back {:.2} s after the last fault (flips {bit_flip_rate}): {}",
            r.back_after_last_s,
            faults.iter().map(|f| f.to_string()).collect::<Vec<_>>().join(" ")
        );
    }
}
