//! Loopy cell firmware image for STM32F405/F411 (stm32f4xx-hal), also run
//! under QEMU `netduinoplus2` (`--features qemu`).
//!
//! USART1 is the servo line (single-wire half-duplex), USART2 the left
//! neighbour, USART6 the right neighbour, USART3 the host's tick clock
//! (QEMU only). Reception and transmission are interrupt-driven
//! (`cell_board::irq_serial` over `usart::Usart`); the loop is
//! `cell_board::run`.
#![no_std]
#![no_main]
#![deny(unsafe_code)]

mod console;
mod usart;

use core::fmt::Write as _;

use cell_board::irq_serial::{self as irq, IsrSide, Port, Rings, Slot, Stats};
use cell_board::run::{self, Exit, Links, BUS_BUF};
use cell_board::systick::{self, SysTickClock};
use cell_firmware::config::{Block, LEN};
use cell_firmware::light;
use cell_stm32f4::CONFIG_ADDR;
use cortex_m_rt::entry;
use hal_dynamixel::bus::{Bus, NoPin};
use static_cell::StaticCell;
use stm32f4xx_hal::pac::{self, interrupt, Interrupt};
use stm32f4xx_hal::prelude::*;
use stm32f4xx_hal::rcc::Config as RccConfig;
use stm32f4xx_hal::serial::config::Config as SerialConfig;
use stm32f4xx_hal::serial::{Event, Serial};
use stm32f4xx_hal::watchdog::IndependentWatchdog;

use crate::console::Console;
use crate::usart::{tc, Usart};

/// The cell's light sensor: a photodiode's amplifier on PA1 (ADC1_IN1),
/// one 12-bit conversion per tick (480 cycles of sampling), VDDA full scale
/// a reading of 1.
#[cfg(not(feature = "qemu"))]
struct AdcLight {
    adc: stm32f4xx_hal::adc::Adc<pac::ADC1>,
    pin: stm32f4xx_hal::gpio::PA1<stm32f4xx_hal::gpio::Analog>,
}

#[cfg(not(feature = "qemu"))]
impl light::LightSensor for AdcLight {
    fn read(&mut self) -> f32 {
        use stm32f4xx_hal::adc::config::SampleTime;
        light::from_adc(self.adc.convert(&self.pin, SampleTime::Cycles_480), 12)
    }
}

/// Watchdog timeout: a loop pass takes microseconds and the longest Bus
/// wait (a level-2 reply at 57,600 baud) a few ms.
const WATCHDOG_MS: u32 = 100;

/// Crystal of the supported boards: 12 MHz on the Adafruit Feather
/// STM32F405 and the pyboard, 25 MHz on the WeAct Black Pill F411.
#[cfg(not(any(feature = "stm32f411", feature = "qemu")))]
const HSE_HZ: u32 = 12_000_000;
#[cfg(feature = "stm32f411")]
const HSE_HZ: u32 = 25_000_000;
/// Core clock on the real chip.
#[cfg(not(any(feature = "stm32f411", feature = "qemu")))]
const SYSCLK_HZ: u32 = 168_000_000;
#[cfg(feature = "stm32f411")]
const SYSCLK_HZ: u32 = 100_000_000;

/// For `runner.sh`: where this image runs (QEMU, or the chip probe-rs
/// flashes).
#[used]
#[cfg(feature = "qemu")]
static TARGET: [u8; 17] = *b"LOOPY-TARGET=qemu";
#[used]
#[cfg(all(not(feature = "qemu"), not(feature = "stm32f411")))]
static TARGET: [u8; 26] = *b"LOOPY-TARGET=STM32F405RGTx";
#[used]
#[cfg(feature = "stm32f411")]
static TARGET: [u8; 26] = *b"LOOPY-TARGET=STM32F411CEUx";

static SERVO: Slot<Usart<pac::USART1>> = irq::slot();
static LEFT: Slot<Usart<pac::USART2>> = irq::slot();
static RIGHT: Slot<Usart<pac::USART6>> = irq::slot();
#[cfg(feature = "qemu")]
static CLOCK: Slot<Usart<pac::USART3>> = irq::slot();
static RINGS: [StaticCell<Rings>; 4] = [const { StaticCell::new() }; 4];
static STATS: [Stats; 4] = [const { Stats::new() }; 4];

#[interrupt]
fn USART1() {
    static mut SIDE: Option<IsrSide<Usart<pac::USART1>>> = None;
    irq::on_interrupt(SIDE, &SERVO);
}

#[interrupt]
fn USART2() {
    static mut SIDE: Option<IsrSide<Usart<pac::USART2>>> = None;
    irq::on_interrupt(SIDE, &LEFT);
}

#[interrupt]
fn USART6() {
    static mut SIDE: Option<IsrSide<Usart<pac::USART6>>> = None;
    irq::on_interrupt(SIDE, &RIGHT);
}

#[cfg(feature = "qemu")]
#[interrupt]
fn USART3() {
    static mut SIDE: Option<IsrSide<Usart<pac::USART3>>> = None;
    irq::on_interrupt(SIDE, &CLOCK);
}

/// The real chip's tick timer (TIM2 update interrupt at the tick rate).
#[cfg(not(feature = "qemu"))]
mod tick_timer {
    use core::cell::RefCell;
    use core::sync::atomic::{AtomicBool, Ordering};

    use critical_section::Mutex;
    use stm32f4xx_hal::pac::{self, interrupt};
    use stm32f4xx_hal::timer::{CounterHz, Event, Flag};
    use stm32f4xx_hal::ClearFlags as _;

    static TIMER: Mutex<RefCell<Option<CounterHz<pac::TIM2>>>> = Mutex::new(RefCell::new(None));
    static TICK: AtomicBool = AtomicBool::new(false);

    /// Starts `tim` at `hz` with its update interrupt.
    pub fn start(mut tim: CounterHz<pac::TIM2>, hz: u32) -> bool {
        use stm32f4xx_hal::prelude::*;
        if tim.start(hz.Hz()).is_err() {
            return false;
        }
        tim.listen(Event::Update);
        critical_section::with(|cs| TIMER.borrow(cs).replace(Some(tim)));
        #[allow(unsafe_code)]
        // SAFETY: the handler only locks TIMER, filled above.
        unsafe {
            cortex_m::peripheral::NVIC::unmask(pac::Interrupt::TIM2)
        };
        true
    }

    /// Whether a period ended since the last call.
    pub fn take() -> bool {
        TICK.swap(false, Ordering::AcqRel)
    }

    #[interrupt]
    fn TIM2() {
        critical_section::with(|cs| {
            if let Some(t) = TIMER.borrow_ref_mut(cs).as_mut() {
                t.clear_flags(Flag::Update);
            }
        });
        TICK.store(true, Ordering::Release);
    }
}

/// The watchdog feed and the real chip's tick timer.
struct Stm32 {
    watchdog: IndependentWatchdog,
    #[cfg(not(feature = "qemu"))]
    timer: bool,
}

impl run::Board for Stm32 {
    fn pass(&mut self) {
        self.watchdog.feed();
    }

    #[cfg(not(feature = "qemu"))]
    fn timer_tick(&mut self) -> Option<bool> {
        self.timer.then(tick_timer::take)
    }
}

extern "C" {
    /// The config block: `LEN` bytes at `ORIGIN(CONFIG)` (memory-*.x), the
    /// chip's last flash sector, outside the image.
    static _loopy_config: [u8; LEN];
}

/// A copy of the config block (erased flash, 0xFF, when none was written).
fn config_block() -> ([u8; LEN], usize) {
    let p = core::ptr::addr_of!(_loopy_config);
    #[allow(unsafe_code)]
    // SAFETY: `_loopy_config` is LEN bytes of flash that lie outside every
    // section of the image; every bit pattern is a valid `[u8; N]`.
    let b = unsafe { core::ptr::read_volatile(p) };
    (b, p as usize)
}

/// Serial settings for `baud`; a rate the USART cannot reach from `pclk`
/// (only in QEMU's 16 MHz build) is lowered to the fastest it can (QEMU
/// ignores the rate).
fn serial_config(out: &mut Console, name: &str, baud: u32, pclk: u32) -> SerialConfig {
    let max = pclk / 8;
    let b = if baud == 0 || baud > max {
        let _ = writeln!(
            out,
            "{name}: {baud} baud not reachable from a {pclk} Hz clock: {max}"
        );
        max
    } else {
        baud
    };
    SerialConfig::default().baudrate(b.bps())
}

/// Single-wire half-duplex on USART1 (HDSEL) with PA9 open-drain: the
/// servo's DATA wire on PA9, pulled up externally (see the README).
fn half_duplex_servo_line() {
    #[allow(unsafe_code)]
    // SAFETY: single-bit changes of USART1 CR3 and GPIOA OTYPER, which the
    // HAL configured above and no other code touches after this; the USART1
    // interrupt is not yet unmasked.
    unsafe {
        (*pac::USART1::ptr())
            .cr3()
            .modify(|_, w| w.hdsel().set_bit());
        (*pac::GPIOA::ptr())
            .otyper()
            .modify(|_, w| w.ot9().set_bit());
    }
}

/// Hands `serial` to its interrupt (RXNE on), unmasks `irq` and returns
/// the loop's end; `kick` pends `irq`.
fn start<U: stm32f4xx_hal::serial::Instance>(
    mut serial: Serial<U>,
    ring: usize,
    slot: &'static Slot<Usart<U>>,
    irq: Interrupt,
    kick: fn(),
    tx_done: fn() -> bool,
) -> Port {
    serial.listen(Event::RxNotEmpty);
    let rings = RINGS[ring].init(Rings::new());
    let port = irq::start(Usart(serial), rings, &STATS[ring], slot, kick, tx_done);
    #[allow(unsafe_code)]
    // SAFETY: the handler only takes its side from `slot`, filled above;
    // no critical section of the loop relies on this interrupt being masked.
    unsafe {
        cortex_m::peripheral::NVIC::unmask(irq)
    };
    port
}

#[entry]
fn main() -> ! {
    let (Some(dp), Some(cp)) = (pac::Peripherals::take(), cortex_m::Peripherals::take()) else {
        console::exit(false);
    };
    // QEMU 7.2 leaves RCC unimplemented (every ready bit reads 0): run on
    // HSI, which needs no wait. SysTick counts at QEMU's fixed 168 MHz.
    #[cfg(feature = "qemu")]
    let (mut rcc, cpu_hz) = (dp.RCC.freeze(RccConfig::hsi()), cell_stm32f4::QEMU_CPU_HZ);
    #[cfg(not(feature = "qemu"))]
    let (mut rcc, cpu_hz) = {
        let rcc = dp
            .RCC
            .freeze(RccConfig::hse(HSE_HZ.Hz()).sysclk(SYSCLK_HZ.Hz()));
        let hz = rcc.clocks.hclk().raw();
        (rcc, hz)
    };
    let clk: SysTickClock = systick::start(cp.SYST, cpu_hz);
    let mut out = Console::open();
    let (bytes, addr) = config_block();
    let parsed = Block::parse(&bytes);
    #[cfg_attr(feature = "qemu", allow(unused_mut))]
    let mut block = run::banner(
        &mut out,
        "cell-stm32f4",
        env!("CARGO_PKG_VERSION"),
        CONFIG_ADDR,
        &parsed,
    );
    if addr != CONFIG_ADDR as usize {
        let _ = writeln!(
            out,
            "config block linked at {addr:#x}, not {CONFIG_ADDR:#x}"
        );
        console::exit(false);
    }
    #[cfg(not(feature = "qemu"))]
    if block.board.host_clock {
        let _ = writeln!(
            out,
            "host clock: only in the qemu build; ticking on the timer"
        );
        block.board.host_clock = false;
    }
    let b = block.board;
    let pclk1 = rcc.clocks.pclk1().raw();
    let pclk2 = rcc.clocks.pclk2().raw();

    let gpioa = dp.GPIOA.split(&mut rcc);
    #[cfg(not(feature = "stm32f411"))]
    let gpioc = dp.GPIOC.split(&mut rcc);
    #[cfg(feature = "qemu")]
    let gpiob = dp.GPIOB.split(&mut rcc);

    // Servo: USART1 (APB2) on PA9, half-duplex; PA10 is left unconnected.
    let servo_cfg = serial_config(&mut out, "usart1", b.servo_baud, pclk2);
    let Ok(servo) = Serial::new(dp.USART1, (gpioa.pa9, gpioa.pa10), servo_cfg, &mut rcc) else {
        let _ = writeln!(out, "usart1: configuration refused");
        console::exit(false);
    };
    half_duplex_servo_line();
    // Left: USART2 (APB1) on PA2/PA3.
    let left_cfg = serial_config(&mut out, "usart2", b.neighbour_baud, pclk1);
    let Ok(left) = Serial::new(dp.USART2, (gpioa.pa2, gpioa.pa3), left_cfg, &mut rcc) else {
        let _ = writeln!(out, "usart2: configuration refused");
        console::exit(false);
    };
    // Right: USART6 (APB2) on PC6/PC7 (F405) or PA11/PA12 (F411).
    let right_cfg = serial_config(&mut out, "usart6", b.neighbour_baud, pclk2);
    #[cfg(not(feature = "stm32f411"))]
    let right_pins = (gpioc.pc6, gpioc.pc7);
    #[cfg(feature = "stm32f411")]
    let right_pins = (gpioa.pa11, gpioa.pa12);
    let Ok(right) = Serial::new(dp.USART6, right_pins, right_cfg, &mut rcc) else {
        let _ = writeln!(out, "usart6: configuration refused");
        console::exit(false);
    };
    // Host clock (QEMU only): USART3 (APB1) on PB10/PB11.
    #[cfg(feature = "qemu")]
    let clock_cfg = serial_config(&mut out, "usart3", b.neighbour_baud, pclk1);
    #[cfg(feature = "qemu")]
    let Ok(clock_serial) = Serial::new(dp.USART3, (gpiob.pb10, gpiob.pb11), clock_cfg, &mut rcc) else {
        let _ = writeln!(out, "usart3: configuration refused");
        console::exit(false);
    };

    #[allow(unsafe_code)]
    // SAFETY: priorities are set before the interrupts are unmasked; the
    // servo line (up to 4 Mbaud) preempts the neighbour lines (1 Mbaud).
    unsafe {
        let mut nvic = cp.NVIC;
        nvic.set_priority(Interrupt::USART1, 0x00);
        nvic.set_priority(Interrupt::USART2, 0x40);
        nvic.set_priority(Interrupt::USART6, 0x40);
        #[cfg(feature = "qemu")]
        nvic.set_priority(Interrupt::USART3, 0x40);
        nvic.set_priority(Interrupt::TIM2, 0x80);
    }
    use cortex_m::peripheral::NVIC;
    let servo = start(
        servo,
        0,
        &SERVO,
        Interrupt::USART1,
        || NVIC::pend(Interrupt::USART1),
        || tc(pac::USART1::ptr()),
    );
    let left = start(
        left,
        1,
        &LEFT,
        Interrupt::USART2,
        || NVIC::pend(Interrupt::USART2),
        || tc(pac::USART2::ptr()),
    );
    let right = start(
        right,
        2,
        &RIGHT,
        Interrupt::USART6,
        || NVIC::pend(Interrupt::USART6),
        || tc(pac::USART6::ptr()),
    );
    #[cfg(feature = "qemu")]
    let clock_line = start(
        clock_serial,
        3,
        &CLOCK,
        Interrupt::USART3,
        || NVIC::pend(Interrupt::USART3),
        || tc(pac::USART3::ptr()),
    );
    #[cfg(not(feature = "qemu"))]
    let clock_line = run::NoLine;
    let _ = writeln!(out, "{}", cell_stm32f4::READY);

    // IWDG (QEMU 7.2 leaves it unimplemented: there it does nothing).
    let mut watchdog = IndependentWatchdog::new(dp.IWDG);
    watchdog.stop_on_debug(&dp.DBGMCU, true);
    watchdog.start(WATCHDOG_MS.millis());

    if b.bench {
        #[cfg(feature = "bench")]
        cell_board::bench::run(&block, &clk, &mut out);
        #[cfg(not(feature = "bench"))]
        let _ = writeln!(
            out,
            "bench: not in this image (build with --features bench)"
        );
        console::exit(true);
    }

    #[cfg(not(feature = "qemu"))]
    let timer = b.tick_period_us != 0
        && tick_timer::start(
            dp.TIM2.counter_hz(&mut rcc),
            (1_000_000 / b.tick_period_us).max(1),
        );
    let mut board = Stm32 {
        watchdog,
        #[cfg(not(feature = "qemu"))]
        timer,
    };
    // The port is an embedded-io Read + ReadReady + Write, as the Bus wants.
    let mut bus: Bus<Port, SysTickClock, NoPin, BUS_BUF> =
        Bus::with_pin(servo, clk, NoPin, run::bus_config(&block));
    let mut links = Links {
        left,
        right,
        clock_line,
    };
    // In QEMU the host refuses a lit ring with QEMU cells: no sensor there.
    #[cfg(feature = "qemu")]
    let mut light = light::Dark;
    #[cfg(not(feature = "qemu"))]
    let mut light = AdcLight {
        adc: stm32f4xx_hal::adc::Adc::new(
            dp.ADC1,
            true,
            stm32f4xx_hal::adc::config::AdcConfig::default(),
            &mut rcc,
        ),
        pin: gpioa.pa1.into_analog(),
    };
    let exit = run::run(
        &block, &mut links, &mut bus, &clk, &mut out, &mut board, &mut light,
    );
    let dropped: u32 = STATS
        .iter()
        .map(|s| s.rx_dropped.load(core::sync::atomic::Ordering::Relaxed))
        .sum();
    let errors: u32 = STATS
        .iter()
        .map(|s| s.rx_errors.load(core::sync::atomic::Ordering::Relaxed))
        .sum();
    let _ = writeln!(out, "usarts: rx dropped {dropped}, rx errors {errors}");
    console::exit(exit == Exit::Done)
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    console::panic(info)
}
