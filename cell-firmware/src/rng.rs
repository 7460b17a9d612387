//! A tiny seeded PRNG (SplitMix64) for the initial noise: no_std, no heap,
//! the same numbers on every target.

/// SplitMix64 (Steele, Lea and Flood): one `u64` of state, full period.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        SplitMix64 { state: seed }
    }

    /// A generator for one cell: the seed mixed with the cell ID, so each
    /// cell draws different noise from one ring-wide seed.
    pub fn for_cell(seed: u64, id: u32) -> Self {
        let mut mix = SplitMix64::new(seed ^ (id as u64).wrapping_mul(0xD6E8_FEB8_6659_FD93));
        SplitMix64::new(mix.next_u64())
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [-1, 1), from the top 24 bits (exact in f32).
    pub fn next_signed_unit(&mut self) -> f32 {
        let bits = (self.next_u64() >> 40) as u32; // 24 bits
        (bits as f32) * (2.0 / 16_777_216.0) - 1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_sequence_and_range() {
        // Reference values of SplitMix64 seeded with 0.
        let mut r = SplitMix64::new(0);
        assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
        let mut r = SplitMix64::for_cell(7, 3);
        for _ in 0..1000 {
            let x = r.next_signed_unit();
            assert!((-1.0..1.0).contains(&x));
        }
        assert_ne!(SplitMix64::for_cell(7, 3), SplitMix64::for_cell(7, 4));
    }
}
