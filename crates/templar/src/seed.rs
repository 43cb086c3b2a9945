//! Seeded random streams, one per (seed, index, purpose).
//!
//! Every random choice in templar draws from a stream derived here, never from a global RNG, so
//! that adding a component does not shift the numbers of the others and results do not depend
//! on the number of threads: world `i`'s obstacles draw from `stream(seed, i, OBSTACLES)`
//! whatever else runs, in whatever order.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Runs `f` on a rayon pool of `threads` workers (0: rayon's default): where a caller picks
/// the thread count, e.g. a test of the contract above (one seed, the same bytes on one
/// thread or two).
pub fn on_threads<T: Send>(
    threads: usize,
    f: impl FnOnce() -> T + Send,
) -> Result<T, rayon::ThreadPoolBuildError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    Ok(pool.install(f))
}

/// What a stream is used for; each purpose gets an independent ChaCha stream.
pub type Purpose = u64;

/// The random stream for `purpose` of item `index` (a world, an episode...) under `seed`.
///
/// ```
/// use rand::Rng;
/// let mut a = templar::seed::stream(7, 3, 1);
/// let mut b = templar::seed::stream(7, 3, 1);
/// let mut c = templar::seed::stream(7, 3, 2);
/// let (x, y, z): (u64, u64, u64) = (a.random(), b.random(), c.random());
/// assert_eq!(x, y);
/// assert_ne!(x, z);
/// ```
pub fn stream(seed: u64, index: u64, purpose: Purpose) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(mix(seed, index));
    rng.set_stream(purpose);
    rng
}

/// A well-mixed 64-bit key from two (SplitMix64 finaliser), so that nearby seeds and indices
/// give unrelated streams.
pub fn mix(a: u64, b: u64) -> u64 {
    let mut z = a ^ b.wrapping_mul(0x9E37_79B9_7F4A_7C15).rotate_left(17);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
