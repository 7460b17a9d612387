//! Joint angle from the morphogens and the Dynamixel goal position.
//!
//! theta = q_pas + q_act (equation M2ang), in radians, the exterior (turning)
//! angle with positive meaning counter-clockwise. A servo at 2048 ticks is a
//! straight joint; 4096 ticks make one revolution; positive theta gives more
//! than 2048 ticks.

use core::f32::consts::PI;

/// Ticks of a straight joint.
pub const CENTER_TICKS: u32 = 2048;
/// Ticks per revolution.
pub const TICKS_PER_REV: u32 = 4096;

/// The range a joint may be commanded to, in radians from straight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Smallest angle (most clockwise), rad.
    pub min_rad: f32,
    /// Largest angle (most counter-clockwise), rad.
    pub max_rad: f32,
}

impl Default for JointLimits {
    /// +-2 rad (about 115 degrees): well inside the servo's range and wider
    /// than any joint angle the calibrated presets reach.
    fn default() -> Self {
        JointLimits {
            min_rad: -2.0,
            max_rad: 2.0,
        }
    }
}

/// A goal for one joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AngleCommand {
    /// The angle commanded, rad, after clamping to the limits.
    pub theta: f32,
    /// The Dynamixel goal position.
    pub ticks: u32,
    /// True when the requested angle was outside the limits (or not finite)
    /// and was clamped.
    pub clamped: bool,
}

/// theta = q_pas + q_act, rad, positive counter-clockwise.
pub fn joint_angle(m: crate::model::Morphogens) -> f32 {
    m.pas + m.act
}

/// The goal position for `theta`, clamped to `limits` (and to the servo's
/// 0..=4095 ticks). A non-finite theta commands straight, flagged clamped.
pub fn command(theta: f32, limits: &JointLimits) -> AngleCommand {
    let (mut t, mut clamped) = if theta.is_finite() {
        (theta, false)
    } else {
        (0.0, true)
    };
    if t > limits.max_rad {
        t = limits.max_rad;
        clamped = true;
    }
    if t < limits.min_rad {
        t = limits.min_rad;
        clamped = true;
    }
    let x = CENTER_TICKS as f32 + t * (TICKS_PER_REV as f32 / (2.0 * PI));
    // Round half up without libm; the servo range is 0..=4095.
    let r = x + 0.5;
    let ticks = if r <= 0.0 {
        clamped = true;
        0
    } else if r >= TICKS_PER_REV as f32 {
        clamped = true;
        TICKS_PER_REV - 1
    } else {
        r as u32
    };
    AngleCommand {
        theta: t,
        ticks,
        clamped,
    }
}

/// The joint angle of a position in ticks, rad.
pub fn ticks_to_rad(ticks: u32) -> f32 {
    (ticks as f32 - CENTER_TICKS as f32) * (2.0 * PI / TICKS_PER_REV as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_and_signs() {
        let l = JointLimits::default();
        assert_eq!(command(0.0, &l).ticks, 2048);
        assert_eq!(command(PI / 2.0, &l).ticks, 3072);
        assert_eq!(command(-PI / 2.0, &l).ticks, 1024);
        assert!(command(0.1, &l).ticks > 2048);
        assert!(!command(0.1, &l).clamped);
        assert_eq!(ticks_to_rad(3072), PI / 2.0);
    }

    #[test]
    fn clamps_are_flagged() {
        let l = JointLimits {
            min_rad: -1.0,
            max_rad: 0.5,
        };
        let c = command(3.0, &l);
        assert!(c.clamped);
        assert_eq!(c.theta, 0.5);
        let c = command(-7.0, &l);
        assert!(c.clamped && c.theta == -1.0);
        assert!(c.ticks < 2048);
        let c = command(f32::NAN, &l);
        assert!(c.clamped && c.ticks == 2048);
        // Limits wider than the servo: clamped to its range, never wrapped.
        let wide = JointLimits {
            min_rad: -10.0,
            max_rad: 10.0,
        };
        assert_eq!(command(4.0, &wide).ticks, 4095);
        assert!(command(4.0, &wide).clamped);
        assert_eq!(command(-4.0, &wide).ticks, 0);
    }
}
