//! Reed-Solomon forward error correction of the frame payload: a shortened
//! RS(34, 22) code over GF(2^8) that repairs up to [`MAX_CORRECTABLE`]
//! corrupted bytes anywhere in the 22 payload and 12 parity bytes.
//!
//! Conventions are the common ones (field polynomial 0x11D, generator 2,
//! first consecutive root alpha^0, systematic, highest degree first), the
//! same as the `reed-solomon` crate, which the tests use as the reference.
//! Hand-written because no maintained no_std Reed-Solomon crate exists;
//! this one needs no heap, has fixed-size buffers and never panics.
//!
//! Decoding is Berlekamp-Massey, a Chien search over the 34 positions and
//! Forney's formula, then the syndromes again: a word with more errors than
//! the code corrects is refused, not "repaired" into another codeword
//! (except with the probability a decoder cannot avoid; the frame's CRC-32
//! then catches it).

use super::PAYLOAD_LEN;

/// Parity bytes after the payload.
pub const PARITY_LEN: usize = 12;
/// Payload and parity: one codeword.
pub const CODEWORD_LEN: usize = PAYLOAD_LEN + PARITY_LEN;
/// Corrupted bytes per codeword the code repairs.
pub const MAX_CORRECTABLE: usize = PARITY_LEN / 2;

// A shortened code over GF(256) holds at most 255 symbols.
const _: () = assert!(CODEWORD_LEN <= 255 && PARITY_LEN.is_multiple_of(2));

/// alpha^i for i in 0..510 (doubled, so a product of two logs needs no
/// reduction; for the compile-time tables), and log_alpha(x) for x in
/// 1..256 (LOG[0] is unused).
struct Tables {
    exp: [u8; 512],
    log: [u8; 256],
}

const fn tables() -> Tables {
    let mut exp = [0u8; 512];
    let mut log = [0u8; 256];
    let mut x: u16 = 1;
    let mut i = 0;
    while i < 255 {
        exp[i] = x as u8;
        log[x as usize] = i as u8;
        x <<= 1;
        if x & 0x100 != 0 {
            x ^= 0x11D;
        }
        i += 1;
    }
    while i < 512 {
        exp[i] = exp[i - 255];
        i += 1;
    }
    Tables { exp, log }
}

/// At run time one period of alpha^i (255 bytes: flash counts on a
/// Cortex-M0) and the logs.
static EXP: [u8; 255] = first_period(&tables().exp);
static LOG: [u8; 256] = tables().log;

const fn first_period(exp: &[u8; 512]) -> [u8; 255] {
    let mut out = [0u8; 255];
    let mut i = 0;
    while i < 255 {
        out[i] = exp[i];
        i += 1;
    }
    out
}

/// alpha^e for e < 510 (a sum of two logs).
fn exp(e: usize) -> u8 {
    EXP[if e >= 255 { e - 255 } else { e }]
}

fn log(x: u8) -> usize {
    usize::from(LOG[usize::from(x)])
}

fn mul(a: u8, b: u8) -> u8 {
    if a == 0 || b == 0 {
        return 0;
    }
    exp(log(a) + log(b))
}

/// a / b for b != 0 (callers check).
fn div(a: u8, b: u8) -> u8 {
    if a == 0 || b == 0 {
        return 0;
    }
    exp(log(a) + 255 - log(b))
}

/// alpha^e for any e (reduced mod 255).
fn pow_alpha(e: usize) -> u8 {
    EXP[e % 255]
}

/// The generator polynomial prod_{j < PARITY_LEN} (x - alpha^j), highest
/// degree first (the leading 1 included).
const fn generator() -> [u8; PARITY_LEN + 1] {
    let t = tables();
    let mut g = [0u8; PARITY_LEN + 1];
    g[0] = 1;
    let mut len = 1;
    let mut j = 0;
    while j < PARITY_LEN {
        // g *= (x + alpha^j), in place from the low end.
        let root = t.exp[j];
        g[len] = 0;
        let mut k = len;
        while k > 0 {
            let prod = if g[k - 1] == 0 || root == 0 {
                0
            } else {
                t.exp[t.log[g[k - 1] as usize] as usize + t.log[root as usize] as usize]
            };
            g[k] ^= prod;
            k -= 1;
        }
        len += 1;
        j += 1;
    }
    g
}

const GENERATOR: [u8; PARITY_LEN + 1] = generator();

/// The parity bytes of `payload`: the remainder of payload(x) x^12 divided
/// by the generator.
pub fn parity(payload: &[u8; PAYLOAD_LEN]) -> [u8; PARITY_LEN] {
    let mut words = [0u64; 3];
    for (k, &b) in payload.iter().enumerate() {
        words[k / 8] |= u64::from(b) << (8 * (k % 8));
    }
    let bytes = parity_of_words(&words).to_le_bytes();
    let mut out = [0u8; PARITY_LEN];
    out.copy_from_slice(&bytes[..PARITY_LEN]);
    out
}

/// [`parity`] of a payload held as three little-endian words (bytes 0..22),
/// as a `u128` whose byte i is parity byte i: what the frame encoder keeps
/// in registers.
#[cfg_attr(feature = "host-speed", inline(always))]
pub(super) fn parity_of_words(words: &[u64; 3]) -> u128 {
    #[cfg(feature = "host-speed")]
    return parity_by_table(words);
    #[cfg(not(feature = "host-speed"))]
    return parity_by_lfsr(words);
}

/// On a host parity is one lookup per payload byte in an 88 KiB table:
/// the code is linear, so the parity of a payload is the XOR of the parity
/// of each of its bytes alone, and the 22 lookups are independent (every
/// frame sent is encoded; an emulated ring sends millions a second; this
/// takes about 8 ns, dividing takes 50). A test checks it against
/// [`parity_by_lfsr`], which the microcontroller keeps for flash.
#[cfg(any(test, feature = "host-speed"))]
static PARITY_BY_BYTE: [[u128; 256]; PAYLOAD_LEN] = parity_byte_table();

/// The generator division at compile time, one byte at a time.
#[cfg(any(test, feature = "host-speed"))]
const fn parity_const(payload: &[u8; PAYLOAD_LEN]) -> [u8; PARITY_LEN] {
    let t = tables();
    let mut rem = [0u8; PARITY_LEN];
    let mut k = 0;
    while k < PAYLOAD_LEN {
        let coef = payload[k] ^ rem[0];
        let mut i = 0;
        while i + 1 < PARITY_LEN {
            rem[i] = rem[i + 1];
            i += 1;
        }
        rem[PARITY_LEN - 1] = 0;
        if coef != 0 {
            let mut i = 0;
            while i < PARITY_LEN {
                let g = GENERATOR[i + 1];
                if g != 0 {
                    rem[i] ^= t.exp[t.log[g as usize] as usize + t.log[coef as usize] as usize];
                }
                i += 1;
            }
        }
        k += 1;
    }
    rem
}

#[cfg(any(test, feature = "host-speed"))]
const fn parity_byte_table() -> [[u128; 256]; PAYLOAD_LEN] {
    // The parity of each single bit, then every byte value as the XOR of
    // its bits' parities (linearity again): 176 divisions, not 5,632.
    let mut bit = [[0u128; 8]; PAYLOAD_LEN];
    let mut k = 0;
    while k < PAYLOAD_LEN {
        let mut b = 0;
        while b < 8 {
            let mut payload = [0u8; PAYLOAD_LEN];
            payload[k] = 1 << b;
            let p = parity_const(&payload);
            let mut i = 0;
            while i < PARITY_LEN {
                bit[k][b] |= (p[i] as u128) << (8 * i);
                i += 1;
            }
            b += 1;
        }
        k += 1;
    }
    let mut table = [[0u128; 256]; PAYLOAD_LEN];
    let mut k = 0;
    while k < PAYLOAD_LEN {
        let mut v = 1;
        while v < 256 {
            let mut acc = 0u128;
            let mut b = 0;
            while b < 8 {
                if v >> b & 1 == 1 {
                    acc ^= bit[k][b];
                }
                b += 1;
            }
            table[k][v] = acc;
            v += 1;
        }
        k += 1;
    }
    table
}

#[cfg(any(test, feature = "host-speed"))]
#[cfg_attr(feature = "host-speed", inline(always))]
fn parity_by_table(words: &[u64; 3]) -> u128 {
    // Two independent chains (even and odd bytes) halve the dependency
    // length; the loops have constant bounds, so they unroll.
    let (mut even, mut odd) = (0u128, 0u128);
    for (w, &word) in words.iter().enumerate() {
        for b in (0..8).step_by(2) {
            let k = 8 * w + b;
            if k < PAYLOAD_LEN {
                even ^= PARITY_BY_BYTE[k][((word >> (8 * b)) & 0xFF) as usize];
                odd ^= PARITY_BY_BYTE[k + 1][((word >> (8 * b + 8)) & 0xFF) as usize];
            }
        }
    }
    even ^ odd
}

/// On a microcontroller: the division's remainder register, shifted one
/// byte per payload byte and XORed with the generator times the byte that
/// leaves it, one lookup in a 3 KiB table (field products by logs cost a
/// Cortex-M0 about 11,000 instructions a frame; this about 500).
#[cfg(any(test, not(feature = "host-speed")))]
fn parity_by_lfsr(words: &[u64; 3]) -> u128 {
    let mut payload = [0u8; 24];
    for (chunk, word) in payload.chunks_exact_mut(8).zip(words) {
        chunk.copy_from_slice(&word.to_le_bytes());
    }
    // Byte i of the remainder is byte i % 4 of r[i / 4]; byte 0 leaves.
    let mut r = [0u32; 3];
    for &byte in &payload[..PAYLOAD_LEN] {
        let t = &GENERATOR_TIMES[usize::from(byte ^ r[0] as u8)];
        r = [
            ((r[0] >> 8) | (r[1] << 24)) ^ t[0],
            ((r[1] >> 8) | (r[2] << 24)) ^ t[1],
            (r[2] >> 8) ^ t[2],
        ];
    }
    u128::from(r[0]) | u128::from(r[1]) << 32 | u128::from(r[2]) << 64
}

/// `GENERATOR_TIMES[c]`: c times the generator's coefficients below its
/// leading 1, packed as [`parity_by_lfsr`]'s remainder.
#[cfg(any(test, not(feature = "host-speed")))]
static GENERATOR_TIMES: [[u32; 3]; 256] = generator_times();

#[cfg(any(test, not(feature = "host-speed")))]
const fn generator_times() -> [[u32; 3]; 256] {
    let t = tables();
    let mut out = [[0u32; 3]; 256];
    let mut c = 1;
    while c < 256 {
        let mut i = 0;
        while i < PARITY_LEN {
            let g = GENERATOR[i + 1];
            if g != 0 {
                let p = t.exp[t.log[c] as usize + t.log[g as usize] as usize];
                out[c][i / 4] |= (p as u32) << (8 * (i % 4));
            }
            i += 1;
        }
        c += 1;
    }
    out
}

/// The syndromes S_j = c(alpha^j), j < 12; all zero for a codeword.
///
/// Computed from the remainder of the word divided by the generator (the
/// parity of its payload against the parity it carries), which has the
/// same values at the generator's roots: 12 terms per syndrome, not 34,
/// and the remainder costs one parity computation.
fn syndromes(word: &[u8; CODEWORD_LEN]) -> [u8; PARITY_LEN] {
    let mut words = [0u64; 3];
    for (k, &b) in word[..PAYLOAD_LEN].iter().enumerate() {
        words[k / 8] |= u64::from(b) << (8 * (k % 8));
    }
    let computed = parity_of_words(&words).to_le_bytes();
    let mut rem = [0u8; PARITY_LEN];
    for (i, r) in rem.iter_mut().enumerate() {
        *r = computed[i] ^ word[PAYLOAD_LEN + i];
    }
    let mut s = [0u8; PARITY_LEN];
    if rem.iter().all(|&r| r == 0) {
        return s;
    }
    for (j, sj) in s.iter_mut().enumerate() {
        *sj = horner_at_alpha_pow(&rem, j);
    }
    s
}

/// The polynomial `coefs` (highest degree first) at alpha^j: Horner, where
/// multiplying by alpha^j adds j to the log.
fn horner_at_alpha_pow(coefs: &[u8], j: usize) -> u8 {
    coefs.iter().fold(0u8, |acc, &c| {
        let times_x = if acc == 0 { 0 } else { exp(log(acc) + j) };
        times_x ^ c
    })
}

/// Why a word could not be repaired.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FecError {
    /// More corrupted bytes than the code corrects.
    TooManyErrors,
}

/// Repairs `word` (payload then parity) in place. Returns how many bytes
/// were corrected (0 for an intact word).
pub fn correct(word: &mut [u8; CODEWORD_LEN]) -> Result<usize, FecError> {
    let s = syndromes(word);
    if s.iter().all(|&x| x == 0) {
        return Ok(0);
    }
    let (lambda, errors) = error_locator(&s)?;
    // Chien search: position k (0 = first byte) is power p = n - 1 - k; an
    // error there makes Lambda(alpha^-p) zero.
    let mut positions = [0usize; MAX_CORRECTABLE];
    let mut found = 0;
    for k in 0..CODEWORD_LEN {
        let p = CODEWORD_LEN - 1 - k;
        let x_inv = pow_alpha(255 - p % 255);
        if eval_low_first(&lambda[..=errors], x_inv) == 0 {
            if found == MAX_CORRECTABLE {
                return Err(FecError::TooManyErrors);
            }
            positions[found] = k;
            found += 1;
        }
    }
    if found != errors {
        return Err(FecError::TooManyErrors);
    }
    // Forney (first root alpha^0): e = X Omega(X^-1) / Lambda'(X^-1), with
    // Omega = S Lambda mod x^12.
    let mut omega = [0u8; PARITY_LEN];
    for (i, o) in omega.iter_mut().enumerate() {
        let mut acc = 0;
        for j in 0..=i.min(errors) {
            acc ^= mul(lambda[j], s[i - j]);
        }
        *o = acc;
    }
    for &k in &positions[..found] {
        let p = CODEWORD_LEN - 1 - k;
        let x = pow_alpha(p);
        let x_inv = pow_alpha(255 - p % 255);
        // Lambda' keeps the odd terms: sum over odd i of lambda_i x^(i-1).
        let x_inv2 = mul(x_inv, x_inv);
        let (mut derivative, mut power) = (0u8, 1u8);
        for &l in lambda[1..=errors].iter().step_by(2) {
            derivative ^= mul(l, power);
            power = mul(power, x_inv2);
        }
        if derivative == 0 {
            return Err(FecError::TooManyErrors);
        }
        let magnitude = mul(x, div(eval_low_first(&omega, x_inv), derivative));
        word[k] ^= magnitude;
    }
    // A word beyond the code's reach can still pass the search; the
    // syndromes of the result say whether it is a codeword.
    if syndromes(word).iter().any(|&x| x != 0) {
        return Err(FecError::TooManyErrors);
    }
    Ok(found)
}

/// Berlekamp-Massey: the error locator Lambda (lowest degree first) and its
/// degree, the number of errors.
fn error_locator(s: &[u8; PARITY_LEN]) -> Result<([u8; PARITY_LEN + 1], usize), FecError> {
    let mut c = [0u8; PARITY_LEN + 1];
    let mut b = [0u8; PARITY_LEN + 1];
    c[0] = 1;
    b[0] = 1;
    let (mut l, mut m, mut last_d) = (0usize, 1usize, 1u8);
    for n in 0..PARITY_LEN {
        let mut d = s[n];
        for i in 1..=l {
            d ^= mul(c[i], s[n - i]);
        }
        if d == 0 {
            m += 1;
            continue;
        }
        let coef = div(d, last_d);
        let before = c;
        for i in 0..=PARITY_LEN - m {
            c[i + m] ^= mul(coef, b[i]);
        }
        if 2 * l <= n {
            l = n + 1 - l;
            b = before;
            last_d = d;
            m = 1;
        } else {
            m += 1;
        }
    }
    if l > MAX_CORRECTABLE {
        return Err(FecError::TooManyErrors);
    }
    Ok((c, l))
}

/// Evaluates a polynomial stored lowest degree first at `x`.
fn eval_low_first(poly: &[u8], x: u8) -> u8 {
    poly.iter().rev().fold(0u8, |acc, &c| mul(acc, x) ^ c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    fn codeword(g: &mut SplitMix64) -> [u8; CODEWORD_LEN] {
        let mut payload = [0u8; PAYLOAD_LEN];
        for b in payload.iter_mut() {
            *b = g.next_u64() as u8;
        }
        let mut word = [0u8; CODEWORD_LEN];
        word[..PAYLOAD_LEN].copy_from_slice(&payload);
        word[PAYLOAD_LEN..].copy_from_slice(&parity(&payload));
        word
    }

    #[test]
    fn syndromes_from_the_remainder_equal_the_direct_ones() {
        let mut g = SplitMix64::new(21);
        for _ in 0..2000 {
            let mut word = codeword(&mut g);
            for _ in 0..(g.next_u64() % 8) {
                let k = (g.next_u64() % CODEWORD_LEN as u64) as usize;
                word[k] ^= g.next_u64() as u8;
            }
            let direct: [u8; PARITY_LEN] = core::array::from_fn(|j| horner_at_alpha_pow(&word, j));
            assert_eq!(syndromes(&word), direct);
        }
    }

    #[test]
    fn field_tables_are_a_field() {
        for a in 1..=255u8 {
            assert_eq!(mul(a, div(1, a)), 1, "inverse of {a}");
            assert_eq!(div(mul(a, 7), 7), a);
        }
        assert_eq!(pow_alpha(255), 1);
        assert_eq!(pow_alpha(8), 0x1D);
    }

    #[test]
    fn parity_table_equals_the_division_register() {
        let mut g = SplitMix64::new(8);
        for _ in 0..2000 {
            let word = codeword(&mut g);
            let mut words = [0u64; 3];
            for (k, &b) in word[..PAYLOAD_LEN].iter().enumerate() {
                words[k / 8] |= u64::from(b) << (8 * (k % 8));
            }
            assert_eq!(parity_by_table(&words), parity_by_lfsr(&words));
        }
    }

    #[test]
    fn parity_matches_the_reed_solomon_crate() {
        let enc = reed_solomon::Encoder::new(PARITY_LEN);
        let mut g = SplitMix64::new(3);
        for _ in 0..500 {
            let word = codeword(&mut g);
            let reference = enc.encode(&word[..PAYLOAD_LEN]);
            assert_eq!(reference.ecc(), &word[PAYLOAD_LEN..]);
            assert!(syndromes(&word).iter().all(|&x| x == 0));
        }
    }

    #[test]
    fn repairs_up_to_six_bytes_anywhere() {
        let mut g = SplitMix64::new(11);
        for trial in 0..3000 {
            let clean = codeword(&mut g);
            let mut word = clean;
            let errors = trial % (MAX_CORRECTABLE + 1);
            let mut hit = [false; CODEWORD_LEN];
            let mut placed = 0;
            while placed < errors {
                let k = (g.next_u64() % CODEWORD_LEN as u64) as usize;
                if !hit[k] {
                    hit[k] = true;
                    word[k] ^= (g.next_u64() % 255 + 1) as u8;
                    placed += 1;
                }
            }
            assert_eq!(correct(&mut word), Ok(errors), "trial {trial}");
            assert_eq!(word, clean, "trial {trial}");
        }
    }

    #[test]
    fn refuses_more_than_it_can_repair_and_agrees_with_the_reference() {
        let dec = reed_solomon::Decoder::new(PARITY_LEN);
        let mut g = SplitMix64::new(5);
        let mut refused = 0;
        for _ in 0..3000 {
            let clean = codeword(&mut g);
            let mut word = clean;
            let errors = MAX_CORRECTABLE + 1 + (g.next_u64() % 6) as usize;
            let mut hit = [false; CODEWORD_LEN];
            let mut placed = 0;
            while placed < errors {
                let k = (g.next_u64() % CODEWORD_LEN as u64) as usize;
                if !hit[k] {
                    hit[k] = true;
                    word[k] ^= (g.next_u64() % 255 + 1) as u8;
                    placed += 1;
                }
            }
            let reference = word;
            let ours = correct(&mut word);
            let theirs = dec.correct(&reference, None);
            match ours {
                Err(FecError::TooManyErrors) => refused += 1,
                // A miscorrection lands on another codeword, never the sent one.
                Ok(_) => assert_ne!(word, clean),
            }
            if let (Ok(_), Ok(t)) = (ours, theirs) {
                assert_eq!(&word[..PAYLOAD_LEN], t.data());
            }
        }
        // Miscorrections past half the distance are rare (about 1e-3 here).
        assert!(refused >= 2990, "refused {refused} of 3000");
    }

    #[test]
    fn never_panics_on_any_word() {
        let mut g = SplitMix64::new(99);
        for _ in 0..20_000 {
            let mut word = [0u8; CODEWORD_LEN];
            for b in word.iter_mut() {
                *b = g.next_u64() as u8;
            }
            let _ = correct(&mut word);
        }
        let mut zeros = [0u8; CODEWORD_LEN];
        assert_eq!(correct(&mut zeros), Ok(0));
        let mut ones = [0xFFu8; CODEWORD_LEN];
        let _ = correct(&mut ones);
    }
}
