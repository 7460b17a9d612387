//! Device and DeviceBus on arbitrary input. The first byte picks the mode:
//! raw bytes, or the input cut into packets with valid CRCs so that random
//! instructions and parameters reach the handlers. Every reply is a whole
//! status packet or fast-reply piece, and no writable item leaves its
//! range (`hal_dynamixel::invariants::run_device`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    hal_dynamixel::invariants::run_device(data);
});
