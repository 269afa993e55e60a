//! NumPy's `Generator(PCG64(SeedSequence(entropy)))`: the bit generator and the uniform-based draws.
//!
//! Sources: `numpy/random/_pcg64.pyx` and `src/pcg64/pcg64.h` (seeding, the 32-bit buffer),
//! `numpy/random/_generator.pyx` (`random`, `uniform`, `integers`, `choice`) and
//! `src/distributions/distributions.c` (`random_bounded_uint64_fill`, Lemire's bounded integers).

use std::convert::Infallible;

use rand_core::TryRng;
use rand_pcg::Pcg64;

use crate::seed_sequence::{EntropyInt, SeedSequence};
use crate::RandomError;

/// A NumPy `default_rng(entropy)` stream: PCG64 seeded through `SeedSequence`, with NumPy's
/// persistent 32-bit buffer (one 64-bit output serves two 32-bit draws, low half first).
#[derive(Clone)]
pub struct Generator {
    pcg: Pcg64,
    buffered_u32: Option<u32>,
}

impl std::fmt::Debug for Generator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Generator").field("buffered_u32", &self.buffered_u32).finish_non_exhaustive()
    }
}

impl Generator {
    /// `default_rng([k1, k2, ...])` for entropy integers that fit in 64 bits.
    pub fn from_entropy(entropy: &[u64]) -> Self {
        let ints: Vec<EntropyInt> = entropy.iter().map(|&k| EntropyInt::from(k)).collect();
        Self::from_seed_sequence(&SeedSequence::new(&ints))
    }

    /// `default_rng(SeedSequence(...))`.
    pub fn from_seed_sequence(seq: &SeedSequence) -> Self {
        let s = seq.generate_state_u64(4);
        let initstate = (u128::from(s[0]) << 64) | u128::from(s[1]);
        let initseq = (u128::from(s[2]) << 64) | u128::from(s[3]);
        // pcg64_srandom_r and rand_pcg's constructor take the same two steps (SPEC section 7).
        Self { pcg: Pcg64::new(initstate, initseq), buffered_u32: None }
    }

    /// The next raw 64-bit output (`bit_generator.random_raw()`).
    #[inline]
    pub fn next_raw_u64(&mut self) -> u64 {
        match self.pcg.try_next_u64() {
            Ok(v) => v,
            Err(never) => match never {},
        }
    }

    /// NumPy's `next_uint32`: the high half of the previous 64-bit output if one is buffered,
    /// else the low half of a fresh one (its high half is kept for the next call).
    #[inline]
    pub fn next_buffered_u32(&mut self) -> u32 {
        if let Some(v) = self.buffered_u32.take() {
            return v;
        }
        let next = self.next_raw_u64();
        self.buffered_u32 = Some((next >> 32) as u32);
        next as u32
    }

    /// `random()`: a double in [0, 1) with 53 random bits.
    #[inline]
    pub fn random(&mut self) -> f64 {
        (self.next_raw_u64() >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0)
    }

    /// `uniform(low, high)` = `low + (high - low) * random()`.
    #[inline]
    pub fn uniform(&mut self, low: f64, high: f64) -> f64 {
        let range = high - low;
        low + range * self.random()
    }

    /// `integers(high)`: an integer in `0..high` (NumPy's default int64 path).
    pub fn integers(&mut self, high: i64) -> Result<i64, RandomError> {
        self.integers_range(0, high)
    }

    /// `integers(low, high)`: an integer in `low..high`, by Lemire's method on 32-bit buffered draws
    /// when the range fits in 32 bits (`random_bounded_uint64_fill`), on 64-bit draws otherwise.
    pub fn integers_range(&mut self, low: i64, high: i64) -> Result<i64, RandomError> {
        if high <= low {
            return Err(RandomError::EmptyRange(i128::from(high) - i128::from(low)));
        }
        let rng = (high as i128 - low as i128 - 1) as u64;
        let draw = if rng == 0 {
            0
        } else if rng < 0xffff_ffff {
            u64::from(self.bounded_lemire_u32(rng as u32))
        } else if rng == 0xffff_ffff {
            u64::from(self.next_buffered_u32())
        } else if rng == u64::MAX {
            self.next_raw_u64()
        } else {
            self.bounded_lemire_u64(rng)
        };
        Ok((low as i128 + draw as i128) as i64)
    }

    fn bounded_lemire_u32(&mut self, rng: u32) -> u32 {
        let rng_excl = rng + 1;
        let mut m = u64::from(self.next_buffered_u32()) * u64::from(rng_excl);
        let mut leftover = m as u32;
        if leftover < rng_excl {
            let threshold = (u32::MAX - rng) % rng_excl;
            while leftover < threshold {
                m = u64::from(self.next_buffered_u32()) * u64::from(rng_excl);
                leftover = m as u32;
            }
        }
        (m >> 32) as u32
    }

    fn bounded_lemire_u64(&mut self, rng: u64) -> u64 {
        let rng_excl = rng + 1;
        let mut m = u128::from(self.next_raw_u64()) * u128::from(rng_excl);
        let mut leftover = m as u64;
        if leftover < rng_excl {
            let threshold = (u64::MAX - rng) % rng_excl;
            while leftover < threshold {
                m = u128::from(self.next_raw_u64()) * u128::from(rng_excl);
                leftover = m as u64;
            }
        }
        (m >> 64) as u64
    }

    /// `choice(n, p=p)`: the index `k` with `cdf[k-1] <= u < cdf[k]`, where `cdf` is the running sum
    /// of `p` divided by its last entry and `u = random()`. Validates `p` as NumPy does: no NaN, no
    /// negative entry, sum within sqrt(machine epsilon) of 1 (Kahan-summed).
    pub fn choice_p(&mut self, p: &[f64]) -> Result<usize, RandomError> {
        validate_probabilities(p)?;
        Ok(self.choice_p_prevalidated(p))
    }

    /// `choice` with `p` already checked by [`validate_probabilities`]: numpy's cumulative sum of
    /// `p` over its last entry, then a search of one draw.
    pub fn choice_p_prevalidated(&mut self, p: &[f64]) -> usize {
        let mut on_stack = [0.0f64; 16];
        let mut heap;
        let cdf: &mut [f64] = if p.len() <= on_stack.len() {
            &mut on_stack[..p.len()]
        } else {
            heap = vec![0.0; p.len()];
            &mut heap
        };
        cumulative_over_last(p, cdf);
        self.search(cdf)
    }

    /// `choice(N, p=p)` from `p`'s [`Cdf`] (made once for a distribution drawn from many times:
    /// the draws of [`Generator::choice_p_prevalidated`] on `p`).
    #[inline]
    pub fn choice_cdf<const N: usize>(&mut self, cdf: &Cdf<N>) -> usize {
        self.search(&cdf.0)
    }

    /// searchsorted(cdf, random(), side='right'): the number of entries <= the draw.
    #[inline]
    fn search(&mut self, cdf: &[f64]) -> usize {
        let u = self.random();
        cdf.iter().take_while(|&&c| c <= u).count()
    }

    /// `choice(items)`: a uniformly drawn element, as `items[integers(len)]`.
    pub fn choice<'a, T>(&mut self, items: &'a [T]) -> Result<&'a T, RandomError> {
        if items.is_empty() {
            return Err(RandomError::EmptyChoice);
        }
        let k = self.integers(items.len() as i64)?;
        Ok(&items[k as usize])
    }
}

/// numpy's `cdf = p.cumsum(); cdf /= cdf[-1]` into `cdf` (as long as `p`).
fn cumulative_over_last(p: &[f64], cdf: &mut [f64]) {
    let mut total = 0.0;
    for (c, &pk) in cdf.iter_mut().zip(p) {
        total += pk;
        *c = total;
    }
    let last = total;
    for c in cdf.iter_mut() {
        *c /= last;
    }
}

/// The cumulative distribution `choice(N, p=p)` searches, made once for a `p` that is drawn
/// from many times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cdf<const N: usize>([f64; N]);

impl<const N: usize> Cdf<N> {
    /// `p`'s, checked as `choice` checks it ([`validate_probabilities`]).
    pub fn new(p: &[f64; N]) -> Result<Self, RandomError> {
        validate_probabilities(p)?;
        let mut cdf = [0.0; N];
        cumulative_over_last(p, &mut cdf);
        Ok(Self(cdf))
    }
}

/// NumPy's checks on `choice(..., p=p)`.
pub fn validate_probabilities(p: &[f64]) -> Result<(), RandomError> {
    if p.is_empty() {
        return Err(RandomError::EmptyChoice);
    }
    // Kahan summation, as numpy's `kahan_sum`.
    let (mut sum, mut comp) = (0.0f64, 0.0f64);
    for &x in p {
        let y = x - comp;
        let t = sum + y;
        comp = (t - sum) - y;
        sum = t;
    }
    if let Some((index, &value)) = p.iter().enumerate().find(|(_, v)| !v.is_finite() || **v < 0.0) {
        return Err(RandomError::NegativeProbability { index, value });
    }
    let atol = f64::EPSILON.sqrt();
    if (sum - 1.0).abs() > atol {
        return Err(RandomError::NotNormalized(sum));
    }
    Ok(())
}

impl TryRng for Generator {
    type Error = Infallible;

    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        Ok(self.next_buffered_u32())
    }

    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        Ok(self.next_raw_u64())
    }

    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        for chunk in dst.chunks_mut(8) {
            let bytes = self.next_raw_u64().to_le_bytes();
            chunk.copy_from_slice(&bytes[..chunk.len()]);
        }
        Ok(())
    }
}
