//! Random exploration: the observations the contexts are learned from.
//!
//! The controller keeps a random move and draws a new one with probability
//! `explore.turn_probability` per step and always after a blocked move, so the walk follows
//! corridors and runs along walls. Worlds are explored in parallel and concatenated in world
//! order; each uses only its own streams, so the result is bit-identical whatever the number of
//! threads.

use rand::Rng;
use rayon::prelude::*;
use thiserror::Error;

use crate::agent::{MOVES, Sim};
use crate::patch::DIM;
use crate::spec::{GridSpec, SpecError};
use crate::streams::{self, Population};
use crate::world::{World, WorldError};

/// Why exploration failed.
#[derive(Debug, Error)]
pub enum ExploreError {
    /// The spec is invalid.
    #[error(transparent)]
    Spec(#[from] SpecError),
    /// A world could not be generated.
    #[error("world {index} (seed {seed}): {source}")]
    World {
        /// Index of the world in its population.
        index: usize,
        /// Its seed.
        seed: u64,
        /// Why.
        #[source]
        source: WorldError,
    },
}

/// Explores `world` for `steps` steps from its start, appending one patch per step to `out`.
pub fn explore_world(spec: &GridSpec, world: &World, steps: usize, out: &mut Vec<f32>) {
    let mut sim = Sim::new(world, &spec.agent, world.start, world.seed);
    let mut rng = streams::world_stream(world.seed, streams::CONTROLLER);
    let mut heading = rng.random_range(0..MOVES);
    let mut blocked = false;
    out.reserve(steps * DIM);
    for _ in 0..steps {
        let start = out.len();
        out.resize(start + DIM, 0.0);
        sim.observe(&mut out[start..]);
        // Draw the coin every step so the stream does not depend on collisions.
        let turn = rng.random::<f32>() < spec.explore.turn_probability;
        let fresh = rng.random_range(0..MOVES);
        if turn || blocked {
            heading = fresh;
        }
        blocked = sim.step(heading).blocked;
    }
}

/// The worlds `0..count` of `population`.
pub fn worlds(
    spec: &GridSpec,
    population: Population,
    count: usize,
) -> Result<Vec<World>, ExploreError> {
    spec.validate()?;
    (0..count)
        .into_par_iter()
        .map(|index| {
            let seed = streams::world_seed(spec.seed, population, index as u64);
            World::generate(&spec.map, seed).map_err(|source| ExploreError::World {
                index,
                seed,
                source,
            })
        })
        .collect()
}

/// Explores the first `count` worlds of `population` for `explore.steps` steps each: rows of
/// [`DIM`] entries, grouped by world in world order.
pub fn collect_observations(
    spec: &GridSpec,
    population: Population,
    count: usize,
) -> Result<Vec<f32>, ExploreError> {
    let worlds = worlds(spec, population, count)?;
    let parts: Vec<Vec<f32>> = worlds
        .par_iter()
        .map(|w| {
            let mut out = Vec::new();
            explore_world(spec, w, spec.explore.steps, &mut out);
            out
        })
        .collect();
    Ok(parts.concat())
}
