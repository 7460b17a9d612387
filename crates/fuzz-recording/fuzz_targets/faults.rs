//! The --faults schedule reader (`FaultSchedule::read`) on any bytes: no
//! panic, allocations within a small multiple of the input, a refusal
//! names the file.
#![no_main]

use libfuzzer_sys::fuzz_target;
use ring_emulator::sim::faults::FaultSchedule;

fuzz_target!(|data: &[u8]| {
    fuzz_recording::with_file("faults.txt", data, |p| {
        if let Err(e) = FaultSchedule::read(p) {
            let msg = e.to_string();
            assert!(msg.contains("faults.txt"), "{msg}");
        }
    });
});
