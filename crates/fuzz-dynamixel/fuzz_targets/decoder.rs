//! The streaming decoder on arbitrary bytes in chunks: a byte-by-byte
//! decoder agrees after every chunk, the counters match the results, an
//! instruction or status packet emitted again decodes to itself; fast
//! replies are walked (`hal_dynamixel::invariants::run_decoder`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    hal_dynamixel::invariants::run_decoder(data);
});
