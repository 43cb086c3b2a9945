//! The random streams of the grid domain and the seed ranges of each population of worlds.
//!
//! Every stream is `templar::seed::stream(world_seed, 0, PURPOSE)`: the map, the obstacles'
//! walk, the agent's slip and each controller's own randomness are independent, so the
//! obstacles of a world move the same whichever agent runs in it.

use rand_chacha::ChaCha8Rng;
use templar::seed::stream;

/// Rooms, corridors, obstacle placement, start and goal.
pub const GEOMETRY: u64 = 1;
/// The obstacles' random walk.
pub const OBSTACLES: u64 = 2;
/// The agent's slip.
pub const DYNAMICS: u64 = 3;
/// A controller's own randomness (the exploration walk).
pub const CONTROLLER: u64 = 4;
/// Start cells and times of local rollouts.
pub const ROLLOUTS: u64 = 5;
/// Purpose of the GNG's stream: `templar::seed::stream(spec.seed, 0, GNG)` of the master seed
/// (the others are used with world seeds).
pub const GNG: u64 = 101;

pub use templar::train::{Population, world_seed};

/// The stream for `purpose` in the world with seed `world_seed`.
pub fn world_stream(world_seed: u64, purpose: u64) -> ChaCha8Rng {
    stream(world_seed, 0, purpose)
}
