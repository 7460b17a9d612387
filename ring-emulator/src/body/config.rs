//! The body's parameters: the two model choices, and [`BodyConfig`], whose
//! every field (name, body.json key, unit, default, bound, help) is declared
//! once, in [`body_fields!`].

use core::f64::consts::PI;

use cell_firmware::Bound;
use serde::{de::DeserializeOwned, Serialize};
use strum::VariantArray as _;

use super::BodyError;

/// Isotropic ground friction law, named `"viscous"` or `"coulomb"` (its
/// `&'static str`) in summaries, captions and body.json.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    strum::EnumString,
    strum::IntoStaticStr,
    strum::VariantArray,
    strum::EnumMessage,
)]
#[strum(serialize_all = "kebab-case")]
pub enum Friction {
    /// Force `-c l v` on each cell (`c` = [`BodyConfig::viscous_coeff`]).
    #[default]
    #[strum(message = "Isotropic viscous.")]
    Viscous,
    /// Force `-f v/|v|` on each moving cell (`f` = [`BodyConfig::coulomb_force`]).
    #[strum(message = "Isotropic Coulomb.")]
    Coulomb,
}

/// How the servos hold their goal, named `"stiff"` or `"torque-limited"`
/// (its `&'static str`) in summaries, captions and body.json.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    strum::EnumString,
    strum::IntoStaticStr,
    strum::VariantArray,
    strum::EnumMessage,
)]
#[strum(serialize_all = "kebab-case")]
pub enum ServoModel {
    /// Nearest closed shape to the goals (infinitely stiff equal servos).
    #[default]
    #[strum(message = "Nearest closed shape.")]
    Stiff,
    /// Compliant servos with stiffness and a torque limit.
    #[strum(message = "Compliant, torque-limited.")]
    TorqueLimited,
}

/// Every [`BodyConfig`] field, once, in body.json's order, handed to the
/// macro `$then`: its help, `name: type = default, body.json key, unit,
/// bound` (a [`Bound<f64>`] for numbers, the allowed variants for a name).
/// The upper bounds keep a step finite: a longer link or more substeps than
/// these is no robot on a table.
macro_rules! body_fields {
    ($then:ident) => {
        $then! {
            /// Link length = cell pitch, m. Default 0.1 m (an XM430-sized cell).
            link_length: f64 = 0.1, link_length_m, "m", Bound::<f64>::positive_to(10.0);
            /// Mass of one cell, kg: an XM430-W210 (82 g), its two brackets
            /// and screws (about 20 g), the printed link, the board and cables
            /// (15-20 g). An estimate (weigh a cell); the quasi-static body has
            /// no mass, only engines with inertia use it.
            mass_per_cell: f64 = 0.12, mass_per_cell_kg, "kg", Bound::<f64>::positive_to(100.0);
            /// Ground friction law. Default viscous.
            friction: Friction = Friction::Viscous, friction, "", Friction::VARIANTS;
            /// Servo model. Default stiff.
            servo: ServoModel = ServoModel::Stiff, servo, "", ServoModel::VARIANTS;
            /// Servo stiffness k, N m/rad. Default 5 N m/rad: with the 1.5 N m
            /// limit the linear zone is +-0.3 rad, three times the ~0.1 rad
            /// closure offset.
            stiffness: f64 = 5.0, stiffness_nm_per_rad, "N m/rad", Bound::<f64>::POSITIVE;
            /// Servo torque limit, N m. Default 1.5 N m (the lab's clip; an
            /// XM430-W210 stalls at about 3.0 N m at 12 V).
            torque_limit: f64 = 1.5, torque_limit_nm, "N m", Bound::<f64>::POSITIVE;
            /// Internal damping of an enabled servo, N m s/rad (compliant model
            /// only). Default 0.6 = stall torque / no-load speed of an
            /// XM430-W210 at 12 V (3.0 N m / 4.8 rad/s): the back-EMF
            /// torque-speed slope.
            servo_damping: f64 = 0.6, servo_damping_nms_per_rad, "N m s/rad",
                Bound::closed(0.0, f64::INFINITY);
            /// Where the floor acts: 0 = at the cells (joints) only; K >= 1 = at
            /// K points per link (midpoint rule, uniform load along the links).
            /// The friction of a link is split evenly over its points. Default
            /// 4: the load of a cell is spread along its link, and it reproduces
            /// docs/physics.md's reference rotation (-0.883 deg per period; -0.878 at
            /// the joints only).
            friction_points_per_link: usize = 4, friction_points_per_link, "",
                Bound::whole(0.0, 64.0);
            /// Viscous coefficient c, N s/m per metre of link (per cell: c * l).
            /// Default 100, i.e. 10 N s/m per 0.1 m cell: a cell at 5 cm/s feels
            /// 0.5 N, the same as the Coulomb default.
            viscous_coeff: f64 = 100.0, viscous_coeff_ns_per_m2, "N s/m^2", Bound::<f64>::POSITIVE;
            /// Coulomb friction force per cell (mu * normal load), N. Default
            /// 0.5 N, so that torque_limit = 30 x friction x link length
            /// (docs/physics.md).
            coulomb_force: f64 = 0.5, coulomb_force_n, "N", Bound::<f64>::POSITIVE;
            /// Joint-angle limit, rad (keeps free links from folding through
            /// each other). Default 2.2 rad. Strictly below pi: a joint at pi
            /// folds its links onto each other.
            joint_limit: f64 = 2.2, joint_limit_rad, "rad", Bound::above(0.0, PI - 1e-9);
            /// Stiffness of the joint-limit spring, N m/rad. Default 20.
            limit_stiffness: f64 = 20.0, limit_stiffness_nm_per_rad, "N m/rad",
                Bound::closed(0.0, f64::INFINITY);
            /// Standard gravity, m/s^2: with `mass_per_cell`, the weight for
            /// contact models; the quasi-static body does not use it.
            gravity: f64 = 9.81, gravity_m_s2, "m/s^2", Bound::<f64>::positive_to(100.0);
            /// Speed below which Coulomb friction is regularised (IRLS floor),
            /// m/s. Default 1e-4 m/s.
            coulomb_eps_speed: f64 = 1e-4, coulomb_eps_speed_m_s, "m/s", Bound::<f64>::positive_to(1.0);
            /// IRLS solves per compliant substep under Coulomb friction.
            /// Default 2.
            coulomb_iterations: usize = 2, coulomb_iterations, "", Bound::whole(1.0, 100.0);
            /// Largest compliant substep, s. Default 0.01 s.
            max_substep: f64 = 0.01, max_substep_s, "s", Bound::closed(1e-5, 1.0);
            /// Largest goal change per stiff substep, rad. Default 0.05 rad.
            max_goal_step: f64 = 0.05, max_goal_step_rad, "rad", Bound::closed(1e-4, PI);
        }
    };
}
pub(super) use body_fields;

/// One [`BodyConfig`] field as [`BodyConfig::FIELDS`] lists it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    /// The field's name in [`BodyConfig`].
    pub name: &'static str,
    /// Its key in body.json.
    pub key: &'static str,
    /// Its unit ("" for counts and names).
    pub unit: &'static str,
    /// What it means.
    pub help: &'static str,
}

/// The type of a [`BodyConfig`] field: how body.json holds it and what
/// bounds it.
pub trait FieldValue: Copy {
    /// What bounds it.
    type Bound;
    /// How body.json holds it.
    type Json: Serialize + DeserializeOwned;
    /// As body.json holds it.
    fn to_json(self) -> Self::Json;
    /// The value body.json holds, or the phrase of what it must be.
    fn from_json(json: &Self::Json, bound: &Self::Bound) -> Result<Self, String>;
    /// As a number, if it is one.
    fn number(self) -> Option<f64>;
    /// The bound of a number.
    fn number_bound(bound: &Self::Bound) -> Option<Bound<f64>>;
}

impl FieldValue for f64 {
    type Bound = Bound<f64>;
    type Json = f64;
    fn to_json(self) -> f64 {
        self
    }
    fn from_json(json: &f64, _: &Bound<f64>) -> Result<f64, String> {
        Ok(*json)
    }
    fn number(self) -> Option<f64> {
        Some(self)
    }
    fn number_bound(bound: &Bound<f64>) -> Option<Bound<f64>> {
        Some(*bound)
    }
}

impl FieldValue for usize {
    type Bound = Bound<f64>;
    type Json = u64;
    fn to_json(self) -> u64 {
        self as u64
    }
    fn from_json(json: &u64, _: &Bound<f64>) -> Result<usize, String> {
        // Counts beyond any bound would wrap in a cast; the bound names them.
        Ok(usize::try_from(*json).unwrap_or(usize::MAX))
    }
    fn number(self) -> Option<f64> {
        Some(self as f64)
    }
    fn number_bound(bound: &Bound<f64>) -> Option<Bound<f64>> {
        Some(*bound)
    }
}

macro_rules! named_field_value {
    ($($t:ty),*) => {$(
        impl FieldValue for $t {
            type Bound = &'static [$t];
            type Json = String;
            fn to_json(self) -> String {
                <&str>::from(self).into()
            }
            fn from_json(json: &String, allowed: &&'static [$t]) -> Result<$t, String> {
                json.parse::<$t>()
                    .ok()
                    .filter(|v| allowed.contains(v))
                    .ok_or_else(|| one_of(allowed.iter().map(|&v| <&str>::from(v))))
            }
            fn number(self) -> Option<f64> {
                None
            }
            fn number_bound(_: &&'static [$t]) -> Option<Bound<f64>> {
                None
            }
        }
    )*};
}
named_field_value!(Friction, ServoModel);

/// `"a", "b" or "c"`.
fn one_of<'a>(names: impl Iterator<Item = &'a str>) -> String {
    let quoted: Vec<String> = names.map(|n| format!("{n:?}")).collect();
    match quoted.split_last() {
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
        None => String::new(),
    }
}

macro_rules! body_config {
    ($(
        $(#[doc = $doc:literal])*
        $field:ident: $ty:ty = $default:expr, $key:ident, $unit:literal, $bound:expr;
    )*) => {
        /// Parameters of the body. All fields are public; call
        /// [`BodyConfig::validate`] (done by [`Body::circle`](super::Body::circle))
        /// after changing them.
        #[derive(Debug, Clone, PartialEq)]
        pub struct BodyConfig {
            $( $(#[doc = $doc])* pub $field: $ty, )*
        }

        impl Default for BodyConfig {
            fn default() -> Self {
                BodyConfig { $( $field: $default, )* }
            }
        }

        impl BodyConfig {
            /// Every field, in body.json's order.
            pub const FIELDS: &'static [Field] = &[$(
                Field {
                    name: stringify!($field),
                    key: stringify!($key),
                    unit: $unit,
                    help: concat!($($doc),*),
                },
            )*];

            /// The value of the number field `field`.
            pub fn number(&self, field: &str) -> Option<f64> {
                match field {
                    $( stringify!($field) => FieldValue::number(self.$field), )*
                    _ => None,
                }
            }

            /// The bound of `field`, if it is a number field.
            pub fn bound(field: &str) -> Option<Bound<f64>> {
                match field {
                    $( stringify!($field) => <$ty as FieldValue>::number_bound(&$bound), )*
                    _ => None,
                }
            }
        }
    };
}
body_fields!(body_config);

impl BodyConfig {
    /// Check every number is in its bound ([`bound`](Self::bound)).
    pub fn validate(&self) -> Result<(), BodyError> {
        for f in Self::FIELDS {
            if let (Some(value), Some(bound)) = (self.number(f.name), Self::bound(f.name)) {
                if !bound.contains(value) {
                    return Err(BodyError::InvalidConfig {
                        field: f.name,
                        value,
                        bound,
                    });
                }
            }
        }
        Ok(())
    }

    /// The [`FIELDS`](Self::FIELDS) entry of `field`.
    pub fn field(field: &str) -> Option<&'static Field> {
        Self::FIELDS.iter().find(|f| f.name == field)
    }
}
