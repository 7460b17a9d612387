//! What the fuzz targets share: the input as a file (every reader takes a
//! path), and an allocation budget of a small multiple of the input's size,
//! counted by the `cap` allocator (past it, the allocation fails and the
//! target aborts: libFuzzer keeps the input).

use std::alloc::System;
use std::path::PathBuf;

use cap::Cap;

#[global_allocator]
static ALLOCATOR: Cap<System> = Cap::new(System, usize::MAX);

/// Bytes a reader may hold at once on top of what was allocated before:
/// 32 MiB, plus 64 times the input (text and C3D expand into a few f64 per
/// number).
pub fn budget(input_len: usize) -> usize {
    (32 << 20) + 64 * input_len
}

/// Runs `f` on `data` written to a file named `name` (one per process), with
/// allocations capped at [`budget`].
pub fn with_file<T>(name: &str, data: &[u8], f: impl FnOnce(&std::path::Path) -> T) -> T {
    let path = scratch().join(name);
    std::fs::write(&path, data).expect("the scratch file is writable");
    ALLOCATOR
        .set_limit(ALLOCATOR.allocated() + budget(data.len()))
        .expect("a limit above what is allocated");
    let out = f(&path);
    ALLOCATOR
        .set_limit(usize::MAX)
        .expect("no limit is always possible");
    out
}

fn scratch() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("fuzz-recording-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("the scratch directory");
    dir
}

/// A recording target: `data` as a file of `format`, every invariant of
/// `ring_emulator::recording::invariants` checked.
pub fn recording(name: &str, format: ring_emulator::recording::Format, data: &[u8]) {
    let opts = ring_emulator::recording::ReadOptions {
        format: Some(format),
        ..Default::default()
    };
    if let Err(broken) = with_file(name, data, |p| {
        ring_emulator::recording::invariants::check_file(p, &opts)
    }) {
        panic!("{broken}");
    }
}
