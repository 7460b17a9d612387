//! How a summary is printed: the same lines for `run`, `drive` and
//! `analyze`.

use std::fmt;

use crate::output::summary::MODE_RECORDING;
use crate::output::Summary;

/// The measured figures of a summary, one per line.
pub(crate) struct Figures<'a>(pub &'a Summary);

impl fmt::Display for Figures<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = self.0;
        writeln!(f, "lobes              {}", s.lobes)?;
        write!(f, "omega_mc           {:+.4} rad/s", s.omega_mc)?;
        // A recording's theory values are unknown unless v and s are given.
        if s.omega_mc_analytic.is_finite() {
            write!(
                f,
                " (discrete theory {:+.4}, paper's continuum {:+.4})",
                s.omega_mc_discrete, s.omega_mc_analytic
            )?;
        }
        writeln!(f)?;
        writeln!(f, "omega_me           {:+.4} rad/s", s.omega_me)?;
        writeln!(f, "omega_ce           {:+.4} rad/s", s.omega_ce)?;
        write!(f, "turning distance   {:.4}", s.turning_distance)?;
        if s.mode == MODE_RECORDING {
            // Nothing was commanded or simulated: no closure, speed or links.
            return Ok(());
        }
        writeln!(f)?;
        writeln!(
            f,
            "closure offset     {:.4} rad per joint",
            s.closure_offset_rad
        )?;
        if s.real_time_factor >= 10.0 {
            writeln!(f, "real-time factor   {:.0}x", s.real_time_factor)?;
        } else {
            writeln!(f, "real-time factor   {:.2}x", s.real_time_factor)?;
        }
        if let Some(c) = &s.chemistry {
            writeln!(
                f,
                "chemistry          advanced on {:.2} % of cell-ticks, {} self-resets, {} forced steps",
                100.0 * c.advanced_share,
                c.self_resets,
                c.forced_steps
            )?;
        }
        let e = &s.link_errors;
        write!(
            f,
            "link errors        crc {}, framing {}, bad values {}, dropped bytes {}, timeouts {}; repaired {}",
            e.crc, e.framing, e.bad_values, e.dropped_bytes, e.timeouts, e.corrected
        )?;
        for o in &s.faults {
            let back = if o.recovered_after_s.is_finite() {
                format!("back {:.2} s after it ended", o.recovered_after_s)
            } else {
                "not back by the end".to_string()
            };
            write!(
                f,
                "\nfault              {}: {} steps lost, {back}",
                o.fault, o.steps_lost
            )?;
        }
        if !s.servo_bus.is_zero() {
            let b = &s.servo_bus;
            write!(
                f,
                "\nservo bus errors   timeouts {}, crc {}, framing {}, status {}, io {}, other {}",
                b.timeouts, b.crc, b.framing, b.status, b.io, b.other
            )?;
        }
        Ok(())
    }
}
