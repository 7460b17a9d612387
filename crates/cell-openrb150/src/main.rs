//! Loopy cell firmware image for the ROBOTIS OpenRB-150 (ATSAMD21G18A,
//! Cortex-M0+ at 48 MHz, atsamd-hal).
//!
//! SERCOM2 is the servo line (the board's DYNAMIXEL ports, PA12/PA13; the
//! board switches the line's direction itself), SERCOM5 the left neighbour
//! (MKR pins 14/13, PB22/PB23), SERCOM3 the right neighbour (MKR pins 0/1,
//! PA22/PA23). Reception and transmission are interrupt-driven
//! (`cell_board::irq_serial`); the loop is `cell_board::run`.
#![no_std]
#![no_main]
#![deny(unsafe_code)]

use core::fmt::Write as _;

use atsamd_hal::adc::{Accumulation, Adc, Adc0, AdcBuilder, AdcResolution, Prescaler, Reference};
use atsamd_hal::clock::{ClockGenId, ClockSource, GenericClockController};
use atsamd_hal::ehal::digital::OutputPin as _;
use atsamd_hal::fugit::RateExtU32 as _;
use atsamd_hal::gpio::{AlternateB, Pin, Pins, PA02};
use atsamd_hal::pac::{self, interrupt, Interrupt};
use atsamd_hal::sercom::uart::{self, BaudMode, Flags, Oversampling, Status, ValidConfig};
use atsamd_hal::sercom::{Sercom2, Sercom3, Sercom5};
use atsamd_hal::watchdog::{Watchdog, WatchdogTimeout};
use cell_board::irq_serial::{self as irq, IrqUart, IsrSide, Port, Rings, RxError, Slot, Stats};
use cell_board::run::{self, Exit, Links, BUS_BUF};
use cell_board::systick::{self, SysTickClock};
use cell_firmware::config::{Block, LEN};
use cell_firmware::light::{self, Dark, LightSensor};
use cell_openrb150::CONFIG_ADDR;
use cortex_m::peripheral::NVIC;
use cortex_m_rt::entry;
use embedded_hal_02::watchdog::{Watchdog as _, WatchdogEnable as _};
use embedded_hal_nb::serial::{Read as NbRead, Write as NbWrite};
use hal_dynamixel::bus::{Bus, NoPin};
use hal_dynamixel::Clock as _;
use static_cell::StaticCell;

/// Core clock: DFLL48M locked to the board's 32.768 kHz crystal.
const CPU_HZ: u32 = 48_000_000;
/// The servos need about this long after their power comes on.
const SERVO_BOOT_US: u64 = 500_000;

type ServoPads = uart::PadsFromIds<Sercom2, atsamd_hal::gpio::PA13, atsamd_hal::gpio::PA12>;
type LeftPads = uart::PadsFromIds<Sercom5, atsamd_hal::gpio::PB23, atsamd_hal::gpio::PB22>;
type RightPads = uart::PadsFromIds<Sercom3, atsamd_hal::gpio::PA23, atsamd_hal::gpio::PA22>;
type Duplex<P> = uart::Uart<uart::Config<P>, uart::Duplex>;

/// One SERCOM UART, owned by its interrupt.
struct Sercom<P: uart::ValidPads>(Duplex<P>)
where
    uart::Config<P>: ValidConfig;

impl<P: uart::ValidPads> IrqUart for Sercom<P>
where
    uart::Config<P>: ValidConfig<Word = u8>,
{
    fn read_byte(&mut self) -> Result<u8, RxError> {
        match NbRead::read(&mut self.0) {
            Ok(b) => Ok(b),
            Err(nb::Error::WouldBlock) => Err(RxError::Empty),
            Err(nb::Error::Other(_)) => {
                self.0.clear_status(Status::all());
                Err(RxError::Line)
            }
        }
    }

    fn write_byte(&mut self, b: u8) -> bool {
        NbWrite::write(&mut self.0, b).is_ok()
    }

    fn set_tx_interrupt(&mut self, on: bool) {
        if on {
            self.0.enable_interrupts(Flags::DRE);
        } else {
            self.0.disable_interrupts(Flags::DRE);
        }
    }
}

static SERVO: Slot<Sercom<ServoPads>> = irq::slot();
static LEFT: Slot<Sercom<LeftPads>> = irq::slot();
static RIGHT: Slot<Sercom<RightPads>> = irq::slot();
static RINGS: [StaticCell<Rings>; 3] = [const { StaticCell::new() }; 3];
static STATS: [Stats; 3] = [const { Stats::new() }; 3];

#[interrupt]
fn SERCOM2() {
    static mut SIDE: Option<IsrSide<Sercom<ServoPads>>> = None;
    irq::on_interrupt(SIDE, &SERVO);
}

#[interrupt]
fn SERCOM5() {
    static mut SIDE: Option<IsrSide<Sercom<LeftPads>>> = None;
    irq::on_interrupt(SIDE, &LEFT);
}

#[interrupt]
fn SERCOM3() {
    static mut SIDE: Option<IsrSide<Sercom<RightPads>>> = None;
    irq::on_interrupt(SIDE, &RIGHT);
}

/// Whether the SERCOM at `rb` has sent its last byte (TXC).
fn txc(rb: *const pac::sercom0::RegisterBlock) -> bool {
    #[allow(unsafe_code)]
    // SAFETY: a read of INTFLAG, which has no side effect; the interrupt
    // owns the rest of the SERCOM.
    unsafe {
        (*rb).usart().intflag().read().txc().bit_is_set()
    }
}

/// Hands `uart` to its interrupt (RXC on), unmasks `irq`, returns the
/// loop's end; `kick` pends `irq`.
fn start<P: uart::ValidPads>(
    mut uart: Duplex<P>,
    ring: usize,
    slot: &'static Slot<Sercom<P>>,
    irq: Interrupt,
    kick: fn(),
    tx_done: fn() -> bool,
) -> Port
where
    uart::Config<P>: ValidConfig<Word = u8>,
{
    uart.enable_interrupts(Flags::RXC);
    let rings = RINGS[ring].init(Rings::new());
    let port = irq::start(Sercom(uart), rings, &STATS[ring], slot, kick, tx_done);
    #[allow(unsafe_code)]
    // SAFETY: the handler only takes its side from `slot`, filled above;
    // no critical section of the loop relies on this interrupt being masked.
    unsafe {
        NVIC::unmask(irq)
    };
    port
}

/// RTT channel 0 (`probe-rs run` shows it; dropped without a probe).
struct Console;

impl core::fmt::Write for Console {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        rtt_target::rprint!("{}", s);
        Ok(())
    }
}

/// Feeds the watchdog once per loop pass.
struct OpenRb {
    watchdog: Watchdog,
}

/// The cell's light sensor: a photodiode's amplifier on A0 (PA02, AIN0),
/// one 12-bit conversion per tick against VDDANA / 2 (the ADC's full
/// scale, a reading of 1).
struct AdcLight {
    adc: Adc<Adc0>,
    pin: Pin<PA02, AlternateB>,
}

impl LightSensor for AdcLight {
    fn read(&mut self) -> f32 {
        light::from_adc(self.adc.read(&mut self.pin), 12)
    }
}

/// The ADC sensor, or dark if the ADC did not come up.
enum Light {
    Adc(AdcLight),
    Dark(Dark),
}

impl LightSensor for Light {
    fn read(&mut self) -> f32 {
        match self {
            Light::Adc(a) => a.read(),
            Light::Dark(d) => d.read(),
        }
    }
}

impl run::Board for OpenRb {
    fn pass(&mut self) {
        self.watchdog.feed();
    }
}

extern "C" {
    /// The config block: `LEN` bytes at `ORIGIN(CONFIG)` (memory.x).
    static _loopy_config: [u8; LEN];
}

fn config_block() -> ([u8; LEN], usize) {
    let p = core::ptr::addr_of!(_loopy_config);
    #[allow(unsafe_code)]
    // SAFETY: `_loopy_config` is LEN bytes of flash outside every section
    // of the image; every bit pattern is a valid `[u8; N]`.
    let b = unsafe { core::ptr::read_volatile(p) };
    (b, p as usize)
}

#[entry]
fn main() -> ! {
    let (Some(mut p), Some(cp)) = (pac::Peripherals::take(), cortex_m::Peripherals::take()) else {
        cortex_m::peripheral::SCB::sys_reset();
    };
    rtt_target::rtt_init_print!();
    let mut out = Console;
    let mut clocks = GenericClockController::with_external_32kosc(
        p.gclk,
        &mut p.pm,
        &mut p.sysctrl,
        &mut p.nvmctrl,
    );
    let clk: SysTickClock = systick::start(cp.SYST, CPU_HZ);
    let (bytes, addr) = config_block();
    let parsed = Block::parse(&bytes);
    let block = run::banner(
        &mut out,
        "cell-openrb150",
        env!("CARGO_PKG_VERSION"),
        CONFIG_ADDR,
        &parsed,
    );
    if addr != CONFIG_ADDR as usize {
        let _ = writeln!(
            out,
            "config block linked at {addr:#x}, not {CONFIG_ADDR:#x}"
        );
    }
    let b = block.board;

    let pins = Pins::new(p.port);
    // The DYNAMIXEL ports' power FET (off at reset), then time for the
    // servo to boot before the torque write.
    let mut dxl_power = pins.pa28.into_push_pull_output();
    let _ = dxl_power.set_high();
    let mut led = pins.pb08.into_push_pull_output();
    let _ = led.set_high();
    let light_pin = pins.pa02.into_alternate::<atsamd_hal::gpio::B>();

    let gclk0 = clocks.gclk0();
    let (Some(c2), Some(c3), Some(c5)) = (
        clocks.sercom2_core(&gclk0),
        clocks.sercom3_core(&gclk0),
        clocks.sercom5_core(&gclk0),
    ) else {
        let _ = writeln!(out, "sercom clocks: already taken");
        cortex_m::peripheral::SCB::sys_reset();
    };
    let baud = |b: u32| (b.Hz(), BaudMode::Fractional(Oversampling::Bits16));
    let (sb, sm) = baud(b.servo_baud);
    let servo = uart::Config::new(
        &p.pm,
        p.sercom2,
        uart::Pads::default().rx(pins.pa13).tx(pins.pa12),
        c2.freq(),
    )
    .baud(sb, sm)
    .enable();
    let (nb_, nm) = baud(b.neighbour_baud);
    let left = uart::Config::new(
        &p.pm,
        p.sercom5,
        uart::Pads::default().rx(pins.pb23).tx(pins.pb22),
        c5.freq(),
    )
    .baud(nb_, nm)
    .enable();
    let right = uart::Config::new(
        &p.pm,
        p.sercom3,
        uart::Pads::default().rx(pins.pa23).tx(pins.pa22),
        c3.freq(),
    )
    .baud(nb_, nm)
    .enable();

    #[allow(unsafe_code)]
    // SAFETY: priorities are set before the interrupts are unmasked.
    unsafe {
        let mut nvic = cp.NVIC;
        nvic.set_priority(Interrupt::SERCOM2, 0x00);
        nvic.set_priority(Interrupt::SERCOM3, 0x40);
        nvic.set_priority(Interrupt::SERCOM5, 0x40);
    }
    let servo = start(
        servo,
        0,
        &SERVO,
        Interrupt::SERCOM2,
        || NVIC::pend(Interrupt::SERCOM2),
        || txc(pac::Sercom2::ptr()),
    );
    let left = start(
        left,
        1,
        &LEFT,
        Interrupt::SERCOM5,
        || NVIC::pend(Interrupt::SERCOM5),
        || txc(pac::Sercom5::ptr()),
    );
    let right = start(
        right,
        2,
        &RIGHT,
        Interrupt::SERCOM3,
        || NVIC::pend(Interrupt::SERCOM3),
        || txc(pac::Sercom3::ptr()),
    );

    // WDT on GCLK3: the 32 kHz ultra-low-power oscillator / 32 = 1,024 Hz
    // (GCLK2's linear divider stops at 31, and the HAL panics above it);
    // 128 cycles = 125 ms.
    let mut watchdog = Watchdog::new(p.wdt);
    if let Some(g3) = clocks.configure_gclk_divider_and_source(
        ClockGenId::Gclk3,
        32,
        ClockSource::Osculp32k,
        false,
    ) {
        if clocks.wdt(&g3).is_some() {
            watchdog.start(WatchdogTimeout::Cycles128 as u8);
        }
    }

    let t0 = clk.now_us();
    while clk.now_us().saturating_sub(t0) < SERVO_BOOT_US {
        watchdog.feed();
    }
    // The port is an embedded-io Read + ReadReady + Write, as the Bus wants.
    let mut bus: Bus<Port, SysTickClock, NoPin, BUS_BUF> =
        Bus::with_pin(servo, clk, NoPin, run::bus_config(&block));
    let mut links = Links {
        left,
        right,
        clock_line: run::NoLine,
    };
    let mut board = OpenRb { watchdog };
    // GCLK0 (48 MHz) / 32 = 1.5 MHz, inside the ADC's 2.1 MHz.
    let adc = clocks.adc(&gclk0).and_then(|c| {
        AdcBuilder::new(Accumulation::single(AdcResolution::_12))
            .with_clock_cycles_per_sample(5)
            .with_clock_divider(Prescaler::Div32)
            .with_vref(Reference::Intvcc1)
            .enable(p.adc, &mut p.pm, &c)
            .ok()
    });
    let mut light = match adc {
        Some(adc) => Light::Adc(AdcLight {
            adc,
            pin: light_pin,
        }),
        None => {
            let _ = writeln!(out, "light: no ADC clock, reading dark");
            Light::Dark(Dark)
        }
    };
    let exit = run::run(
        &block, &mut links, &mut bus, &clk, &mut out, &mut board, &mut light,
    );
    let _ = writeln!(
        out,
        "stopped: {}",
        if exit == Exit::Done {
            "tick limit"
        } else {
            "error"
        }
    );
    // Stop feeding: the watchdog restarts the cell.
    loop {
        cortex_m::asm::wfi();
    }
}

/// Prints the panic over RTT and resets (the cell reboots and rejoins).
#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    cortex_m::interrupt::disable();
    rtt_target::rprintln!("cell-openrb150 panic: {}", info);
    cortex_m::peripheral::SCB::sys_reset()
}
