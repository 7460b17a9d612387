//! Cost of one cell update on the target, for QEMU `-icount` runs: with
//! `-icount shift=0` QEMU advances virtual time 1 ns per instruction, so the
//! microseconds printed are thousands of instructions (instructions, not
//! cycles: QEMU has no cycle model).

use core::hint::black_box;

use cell_firmware::config::Block;
use cell_firmware::{step, Cell, Flags, Frame, Side, MAX_WIRE_LEN};
use hal_dynamixel::Clock;

/// Iterations of each loop.
pub const N: u32 = 10_000;

/// Prints `bench: 10000 x step: <us> us, empty loop <us> us` and
/// `bench: 10000 x (2 x receive + tick): <us> us incl. encoding the input
/// frame; that encoding alone <us> us; cell at step <s>`.
pub fn run(block: &Block, clk: &impl Clock, out: &mut impl core::fmt::Write) {
    let p = block.cell.params;
    let own = block.cell.initial_state();
    let mut nb = own;
    nb.act += 0.01;

    // Loop overhead alone.
    let t0 = clk.now_us();
    let mut m = own;
    for _ in 0..N {
        m = black_box(black_box(m));
    }
    let t1 = clk.now_us();
    // `step`: the model update.
    for _ in 0..N {
        m = black_box(step(
            black_box(m),
            black_box(nb),
            black_box(nb),
            black_box(0.0),
            black_box(&p),
        ));
    }
    let t2 = clk.now_us();
    let _ = writeln!(
        out,
        "bench: {} x step: {} us, empty loop {} us",
        N,
        t2 - t1,
        t1 - t0
    );

    // A whole lockstep cycle: decode one frame from each side, tick (step,
    // the frame encoded once, angle command).
    let Ok(mut cell) = Cell::new(block.cell) else {
        let _ = writeln!(out, "bench: invalid cell parameters");
        return;
    };
    let mut wire = [0u8; MAX_WIRE_LEN];
    let flags = Flags {
        torque_on: true,
        just_rebooted: false,
    };
    let t3 = clk.now_us();
    for _ in 0..N {
        let f = Frame {
            step: cell.step_number(),
            state: nb,
            flags,
        };
        let n = f.encode(&mut wire);
        black_box(&mut wire);
        cell.receive(Side::Left, &wire[..n]);
        cell.receive(Side::Right, &wire[..n]);
        black_box(cell.tick());
    }
    let t4 = clk.now_us();
    // The neighbour frames' encoding alone, to subtract.
    for _ in 0..N {
        let f = Frame {
            step: black_box(0),
            state: nb,
            flags,
        };
        black_box(f.encode(&mut wire));
    }
    let t5 = clk.now_us();
    let _ = writeln!(
        out,
        "bench: {} x (2 x receive + tick): {} us incl. encoding the input frame; that encoding alone {} us; cell at step {}",
        N,
        t4 - t3,
        t5 - t4,
        cell.step_number()
    );
}
