//! The random streams of the navigation domain and the seed ranges of each kind of world.
//!
//! Every stream is `templar::seed::stream(world_seed, 0, PURPOSE)`: world geometry, obstacle
//! motion, dynamics noise and each controller's own randomness are independent streams, so the
//! obstacles of a world move the same whichever agent runs in it.

use rand_chacha::ChaCha8Rng;
use templar::seed::stream;
#[cfg(doc)]
use templar::train::Population;

/// Boundary polygon, obstacle placement, start and goal.
pub const GEOMETRY: u64 = 1;
/// The obstacles' random walk.
pub const OBSTACLES: u64 = 2;
/// The agent's hidden heading and step-length noise.
pub const DYNAMICS: u64 = 3;
/// A controller's own randomness (exploration, epsilon-greedy, sampling).
pub const CONTROLLER: u64 = 4;
/// Start positions of local training and robustness rollouts.
pub const ROLLOUTS: u64 = 5;
/// The geometry property sweep's spec draws and raw worlds (`bench/geometry_sweep.sh`).
pub const SWEEP: u64 = 6;
/// Headings and noise of the contact predictor's rollouts ([`crate::contact`]).
pub const CONTACT: u64 = 7;

/// The perception GNG over all observations: `stream(spec.seed, 0, GNG)`. Far from the world
/// purposes so that a future per-world purpose cannot collide with it.
pub const GNG: u64 = 101;
/// The GNG of a context learned online (`--lifelong`): `stream(lifelong.seed, 0, LIFELONG_GNG)`.
pub const LIFELONG_GNG: u64 = 102;
/// The bootstrap resamples of a summary row: `stream(spec.seed, row, BOOTSTRAP)`.
pub const BOOTSTRAP: u64 = 301;

/// Which population a world belongs to (the core's [`Population`]); the index ranges are
/// disjoint, so no test world is ever a training world, whatever the counts.
pub use templar::train::Population as WorldKind;

/// The purposes of the core training pipeline's streams (201..=205).
pub use templar::train::purpose as training;

/// The seed of world `index` of a population under the run's master `seed` (the core's scheme,
/// shared with every domain).
pub use templar::train::world_seed;

/// The first index of the validation worlds: training-population worlds far beyond the ones
/// training uses (`explore.worlds`), for tuning agents and learning without touching test worlds.
pub const VALIDATION_INDEX: u64 = 1 << 20;

/// The stream for `purpose` in the world with seed `world_seed`.
pub fn world_stream(world_seed: u64, purpose: u64) -> ChaCha8Rng {
    stream(world_seed, 0, purpose)
}
