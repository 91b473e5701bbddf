//! The traces' float format, `{x:.9e}` (ten significant digits, correctly rounded), written
//! without `core::fmt` for the values it can do exactly in integers.
//!
//! # Method
//! A finite non-zero `x` is `m·2^q` exactly (`m` < 2⁵³ an integer). Its ten digits are
//! `N = round(|x|·10^(9−e))` with `e = ⌊log₁₀|x|⌋`, `10⁹ ≤ N < 10¹⁰`, rounded half to even, which
//! is what `core`'s exact formatting does. `N` is computed from `m·2^q·10^k` in 128-bit integers:
//! for `k ≥ 0` as `(m·10^k) / 2^−q` (or `· 2^q`), for `k < 0` as `(m·2^q) / 10^−k` — one
//! integer division (a shift for `2^−q`) with its remainder, so the rounding decision is exact.
//! `e` starts at `⌊log₁₀ 2^E⌋` of the binary exponent `E` and is corrected by one when `N` falls
//! outside `[10⁹, 10¹⁰)` (also when rounding carries to `10¹⁰`).
//!
//! # Limitations
//! Only where the integers fit in 128 bits (`k ≤ 22`, i.e. `|x| ≳ 10⁻¹³`, and the shifts
//! in range, `|x| ≲ 10³⁰`; zero is written directly): subnormals, non-finite values and magnitudes outside that
//! range return `false` and the caller uses `core::fmt`, so the text is `{x:.9e}`'s for every
//! input (tested against it on random bit patterns, random magnitudes and constructed ties).
//! Why: the trace CSV is a run's largest output; `core`'s formatter spent ≈ 1000
//! instructions a value (21 % of `run wall_5m.toml`).

/// `10^k` for `k` in `0..=38`.
const POW10: [u128; 39] = {
    let mut t = [1u128; 39];
    let mut i = 1;
    while i < 39 {
        t[i] = t[i - 1] * 10;
        i += 1;
    }
    t
};

/// `round_half_even(num / den)` for `den > 0`, as `u64` if it fits.
fn div_round(num: u128, den: u128) -> Option<u64> {
    let (q, r) = (num / den, num % den);
    // Compare 2·r with den without overflow: r < den, so r ≥ den − r decides.
    let up = match r.cmp(&(den - r)) {
        std::cmp::Ordering::Greater => true,
        std::cmp::Ordering::Equal => q % 2 == 1,
        std::cmp::Ordering::Less => false,
    };
    u64::try_from(q + u128::from(up)).ok()
}

/// `round_half_even(num / 2^s)` for `1 ≤ s < 128` (shifts: no 128-bit division).
fn shift_round(num: u128, s: u32) -> Option<u64> {
    let q = num >> s;
    let r = num & ((1u128 << s) - 1);
    let half = 1u128 << (s - 1);
    let up = r > half || (r == half && q & 1 == 1);
    u64::try_from(q + u128::from(up)).ok()
}

/// `round_half_even(m·2^q·10^k)`, or `None` where the 128-bit integers do not hold it.
fn scaled(m: u64, q: i32, k: i32) -> Option<u64> {
    let m = u128::from(m);
    if k >= 0 {
        if k > 22 {
            return None;
        }
        let num = m * POW10[k as usize];
        if q >= 0 {
            let q = q as u32;
            if q >= num.leading_zeros() {
                return None;
            }
            u64::try_from(num << q).ok()
        } else {
            let s = q.unsigned_abs();
            if s >= 128 {
                return None;
            }
            shift_round(num, s)
        }
    } else {
        let j = k.unsigned_abs();
        if j > 38 {
            return None;
        }
        let den = POW10[j as usize];
        if q >= 0 {
            let q = q as u32;
            if q >= m.leading_zeros() {
                return None;
            }
            div_round(m << q, den)
        } else {
            let s = q.unsigned_abs();
            if s >= den.leading_zeros() {
                return None;
            }
            div_round(m, den << s)
        }
    }
}

/// Appends the bytes of `{x:.9e}` to `buf` and returns `true`, or leaves `buf` untouched and
/// returns `false` where the method does not apply (module docs): subnormal, non-finite, or a
/// magnitude outside the 128-bit range. Zero is `0.000000000e0` (with `-` for `-0.0`).
pub(crate) fn push_exp9(buf: &mut Vec<u8>, x: f64) -> bool {
    let bits = x.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i32;
    let frac = bits & ((1u64 << 52) - 1);
    if biased == 0 && frac == 0 {
        if bits >> 63 == 1 {
            buf.push(b'-');
        }
        buf.extend_from_slice(b"0.000000000e0");
        return true;
    }
    if biased == 0 || biased == 0x7ff {
        return false;
    }
    let (m, q) = (frac | (1u64 << 52), biased - 1075);
    // ⌊log₁₀ 2^E⌋ for |x| in [2^E, 2^(E+1)) (78913/2¹⁸ = log₁₀ 2 to 6 digits, exact floor for
    // |E| < 1100): the decimal exponent is it or one more, which the loop finds.
    let mut e = ((biased - 1023) * 78_913) >> 18;
    for _ in 0..4 {
        let Some(n) = scaled(m, q, 9 - e) else {
            return false;
        };
        if n < 1_000_000_000 {
            e -= 1;
        } else if n >= 10_000_000_000 {
            e += 1;
        } else {
            // `-d.ddddddddde-ddd` at most: 17 bytes.
            let mut out = [0u8; 20];
            let mut i = 0;
            if x < 0.0 {
                out[i] = b'-';
                i += 1;
            }
            let lead = n / 1_000_000_000;
            let mut r = n % 1_000_000_000;
            out[i] = b'0' + lead as u8;
            out[i + 1] = b'.';
            for d in out[i + 2..i + 11].iter_mut().rev() {
                *d = b'0' + (r % 10) as u8;
                r /= 10;
            }
            i += 11;
            out[i] = b'e';
            i += 1;
            if e < 0 {
                out[i] = b'-';
                i += 1;
            }
            let u = e.unsigned_abs();
            let width = if u >= 100 {
                3
            } else if u >= 10 {
                2
            } else {
                1
            };
            let mut v = u;
            for d in out[i..i + width].iter_mut().rev() {
                *d = b'0' + (v % 10) as u8;
                v /= 10;
            }
            i += width;
            buf.extend_from_slice(&out[..i]);
            return true;
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reference(x: f64) -> String {
        format!("{x:.9e}")
    }

    fn ours(x: f64) -> Option<String> {
        let mut s = Vec::new();
        push_exp9(&mut s, x).then(|| String::from_utf8(s).expect("ASCII"))
    }

    /// Every case: our text where the method applies equals `core`'s; where it does not, the
    /// caller's fallback is `core` itself.
    fn check(x: f64, applied: &mut usize) {
        if let Some(s) = ours(x) {
            assert_eq!(s, reference(x), "x = {x:e} (bits {:#x})", x.to_bits());
            *applied += 1;
        }
    }

    /// xorshift64*: a fixed, dependency-free stream of test inputs.
    fn stream(seed: u64) -> impl Iterator<Item = u64> {
        let mut s = seed;
        std::iter::from_fn(move || {
            s ^= s >> 12;
            s ^= s << 25;
            s ^= s >> 27;
            Some(s.wrapping_mul(0x2545_F491_4F6C_DD1D))
        })
    }

    #[test]
    fn random_bit_patterns_format_as_core_does() {
        let mut applied = 0;
        for b in stream(0x9E37_79B9_7F4A_7C15).take(300_000) {
            check(f64::from_bits(b), &mut applied);
        }
        // About 60 of the 2046 binary exponents (10⁻¹³ … 10³⁰) are in range.
        assert!(applied > 5_000, "{applied}");
    }

    #[test]
    fn trace_magnitudes_format_as_core_does() {
        // Uniform in log|x| over 10⁻¹⁴ … 10¹², both signs: every magnitude a trace holds.
        let mut applied = 0;
        for b in stream(42).take(300_000) {
            let u = (b >> 11) as f64 / (1u64 << 53) as f64;
            let x = 10f64.powf(-14.0 + 26.0 * u);
            check(if b & 1 == 0 { x } else { -x }, &mut applied);
        }
        // All but the decade below 10⁻¹³ (1/26 of the log range, left to core): ≈ 288 500.
        assert!(applied > 280_000, "{applied}");
    }

    #[test]
    fn exact_ties_round_half_to_even_as_core_does() {
        // Integers with an 11th digit 5 and nothing after it, and halves after 10 digits: exact
        // ties between two 10-digit results, in both parities.
        let mut applied = 0;
        for b in stream(7).take(20_000) {
            let n = 1_000_000_000 + b % 9_000_000_000;
            check((n * 10 + 5) as f64, &mut applied);
            check(n as f64 + 0.5, &mut applied);
            check(-(n as f64 + 0.5), &mut applied);
        }
        // Powers of ten and their neighbours (the exponent estimate's edges), carries to 10¹⁰.
        for e in -13..=29 {
            let p = 10f64.powi(e);
            for x in [
                p,
                p.next_up(),
                p.next_down(),
                9.9999999995 * p,
                9.99999999949 * p,
            ] {
                check(x, &mut applied);
            }
        }
        for x in [
            1.375000030e-1,
            5.310541957e5,
            1.0,
            0.1,
            0.5,
            2.5e-7,
            123_456.789,
        ] {
            check(x, &mut applied);
        }
        assert!(applied > 60_000, "{applied}");
    }

    #[test]
    fn zeros_format_as_core_does_and_the_rest_is_left_to_core() {
        for x in [0.0, -0.0] {
            assert_eq!(ours(x).as_deref(), Some(reference(x).as_str()), "{x}");
        }
        for x in [5e-324, -2.2e-310, f64::NAN, f64::INFINITY, -f64::INFINITY] {
            assert_eq!(ours(x), None, "{x}");
        }
    }
}
