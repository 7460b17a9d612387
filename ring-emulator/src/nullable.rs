//! Serde for an `f64` that is written as `null` when not finite and read
//! back as NaN (an omega that could not be measured, a fault the ring did
//! not recover from): JSON has no NaN.

use serde::{Deserialize, Deserializer, Serializer};

/// Writes `v`, or `null` when it is not finite.
pub(crate) fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    if v.is_finite() {
        s.serialize_f64(*v)
    } else {
        s.serialize_none()
    }
}

/// Reads a number, or NaN for `null`.
pub(crate) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}
