//! The workspace's one random number generator: SplitMix64 with uniform,
//! weighted and normal (Box-Muller) draws, and [`mix`], its output
//! function used to derive seeds. Everything random in mdgsim (built-in
//! scenarios, scene seeds of a batch, training masks and noise, weight
//! initialisation, sampling noise) draws from it, so that a result depends
//! on nothing but its seeds, on any machine and thread count; every
//! shipped checkpoint and table relies on these exact streams.

/// The golden-ratio increment of SplitMix64.
const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64's output function of a state already advanced.
fn scramble(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// SplitMix64's output for state `z`: 64 well-mixed bits of `z` (a seed
/// derived from another, e.g. per scene).
pub fn mix(z: u64) -> u64 {
    scramble(z.wrapping_add(GOLDEN))
}

/// SplitMix64.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A generator for `seed`, decorrelated per `stream`.
    pub fn new(seed: u64, stream: u64) -> Self {
        let mut r = Rng(seed ^ stream.wrapping_mul(GOLDEN));
        r.next_u64();
        r
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(GOLDEN);
        scramble(self.0)
    }

    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in `[a, b)`.
    pub fn range(&mut self, a: f32, b: f32) -> f32 {
        a + (b - a) * self.unit()
    }

    /// A standard normal draw (Box-Muller from two uniforms, the first
    /// kept above 1e-7).
    pub fn normal(&mut self) -> f32 {
        self.normal_with_sd(1.0)
    }

    /// A normal draw with standard deviation `sd`, computed as
    /// `sd * r * cos(theta)` left to right (the exact arithmetic of the
    /// weight initialisation of every trained checkpoint).
    pub fn normal_with_sd(&mut self, sd: f32) -> f32 {
        let (u, w) = (self.unit().max(1e-7), self.unit());
        sd * (-2.0 * u.ln()).sqrt() * (std::f32::consts::TAU * w).cos()
    }

    /// True with probability `p`.
    pub fn chance(&mut self, p: f32) -> bool {
        self.unit() < p
    }

    /// An index drawn with the given weights.
    pub fn weighted(&mut self, weights: &[f32]) -> usize {
        let total: f32 = weights.iter().sum();
        let mut x = self.unit() * total;
        for (i, w) in weights.iter().enumerate() {
            if x < *w {
                return i;
            }
            x -= w;
        }
        weights.len() - 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_pinned() {
        // Built-in scenarios, training and sampling depend on these exact
        // streams: a change here changes every shipped table.
        let mut r = Rng::new(7, 3);
        let first: Vec<u64> = (0..3).map(|_| r.next_u64()).collect();
        assert_eq!(first, PINNED);
        assert_eq!(mix(41), Rng(41).next_u64());
        let (mut a, mut b) = (Rng::new(1, 2), Rng::new(1, 2));
        let n = a.normal();
        let (u, w) = (b.unit().max(1e-7), b.unit());
        assert_eq!(
            n.to_bits(),
            ((-2.0 * u.ln()).sqrt() * (std::f32::consts::TAU * w).cos()).to_bits()
        );
    }

    const PINNED: [u64; 3] = [
        10_439_198_631_842_511_153,
        14_902_973_265_903_701_061,
        10_157_257_148_626_131_576,
    ];
}
