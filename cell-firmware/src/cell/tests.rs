use super::*;
use crate::params::Preset;
use crate::wire::MAX_WIRE_LEN;

fn pair_ring(n: usize) -> std::vec::Vec<Cell> {
    let p = Preset::Calibrated3Lobes.params(n as u32);
    (0..n)
        .map(|i| Cell::new(CellConfig::new(i as u32, p)).unwrap())
        .collect()
}

fn round(cells: &mut [Cell]) {
    let n = cells.len();
    let outs: std::vec::Vec<TickOutput> = cells.iter_mut().map(|c| c.tick()).collect();
    for (i, o) in outs.iter().enumerate() {
        cells[(i + n - 1) % n].receive(Side::Right, o.to_left.as_bytes());
        cells[(i + 1) % n].receive(Side::Left, o.to_right.as_bytes());
    }
}

#[test]
fn lone_cell_mirrors_after_timeout() {
    let mut c = pair_ring(3).remove(0);
    for _ in 0..=DEFAULT_TIMEOUT_TICKS {
        assert!(!c.tick().advanced);
    }
    let o = c.tick();
    assert!(o.advanced);
    assert_eq!(o.left, NeighbourStatus::Mirrored);
    // The current frame and its copy: 72 of the 100 bytes a 1 ms tick holds.
    assert_eq!(o.to_left.len(), 2 * MAX_WIRE_LEN);
}

#[test]
fn ring_advances_once_per_round() {
    let mut cells = pair_ring(5);
    for _ in 0..11 {
        round(&mut cells);
    }
    assert!(cells.iter().all(|c| c.step_number() == 10));
}

#[test]
fn invalid_params_rejected() {
    let mut p = Preset::Calibrated.params(36);
    p.dt = 1.0;
    assert!(Cell::new(CellConfig::new(0, p)).is_err());
    let mut c = pair_ring(3).remove(0);
    assert!(c.set_params(p).is_err());
    assert_eq!(c.config().params, Preset::Calibrated3Lobes.params(3));
}

#[test]
fn choose_step_stays_within_one() {
    assert_eq!(Cell::choose_step(Some(5), Some(7)), Some(6));
    assert_eq!(Cell::choose_step(Some(5), Some(6)), Some(6));
    assert_eq!(Cell::choose_step(None, Some(6)), Some(6));
    assert_eq!(Cell::choose_step(None, None), None);
}
