//! A microsecond clock from SysTick: a 1 ms interrupt counts milliseconds,
//! the counter gives the fraction. Runs on the processor clock.

use core::sync::atomic::{AtomicU32, Ordering};

use cortex_m::peripheral::{syst::SystClkSource, SCB, SYST};
use cortex_m_rt::exception;
use hal_dynamixel::Clock;

/// Processor and peripheral clock of the MPS2 FPGA images (QEMU: 25 MHz).
pub const CPU_HZ: u32 = 25_000_000;
const TICKS_PER_US: u32 = CPU_HZ / 1_000_000;
const RELOAD: u32 = CPU_HZ / 1_000 - 1;

static MS_LO: AtomicU32 = AtomicU32::new(0);
static MS_HI: AtomicU32 = AtomicU32::new(0);

/// Starts SysTick: processor clock, 1 ms period, interrupt on.
pub fn start(mut syst: SYST) -> SysTickClock {
    syst.disable_counter();
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(RELOAD);
    syst.clear_current();
    syst.enable_interrupt();
    syst.enable_counter();
    SysTickClock(())
}

#[exception]
fn SysTick() {
    let lo = MS_LO.load(Ordering::Relaxed).wrapping_add(1);
    if lo == 0 {
        MS_HI.fetch_add(1, Ordering::Relaxed);
    }
    MS_LO.store(lo, Ordering::Release);
}

/// Microseconds since [`start`]. Monotonic: a reload whose interrupt is
/// still pending is counted.
#[derive(Clone, Copy, Debug)]
pub struct SysTickClock(());

impl Clock for SysTickClock {
    fn now_us(&self) -> u64 {
        loop {
            let lo = MS_LO.load(Ordering::Acquire);
            let hi = MS_HI.load(Ordering::Relaxed);
            let p1 = SCB::is_pendst_pending();
            let cur = SYST::get_current();
            let p2 = SCB::is_pendst_pending();
            if lo != MS_LO.load(Ordering::Acquire) || p1 != p2 {
                continue;
            }
            let ms = (u64::from(hi) << 32 | u64::from(lo)) + u64::from(p1);
            let frac = u64::from((RELOAD - cur.min(RELOAD)) / TICKS_PER_US);
            return ms * 1_000 + frac;
        }
    }
}
