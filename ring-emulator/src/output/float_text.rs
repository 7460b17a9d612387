//! `f64` as text, exactly as `format!("{v}")` writes it, but faster.
//!
//! Hand-written because ryu gives the shortest round-trip digits fast, but
//! in its own layout (`1e-7`, `123.0`), while the trace format promises
//! Display's positional one (`0.0000001`, `123`), and no crate writes that
//! form fast. (Where two shortest digit strings are equally near, ryu takes
//! the even one and Display the one above; this takes Display's.)

use std::fmt::Write as _;

/// Appends `v` to `s` exactly as `write!(s, "{v}")` would: the shortest
/// digits that read back to `v`, positional (never an exponent), no `.0`
/// on integral values, `-0`, `NaN`, `inf`, `-inf`.
pub(crate) fn push_f64(s: &mut String, v: f64) {
    if v.is_finite() {
        let mut buf = ryu::Buffer::new();
        let text = buf.format_finite(v);
        // Most numbers: ryu's `12.34`, `0.001234`, `1234000.0` are Display's
        // text but for the `.0` of an integer.
        if !may_be_tie(v) && !text.as_bytes().contains(&b'e') {
            s.push_str(text.strip_suffix(".0").unwrap_or(text));
            return;
        }
        if let Some(mut d) = Decimal::parse(text) {
            d.round_ties_up(v);
            d.push(s);
            return;
        }
    }
    let _ = write!(s, "{v}");
}

/// A decimal number: `0.DIGITS * 10^point`, zero if there are no digits.
struct Decimal {
    negative: bool,
    /// Significant digits (ASCII), no leading or trailing zeros.
    digits: [u8; Decimal::MAX_DIGITS],
    len: usize,
    point: i32,
}

impl Decimal {
    /// ryu writes at most 17 significant digits, and a `.0` after an integer
    /// of up to 16.
    const MAX_DIGITS: usize = 24;

    /// Reads ryu's text (`-0.0`, `12.34`, `0.001234`, `1234000.0`, `1e-7`,
    /// `-1.5e20`); `None` for anything else.
    fn parse(text: &str) -> Option<Decimal> {
        let (negative, unsigned) = match text.strip_prefix('-') {
            Some(rest) => (true, rest),
            None => (false, text),
        };
        let (mantissa, exponent) = match unsigned.split_once('e') {
            Some((m, e)) => (m, e.parse::<i32>().ok()?),
            None => (unsigned, 0),
        };
        let mut d = Decimal {
            negative,
            digits: [b'0'; Decimal::MAX_DIGITS],
            len: 0,
            point: 0,
        };
        let (mut seen_digit, mut seen_point, mut leading) = (false, false, true);
        for b in mantissa.bytes() {
            match b {
                b'.' if !seen_point => seen_point = true,
                b'0'..=b'9' => {
                    seen_digit = true;
                    if leading && b == b'0' {
                        // Leading zeros after the point move it.
                        d.point -= i32::from(seen_point);
                        continue;
                    }
                    leading = false;
                    *d.digits.get_mut(d.len)? = b;
                    d.len += 1;
                    d.point += i32::from(!seen_point);
                }
                _ => return None,
            }
        }
        if !seen_digit {
            return None;
        }
        while d.len > 0 && d.digits[d.len - 1] == b'0' {
            d.len -= 1;
        }
        d.point = d.point.checked_add(exponent)?;
        // An f64 lies within 10^-324 and 10^309.
        (-400..=400).contains(&d.point).then_some(d)
    }

    /// ryu breaks a tie between two shortest candidates to the even one,
    /// Display to the larger magnitude: where `v` lies exactly halfway,
    /// take the one above.
    fn round_ties_up(&mut self, v: f64) {
        let Some(last) = self.len.checked_sub(1) else {
            return;
        };
        // ryu's pick below a tie is even, so the digit above needs no carry
        // (`b'0'` is even too).
        if !self.digits[last].is_multiple_of(2) {
            return;
        }
        let d = self.digits[..self.len].iter().try_fold(0u64, |d, &x| {
            d.checked_mul(10)?.checked_add(u64::from(x - b'0'))
        });
        if d.is_some_and(|d| is_tie(v, d, self.point - self.len as i32)) {
            self.digits[last] += 1;
        }
    }

    /// Writes the number positionally, as Display does.
    fn push(&self, s: &mut String) {
        if self.negative {
            s.push('-');
        }
        let digits = &self.digits[..self.len];
        if digits.is_empty() {
            s.push('0');
        } else if self.point <= 0 {
            s.push_str("0.");
            push_zeros(s, self.point.unsigned_abs() as usize);
            push_ascii(s, digits);
        } else if (self.point as usize) < digits.len() {
            let (before, after) = digits.split_at(self.point as usize);
            push_ascii(s, before);
            s.push('.');
            push_ascii(s, after);
        } else {
            push_ascii(s, digits);
            push_zeros(s, self.point as usize - digits.len());
        }
    }
}

/// `2|v|` as `odd * 2^exponent`; `None` for zero.
fn twice_in_binary(v: f64) -> Option<(u64, i32)> {
    let bits = v.to_bits();
    let exponent = ((bits >> 52) & 0x7ff) as i32;
    let fraction = bits & ((1 << 52) - 1);
    let (m, e) = if exponent == 0 {
        (fraction, -1074)
    } else {
        (fraction | 1 << 52, exponent - 1075)
    };
    if m == 0 {
        return None;
    }
    let zeros = m.trailing_zeros();
    Some((m >> zeros, e + 1 + zeros as i32))
}

/// False where `v` cannot be halfway between two numbers of at most 17
/// significant digits (see [`is_tie`]: `2|v| = odd * 2^k` with `5^|k|`
/// below `2^58`, so `|k| <= 24`): almost every number with a fraction.
fn may_be_tie(v: f64) -> bool {
    twice_in_binary(v).is_some_and(|(_, k)| (-30..=30).contains(&k))
}

/// Whether `|v|` is exactly `(d + 1/2) * 10^k`.
fn is_tie(v: f64, d: u64, k: i32) -> bool {
    // 2|v| = odd * 2^e against (2d + 1) * 5^k * 2^k: the odd parts and the
    // powers of two must agree.
    let Some((odd, e)) = twice_in_binary(v) else {
        return false;
    };
    if e != k {
        return false;
    }
    let (odd, half) = (u128::from(odd), u128::from(d) * 2 + 1);
    let Some(five) = 5u128.checked_pow(k.unsigned_abs()) else {
        return false;
    };
    if k >= 0 {
        half.checked_mul(five) == Some(odd)
    } else {
        odd.checked_mul(five) == Some(half)
    }
}

/// Appends ASCII bytes (digits here).
fn push_ascii(s: &mut String, ascii: &[u8]) {
    if let Ok(t) = std::str::from_utf8(ascii) {
        s.push_str(t);
    }
}

fn push_zeros(s: &mut String, mut n: usize) {
    const ZEROS: &str = "0000000000000000000000000000000000000000000000000000000000000000";
    while n > 0 {
        let k = n.min(ZEROS.len());
        s.push_str(&ZEROS[..k]);
        n -= k;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn text(v: f64) -> String {
        let mut s = String::new();
        push_f64(&mut s, v);
        s
    }

    fn check(v: f64) {
        assert_eq!(text(v), format!("{v}"), "bits {:#018x}", v.to_bits());
    }

    #[test]
    fn edge_cases_read_as_display_writes_them() {
        let cases = [
            0.0,
            -0.0,
            5e-324,
            -5e-324,
            1e-323,
            2.225073858507201e-308,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            1e-7,
            1e-6,
            1e-5,
            1e15,
            1e16,
            1e17,
            1e21,
            1e22,
            1e23,
            0.1,
            0.2 + 0.1,
            123456789.0,
            1.5,
            -2.5e-10,
            123.0,
            -1.0,
            9007199254740992.0,
            9007199254740993.0,
            // Halfway between two shortest candidates (.2 and .3).
            1e15 + 0.25,
            780543710870590.0 + 0.25,
            -(780543710870590.0 + 0.75),
            2.5,
            0.125,
            4503599627370495.5,
            18446744073709551616.0,
            1.7976931348623157e300,
            f64::NAN,
            -f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for v in cases {
            check(v);
        }
        for e in -320..=308 {
            let p: f64 = format!("1e{e}").parse().unwrap();
            check(p);
            check(-p);
            check(1.5 * p);
            check(p * (1.0 + f64::EPSILON));
        }
        for e in -1074..=1023 {
            check(2f64.powi(e));
        }
    }

    #[test]
    fn appends_after_what_is_there() {
        let mut s = String::from("t,");
        push_f64(&mut s, 1e-7);
        push_f64(&mut s, 2.0);
        assert_eq!(s, "t,0.00000012");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20000))]

        #[test]
        fn any_bits_read_as_display_writes_them(v in any::<u64>().prop_map(f64::from_bits)) {
            prop_assert_eq!(text(v), format!("{v}"));
        }

        #[test]
        fn any_trace_sized_value_reads_as_display_writes_it(v in -1e4f64..1e4) {
            prop_assert_eq!(text(v), format!("{v}"));
        }

        /// Few fraction bits: many values lie halfway between two shortest
        /// candidates (1000000000000000.25).
        #[test]
        fn halfway_values_read_as_display_writes_them(
            m in (1u64 << 52)..(1u64 << 53),
            e in -12i32..=20,
            negative in any::<bool>(),
        ) {
            let v = m as f64 * 2f64.powi(e) * if negative { -1.0 } else { 1.0 };
            prop_assert_eq!(text(v), format!("{v}"));
        }

        #[test]
        fn halfway_subnormals_and_giants_read_as_display_writes_them(
            m in 1u64..(1u64 << 53),
            e in prop_oneof![-1074i32..=-1000, 900i32..=971],
        ) {
            let v = m as f64 * 2f64.powi(e);
            prop_assert_eq!(text(v), format!("{v}"));
        }
    }
}
