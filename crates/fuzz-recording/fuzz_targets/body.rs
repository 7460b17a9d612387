//! The body.json reader (`BodyFile::read`) on any bytes: no panic,
//! allocations within a small multiple of the input, an accepted body is a
//! ring of 3 to 16,777,215 cells (`cell_firmware::params::CELLS_MAX`).
#![no_main]

use libfuzzer_sys::fuzz_target;
use ring_emulator::body::BodyFile;

fuzz_target!(|data: &[u8]| {
    fuzz_recording::with_file("body.json", data, |p| {
        if let Ok((cells, _)) = BodyFile::read(p) {
            assert!((3..=16_777_215).contains(&cells), "{cells} cells");
        }
    });
});
