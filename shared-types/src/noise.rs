//! One seeded random stream per noise source, all drawn from the scenario's master seed, so a
//! run is reproducible and changing one source (say, more beams) leaves the others alone.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The noise sources of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// Range noise of robot i's laser.
    Laser(usize),
    /// The tracker's position noise.
    TrackerPosition,
    /// The tracker's yaw noise.
    TrackerYaw,
    /// The tracker's marker dropouts.
    TrackerDropout,
}

impl Source {
    /// The ChaCha stream number of the source.
    pub fn stream_id(self) -> u64 {
        match self {
            Source::TrackerPosition => 1,
            Source::TrackerYaw => 2,
            Source::TrackerDropout => 3,
            Source::Laser(i) => 1_000 + i as u64,
        }
    }
}

/// The random stream of `source` under the master seed `seed`.
pub fn stream(seed: u64, source: Source) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(source.stream_id());
    rng
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<u32> = stream(7, Source::Laser(0)).random_iter().take(4).collect();
        let b: Vec<u32> = stream(7, Source::Laser(0)).random_iter().take(4).collect();
        let c: Vec<u32> = stream(7, Source::Laser(1)).random_iter().take(4).collect();
        let d: Vec<u32> = stream(8, Source::Laser(0)).random_iter().take(4).collect();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_ne!(a, d);
    }
}
