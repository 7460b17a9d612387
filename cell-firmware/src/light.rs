//! The cell's light reading: one scalar from its own sensor, the light at
//! its position as a photodiode on the cell reads it, as a fraction of the
//! sensor's full scale. The chemistry takes it as the source term
//! `k_light I` of the activator's production (see [`crate::model`] and the
//! crate README's "Light").
//!
//! A board reads it through [`LightSensor`] (an ADC channel); the host
//! emulator gives each emulated cell its reading with
//! [`crate::Cell::set_light`].

use core::fmt;

use crate::bound::{Bound, Num};

/// Largest reading: the sensor's full scale. A photodiode clips there.
pub const READING_MAX: f32 = 1.0;

/// The values a reading may take: 0 (dark) to full scale.
pub const READING: Bound<f32> = Bound::closed(0.0, READING_MAX);

/// One light sensor on one cell.
pub trait LightSensor {
    /// The light now, as a fraction of full scale inside [`READING`].
    fn read(&mut self) -> f32;
}

/// A cell without a sensor reads 0.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Dark;

impl LightSensor for Dark {
    fn read(&mut self) -> f32 {
        0.0
    }
}

/// A reading outside [`READING`] (or not a number).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReadingError {
    /// The value given.
    pub value: f32,
}

impl fmt::Display for ReadingError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "a light reading must be {READING} (a fraction of the sensor's full scale), got {}",
            Num(self.value)
        )
    }
}

impl core::error::Error for ReadingError {}

/// `Ok(value)` if `value` is a reading inside [`READING`].
pub fn check(value: f32) -> Result<f32, ReadingError> {
    if READING.contains(value) {
        Ok(value)
    } else {
        Err(ReadingError { value })
    }
}

/// The full-scale fraction of a `bits`-bit ADC count, clipped at full
/// scale: the boards' [`LightSensor`]s share it.
pub fn from_adc(count: u16, bits: u32) -> f32 {
    let full = ((1u32 << bits.min(16)) - 1) as f32;
    (f32::from(count) / full).min(READING_MAX)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn readings_are_checked_against_their_bound() {
        assert_eq!(check(0.0), Ok(0.0));
        assert_eq!(check(1.0), Ok(1.0));
        for bad in [-0.1, 1.01, f32::NAN, f32::INFINITY] {
            let e = check(bad).unwrap_err();
            assert!(e.to_string().contains("from 0 to 1"), "{e}");
        }
        assert_eq!(Dark.read(), 0.0);
    }

    #[test]
    fn adc_counts_map_to_full_scale() {
        assert_eq!(from_adc(0, 12), 0.0);
        assert_eq!(from_adc(4095, 12), 1.0);
        assert_eq!(from_adc(u16::MAX, 12), 1.0);
        assert!((from_adc(2048, 12) - 0.5).abs() < 1e-3);
    }
}
