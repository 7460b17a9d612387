//! The Dynamixel line as the `Bus` wants it: a read that gives up after a
//! short poll (`ErrorKind::TimedOut`), so a missing servo costs the Bus's
//! reply deadline and never hangs the cell.

use embedded_io::{ErrorKind, ErrorType, Read, Write};
use hal_dynamixel::Clock;

use crate::clock::SysTickClock;
use crate::uart::Uart;

/// How long one `read` waits for a first byte.
pub const POLL_US: u64 = 20;

/// UART2 with a polling read.
pub struct ServoPort {
    uart: Uart,
    clock: SysTickClock,
}

impl ServoPort {
    /// Wraps the servo UART.
    pub fn new(uart: Uart, clock: SysTickClock) -> Self {
        ServoPort { uart, clock }
    }
}

impl ErrorType for ServoPort {
    type Error = ErrorKind;
}

impl Read for ServoPort {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, ErrorKind> {
        if buf.is_empty() {
            return Ok(0);
        }
        let start = self.clock.now_us();
        loop {
            let n = self.uart.read_available(buf);
            if n > 0 {
                return Ok(n);
            }
            if self.clock.now_us().saturating_sub(start) >= POLL_US {
                return Err(ErrorKind::TimedOut);
            }
        }
    }
}

impl Write for ServoPort {
    fn write(&mut self, buf: &[u8]) -> Result<usize, ErrorKind> {
        Ok(self.uart.write(buf).unwrap_or_else(|e| match e {}))
    }

    fn flush(&mut self) -> Result<(), ErrorKind> {
        self.uart.flush().unwrap_or_else(|e| match e {});
        Ok(())
    }
}
