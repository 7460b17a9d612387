//! `std` transport over the `serialport` crate (U2D2, FTDI and similar
//! USB adapters with automatic direction control).
//!
//! Latency: FTDI adapters hold received bytes up to their latency timer
//! (16 ms by default) before sending them over USB. Set it to 1 ms:
//! `echo 1 | sudo tee /sys/bus/usb-serial/devices/ttyUSB0/latency_timer`.

use std::io;
use std::time::Duration;

/// A serial port implementing `embedded_io::{Read, Write}`.
///
/// Reads wait at most the port timeout (1 ms by default) and return
/// `Ok(0)` when nothing came, which the [`Bus`](crate::bus::Bus) treats as
/// "no data yet". The port is opened exclusively and closed on drop, so a
/// panic elsewhere does not leave it busy.
pub struct SerialTransport {
    port: Box<dyn serialport::SerialPort>,
}

impl core::fmt::Debug for SerialTransport {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("SerialTransport")
            .field("name", &self.port.name())
            .finish()
    }
}

impl SerialTransport {
    /// Open `path` at `baud`, 8N1, no flow control, 1 ms read timeout.
    pub fn open(path: &str, baud: u32) -> Result<Self, serialport::Error> {
        let port = serialport::new(path, baud)
            .timeout(Duration::from_millis(1))
            .open()?;
        let mut t = SerialTransport { port };
        t.clear_input()?;
        Ok(t)
    }

    /// Wrap an already opened port.
    pub fn from_port(port: Box<dyn serialport::SerialPort>) -> Self {
        SerialTransport { port }
    }

    /// Change the baud rate.
    pub fn set_baud(&mut self, baud: u32) -> Result<(), serialport::Error> {
        self.port.set_baud_rate(baud)
    }

    /// Change the read timeout (granularity of the Bus's deadline checks).
    pub fn set_read_timeout(&mut self, t: Duration) -> Result<(), serialport::Error> {
        self.port.set_timeout(t)
    }

    /// Drop stale received bytes (e.g. late replies after a timeout).
    pub fn clear_input(&mut self) -> Result<(), serialport::Error> {
        self.port.clear(serialport::ClearBuffer::Input)
    }

    /// The underlying port.
    pub fn port_mut(&mut self) -> &mut dyn serialport::SerialPort {
        &mut *self.port
    }
}

impl embedded_io::ErrorType for SerialTransport {
    type Error = io::Error;
}

impl embedded_io::Read for SerialTransport {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, io::Error> {
        match io::Read::read(&mut self.port, buf) {
            Err(e) if e.kind() == io::ErrorKind::TimedOut => Ok(0),
            r => r,
        }
    }
}

impl embedded_io::Write for SerialTransport {
    fn write(&mut self, buf: &[u8]) -> Result<usize, io::Error> {
        io::Write::write(&mut self.port, buf)
    }

    fn flush(&mut self) -> Result<(), io::Error> {
        io::Write::flush(&mut self.port)
    }
}

/// List serial ports the OS knows.
pub fn available_ports() -> Result<Vec<String>, serialport::Error> {
    Ok(serialport::available_ports()?
        .into_iter()
        .map(|p| p.port_name)
        .collect())
}
