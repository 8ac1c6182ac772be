//! Randomness for lotto draws and for repeat, retry and wait ranges, without any external crate.

use std::fmt;

/// A small, fast, seedable generator (SplitMix64): the same seed always gives the same sequence, on every
/// platform, so runs can be replayed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator starting from `seed`.
    pub fn new(seed: u64) -> Self {
        SplitMix64 { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A number in `[0, 1)` with 53 random bits, like JavaScript's `Math.random()`.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// Where the executor takes random numbers from: the counterpart of Mistreevous's `random` option.
///
/// Mistreevous calls `random()` once per lotto draw and once per start of a repeat, retry or wait that has a
/// `[min, max]` range; the executor calls this source at exactly the same moments.
pub enum Random {
    /// The built-in generator with a seed: deterministic and recorded in trace headers.
    Seeded {
        /// The seed the generator started from.
        seed: u64,
        /// The generator itself.
        rng: SplitMix64,
    },
    /// A caller-supplied function returning numbers in `[0, 1)`, exactly like Mistreevous's `random` option
    /// (lotto draws reject numbers outside that interval, as Mistreevous does).
    Custom(Box<dyn FnMut() -> f64>),
}

impl Random {
    /// The built-in generator started from `seed`.
    pub fn seeded(seed: u64) -> Self {
        Random::Seeded {
            seed,
            rng: SplitMix64::new(seed),
        }
    }

    /// A caller-supplied source.
    pub fn custom(f: impl FnMut() -> f64 + 'static) -> Self {
        Random::Custom(Box::new(f))
    }

    /// The next number.
    pub fn next_f64(&mut self) -> f64 {
        match self {
            Random::Seeded { rng, .. } => rng.next_f64(),
            Random::Custom(f) => f(),
        }
    }

    /// The seed, when the built-in generator is used.
    pub fn seed(&self) -> Option<u64> {
        match self {
            Random::Seeded { seed, .. } => Some(*seed),
            Random::Custom(_) => None,
        }
    }
}

impl Default for Random {
    /// The built-in generator with seed 0.
    fn default() -> Self {
        Random::seeded(0)
    }
}

impl fmt::Debug for Random {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Random::Seeded { seed, .. } => write!(f, "Random::Seeded({seed})"),
            Random::Custom(_) => f.write_str("Random::Custom(..)"),
        }
    }
}
