use super::*;
use cell_firmware::{command, joint_angle, Preset};

fn config(cells: u32) -> RingConfig {
    RingConfig::new(Preset::Calibrated3Lobes.params(cells))
}

fn bits(m: Morphogens) -> [u32; 3] {
    [m.act.to_bits(), m.inh.to_bits(), m.pas.to_bits()]
}

#[test]
fn fidelity_and_fast_give_bit_identical_morphogen_traces_in_lockstep() {
    let mut fid = Ring::new(config(36), Mode::Fidelity).unwrap();
    let mut fast = Ring::new(config(36), Mode::Fast).unwrap();
    let mut compared = 0;
    for _ in 0..3000 {
        fid.tick().unwrap();
        let k = fid.step_number(0);
        if (0..36).any(|i| fid.step_number(i) != k) {
            continue;
        }
        while fast.step_number(0) < k {
            fast.tick().unwrap();
        }
        for i in 0..36 {
            assert_eq!(
                bits(fid.morphogens(i)),
                bits(fast.morphogens(i)),
                "cell {i} step {k}"
            );
        }
        compared += 1;
    }
    // Clean links: every tick but the first advances every cell.
    assert!(fid.step_number(0) >= 2990, "{}", fid.step_number(0));
    assert!(compared >= 2990);
    assert_eq!(fid.link_errors(), LinkErrors::default());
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
    // The goal on the servo is at most a tick behind the cell's state.
    assert!((s.goal_position() - expected as i32).abs() <= 1);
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
