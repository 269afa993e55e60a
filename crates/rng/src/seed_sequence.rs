//! NumPy's `SeedSequence` (numpy/random/bit_generator.pyx), SPEC section 7.
//!
//! The algorithm is M.E. O'Neill's `seed_seq` improvement as adopted by NumPy: the entropy words are
//! hashed into a pool of four 32-bit words, every word is mixed into every other, and
//! `generate_state` hashes the pool once more into the requested words.

use crate::RandomError;

const INIT_A: u32 = 0x43b0_d7e5;
const MULT_A: u32 = 0x931e_8875;
const INIT_B: u32 = 0x8b51_f9dd;
const MULT_B: u32 = 0x58f3_8ded;
const MIX_MULT_L: u32 = 0xca01_f9dd;
const MIX_MULT_R: u32 = 0x4973_f715;
const XSHIFT: u32 = 16;
const POOL_SIZE: usize = 4;

/// A non-negative integer of any size, as NumPy accepts in an entropy list; stored as 32-bit words,
/// least significant first (zero is one word 0).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EntropyInt(Vec<u32>);

impl EntropyInt {
    /// The 32-bit words of the integer, least significant first.
    pub fn words(&self) -> &[u32] {
        &self.0
    }

    /// Parses a non-negative decimal integer of any length.
    pub fn parse_decimal(text: &str) -> Result<Self, RandomError> {
        let text = text.trim();
        if text.is_empty() || !text.bytes().all(|b| b.is_ascii_digit()) {
            return Err(RandomError::BadEntropy(text.to_string()));
        }
        // Schoolbook multiply-add in base 2^32.
        let mut words: Vec<u32> = vec![0];
        for digit in text.bytes().map(|b| u64::from(b - b'0')) {
            let mut carry = digit;
            for w in words.iter_mut() {
                let v = u64::from(*w) * 10 + carry;
                *w = v as u32;
                carry = v >> 32;
            }
            if carry > 0 {
                words.push(carry as u32);
            }
        }
        Ok(Self(words))
    }
}

impl From<u64> for EntropyInt {
    fn from(v: u64) -> Self {
        let lo = v as u32;
        let hi = (v >> 32) as u32;
        if hi == 0 {
            Self(vec![lo])
        } else {
            Self(vec![lo, hi])
        }
    }
}

impl From<u128> for EntropyInt {
    fn from(v: u128) -> Self {
        let mut words = Vec::new();
        let mut rest = v;
        loop {
            words.push(rest as u32);
            rest >>= 32;
            if rest == 0 {
                break;
            }
        }
        Self(words)
    }
}

/// NumPy's `SeedSequence(entropy)` with no spawn key and the default pool size of 4.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SeedSequence {
    pool: [u32; POOL_SIZE],
}

impl SeedSequence {
    /// Builds the pool from an entropy list, as `SeedSequence([k1, k2, ...])`.
    pub fn new(entropy: &[EntropyInt]) -> Self {
        let words: Vec<u32> = entropy.iter().flat_map(|e| e.words().iter().copied()).collect();
        Self::from_words(&words)
    }

    /// Builds the pool from already-split 32-bit entropy words.
    pub fn from_words(entropy: &[u32]) -> Self {
        let mut hash_const = INIT_A;
        let mut hashmix = |mut value: u32| -> u32 {
            value ^= hash_const;
            hash_const = hash_const.wrapping_mul(MULT_A);
            value = value.wrapping_mul(hash_const);
            value ^ (value >> XSHIFT)
        };
        let mix = |x: u32, y: u32| -> u32 {
            let r = MIX_MULT_L.wrapping_mul(x).wrapping_sub(MIX_MULT_R.wrapping_mul(y));
            r ^ (r >> XSHIFT)
        };

        let mut pool = [0u32; POOL_SIZE];
        for (i, slot) in pool.iter_mut().enumerate() {
            *slot = hashmix(entropy.get(i).copied().unwrap_or(0));
        }
        for src in 0..POOL_SIZE {
            for dst in 0..POOL_SIZE {
                if src != dst {
                    pool[dst] = mix(pool[dst], hashmix(pool[src]));
                }
            }
        }
        for &word in entropy.iter().skip(POOL_SIZE) {
            for slot in pool.iter_mut() {
                *slot = mix(*slot, hashmix(word));
            }
        }
        Self { pool }
    }

    /// The entropy pool after mixing.
    pub fn pool(&self) -> [u32; POOL_SIZE] {
        self.pool
    }

    /// `generate_state(n_words, np.uint32)`.
    pub fn generate_state_u32(&self, n_words: usize) -> Vec<u32> {
        let mut hash_const = INIT_B;
        (0..n_words)
            .map(|i| {
                let mut v = self.pool[i % POOL_SIZE] ^ hash_const;
                hash_const = hash_const.wrapping_mul(MULT_B);
                v = v.wrapping_mul(hash_const);
                v ^ (v >> XSHIFT)
            })
            .collect()
    }

    /// `generate_state(n_words, np.uint64)`: pairs of 32-bit words, low word first.
    pub fn generate_state_u64(&self, n_words: usize) -> Vec<u64> {
        self.generate_state_u32(2 * n_words)
            .chunks_exact(2)
            .map(|p| u64::from(p[0]) | (u64::from(p[1]) << 32))
            .collect()
    }
}
