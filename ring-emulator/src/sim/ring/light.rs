//! The light each cell's sensor reads, fed by the host to the emulated
//! cells: the same readings reach the fast kernel and every fidelity cell,
//! so the two modes step with the same bits.

use cell_firmware::ReadingError;

use super::{Engine, Fidelity, Ring, RingError};

/// Why the ring refused a light input.
#[derive(Debug, thiserror::Error)]
pub enum LightError {
    /// A QEMU cell cannot sense light.
    #[error(
        "QEMU cell {cell} cannot sense light (k_light = {k_light}): its config block has no field for the gain and its host link carries only the clock token; run the light with host cells or k_light = 0"
    )]
    QemuCell {
        /// The cell.
        cell: usize,
        /// The gain asked for.
        k_light: f32,
    },
    /// Not one light reading per cell.
    #[error("{got} light readings for a ring of {cells} cells")]
    Count {
        /// Readings given.
        got: usize,
        /// Cells in the ring.
        cells: usize,
    },
    /// A light reading out of its bound.
    #[error("cell {cell}'s light reading")]
    Reading {
        /// The cell.
        cell: usize,
        /// The broken bound.
        #[source]
        error: ReadingError,
    },
}

/// QEMU cells (`qemu_ids`) run only a dark chemistry: `Err` for a gain
/// other than 0.
pub(super) fn refuse_qemu_light(qemu_ids: &[usize], k_light: f32) -> Result<(), LightError> {
    match qemu_ids.first() {
        Some(&cell) if k_light != 0.0 => Err(LightError::QemuCell { cell, k_light }),
        _ => Ok(()),
    }
}

impl Ring {
    /// Every cell's light reading from the next tick on, cell i's as
    /// `readings[i]`, each checked against `cell_firmware::light::READING`
    /// (0 to 1, the sensor's full scale). On an error nothing changes.
    /// A step takes the readings set before the tick that takes it.
    pub fn set_light(&mut self, readings: &[f32]) -> Result<(), RingError> {
        if readings.len() != self.n {
            return Err(LightError::Count {
                got: readings.len(),
                cells: self.n,
            }
            .into());
        }
        for (cell, &r) in readings.iter().enumerate() {
            cell_firmware::light::check(r).map_err(|error| LightError::Reading { cell, error })?;
        }
        if let Engine::Fidelity(f) = &mut self.engine {
            give_light(f, readings)?;
        }
        self.light.copy_from_slice(readings);
        Ok(())
    }

    /// The world's light at each cell's position now, as its sensor reads
    /// it: the intensity clamped to the sensor's full scale
    /// (`cell_firmware::light::READING_MAX`), as a photodiode's ADC
    /// saturates. Called at the start and after every body step, so a step
    /// takes the readings of the last body step before it. No light, or no
    /// world: nothing changes.
    pub(super) fn read_world_light(&mut self) -> Result<(), RingError> {
        let Some(source) = self.cfg.world.as_ref().and_then(|w| w.light) else {
            return Ok(());
        };
        let max = f64::from(cell_firmware::light::READING_MAX);
        let readings: Vec<f32> = self
            .body
            .positions()
            .iter()
            .map(|&p| source.intensity_at(p).clamp(0.0, max) as f32)
            .collect();
        self.set_light(&readings)
    }

    /// Every cell's light reading as last set (0 until then).
    pub fn light(&self) -> &[f32] {
        &self.light
    }
}

/// Gives each fidelity cell its reading, cell i `readings[i]`.
fn give_light(f: &mut Fidelity, readings: &[f32]) -> Result<(), RingError> {
    for (cell, (node, &r)) in f.nodes_mut().iter_mut().zip(readings).enumerate() {
        node.set_light(r)
            .map_err(|error| LightError::Reading { cell, error })?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::{Mode, RingConfig};
    use super::*;
    use cell_firmware::{Morphogens, Params, Preset};

    fn lit(k_light: f32) -> RingConfig {
        RingConfig::new(Params {
            k_light,
            ..Preset::Calibrated3Lobes.params(12)
        })
    }

    fn bits(m: Morphogens) -> [u32; 3] {
        [m.act.to_bits(), m.inh.to_bits(), m.pas.to_bits()]
    }

    fn gradient(n: usize) -> Vec<f32> {
        (0..n).map(|i| i as f32 / (n - 1) as f32).collect()
    }

    #[test]
    fn readings_are_checked_and_a_refused_set_changes_nothing() {
        let mut ring = Ring::new(lit(0.5), Mode::Fast).unwrap();
        let e = ring.set_light(&[0.5; 11]).unwrap_err();
        assert_eq!(e.to_string(), "11 light readings for a ring of 12 cells");
        let mut bad = vec![0.25; 12];
        bad[7] = -0.5;
        let e = ring.set_light(&bad).unwrap_err();
        assert_eq!(e.to_string(), "cell 7's light reading");
        let cause = std::error::Error::source(&e).unwrap().to_string();
        assert!(
            cause.contains("from 0 to 1") && cause.contains("-0.5"),
            "{cause}"
        );
        for v in [f32::NAN, f32::INFINITY, 1.5] {
            bad[7] = v;
            assert!(ring.set_light(&bad).is_err());
        }
        assert_eq!(ring.light(), &[0.0; 12]);
        ring.set_light(&gradient(12)).unwrap();
        assert_eq!(ring.light(), &gradient(12)[..]);
    }

    #[test]
    fn fast_and_fidelity_step_the_lit_ring_with_the_same_bits() {
        let mut fid = Ring::new(lit(-0.3), Mode::Fidelity).unwrap();
        let mut fast = Ring::new(lit(-0.3), Mode::Fast).unwrap();
        fid.set_light(&gradient(12)).unwrap();
        fast.set_light(&gradient(12)).unwrap();
        let mut dark = Ring::new(lit(-0.3), Mode::Fast).unwrap();
        for _ in 0..400 {
            fid.tick().unwrap();
            dark.tick().unwrap();
        }
        let k = fid.step_number(0);
        assert!((0..12).all(|i| fid.step_number(i) == k) && k > 390);
        while fast.step_number(0) < k {
            fast.tick().unwrap();
        }
        for i in 0..12 {
            assert_eq!(
                bits(fid.morphogens(i)),
                bits(fast.morphogens(i)),
                "cell {i}"
            );
        }
        // And the light did something.
        assert!((0..12).any(|i| fid.morphogens(i).act != dark.morphogens(i).act));
    }

    #[test]
    fn qemu_cells_refuse_a_lit_ring_before_any_starts() {
        use super::super::QemuSetup;
        use crate::sim::qemu::QemuBoard;
        let mut cfg = lit(0.002);
        cfg.qemu = Some(QemuSetup {
            board: QemuBoard::Mps2An386,
            firmware: "/nonexistent/image".into(),
            cells: vec![4, 7],
            timeout: std::time::Duration::from_secs(1),
        });
        let e = Ring::new(cfg, Mode::Fidelity).err().unwrap();
        assert!(
            matches!(e, RingError::Light(LightError::QemuCell { cell: 4, .. })),
            "{e}"
        );
        assert!(e.to_string().contains("k_light = 0.002"), "{e}");
    }

    #[test]
    fn zero_gain_ignores_the_light() {
        let mut lit_ring = Ring::new(lit(0.0), Mode::Fast).unwrap();
        let mut dark = Ring::new(lit(0.0), Mode::Fast).unwrap();
        lit_ring.set_light(&[1.0; 12]).unwrap();
        for _ in 0..200 {
            lit_ring.tick().unwrap();
            dark.tick().unwrap();
        }
        for i in 0..12 {
            assert_eq!(bits(lit_ring.morphogens(i)), bits(dark.morphogens(i)));
        }
    }

    #[test]
    fn a_world_light_is_read_at_each_cell_after_every_body_step() {
        use crate::world::{Falloff, LightOrigin, LightSource, World};
        use nalgebra::Point2;
        let source = LightSource {
            origin: LightOrigin::Point(Point2::new(0.5, 0.0)),
            intensity: 5.0,
            falloff: Falloff::InverseSquare,
            scale: 0.2,
        };
        let world = World::new(vec![], vec![], None, Some(source), "light.toml".as_ref());
        let mut cfg = lit(0.002);
        cfg.world = Some(std::sync::Arc::new(world));
        let mut ring = Ring::new(cfg, Mode::Fast).unwrap();
        let want = |ring: &Ring| -> Vec<f32> {
            ring.body()
                .positions()
                .iter()
                .map(|&p| source.intensity_at(p).min(1.0) as f32)
                .collect()
        };
        assert_eq!(ring.light(), &want(&ring)[..]);
        // The cell nearest the source saturates at full scale.
        assert!(ring.light().contains(&1.0), "{:?}", ring.light());
        for _ in 0..300 {
            ring.tick().unwrap();
        }
        assert_eq!(ring.light(), &want(&ring)[..]);
    }
}
