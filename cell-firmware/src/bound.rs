//! The one bound type: the values a number may take, for every number the
//! project checks (chemistry parameters, body fields, command-line flags,
//! recordings), and the phrase every message uses for it.

use core::fmt;

/// The values one number may take: `min..=max`, `min` itself excluded when
/// `min_open`, only whole numbers when `whole`. NaN and infinities are
/// never inside.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bound<T> {
    /// Smallest value.
    pub min: T,
    /// Whether `min` itself is excluded (`value > min`).
    pub min_open: bool,
    /// Largest value (an infinity: any finite value).
    pub max: T,
    /// Whether only whole numbers are allowed.
    pub whole: bool,
}

/// A number type a [`Bound`] can hold.
pub trait BoundValue: Copy + PartialOrd {
    /// Whether the value is finite (integers always are).
    fn finite(self) -> bool;
    /// Whether the value is a whole number (integers always are).
    fn is_whole(self) -> bool;
    /// Writes the value as messages print it.
    fn write(self, f: &mut fmt::Formatter<'_>) -> fmt::Result;
    /// Writes the value of a whole-number bound: in digits, as it is typed
    /// (`16777215`, not `1.6777215e7`).
    fn write_whole(self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.write(f)
    }
}

impl<T> Bound<T> {
    /// `min <= value <= max`.
    pub const fn closed(min: T, max: T) -> Bound<T> {
        Bound {
            min,
            min_open: false,
            max,
            whole: false,
        }
    }

    /// `min < value <= max`.
    pub const fn above(min: T, max: T) -> Bound<T> {
        Bound {
            min,
            min_open: true,
            max,
            whole: false,
        }
    }

    /// A whole number from `min` to `max`.
    pub const fn whole(min: T, max: T) -> Bound<T> {
        Bound {
            min,
            min_open: false,
            max,
            whole: true,
        }
    }
}

impl<T: BoundValue> Bound<T> {
    /// Whether `value` is allowed (never for NaN or an infinity).
    pub fn contains(&self, value: T) -> bool {
        let above = if self.min_open {
            value > self.min
        } else {
            value >= self.min
        };
        value.finite() && above && value <= self.max && (!self.whole || value.is_whole())
    }
}

macro_rules! float_bounds {
    ($($t:ty),*) => {$(
        impl Bound<$t> {
            /// `value > 0`, finite.
            pub const POSITIVE: Bound<$t> = Bound::above(0.0, <$t>::INFINITY);
            /// Any finite number.
            pub const FINITE: Bound<$t> = Bound::closed(<$t>::NEG_INFINITY, <$t>::INFINITY);
            /// `0 < value <= max`.
            pub const fn positive_to(max: $t) -> Bound<$t> {
                Bound::above(0.0, max)
            }
        }

        impl BoundValue for $t {
            fn finite(self) -> bool {
                self.is_finite()
            }
            fn is_whole(self) -> bool {
                // Past 2^52 every f64 (2^23 every f32) is whole; below it
                // truncation toward zero is exact.
                self.is_finite() && (self.abs() >= 4.5e15 || self == (self as i64) as $t)
            }
            fn write(self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                fmt::Display::fmt(&Num(self), f)
            }
            fn write_whole(self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                if self.is_whole() && self.abs() < 4.5e15 {
                    write!(f, "{}", self as i64)
                } else {
                    self.write(f)
                }
            }
        }
    )*};
}
float_bounds!(f32, f64);

macro_rules! int_bounds {
    ($($t:ty),*) => {$(
        impl BoundValue for $t {
            fn finite(self) -> bool {
                true
            }
            fn is_whole(self) -> bool {
                true
            }
            fn write(self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "{self}")
            }
        }
    )*};
}
int_bounds!(u8, u16, u32, u64, usize, i32, i64, i128);

impl<T: BoundValue> fmt::Display for Bound<T> {
    /// E.g. "a whole number from 3 to 253", "a finite number > 0",
    /// "a number from 0 to 1", "a finite number".
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let kind = if self.whole {
            "a whole number"
        } else {
            "a number"
        };
        let (min, max) = (Shown(self.min, self.whole), Shown(self.max, self.whole));
        match (self.min_open, self.max.finite(), self.min.finite()) {
            (_, false, false) => write!(f, "a finite number"),
            (false, true, _) => write!(f, "{kind} from {min} to {max}"),
            (true, true, _) => write!(f, "{kind} > {min} and <= {max}"),
            (false, false, true) => write!(f, "a finite number >= {min}"),
            (true, false, true) => write!(f, "a finite number > {min}"),
        }
    }
}

/// A bound's value as [`BoundValue::write`] (or, in a whole-number
/// bound, [`BoundValue::write_whole`]) prints it.
struct Shown<T>(T, bool);

impl<T: BoundValue> fmt::Display for Shown<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.1 {
            self.0.write_whole(f)
        } else {
            self.0.write(f)
        }
    }
}

/// A number as messages print it: plain in 1e-4..1e6, else with an
/// exponent (`1e30`, not thirty-one digits).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Num<T>(pub T);

macro_rules! num_display {
    ($($t:ty),*) => {$(
        impl fmt::Display for Num<$t> {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                let x = self.0;
                let a = if x < 0.0 { -x } else { x };
                if x == 0.0 || !x.is_finite() || (1e-4..1e6).contains(&a) {
                    write!(f, "{x}")
                } else {
                    write!(f, "{x:e}")
                }
            }
        }
    )*};
}
num_display!(f32, f64);

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::string::ToString;

    #[test]
    fn phrases() {
        assert_eq!(
            Bound::<f32>::whole(3.0, 253.0).to_string(),
            "a whole number from 3 to 253"
        );
        assert_eq!(
            Bound::<i128>::whole(0, u64::MAX as i128).to_string(),
            "a whole number from 0 to 18446744073709551615"
        );
        assert_eq!(Bound::<f64>::POSITIVE.to_string(), "a finite number > 0");
        assert_eq!(Bound::<f64>::FINITE.to_string(), "a finite number");
        assert_eq!(
            Bound::closed(0.0f32, 1.0).to_string(),
            "a number from 0 to 1"
        );
        assert_eq!(
            Bound::<f64>::positive_to(1e6).to_string(),
            "a number > 0 and <= 1e6"
        );
        assert_eq!(
            Bound::closed(1e-6f32, f32::INFINITY).to_string(),
            "a finite number >= 1e-6"
        );
    }

    #[test]
    fn membership() {
        let b = Bound::<f64>::positive_to(10.0);
        assert!(!b.contains(0.0) && b.contains(1e-300) && b.contains(10.0));
        assert!(!b.contains(f64::NAN) && !b.contains(10.000001));
        let w = Bound::<f32>::whole(3.0, 253.0);
        assert!(w.contains(3.0) && !w.contains(3.5) && !w.contains(254.0));
        assert!(!Bound::<f64>::FINITE.contains(f64::INFINITY));
        assert!(Bound::<f64>::whole(0.0, 1e300).contains(1e20));
        assert!(Bound::<i128>::whole(-1, 1).contains(-1));
    }
}
