//! The seeded generator of the optimiser and the sensitivity designs: xoshiro256** (Blackman &
//! Vigna, "Scrambled linear pseudorandom number generators", ACM TOMS 47, 2021), its 256-bit
//! state filled from the 64-bit seed by SplitMix64 (Steele, Lea & Flood 2014), as its authors
//! recommend.
//!
//! Uniform doubles take the top 53 bits: `u = (x >> 11)·2⁻⁵³ ∈ [0, 1)`. Integers below `n` use
//! Lemire's multiply-and-reject (unbiased).
//!
//! # Limitations
//! Not cryptographic. Period `2²⁵⁶ − 1`; streams from different seeds are not proven
//! independent, only decorrelated by SplitMix64.

/// A xoshiro256** generator.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rng {
    s: [u64; 4],
}

/// One SplitMix64 step: advances `state` and returns the mixed output.
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    /// The generator for `seed` (any value, 0 included).
    pub fn new(seed: u64) -> Self {
        let mut sm = seed;
        let s = [
            splitmix64(&mut sm),
            splitmix64(&mut sm),
            splitmix64(&mut sm),
            splitmix64(&mut sm),
        ];
        Self { s }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let result = self.s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        result
    }

    /// A uniform double in `[0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        #[expect(clippy::cast_precision_loss, reason = "53 bits are exact in an f64")]
        let top = (self.next_u64() >> 11) as f64;
        top * (1.0 / (1u64 << 53) as f64)
    }

    /// A uniform integer in `0..n` (`n > 0`; 0 when `n == 0`).
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            return 0;
        }
        let n = n as u64;
        loop {
            let m = u128::from(self.next_u64()) * u128::from(n);
            #[expect(
                clippy::cast_possible_truncation,
                reason = "the low word of the product"
            )]
            let low = m as u64;
            if low >= n.wrapping_neg() % n {
                #[expect(clippy::cast_possible_truncation, reason = "the high word is below n")]
                return (m >> 64) as usize;
            }
        }
    }

    /// A fair coin.
    pub fn coin(&mut self) -> bool {
        self.next_u64() >> 63 == 1
    }

    /// Shuffles `v` in place (Fisher–Yates).
    pub fn shuffle<T>(&mut self, v: &mut [T]) {
        for i in (1..v.len()).rev() {
            let j = self.below(i + 1);
            v.swap(i, j);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Rng;

    /// The reference xoshiro256** output for the state [1, 2, 3, 4] (the authors' C code):
    /// 11520, 0, 1509978240, 1215971899390074240.
    #[test]
    fn matches_the_reference_sequence() {
        let mut r = Rng { s: [1, 2, 3, 4] };
        let got: Vec<u64> = (0..4).map(|_| r.next_u64()).collect();
        assert_eq!(got, [11520, 0, 1_509_978_240, 1_215_971_899_390_074_240]);
    }

    /// 10⁵ uniforms: mean 1/2 and variance 1/12 within 5 standard errors
    /// (σ_mean = √(1/12/10⁵) ≈ 9.1e-4); every draw of `below(7)` in range, all values hit.
    #[test]
    fn uniform_moments_and_below() {
        let mut r = Rng::new(42);
        let n = 100_000;
        let xs: Vec<f64> = (0..n).map(|_| r.uniform()).collect();
        let mean = xs.iter().sum::<f64>() / f64::from(n);
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / f64::from(n);
        assert!((mean - 0.5).abs() < 5.0 * 9.1e-4, "mean {mean}");
        assert!((var - 1.0 / 12.0).abs() < 2e-3, "variance {var}");
        assert!(xs.iter().all(|&x| (0.0..1.0).contains(&x)));
        let mut hits = [0usize; 7];
        for _ in 0..7000 {
            hits[r.below(7)] += 1;
        }
        assert!(hits.iter().all(|&h| h > 800), "{hits:?}");
    }
}
