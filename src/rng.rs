//! Counter-based randomness: every random number is a pure function of (seed, stream, index),
//! never of time, thread or frame, so renders are reproducible and particles keep their looks.

/// SplitMix64 finaliser: a good 64-bit mixer (Steele et al., "Fast splittable PRNGs", 2014).
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Hashes several words into one key, in order (`[a, b]` and `[b, a]` differ).
#[inline]
pub fn hash(words: &[u64]) -> u64 {
    words.iter().fold(0x51_7CC1_B727_220A, |h, &w| mix64(h ^ mix64(w)))
}

/// What a random stream is for. Each purpose has its own key, so draws added for one purpose never
/// shift the numbers of another; the keys are hashed with the seed and the owner's ids.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Purpose {
    /// A particle's size variation.
    ParticleSize,
    /// A particle's shadow rays toward each light (soft shadows).
    LightSamples,
    /// A particle's rays for the environment's occlusion.
    Occlusion,
    /// A stroke's landing end, brush, dryness and paint load.
    Stroke,
    /// A stroke's colour jitter and accents.
    StrokeColor,
    /// A stroke's members of its layer's painter's mix, and where its value bands change.
    StrokeMix,
    /// Where a layer's seeding candidates fall, per triangle and candidate.
    Candidates,
    /// The fixed probe set that estimates a layer's effective area before it is seeded.
    AreaProbe,
    /// The fractional carry that rounds a layer's candidate counts per triangle.
    CandidateCarry,
    /// The jittered elimination threshold of a masked candidate.
    MaskThreshold,
    /// The backdrop's stroke grid and its swirl centres.
    Background,
    /// The order in which a layer's particles are thinned into stripes.
    Stripes,
    /// A pattern-map stroke's position, size and brush.
    PatternStroke,
    /// A stroke's own turn from its group's direction (its layer's `angle_jitter`).
    StrokeAngle,
    /// A stroke's bristle furrows and the shape of its ends.
    Marks,
    /// The pixels `impasto measure` samples the along-stroke correlation at.
    MeasureSamples,
}

impl Purpose {
    /// The word this purpose adds to a hash.
    pub const fn key(self) -> u64 {
        match self {
            Purpose::ParticleSize => 1,
            Purpose::LightSamples => 2,
            Purpose::Stroke => 3,
            Purpose::StrokeColor => 4,
            Purpose::Occlusion => 5,
            Purpose::StrokeMix => 6,
            Purpose::Candidates => 0,
            Purpose::AreaProbe => 0x9_B0BE,
            Purpose::CandidateCarry => 0x5EED,
            Purpose::MaskThreshold => 0x7A1,
            Purpose::Background => 0xBAC6,
            Purpose::Stripes => 0x57_819E,
            Purpose::PatternStroke => 0x9A77,
            Purpose::StrokeAngle => 0xA9_61E,
            Purpose::Marks => 0x3A2C5,
            Purpose::MeasureSamples => 0x3EA5,
        }
    }
}

/// A small random stream; `Stream::new(hash(&[seed, layer, id]))` gives a particle its own.
#[derive(Clone, Debug)]
pub struct Stream {
    state: u64,
}

impl Stream {
    /// The stream of `key` (a [`hash`] of its owner's ids and [`Purpose`]).
    pub fn new(key: u64) -> Self {
        Stream { state: key }
    }

    /// The next 64 random bits: a Weyl sequence through [`mix64`] (SplitMix64 itself).
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        mix64(self.state)
    }

    /// Uniform in [0, 1).
    #[inline]
    pub fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }

    /// Uniform in [-1, 1).
    #[inline]
    pub fn signed(&mut self) -> f32 {
        self.f32() * 2.0 - 1.0
    }

    /// Uniform integer in 0..n (n > 0).
    #[inline]
    pub fn below(&mut self, n: u32) -> u32 {
        (((self.next_u64() >> 32) * n as u64) >> 32) as u32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_mean_and_range() {
        let mut s = Stream::new(hash(&[1, 2, 3]));
        let n = 100_000;
        let mut sum = 0.0f64;
        for _ in 0..n {
            let x = s.f32();
            assert!((0.0..1.0).contains(&x));
            sum += x as f64;
        }
        assert!((sum / n as f64 - 0.5).abs() < 0.01);
    }

    #[test]
    fn streams_differ_by_key() {
        let a = Stream::new(hash(&[7, 0, 1])).next_u64();
        let b = Stream::new(hash(&[7, 0, 2])).next_u64();
        assert_ne!(a, b);
    }

    #[test]
    fn below_stays_in_range() {
        let mut s = Stream::new(9);
        assert!((0..1000).all(|_| s.below(3) < 3));
    }
}
