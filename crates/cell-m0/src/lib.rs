#![doc = include_str!("../README.md")]
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

use cell_firmware::{Morphogens, Params};

/// Magic at the start of `vectors.bin`.
pub const MAGIC: [u8; 4] = *b"LPTV";
/// Header: magic, step vectors (`u32`), ticks (`u32`), bench flag (`u32`).
pub const HEADER_LEN: usize = 16;
/// One step vector: 8 `f32` parameters, `cells` (`u32`; a `u16` and 2 zero
/// bytes in files from before rings outgrew a `u16`), then own, left and right morphogens (3 x 3 `f32`).
pub const STEP_LEN: usize = 72;

/// The header of `vectors.bin`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Header {
    /// Step vectors that follow.
    pub steps: u32,
    /// Ticks of the cell scenario after the config block.
    pub ticks: u32,
    /// Run the cycle benchmark at the end.
    pub bench: bool,
}

fn word(b: &[u8], i: usize) -> u32 {
    u32::from_le_bytes([b[4 * i], b[4 * i + 1], b[4 * i + 2], b[4 * i + 3]])
}

impl Header {
    /// The header's bytes.
    pub fn emit(&self) -> [u8; HEADER_LEN] {
        let mut b = [0; HEADER_LEN];
        b[..4].copy_from_slice(&MAGIC);
        b[4..8].copy_from_slice(&self.steps.to_le_bytes());
        b[8..12].copy_from_slice(&self.ticks.to_le_bytes());
        b[12..].copy_from_slice(&u32::from(self.bench).to_le_bytes());
        b
    }

    /// Reads a header; `None` without the magic.
    pub fn parse(b: &[u8; HEADER_LEN]) -> Option<Header> {
        (b[..4] == MAGIC).then(|| Header {
            steps: word(b, 1),
            ticks: word(b, 2),
            bench: word(b, 3) != 0,
        })
    }
}

/// Inputs of one `cell_firmware::step`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepVector {
    /// Parameters (not validated: any finite or non-finite values).
    pub params: Params,
    /// The cell's state.
    pub own: Morphogens,
    /// The left neighbour's.
    pub left: Morphogens,
    /// The right neighbour's.
    pub right: Morphogens,
}

impl StepVector {
    /// The vector's bytes.
    pub fn emit(&self) -> [u8; STEP_LEN] {
        let p = &self.params;
        let m = [self.own, self.left, self.right];
        let words = [
            p.gamma_act.to_bits(),
            p.gamma_inh.to_bits(),
            p.gamma_pas.to_bits(),
            p.alpha.to_bits(),
            p.beta.to_bits(),
            p.v.to_bits(),
            p.s.to_bits(),
            p.dt.to_bits(),
            p.cells,
            m[0].act.to_bits(),
            m[0].inh.to_bits(),
            m[0].pas.to_bits(),
            m[1].act.to_bits(),
            m[1].inh.to_bits(),
            m[1].pas.to_bits(),
            m[2].act.to_bits(),
            m[2].inh.to_bits(),
            m[2].pas.to_bits(),
        ];
        let mut b = [0; STEP_LEN];
        for (i, w) in words.iter().enumerate() {
            b[4 * i..4 * i + 4].copy_from_slice(&w.to_le_bytes());
        }
        b
    }

    /// Reads a vector.
    pub fn parse(b: &[u8; STEP_LEN]) -> StepVector {
        let f = |i| f32::from_bits(word(b, i));
        let m = |i| Morphogens {
            act: f(i),
            inh: f(i + 1),
            pas: f(i + 2),
        };
        StepVector {
            params: Params {
                gamma_act: f(0),
                gamma_inh: f(1),
                gamma_pas: f(2),
                alpha: f(3),
                // The vectors carry no light: the dark step.
                k_light: 0.0,
                beta: f(4),
                v: f(5),
                s: f(6),
                dt: f(7),
                cells: word(b, 8),
            },
            own: m(9),
            left: m(12),
            right: m(15),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roundtrip() {
        let m = |x: f32| Morphogens {
            act: x,
            inh: -x,
            pas: x * 2.0,
        };
        let v = StepVector {
            params: cell_firmware::Preset::Calibrated.params(36),
            own: m(0.1),
            left: m(f32::MIN_POSITIVE / 4.0),
            right: m(-3.5),
        };
        assert_eq!(StepVector::parse(&v.emit()), v);
        let h = Header {
            steps: 7,
            ticks: 9,
            bench: true,
        };
        assert_eq!(Header::parse(&h.emit()), Some(h));
        assert_eq!(Header::parse(&[0; HEADER_LEN]), None);
    }
}
