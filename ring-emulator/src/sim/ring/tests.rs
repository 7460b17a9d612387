use super::*;
use crate::sim::servo::ticks_to_rad_f64;
use cell_firmware::{command, joint_angle, Preset};

fn config(cells: u32) -> RingConfig {
    RingConfig::new(Preset::Calibrated3Lobes.params(cells))
}

fn bits(m: Morphogens) -> [u32; 3] {
    [m.act.to_bits(), m.inh.to_bits(), m.pas.to_bits()]
}

/// Ticks a fidelity ring of `cfg` and a fast one; every time all fidelity
/// cells are at the same step, their morphogens equal the fast ring's at
/// that step to the bit.
fn assert_fidelity_matches_fast(cfg: RingConfig) {
    let n = cfg.params.cells as usize;
    let mut fid = Ring::new(cfg.clone(), Mode::Fidelity).unwrap();
    let mut fast = Ring::new(cfg, Mode::Fast).unwrap();
    let mut compared = 0;
    for _ in 0..3000 {
        fid.tick().unwrap();
        let k = fid.step_number(0);
        if (0..n).any(|i| fid.step_number(i) != k) {
            continue;
        }
        while fast.step_number(0) < k {
            fast.tick().unwrap();
        }
        for i in 0..n {
            assert_eq!(
                bits(fid.morphogens(i)),
                bits(fast.morphogens(i)),
                "cell {i} step {k}"
            );
        }
        compared += 1;
    }
    // Clean links: every tick advances every cell, as fast mode's kernel.
    assert_eq!(fid.step_number(0), 3000);
    assert_eq!(compared, 3000);
    assert_eq!(fid.link_errors(), LinkErrors::default());
}

#[test]
fn fidelity_and_fast_give_bit_identical_morphogen_traces_in_lockstep() {
    assert_fidelity_matches_fast(config(36));
}

#[test]
fn the_traces_stay_identical_with_the_servos_over_several_buses() {
    for (cells, per_bus) in [(36, 18), (12, 4)] {
        let mut cfg = config(cells);
        cfg.cells_per_bus = per_bus;
        assert_fidelity_matches_fast(cfg);
    }
}

#[test]
fn each_bus_has_its_own_servo_ids_and_packet_stream() {
    let mut cfg = config(12);
    cfg.cells_per_bus = 4;
    let mut ring = Ring::new(cfg, Mode::Fidelity).unwrap();
    for _ in 0..50 {
        ring.tick().unwrap();
    }
    let ids: Vec<u8> = (0..12)
        .map(|i| ring.servo(i).unwrap().device().id())
        .collect();
    assert_eq!(ids, [0, 1, 2, 3, 0, 1, 2, 3, 0, 1, 2, 3]);
    let buses = ring.bus_traffic();
    assert_eq!(buses.len(), 3);
    // The same packets on every bus: only the IDs (and CRCs) differ.
    assert!(
        buses.iter().all(|&(to, from)| to > 0 && from > 0),
        "{buses:?}"
    );
    let total = buses.iter().fold(0, |t, (a, b)| t + a + b);
    assert_eq!(total, ring.traffic().1);
    assert!(ring.servo_errors().is_zero());
}

#[test]
fn with_the_servos_over_several_buses_the_goals_are_fast_modes() {
    let mut cfg = config(36);
    cfg.cells_per_bus = 12;
    let limits = cfg.limits;
    let mut fid = Ring::new(cfg.clone(), Mode::Fidelity).unwrap();
    let mut fast = Ring::new(cfg, Mode::Fast).unwrap();
    let every = fid.config().physics_every();
    // The cells booted before robot time 0, so after tick t (a body step)
    // the servos hold the goals of fast mode's step t.
    let mut steps = 0;
    for t in 1..=1000u64 {
        fid.tick().unwrap();
        fast.tick().unwrap();
        if t % every != 0 {
            continue;
        }
        assert_eq!(fid.step_number(0), fast.step_number(0));
        assert_eq!(u64::from(fid.step_number(0)), t);
        let (goals, enabled) = fid.body_input();
        for i in 0..36 {
            let want = command(joint_angle(fast.morphogens(i)), &limits).ticks;
            assert_eq!(
                goals[i].to_bits(),
                ticks_to_rad_f64(want as i32).to_bits(),
                "cell {i} tick {t}"
            );
            assert!(enabled[i]);
        }
        steps += 1;
    }
    assert_eq!(steps, 100);
}

#[test]
fn any_thread_count_gives_the_same_bits() {
    let run = |threads: usize| {
        let mut cfg = config(24);
        cfg.cells_per_bus = 10;
        cfg.threads = threads;
        // Faults draw from every link's generator: a split that reordered
        // them would show.
        cfg.neighbour_line.bit_flip_rate = 1e-4;
        cfg.neighbour_line.drop_rate = 1e-4;
        let mut ring = Ring::new(cfg, Mode::Fidelity).unwrap();
        let f = ring.fidelity_mut().unwrap();
        f.set_min_cells_per_thread(3);
        assert_eq!(f.threads(), threads);
        ring.set_torque(5, false);
        for _ in 0..1500 {
            ring.tick().unwrap();
        }
        let state: Vec<[u32; 3]> = (0..24).map(|i| bits(ring.morphogens(i))).collect();
        let body: Vec<[u64; 2]> = ring
            .body()
            .positions()
            .iter()
            .map(|p| [p.x.to_bits(), p.y.to_bits()])
            .collect();
        let counts = (
            ring.advances(),
            ring.link_errors(),
            ring.traffic(),
            ring.bus_traffic(),
        );
        (state, body, format!("{counts:?}"))
    };
    let one = run(1);
    assert!(one.2.contains("crc"), "{}", one.2);
    for threads in [2, 4] {
        assert_eq!(run(threads), one, "{threads} threads");
    }
}

#[test]
fn bad_bus_and_thread_settings_name_their_bound() {
    for per_bus in [0, 300] {
        let mut cfg = config(36);
        cfg.cells_per_bus = per_bus;
        let e = Ring::new(cfg, Mode::Fidelity).err().unwrap().to_string();
        assert!(
            e.contains("from 1 to 253") && e.contains("Dynamixel"),
            "{e}"
        );
    }
    let mut cfg = config(36);
    cfg.threads = 0;
    let e = Ring::new(cfg, Mode::Fidelity).err().unwrap().to_string();
    assert!(
        e.contains("--threads must be a whole number from 1 to 1024"),
        "{e}"
    );
}

#[test]
fn goals_reach_the_servos_and_the_body_moves() {
    let mut ring = Ring::new(config(12), Mode::Fidelity).unwrap();
    let start = ring.body().positions().to_vec();
    for _ in 0..200 {
        ring.tick().unwrap();
    }
    let s = ring.servo(3).unwrap().device();
    let expected = command(joint_angle(ring.morphogens(3)), &ring.config().limits).ticks;
    // The servo holds the goal of the cell's state.
    assert_eq!(s.goal_position(), expected as i32);
    assert!(s.torque_enabled());
    let moved = ring
        .body()
        .positions()
        .iter()
        .zip(&start)
        .any(|(a, b)| (a - b).norm() > 1e-9);
    assert!(moved);
    // Present position reports the body, not the goal.
    let theta = ring.body().joint_angles()[3];
    assert_eq!(
        s.present_position(),
        super::super::servo::rad_to_ticks_f64(theta)
    );
}

#[test]
fn a_failed_servo_goes_limp_but_its_cell_keeps_computing() {
    let mut ring = Ring::new(config(12), Mode::Fidelity).unwrap();
    ring.set_torque(5, false);
    for _ in 0..100 {
        ring.tick().unwrap();
    }
    let on = |i| ring.servo(i).unwrap().device().torque_enabled();
    assert!(!on(5));
    assert!(on(4));
    assert!(ring.step_number(5) >= 98);
}

#[test]
fn noisy_links_are_counted_and_the_ring_keeps_going() {
    let mut cfg = config(36);
    cfg.neighbour_line.bit_flip_rate = 1e-3;
    cfg.neighbour_line.drop_rate = 1e-3;
    let mut ring = Ring::new(cfg, Mode::Fidelity).unwrap();
    for _ in 0..2000 {
        ring.tick().unwrap();
    }
    let e = ring.link_errors();
    assert!(e.crc + e.framing > 0, "{e:?}");
    assert!(e.dropped_bytes > 0, "{e:?}");
    // About 18 % of frames are hit at this rate, so lockstep slows down
    // (a lost frame costs its receiver a tick) but never stops, and
    // neighbours stay within one step of each other.
    let steps: Vec<u32> = (0..36).map(|i| ring.step_number(i)).collect();
    assert!(steps.iter().all(|&s| s > 500), "{steps:?}");
    for i in 0..36 {
        assert!(steps[i].abs_diff(steps[(i + 1) % 36]) <= 1, "{steps:?}");
    }
}

#[test]
fn bad_settings_are_refused_with_a_reason() {
    let mut cfg = config(36);
    cfg.physics_dt = -1.0;
    let e = Ring::new(cfg, Mode::Fast).err().unwrap();
    assert!(e.to_string().contains("physics step"), "{e}");
    let mut ring = Ring::new(config(36), Mode::Fast).unwrap();
    let e = ring.set_params(Preset::Calibrated.params(12)).unwrap_err();
    assert!(e.to_string().contains("cannot become 12"), "{e}");
}

#[test]
fn fast_mode_moves_the_body_as_fidelity_over_two_buses() {
    // 506 cells on two buses of 253: the body input and the joint angles
    // of every body step are the same bits in both engines.
    let cfg = config(506);
    let mut fid = Ring::new(cfg.clone(), Mode::Fidelity).unwrap();
    let mut fast = Ring::new(cfg, Mode::Fast).unwrap();
    let every = fid.config().physics_every();
    for t in 1..=300u64 {
        fid.tick().unwrap();
        fast.tick().unwrap();
        if t % every != 0 {
            continue;
        }
        let (fg, _) = fid.body_input();
        let (sg, _) = fast.body_input();
        assert!(
            fg.iter().zip(sg).all(|(a, b)| a.to_bits() == b.to_bits()),
            "goals, tick {t}"
        );
        let (fa, sa) = (fid.body().joint_angles(), fast.body().joint_angles());
        assert!(
            fa.iter().zip(sa).all(|(a, b)| a.to_bits() == b.to_bits()),
            "angles, tick {t}"
        );
    }
}
