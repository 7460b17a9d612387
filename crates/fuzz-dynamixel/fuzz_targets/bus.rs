//! The controller-side Bus reading arbitrary replies (raw bytes, or status
//! packets and fast replies with any IDs, error bytes and lengths) to
//! PING, READ, WRITE, SYNC_READ, FAST_SYNC_READ, BULK_READ, FAST_BULK_READ
//! and a scan: it returns, with typed errors, and every value it returns
//! was carried by a packet of the ID asked
//! (`hal_dynamixel::invariants::run_bus`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    hal_dynamixel::invariants::run_bus(data);
});
