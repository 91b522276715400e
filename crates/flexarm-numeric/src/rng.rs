//! flexarm's seeded pseudo-random streams, in one place: every random number the project draws
//! (sensor noise, model errors, sweep seeds, excitation, test data) comes from one of these, so a
//! seed names the same numbers everywhere. Allocation-free, `no_std`; not cryptographic.
//!
//! - [`splitmix64`] and [`SplitMix64`]: SplitMix64 (Steele, Lea & Flood 2014), for seeds and test data;
//! - [`XorShift64Star`]: xorshift64* (Vigna 2016), the sensor noise and the model errors;
//! - [`XorShift64`]: Marsaglia's xorshift64 (13, 7, 17), the AR self-tuning law's dither and test chains;
//! - [`Lcg64`]: Knuth's MMIX linear congruential generator, for test matrices.

/// The golden-ratio increment of SplitMix64, `2^64 / phi`; also the seed multiplier of the others.
pub const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

fn finalise(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// SplitMix64's output for the state `x`: a seed-to-seed mixing function.
pub fn splitmix64(x: u64) -> u64 {
    finalise(x.wrapping_add(GOLDEN_GAMMA))
}

/// The top 53 bits of `z` as a number in `[0, 1)`.
fn unit53(z: u64) -> f64 {
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// A SplitMix64 stream.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// The stream of `seed`: state `seed * GOLDEN_GAMMA + 1`.
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64 { state: seed.wrapping_mul(GOLDEN_GAMMA).wrapping_add(1) }
    }
    /// The next 64 bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GOLDEN_GAMMA);
        finalise(self.state)
    }
    /// The next number in `[-1, 1)`.
    pub fn signed(&mut self) -> f64 {
        unit53(self.next_u64()) * 2.0 - 1.0
    }
}

/// An xorshift64* stream.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct XorShift64Star {
    state: u64,
}

impl XorShift64Star {
    /// The stream of `seed`: state `seed * GOLDEN_GAMMA | 1` (never zero).
    pub fn new(seed: u64) -> XorShift64Star {
        XorShift64Star { state: seed.wrapping_mul(GOLDEN_GAMMA) | 1 }
    }
    /// The next 64 bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state ^= self.state >> 12;
        self.state ^= self.state << 25;
        self.state ^= self.state >> 27;
        self.state.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// The next number in the open interval `(0, 1)` (the midpoint of its 53-bit cell).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
}

/// A Marsaglia xorshift64 stream (shifts 13, 7, 17).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct XorShift64 {
    state: u64,
}

impl XorShift64 {
    /// The stream of `seed`: state `seed * GOLDEN_GAMMA | 1` (never zero).
    pub fn new(seed: u64) -> XorShift64 {
        XorShift64 { state: seed.wrapping_mul(GOLDEN_GAMMA) | 1 }
    }
    /// The stream whose state starts at `state` (non-zero).
    pub fn from_state(state: u64) -> XorShift64 {
        XorShift64 { state: state.max(1) }
    }
    /// The next 64 bits (the new state).
    pub fn next_u64(&mut self) -> u64 {
        self.state ^= self.state << 13;
        self.state ^= self.state >> 7;
        self.state ^= self.state << 17;
        self.state
    }
    /// The next number in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        unit53(self.next_u64())
    }
}

/// Knuth's MMIX linear congruential stream.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Lcg64 {
    state: u64,
}

impl Lcg64 {
    /// The stream whose state starts at `state`.
    pub fn from_state(state: u64) -> Lcg64 {
        Lcg64 { state }
    }
    /// The stream of `seed`: state `seed * GOLDEN_GAMMA | 1`.
    pub fn new(seed: u64) -> Lcg64 {
        Lcg64 { state: seed.wrapping_mul(GOLDEN_GAMMA) | 1 }
    }
    /// The next number in `[0, 1)` (the top 53 bits of the new state).
    pub fn unit(&mut self) -> f64 {
        self.state = self.state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        unit53(self.state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SplitMix64's published first outputs for seed state 0 (Vigna's reference `splitmix64.c`:
    /// state 0, outputs 0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4, 0x06C45D188009454F).
    #[test]
    fn splitmix64_matches_the_reference_outputs() {
        let mut s = SplitMix64 { state: 0 };
        assert_eq!(s.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(s.next_u64(), 0x6E78_9E6A_A1B9_65F4);
        assert_eq!(s.next_u64(), 0x06C4_5D18_8009_454F);
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
    }

    /// Every stream stays in its interval, and distinct seeds give distinct streams.
    #[test]
    fn streams_stay_in_their_intervals() {
        let (mut a, mut b, mut c, mut d) =
            (SplitMix64::new(1), XorShift64Star::new(1), XorShift64::new(1), Lcg64::new(1));
        for _ in 0..10_000 {
            let v = a.signed();
            assert!((-1.0..1.0).contains(&v));
            let u = b.uniform();
            assert!(u > 0.0 && u < 1.0);
            assert!((0.0..1.0).contains(&c.unit()) && (0.0..1.0).contains(&d.unit()));
        }
        assert_ne!(XorShift64Star::new(1).next_u64(), XorShift64Star::new(2).next_u64());
    }
}
