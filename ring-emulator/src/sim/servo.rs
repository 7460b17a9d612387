//! The virtual servo: a `hal_dynamixel::Device` with the XM430-W210 control
//! table on a simulated half-duplex UART, driven by the cell's own
//! `hal_dynamixel::Bus` and kept by `hal_dynamixel::supervisor` (the same
//! supervisor the board images and `loopy drive` run).
//!
//! The body mechanics, not the goal, set what the servo reports: present
//! position, velocity and current come from [`crate::body::Body`]. A servo held
//! at its torque limit long enough raises Overload in Hardware Error Status:
//! the alert bit is set on every later status packet and torque drops
//! (Overload is in Shutdown), until the supervisor REBOOTs it.
//!
//! Faults to inject: [`VirtualServo::raise_alert`] and
//! [`VirtualServo::set_silent`].

use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicU64;
use std::sync::Arc;

use hal_dynamixel::bus::NoPin;
use hal_dynamixel::supervisor::{
    Event, ServoSettings, ServoSupervisor, SupervisorConfig, SupervisorStats,
};
use hal_dynamixel::table::XM430_W210;
use hal_dynamixel::{
    Bus, BusConfig, BusError, Device, DeviceBus, HardwareErrors, SimClock, SimPort,
};

/// Bus buffer size: the largest packet a cell sends or reads is tiny.
const BUS_BUF: usize = 64;

/// Ticks between the cell's Hardware Error Status polls: 100 ms at 1 ms
/// ticks. An XM430 turns its torque off by itself at once; the poll only
/// decides how soon the cell reboots it, and each poll costs the emulator
/// a simulated READ and its status (about 1 us of host time per servo).
pub(crate) const POLL_EVERY: u32 = 100;

/// XM430-W210 torque constant near stall, Nm per A (3.0 Nm at 2.3 A, 12 V).
pub(crate) const TORQUE_PER_AMP: f64 = 1.3;
/// Present Current unit of the X series, A.
pub(crate) const CURRENT_UNIT_A: f64 = 0.002_69;
/// Present Velocity unit of the X series, rad/s (0.229 rpm); also the
/// Profile Velocity unit.
pub const VELOCITY_UNIT_RAD_S: f64 = 0.229 * std::f64::consts::TAU / 60.0;

/// Writes what the body did to a joint into its servo's control table:
/// present position, velocity, current (from the joint torque) and Moving.
pub(crate) fn write_present(d: &mut Device, theta: f64, velocity: f64, torque: f64) {
    d.set_present_position(rad_to_ticks_f64(theta));
    d.set_present_velocity((velocity / VELOCITY_UNIT_RAD_S).round() as i32);
    let units = (torque / TORQUE_PER_AMP / CURRENT_UNIT_A)
        .round()
        .clamp(-32768.0, 32767.0);
    d.set_present_current(units as i16);
    d.set_moving(velocity.abs() > VELOCITY_UNIT_RAD_S);
}

/// Time of one servo's line in microseconds, shared by its port and its
/// bus's clock; atomic so that a servo may tick on any thread of the
/// fidelity engine (only its own node ever touches it).
type LineTime = Arc<AtomicU64>;

/// One half-duplex line with one virtual servo on it.
type ServoPort = SimPort<'static, 1, LineTime>;

/// A cell's servo: the bus the cell drives, its supervisor and the device
/// behind it.
#[derive(Debug)]
pub struct VirtualServo {
    bus: Bus<ServoPort, SimClock<'static, LineTime>, NoPin, BUS_BUF>,
    keeper: ServoSupervisor,
    events: Vec<(u64, Event)>,
    saturated_for_s: f64,
    overload_after_s: f64,
    errors: BusErrors,
}

impl VirtualServo {
    /// An XM430-W210 with `id`, reached at `baud`, brought up as the cell
    /// firmware does: ping, model check, Status Return Level 1 (goal writes
    /// are not answered: that keeps a 2 kHz goal stream inside a tick on a
    /// 4 Mbaud line), position mode.
    pub fn new(id: u8, baud: u32, overload_after_s: f64) -> Result<Self, BusError> {
        let mut devices = DeviceBus::new();
        let _ = devices.push(Device::new(id, &XM430_W210));
        let port = ServoPort::new(devices, LineTime::default(), baud);
        let clock = port.clock();
        let settings = ServoSettings::position_mode(1);
        let cfg = BusConfig {
            baud,
            // The device's factory return delay; the cell does not change it.
            return_delay_us: 500,
            status_return_level: settings.status_return_level,
            margin_us: 200,
        };
        let mut servo = VirtualServo {
            bus: Bus::with_pin(port, clock, NoPin, cfg),
            keeper: ServoSupervisor::new(
                id,
                SupervisorConfig {
                    poll_every: POLL_EVERY,
                    ..SupervisorConfig::new(&XM430_W210, settings)
                },
            ),
            events: Vec::new(),
            saturated_for_s: 0.0,
            overload_after_s,
            errors: BusErrors::default(),
        };
        servo.keeper.bring_up(&mut servo.bus, None, false)?;
        Ok(servo)
    }

    /// One tick of the cell's servo keeping at time `now_us` of this
    /// servo's bus: alert polls and recovery as due, then torque (if it
    /// changed) and the goal (if it changed), as real packets. The goal
    /// reaches the device within this call.
    pub fn command(&mut self, now_us: u64, goal_ticks: u32, torque_on: bool) {
        self.keep(now_us, Some(goal_ticks as i32), torque_on);
    }

    /// The same keeping, with the goal left to whoever else drives the
    /// servo (a QEMU cell's firmware).
    pub fn set_torque(&mut self, now_us: u64, torque_on: bool) {
        self.keep(now_us, None, torque_on);
    }

    fn keep(&mut self, now_us: u64, goal: Option<i32>, torque_on: bool) {
        self.bus.clock().catch_up(now_us);
        let errors = &mut self.errors;
        let event = self
            .keeper
            .tick(&mut self.bus, goal, torque_on, &mut |e| errors.count(&e));
        if let Some(e) = event {
            self.events.push((now_us, e));
        }
    }

    /// Fault injection: the servo detects `errors` (e.g.
    /// [`HardwareErrors::OVERLOAD`]): they are set in its Hardware Error
    /// Status, the alert bit goes on every status packet, and a bit in
    /// Shutdown (overload, overheating, electrical shock by default)
    /// switches torque off until a REBOOT, as on an XM430.
    pub fn raise_alert(&mut self, errors: HardwareErrors) {
        self.device_mut().raise_hardware_error(errors);
    }

    /// Fault injection: the servo hears nothing and answers nothing while
    /// `silent` (an unplugged cable); it keeps its state.
    pub fn set_silent(&mut self, silent: bool) {
        self.device_mut().set_silent(silent);
    }

    /// What the supervisor has done: alerts seen, reboots sent, bring-ups,
    /// the last Hardware Error Status.
    pub fn keeping(&self) -> SupervisorStats {
        self.keeper.stats()
    }

    /// What happened to the servo, with the tick time (us) it happened at.
    pub fn events(&self) -> &[(u64, Event)] {
        &self.events
    }

    /// Bytes another master put on this servo's bus (a QEMU cell's
    /// packets), handed to the device as they came off the wire. The device
    /// is at Status Return Level 1, so writes get no answer; any answer
    /// would go to that master and is dropped here.
    pub(crate) fn deliver_packet(&mut self, bytes: &[u8]) {
        self.bus.port_mut().overhear(bytes);
    }

    /// The device as the simulation sees it.
    pub fn device(&self) -> &Device {
        &self.bus.port().devices().devices()[0]
    }

    fn device_mut(&mut self) -> &mut Device {
        &mut self.bus.port_mut().devices_mut().devices_mut()[0]
    }

    /// Goal in radians from straight and whether torque is on, as the device
    /// holds them (what actually reached the servo).
    pub fn goal(&self) -> (f64, bool) {
        let d = self.device();
        (ticks_to_rad_f64(d.goal_position()), d.torque_enabled())
    }

    /// Writes what the body did into the control table.
    pub fn report(&mut self, theta: f64, velocity: f64, torque: f64, saturated: bool, dt: f64) {
        self.saturated_for_s = if saturated {
            self.saturated_for_s + dt
        } else {
            0.0
        };
        let overload = self.saturated_for_s >= self.overload_after_s;
        let d = self.device_mut();
        write_present(d, theta, velocity, torque);
        if overload {
            // The overload integrator starts again after the shutdown.
            self.saturated_for_s = 0.0;
            self.raise_alert(HardwareErrors::OVERLOAD);
        }
    }

    /// Bus operations that failed, by kind.
    pub fn errors(&self) -> BusErrors {
        self.errors
    }

    /// Bytes sent to and received from the servo.
    pub(crate) fn traffic(&self) -> (u64, u64) {
        self.bus.port().traffic()
    }
}

/// Dynamixel ticks to radians from straight (2048).
pub(crate) fn ticks_to_rad_f64(ticks: i32) -> f64 {
    f64::from(ticks - 2048) * std::f64::consts::TAU / 4096.0
}

/// Radians from straight to Dynamixel ticks.
pub(crate) fn rad_to_ticks_f64(theta: f64) -> i32 {
    2048 + (theta * 4096.0 / std::f64::consts::TAU).round() as i32
}

/// Error counters of the servo buses, by kind (event counts).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct BusErrors {
    /// Replies that did not come in time.
    pub timeouts: u64,
    /// Replies with a bad CRC.
    pub crc: u64,
    /// Other undecodable replies (header, length).
    pub framing: u64,
    /// Status packets with an error number, or the wrong data length.
    pub status: u64,
    /// Transport (I/O) errors.
    pub io: u64,
    /// Anything else.
    pub other: u64,
}

impl BusErrors {
    /// Counts one failed bus operation by its kind.
    pub fn count(&mut self, e: &hal_dynamixel::BusError) {
        use hal_dynamixel::{BusError, DecodeError};
        match e {
            BusError::Timeout => self.timeouts += 1,
            BusError::Decode(DecodeError::Crc { .. }) => self.crc += 1,
            BusError::Decode(_) => self.framing += 1,
            BusError::Status { .. } | BusError::WrongLength => self.status += 1,
            BusError::Io(_) | BusError::Closed => self.io += 1,
            _ => self.other += 1,
        }
    }

    /// All errors.
    pub fn total(&self) -> u64 {
        self.timeouts + self.crc + self.framing + self.status + self.io + self.other
    }

    /// Whether there were none.
    pub(crate) fn is_zero(&self) -> bool {
        self.total() == 0
    }
}

impl std::ops::AddAssign for BusErrors {
    fn add_assign(&mut self, o: BusErrors) {
        self.timeouts += o.timeouts;
        self.crc += o.crc;
        self.framing += o.framing;
        self.status += o.status;
        self.io += o.io;
        self.other += o.other;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn goals_reach_the_device_as_packets() {
        let mut s = VirtualServo::new(7, 4_000_000, 1.0).unwrap();
        assert_eq!(s.device().status_return_level(), 1);
        s.command(1_000, 2100, true);
        assert_eq!(s.device().goal_position(), 2100);
        assert!(s.device().torque_enabled());
        let (goal, on) = s.goal();
        assert!((goal - 52.0 * std::f64::consts::TAU / 4096.0).abs() < 1e-12);
        assert!(on);
        let (to, _from) = s.traffic();
        // Bring-up: ping 10, Status Return Level 13, READ Operating Mode 14,
        // torque off 13; then torque on 13 and the goal 16 bytes.
        assert_eq!(to, 10 + 13 + 14 + 13 + 13 + 16);
        // An unchanged goal sends nothing until the Hardware Error Status
        // poll is due (READ of 14 bytes every POLL_EVERY ticks).
        s.command(2_000, 2100, true);
        assert_eq!(s.traffic().0, to);
        for t in 3..=u64::from(POLL_EVERY) {
            s.command(t * 1_000, 2100, true);
        }
        assert_eq!(s.traffic().0, to + 14);
        assert!(s.errors().is_zero());
        assert!(
            s.events().is_empty(),
            "the bring-up in new() is no tick event"
        );
    }

    /// Ticks of 1 ms from `from` on until the servo has torque again.
    fn ticks_to_recover(s: &mut VirtualServo, from: u64) -> u64 {
        (from..from + 1_000)
            .find(|&t| {
                s.command(t * 1_000, 2100, true);
                s.device().torque_enabled()
            })
            .map(|t| t - from + 1)
            .expect("recovered within a second")
    }

    #[test]
    fn an_overload_alert_is_rebooted_away_and_torque_comes_back() {
        let mut s = VirtualServo::new(4, 4_000_000, 1.0).unwrap();
        for t in 1..=5 {
            s.command(t * 1_000, 2100, true);
        }
        s.raise_alert(HardwareErrors::OVERLOAD);
        assert!(!s.device().torque_enabled(), "Shutdown drops torque");
        let ticks = ticks_to_recover(&mut s, 6);
        // Seen at the next poll (<= POLL_EVERY ticks), REBOOT the tick
        // after, up after the 2 ms boot wait.
        assert!(ticks <= u64::from(POLL_EVERY) + 1 + 3, "{ticks} ticks");
        let kinds: Vec<Event> = s.events().iter().map(|e| e.1).collect();
        assert_eq!(
            kinds,
            [
                Event::Alert(HardwareErrors::OVERLOAD),
                Event::Rebooting,
                Event::Up
            ]
        );
        let k = s.keeping();
        assert_eq!((k.alerts, k.reboots, k.bring_ups), (1, 1, 2));
        assert_eq!(k.last_hardware_errors, HardwareErrors::OVERLOAD);
        assert_eq!(s.device().goal_position(), 2100);
        assert_eq!(s.device().status_return_level(), 1);
        assert!(s.errors().is_zero(), "an alert is no bus error");
    }

    #[test]
    fn a_silent_servo_is_found_again_with_its_settings() {
        let mut s = VirtualServo::new(2, 4_000_000, 1.0).unwrap();
        s.command(1_000, 2100, true);
        s.set_silent(true);
        // Lost after three unanswered polls.
        let back = 2 + 4 * u64::from(POLL_EVERY);
        for t in 2..back {
            s.command(t * 1_000, 2000 + t as u32 % 100, true);
        }
        assert_eq!(s.device().goal_position(), 2100, "it heard nothing");
        s.set_silent(false);
        for t in back..back + 2_000 {
            s.command(t * 1_000, 2300, true);
        }
        assert_eq!(s.device().goal_position(), 2300);
        let kinds: Vec<Event> = s.events().iter().map(|e| e.1).collect();
        assert_eq!(kinds, [Event::Lost, Event::Up]);
        assert!(s.errors().timeouts >= 3);
    }

    #[test]
    fn present_values_come_from_the_body() {
        let mut s = VirtualServo::new(1, 4_000_000, 0.5).unwrap();
        s.report(0.1, 1.0, 0.65, false, 0.01);
        let d = s.device();
        assert_eq!(d.present_position(), rad_to_ticks_f64(0.1));
        assert!(d.hardware_errors().is_empty());
        for _ in 0..60 {
            s.report(0.1, 0.0, 1.5, true, 0.01);
        }
        assert!(s
            .device()
            .hardware_errors()
            .contains(HardwareErrors::OVERLOAD));
    }

    #[test]
    fn tick_conversions_round_trip() {
        for t in [0, 1000, 2048, 3000, 4095] {
            assert_eq!(rad_to_ticks_f64(ticks_to_rad_f64(t)), t);
        }
    }
}
