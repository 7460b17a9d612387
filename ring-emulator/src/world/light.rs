//! The `[light]` table: a point source or a distant one, and the
//! intensity a photodiode at a floor point reads from it.

use nalgebra::{Point2, Vector2};

/// How a point source's intensity falls with distance `r` from it, named
/// as in the world file.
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
)]
#[strum(serialize_all = "kebab-case")]
pub enum Falloff {
    /// `I / (1 + (r / r0)^2)`: inverse square, finite at the source.
    #[default]
    InverseSquare,
    /// `I max(0, 1 - r / r0)`.
    Linear,
    /// `I` everywhere.
    None,
}

/// Where the light comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LightOrigin {
    /// A point source on the floor plane, m.
    Point(Point2<f64>),
    /// A distant source in this direction (unit vector, from the origin
    /// towards the light): the intensity grows linearly towards it.
    Distant(Vector2<f64>),
}

/// A light source: what [`LightSource::intensity_at`] reads at a point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightSource {
    /// The source.
    pub origin: LightOrigin,
    /// Intensity at the source (point) or at the origin (distant), in the
    /// sensor's own units.
    pub intensity: f64,
    /// The point source's falloff.
    pub falloff: Falloff,
    /// The falloff's length scale r0, m (1 m).
    pub scale: f64,
}

impl LightSource {
    /// The intensity a sensor at `p` reads, >= 0. A distant source gives
    /// `I (1 + d . p / r0)`, clamped at 0: a uniform gradient along `d`.
    pub fn intensity_at(&self, p: Point2<f64>) -> f64 {
        match self.origin {
            LightOrigin::Point(s) => {
                let r = (p - s).norm() / self.scale;
                match self.falloff {
                    Falloff::InverseSquare => self.intensity / (1.0 + r * r),
                    Falloff::Linear => self.intensity * (1.0 - r).max(0.0),
                    Falloff::None => self.intensity,
                }
            }
            LightOrigin::Distant(d) => {
                (self.intensity * (1.0 + d.dot(&p.coords) / self.scale)).max(0.0)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_source_falls_off_as_named() {
        let at = |falloff| LightSource {
            origin: LightOrigin::Point(Point2::new(2.0, 0.0)),
            intensity: 4.0,
            falloff,
            scale: 1.0,
        };
        let p = Point2::new(0.0, 0.0);
        assert_eq!(at(Falloff::InverseSquare).intensity_at(p), 4.0 / 5.0);
        assert_eq!(at(Falloff::Linear).intensity_at(p), 0.0);
        assert_eq!(at(Falloff::Linear).intensity_at(Point2::new(1.5, 0.0)), 2.0);
        assert_eq!(at(Falloff::None).intensity_at(p), 4.0);
        assert_eq!(
            at(Falloff::InverseSquare).intensity_at(Point2::new(2.0, 0.0)),
            4.0
        );
    }

    #[test]
    fn a_distant_source_is_a_gradient_towards_it() {
        let l = LightSource {
            origin: LightOrigin::Distant(Vector2::new(0.0, 1.0)),
            intensity: 1.0,
            falloff: Falloff::None,
            scale: 1.0,
        };
        assert_eq!(l.intensity_at(Point2::new(5.0, 0.5)), 1.5);
        assert_eq!(l.intensity_at(Point2::new(0.0, -3.0)), 0.0);
    }
}
