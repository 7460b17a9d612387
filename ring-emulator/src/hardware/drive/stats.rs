//! The statistics of the control loop, as written to `hardware.json`.

use std::collections::BTreeMap;

use serde::Serialize;

use hal_dynamixel::supervisor::Event;

use super::port::PortCycle;
use crate::output::{BusErrors, ServoAlerts};

/// Statistics of the control loop, as written to `hardware.json`.
#[derive(Clone, Debug, Default, Serialize)]
pub struct DriveStats {
    /// Serial ports used.
    pub ports: Vec<String>,
    /// Servo IDs found on each port.
    pub ids_per_port: Vec<Vec<u8>>,
    /// With `--cells-per-bus`: the cell of ID 0 on each port (bus k's
    /// IDs 0.. are the cells from its entry on). Omitted on one ID space,
    /// where the ID is the cell.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub first_cell_per_port: Vec<usize>,
    /// Control cycles run (after the ramp).
    pub cycles: u64,
    /// Wall time of the bus part of a cycle (writes and reads), ms.
    pub cycle_ms_mean: f64,
    /// Median of the same.
    pub cycle_ms_p50: f64,
    /// 99th percentile of the same.
    pub cycle_ms_p99: f64,
    /// Largest.
    pub cycle_ms_max: f64,
    /// Wall seconds of the run (after the ramp).
    pub wall_s: f64,
    /// Robot seconds driven (after the ramp).
    pub robot_s: f64,
    /// Present-position readings that failed, by kind.
    pub errors: BusErrors,
    /// Readings that failed, per servo by its cell (on one ID space, its ID).
    pub errors_per_id: BTreeMap<u16, u64>,
    /// Repeated reads of servos that did not answer.
    pub retries: u64,
    /// Readings that succeeded on a retry.
    pub retry_successes: u64,
    /// Cycles in which at least one reading was missing (the last good
    /// value was used).
    pub cycles_with_missing: u64,
    /// Cycles in which no servo at all answered.
    pub cycles_all_missing: u64,
    /// Robot time of the last cycle with a missing reading.
    pub last_missing_s: Option<f64>,
    /// Goal SYNC_WRITEs that failed to go out.
    pub write_errors: u64,
    /// Reads used: "fast" or "sync" (after any fallback).
    pub read_mode: String,
    /// Whether FAST_SYNC_READ failed and SYNC_READ was used instead.
    pub fast_read_fallback: bool,
    /// Switches from fast to sync reads during the run (per port).
    pub fallbacks: u64,
    /// Switches back to fast reads (every servo answered a fast probe).
    pub back_to_fast: u64,
    /// Goals clamped by the joint limits (servo-cycles).
    pub clamped_goals: u64,
    /// Servos whose torque was turned off (`--fail`).
    pub failed_servos: Vec<u16>,
    /// Whether the run was stopped early (Ctrl-C).
    pub interrupted: bool,
    /// Scheduled changes applied: (robot second, what).
    pub applied_steps: Vec<(f64, String)>,
    /// What was done at the stop: "hold" or "torque-off".
    pub on_stop: String,
    /// Servos whose Torque Enable did not read back 0 after the
    /// torque-off at the stop (three attempts). Omitted when empty.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub torque_off_unconfirmed: Vec<u16>,
    /// Return Delay Time the servos report, us (per port).
    pub return_delay_us: Vec<u32>,
    /// Hardware alerts per servo by its cell (on one ID space, its ID),
    /// apart from `errors` (an alert is no bus error). Omitted when no servo
    /// raised one.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub servo_alerts: BTreeMap<u16, ServoAlerts>,
}

/// Counts and shows (on stderr, always: an alert is worth seeing) what the
/// servos' supervisors reported in a cycle.
pub(super) fn note_events(stats: &mut DriveStats, cycle: &[PortCycle]) {
    for (id, e) in cycle.iter().flat_map(|c| &c.events) {
        if let Some(line) = describe(*id, e) {
            eprintln!("{line}");
        }
        stats.servo_alerts.entry(*id).or_default().count(e);
    }
    stats.servo_alerts.retain(|_, a| a.alerts > 0);
}

/// One line on a supervisor's event, e.g. `servo 7: hardware alert:
/// overload (Hardware Error Status 0x20): rebooting it`; the servo by its
/// cell (on one ID space, its ID).
pub fn describe(id: u16, e: &Event) -> Option<String> {
    Some(match e {
        Event::Alert(bits) => format!(
            "servo {id}: hardware alert: {bits} (Hardware Error Status {:#04x}): rebooting it",
            bits.bits()
        ),
        Event::Rebooting => format!("servo {id}: REBOOT sent"),
        Event::Up => format!("servo {id}: up again, settings and torque restored"),
        Event::Lost => format!("servo {id}: stopped answering"),
        Event::NoAnswer => format!("servo {id}: no answer; retrying with back-off"),
        Event::WrongModel(m) => format!("servo {id}: answers as model {m}, not an XM430-W210"),
    })
}

impl DriveStats {
    /// Fills in the cycle-time figures from every cycle's bus time (ms).
    pub(crate) fn set_cycle_times(&mut self, cycle_ms: &[f64]) {
        let mut sorted = cycle_ms.to_vec();
        sorted.sort_by(|a, b| a.total_cmp(b));
        self.cycle_ms_mean = crate::measure::recorder::mean_or_nan(cycle_ms);
        self.cycle_ms_p50 = percentile(&sorted, 0.5);
        self.cycle_ms_p99 = percentile(&sorted, 0.99);
        self.cycle_ms_max = sorted.last().copied().unwrap_or(f64::NAN);
    }
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}
