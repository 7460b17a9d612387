//! The machinery that turns the parameter table ([`super::table`]) into
//! the struct [`Params`](super::Params), its key list, its bounds and its
//! accessors by name.

use super::ParamError;
use crate::bound::Bound;

/// One parameter's bound.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limit {
    /// The parameter's paper name.
    pub key: &'static str,
    /// The values it may take.
    pub bound: Bound<f32>,
}

impl Limit {
    /// `Ok` if `value` is inside the bound, else the error naming it.
    pub fn check(&self, value: f32) -> Result<(), ParamError> {
        if self.bound.contains(value) {
            Ok(())
        } else {
            Err(ParamError::OutOfRange {
                key: self.key,
                value,
                bound: self.bound,
            })
        }
    }
}

/// How a parameter's field holds the `f32` that `get` and `set` exchange.
pub(super) trait FieldValue: Copy {
    /// Whether the field holds every finite `f32` as given. If not (a
    /// whole number), `set` checks the bound before it stores the value.
    const HOLDS_ANY_FINITE: bool;
    /// The value as stored; `value` is inside the bound when
    /// `HOLDS_ANY_FINITE` is false.
    fn from_f32(value: f32) -> Self;
    /// The value as `get` gives it.
    fn to_f32(self) -> f32;
}

impl FieldValue for f32 {
    const HOLDS_ANY_FINITE: bool = true;
    fn from_f32(value: f32) -> Self {
        value
    }
    fn to_f32(self) -> f32 {
        self
    }
}

impl FieldValue for u32 {
    const HOLDS_ANY_FINITE: bool = false;
    fn from_f32(value: f32) -> Self {
        // In bound, so whole and in range.
        value as u32
    }
    fn to_f32(self) -> f32 {
        // The bounds of whole-number fields stay within 2^24, exact in f32.
        self as f32
    }
}

/// `a == b`, in a `const fn`.
pub(super) const fn same_key(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

/// Declares the parameter struct from one entry per parameter:
///
/// ```text
/// /// Field doc.
/// name: f32 { unit: "1/s", bound: Bound::<f32>::POSITIVE, paper: 1.0, why: "help text" },
/// ```
///
/// `name` is the field and the key (the paper's name), `unit` the value's
/// unit, `bound` its [`Bound`], `paper` the paper's printed value (the
/// `paper` preset), `why` what the bound means ([`Limit::why`]). From the
/// entries it derives the struct and its field docs, `KEYS`, `LIMITS`,
/// `PAPER`, `get`, `set`, [`Limit::why`] and [`Limit::unit`].
macro_rules! parameters {
    (
        $(#[doc = $struct_doc:expr])*
        pub struct $name:ident {
            $(
                $(#[doc = $doc:expr])*
                $field:ident: $ty:ty {
                    unit: $unit:expr,
                    bound: $bound:expr,
                    paper: $paper:expr,
                    why: $why:expr $(,)?
                }
            ),* $(,)?
        }
    ) => {
        $(#[doc = $struct_doc])*
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct $name {
            $(
                $(#[doc = $doc])*
                #[doc = ""]
                #[doc = concat!(
                    "Unit: ", $unit, "; the paper's value: ", stringify!($paper),
                    "; the bound: [`Params::limit`]`(\"", stringify!($field), "\")`."
                )]
                pub $field: $ty,
            )*
        }

        impl $name {
            /// The keys [`Params::set`] accepts, the paper's names.
            pub const KEYS: [&'static str; [$(stringify!($field)),*].len()] =
                [$(stringify!($field)),*];

            /// Every parameter's bound, in [`Params::KEYS`] order.
            pub const LIMITS: [$crate::params::Limit; [$(stringify!($field)),*].len()] = [$(
                $crate::params::Limit {
                    key: stringify!($field),
                    bound: $bound,
                },
            )*];

            /// The paper's printed values (and its ring of 36 cells).
            pub(super) const PAPER: $name = $name { $($field: $paper),* };

            /// The value of one parameter by its paper name.
            pub fn get(&self, key: &str) -> Option<f32> {
                use $crate::params::declare::FieldValue;
                match key {
                    $(stringify!($field) => Some(self.$field.to_f32()),)*
                    _ => None,
                }
            }

            /// Sets one parameter by its paper name (see [`Params::KEYS`]).
            ///
            /// Rejects unknown keys, non-finite values and a value outside
            /// the bound of a parameter stored as a whole number (`cells`);
            /// other checks are left to [`Params::validate`], since a
            /// change may be one of several.
            pub fn set(&mut self, key: &str, value: f32) -> Result<(), $crate::params::ParamError> {
                use $crate::params::declare::FieldValue;
                let unknown = || $crate::params::ParamError::UnknownKey(
                    $crate::params::UnknownKey::new(key),
                );
                let Some(limit) = $name::limit(key) else {
                    return Err(unknown());
                };
                match key {
                    $(stringify!($field) => {
                        if !<$ty as FieldValue>::HOLDS_ANY_FINITE || !value.is_finite() {
                            limit.check(value)?;
                        }
                        self.$field = <$ty as FieldValue>::from_f32(value);
                    })*
                    _ => return Err(unknown()),
                }
                Ok(())
            }
        }

        impl $crate::params::Limit {
            /// What the bound means, in a few words (a function, not a
            /// field, so that an image that prints no message links none of
            /// the text).
            pub fn why(&self) -> &'static str {
                match self.key {
                    $(stringify!($field) => $why,)*
                    _ => "",
                }
            }

            /// The unit of the parameter's value ("1" for none).
            pub fn unit(&self) -> &'static str {
                match self.key {
                    $(stringify!($field) => $unit,)*
                    _ => "",
                }
            }
        }
    };
}
pub(super) use parameters;
