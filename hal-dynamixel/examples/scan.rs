//! List the servos on a serial port.
//!
//! `cargo run -p hal-dynamixel --features std --example scan -- /dev/ttyUSB0 57600`

use hal_dynamixel::bus::{Bus, BusConfig, PingInfo};
use hal_dynamixel::clock::StdClock;
use hal_dynamixel::serial::SerialTransport;

fn main() {
    let mut args = std::env::args().skip(1);
    let (Some(path), baud) = (args.next(), args.next()) else {
        eprintln!("usage: scan <port> [baud=57600]");
        if let Ok(ports) = hal_dynamixel::serial::available_ports() {
            eprintln!("ports: {}", ports.join(", "));
        }
        std::process::exit(2);
    };
    let baud: u32 = match baud.as_deref().unwrap_or("57600").parse() {
        Ok(b) => b,
        Err(e) => {
            eprintln!("bad baud: {e}");
            std::process::exit(2);
        }
    };
    let port = match SerialTransport::open(&path, baud) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("cannot open {path}: {e}");
            std::process::exit(1);
        }
    };
    let mut bus = Bus::new(port, StdClock::new(), BusConfig::with_baud(baud));
    let mut found = [PingInfo::default(); 253];
    let n = match bus.scan(&mut found) {
        Ok(n) => n,
        Err(e) => {
            eprintln!("scan failed: {e}");
            std::process::exit(1);
        }
    };
    println!("{n} servo(s) on {path} at {baud} baud");
    let mut found = found[..n].to_vec();
    found.sort_by_key(|p| p.id);
    for p in found {
        let name = p.model().map(|m| m.name).unwrap_or("unknown model");
        println!(
            "ID {:3}  model {:5} ({name})  firmware {}",
            p.id, p.model_number, p.firmware
        );
    }
    if n == 0 {
        println!(
            "none found: check baud rate, power, and the adapter's latency timer (see README)"
        );
    }
}
