//! N `Cell`s exchange frames through byte buffers. In lockstep their states
//! equal, bit for bit, a centralized ring loop calling `step`; cuts and
//! reboots never deadlock the ring.
// Ring code indexes neighbours (i - 1, i + 1), so index loops read best.
#![allow(clippy::needless_range_loop)]
mod common;

use cell_firmware::model::count_lobes;
use cell_firmware::rng::SplitMix64;
use cell_firmware::{
    Cell, CellConfig, Morphogens, NeighbourStatus, Preset, Side, SyncMode, TickOutput,
};
use common::{bits, run};
use std::collections::VecDeque;

const N: usize = 36;
const STEPS: u32 = 10_000;

/// A ring of cells with one byte queue per direction of each link.
struct Ring {
    cells: Vec<Cell>,
    /// to_right[i]: bytes in flight from cell i to cell i+1 (its Left side).
    to_right: Vec<VecDeque<u8>>,
    /// to_left[i]: bytes in flight from cell i to cell i-1 (its Right side).
    to_left: Vec<VecDeque<u8>>,
    /// Cells whose links are cut (bytes to and from them are dropped).
    cut: Vec<bool>,
    rng: SplitMix64,
    /// Deliver bytes in random chunks, keeping a random tail for the next round.
    chunky: bool,
    /// Chance (in 1/1000) that one tick's bytes on one link are lost whole.
    drop_per_mille: u64,
    last: Vec<Option<TickOutput>>,
}

impl Ring {
    fn new(n: usize, mode: SyncMode, timeout: u32, chunky: bool) -> Ring {
        let p = Preset::Calibrated3Lobes.params(n as u32);
        let cells = (0..n)
            .map(|i| {
                let mut c = CellConfig::new(i as u32, p);
                c.mode = mode;
                c.neighbour_timeout_ticks = timeout;
                c.seed = 42;
                Cell::new(c).unwrap()
            })
            .collect();
        Ring {
            cells,
            to_right: vec![VecDeque::new(); n],
            to_left: vec![VecDeque::new(); n],
            cut: vec![false; n],
            rng: SplitMix64::new(7),
            chunky,
            drop_per_mille: 0,
            last: vec![None; n],
        }
    }

    fn initial_states(&self) -> Vec<Morphogens> {
        self.cells
            .iter()
            .map(|c| c.config().initial_state())
            .collect()
    }

    fn deliver(
        rng: &mut SplitMix64,
        chunky: bool,
        q: &mut VecDeque<u8>,
        cell: &mut Cell,
        side: Side,
    ) {
        let take = if chunky && !q.is_empty() {
            // Keep up to a quarter of the bytes for the next round.
            let keep = (rng.next_u64() % (q.len() as u64 / 4 + 1)) as usize;
            q.len() - keep
        } else {
            q.len()
        };
        let bytes: Vec<u8> = q.drain(..take).collect();
        let mut rest = &bytes[..];
        while !rest.is_empty() {
            let n = if chunky {
                1 + (rng.next_u64() % 9) as usize
            } else {
                rest.len()
            };
            let n = n.min(rest.len());
            cell.receive(side, &rest[..n]);
            rest = &rest[n..];
        }
    }

    /// Every cell ticks once, then the bytes move.
    fn round(&mut self) {
        let n = self.cells.len();
        for i in 0..n {
            let out = self.cells[i].tick();
            if !self.cut[i] {
                if self.rng.next_u64() % 1000 >= self.drop_per_mille {
                    self.to_left[i].extend(out.to_left.as_bytes());
                }
                if self.rng.next_u64() % 1000 >= self.drop_per_mille {
                    self.to_right[i].extend(out.to_right.as_bytes());
                }
            }
            self.last[i] = Some(out);
        }
        for i in 0..n {
            let r = (i + 1) % n;
            let l = (i + n - 1) % n;
            if self.cut[r] {
                self.to_right[i].clear();
            }
            if self.cut[l] {
                self.to_left[i].clear();
            }
            let (rng, chunky) = (&mut self.rng, self.chunky);
            Self::deliver(
                rng,
                chunky,
                &mut self.to_right[i],
                &mut self.cells[r],
                Side::Left,
            );
            Self::deliver(
                rng,
                chunky,
                &mut self.to_left[i],
                &mut self.cells[l],
                Side::Right,
            );
        }
    }

    fn steps(&self) -> Vec<u32> {
        self.cells.iter().map(|c| c.step_number()).collect()
    }
}

fn centralized(init: &[Morphogens], steps: u32) -> Vec<Morphogens> {
    let p = Preset::Calibrated3Lobes.params(init.len() as u32);
    run(init, &p, steps as usize)
}

/// Runs until every cell has passed `STEPS`, recording each state at `STEPS`.
fn run_to_target(ring: &mut Ring, max_rounds: usize) -> Vec<Morphogens> {
    let mut at_target: Vec<Option<Morphogens>> = vec![None; ring.cells.len()];
    for _ in 0..max_rounds {
        ring.round();
        for (slot, c) in at_target.iter_mut().zip(&ring.cells) {
            if c.step_number() == STEPS && slot.is_none() {
                *slot = Some(c.state());
            }
        }
        if at_target.iter().all(|s| s.is_some()) {
            break;
        }
    }
    at_target
        .into_iter()
        .map(|s| s.expect("cell never reached the target step"))
        .collect()
}

#[test]
fn lockstep_ring_equals_centralized_loop() {
    let mut ring = Ring::new(N, SyncMode::Lockstep, 50, false);
    let reference = centralized(&ring.initial_states(), STEPS);
    let got = run_to_target(&mut ring, STEPS as usize + 10);
    for i in 0..N {
        assert_eq!(bits(got[i]), bits(reference[i]), "cell {i}");
    }
    // One step per round after the first, and no link ever timed out.
    assert!(ring.steps().iter().all(|&s| s == STEPS));
    for c in &ring.cells {
        for side in [Side::Left, Side::Right] {
            let s = c.link_stats(side);
            assert_eq!(s.rejected(), 0);
        }
    }
    // By now the start's noise (12 maxima of q_act) has sorted into the
    // fastest-growing mode: 3 lobes, still small.
    let lobes = |m: &[Morphogens]| {
        let act: Vec<f32> = m.iter().map(|m| m.act).collect();
        count_lobes(&act, 1e-3)
    };
    assert_ne!(lobes(&ring.initial_states()), 3);
    assert_eq!(lobes(&got), 3);
}

#[test]
fn lockstep_ring_with_random_chunking_equals_centralized_loop() {
    // A timeout longer than any delay here, so no cell ever mirrors.
    let mut ring = Ring::new(N, SyncMode::Lockstep, 1_000, true);
    let reference = centralized(&ring.initial_states(), STEPS);
    let got = run_to_target(&mut ring, 4 * STEPS as usize);
    for i in 0..N {
        assert_eq!(bits(got[i]), bits(reference[i]), "cell {i}");
    }
}

/// Lost frames are re-sent (and a neighbour that fell behind is sent the
/// previous-step frame), so the ring stays in exact lockstep without ever
/// waiting for the timeout.
#[test]
fn lost_frames_are_recovered_without_timeouts() {
    let steps = 2_000;
    let mut ring = Ring::new(N, SyncMode::Lockstep, 1_000_000, false);
    ring.drop_per_mille = 100;
    let reference = centralized(&ring.initial_states(), steps);
    let mut got: Vec<Option<Morphogens>> = vec![None; N];
    let mut rounds = 0;
    while got.iter().any(|g| g.is_none()) {
        ring.round();
        rounds += 1;
        assert!(
            rounds < 20 * steps as usize,
            "ring stalled: {:?}",
            ring.steps()
        );
        for (slot, c) in got.iter_mut().zip(&ring.cells) {
            if c.step_number() == steps && slot.is_none() {
                *slot = Some(c.state());
            }
        }
    }
    for i in 0..N {
        assert_eq!(bits(got[i].unwrap()), bits(reference[i]), "cell {i}");
    }
}

#[test]
fn cut_neighbour_does_not_deadlock() {
    let timeout = 20;
    let mut ring = Ring::new(12, SyncMode::Lockstep, timeout, false);
    for _ in 0..50 {
        ring.round();
    }
    let before = ring.steps();
    ring.cut[5] = true;
    let rounds = 200;
    for _ in 0..rounds {
        ring.round();
    }
    let after = ring.steps();
    for i in 0..12 {
        // Each cell loses at most the timeout (and a little ring-wide slack).
        let gained = after[i] - before[i];
        assert!(
            gained as usize >= rounds - 2 * timeout as usize - 12,
            "cell {i} gained only {gained}"
        );
    }
    let out4 = ring.last[4].unwrap();
    let out6 = ring.last[6].unwrap();
    assert_eq!(out4.right, NeighbourStatus::Mirrored);
    assert_eq!(out6.left, NeighbourStatus::Mirrored);
    assert_eq!(out4.left, NeighbourStatus::Live);
    let out5 = ring.last[5].unwrap();
    assert_eq!(
        (out5.left, out5.right),
        (NeighbourStatus::Mirrored, NeighbourStatus::Mirrored)
    );
    // Heal the cut: the ring resynchronises and runs in lockstep again.
    ring.cut[5] = false;
    for _ in 0..100 {
        ring.round();
    }
    let s = ring.steps();
    for i in 0..12 {
        let d = s[i].abs_diff(s[(i + 1) % 12]);
        assert!(
            d <= 1,
            "cells {i} and {} are {d} steps apart: {s:?}",
            (i + 1) % 12
        );
        let o = ring.last[i].unwrap();
        assert_eq!(
            (o.left, o.right),
            (NeighbourStatus::Live, NeighbourStatus::Live)
        );
    }
    let s2 = {
        ring.round();
        ring.steps()
    };
    assert!(
        s2.iter().zip(&s).all(|(a, b)| a > b),
        "ring stalled after healing"
    );
}

#[test]
fn rebooted_cell_rejoins_without_stalling_neighbours() {
    let timeout = 50;
    let mut ring = Ring::new(N, SyncMode::Lockstep, timeout, false);
    for _ in 0..300 {
        ring.round();
    }
    ring.cells[7].reboot();
    assert_eq!(ring.cells[7].step_number(), 0);
    assert!(ring.cells[7].just_rebooted());
    let mut idle = vec![0u32; N];
    for _ in 0..100 {
        ring.round();
        for i in 0..N {
            let o = ring.last[i].unwrap();
            if !o.advanced {
                idle[i] += 1;
            }
            assert_eq!(
                (o.left, o.right),
                (NeighbourStatus::Live, NeighbourStatus::Live),
                "cell {i}"
            );
        }
    }
    // The reboot costs a tick or two, far less than the timeout.
    assert!(idle.iter().all(|&t| t <= 2), "idle ticks {idle:?}");
    let s = ring.steps();
    for i in 0..N {
        assert!(s[i].abs_diff(s[(i + 1) % N]) <= 1, "{s:?}");
    }
    assert!(s[7] > 300);
    assert!(!ring.cells[7].just_rebooted());

    // Two adjacent cells at once: neither waits on the other.
    ring.cells[20].reboot();
    ring.cells[21].reboot();
    let mut idle = vec![0u32; N];
    for _ in 0..100 {
        ring.round();
        for i in 0..N {
            let o = ring.last[i].unwrap();
            idle[i] += u32::from(!o.advanced);
            assert_eq!(
                (o.left, o.right),
                (NeighbourStatus::Live, NeighbourStatus::Live),
                "cell {i}"
            );
        }
    }
    assert!(idle.iter().all(|&t| t <= 3), "idle ticks {idle:?}");
    let s = ring.steps();
    for i in 0..N {
        assert!(s[i].abs_diff(s[(i + 1) % N]) <= 1, "{s:?}");
    }
}

#[test]
fn rebooted_cell_rejoins_under_random_chunking() {
    let mut ring = Ring::new(N, SyncMode::Lockstep, 200, true);
    for _ in 0..300 {
        ring.round();
    }
    let before = *ring.steps().iter().max().unwrap();
    for k in [3usize, 4, 20] {
        ring.cells[k].reboot();
    }
    for _ in 0..300 {
        ring.round();
    }
    let s = ring.steps();
    for i in 0..N {
        assert!(s[i].abs_diff(s[(i + 1) % N]) <= 1, "{s:?}");
        let o = ring.last[i].unwrap();
        assert_eq!(
            (o.left, o.right),
            (NeighbourStatus::Live, NeighbourStatus::Live)
        );
    }
    // Chunked delivery runs at about one step per two rounds; all moved on.
    assert!(s.iter().all(|&x| x > before + 50), "before {before}: {s:?}");
}

#[test]
fn free_running_ring_advances_every_tick_and_survives_a_cut() {
    let mut ring = Ring::new(N, SyncMode::FreeRunning, 10, true);
    for _ in 0..100 {
        ring.round();
    }
    assert!(ring.steps().iter().all(|&s| s == 100));
    ring.cut[0] = true;
    for _ in 0..50 {
        ring.round();
    }
    assert!(ring.steps().iter().all(|&s| s == 150));
    assert_eq!(ring.last[1].unwrap().left, NeighbourStatus::Mirrored);
    assert!(ring.cells.iter().all(|c| c.state().act.is_finite()));
}
