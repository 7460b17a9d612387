//! Cost of the neighbour wire format on a host: encoding one frame, decoding
//! one through the streaming decoder (and a frame with its copy), and one
//! whole cell tick (a frame and its copy in from each side, the same out
//! both ways), which is what an emulated ring does per cell.
//! `--features host-speed` measures the host path; without it, the
//! microcontroller's (the `crc` crate's 1 KiB table, no forced inlining).
use cell_firmware::{Cell, CellConfig, Flags, Frame, FrameDecoder, Morphogens, Preset, Side};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn frame(step: u32) -> Frame {
    Frame {
        step,
        state: Morphogens {
            act: 0.4321,
            inh: -1.25,
            pas: 0.1745,
        },
        flags: Flags {
            torque_on: true,
            just_rebooted: false,
        },
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("wire");
    let mut step = 0u32;
    g.bench_function("encode", |b| {
        b.iter(|| {
            step = step.wrapping_add(1);
            black_box(frame(black_box(step)).to_wire())
        })
    });
    // Two frames in turn, so each one is decoded (a copy is not).
    let wires = [frame(1234).to_wire(), frame(1235).to_wire()];
    let mut decoder = FrameDecoder::new();
    let mut k = 0;
    g.bench_function("decode", |b| {
        b.iter(|| {
            k ^= 1;
            let mut got = None;
            decoder.feed(black_box(&wires[k]), |f| got = Some(f.step));
            black_box(got)
        })
    });
    // A frame and its copy in one chunk, as a tick delivers them.
    let copies = [[wires[0], wires[0]].concat(), [wires[1], wires[1]].concat()];
    g.bench_function("decode_frame_and_copy", |b| {
        b.iter(|| {
            k ^= 1;
            let mut got = 0;
            decoder.feed(black_box(&copies[k]), |f| got += f.step);
            black_box(got)
        })
    });

    // A cell between two neighbours that stay one step ahead of it, so that
    // it advances every tick.
    let p = Preset::Calibrated3Lobes.params(36);
    let mut cell = Cell::new(CellConfig::new(1, p)).expect("preset parameters are valid");
    let mut t = 0u32;
    g.bench_function("cell_tick", |b| {
        b.iter(|| {
            let wire = frame(t).to_wire();
            let copies = [wire, wire].concat();
            cell.receive(Side::Left, &copies);
            cell.receive(Side::Right, &copies);
            t = t.wrapping_add(1);
            black_box(cell.tick().to_left.len())
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
