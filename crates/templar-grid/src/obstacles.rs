//! Dynamic obstacles: single cells doing a random walk on the free cells, independent of the
//! agent (they neither see nor avoid it), from the world's OBSTACLES stream, so that every agent
//! evaluated on a world meets the same trajectories.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::map::{Cell, DIRECTIONS, Map};
use crate::streams;

/// The obstacles of one world as they move.
#[derive(Debug, Clone)]
pub struct Obstacles {
    cells: Vec<Cell>,
    move_probability: f32,
    rng: ChaCha8Rng,
}

impl Obstacles {
    /// The obstacles at their t = 0 cells, walking with the stream of `world_seed`.
    pub fn new(cells: Vec<Cell>, move_probability: f32, world_seed: u64) -> Self {
        Self {
            cells,
            move_probability,
            rng: streams::world_stream(world_seed, streams::OBSTACLES),
        }
    }

    /// Where the obstacles are.
    pub fn cells(&self) -> &[Cell] {
        &self.cells
    }

    /// Whether an obstacle is on `c`.
    pub fn occupies(&self, c: Cell) -> bool {
        self.cells.contains(&c)
    }

    /// One step: each obstacle in turn, with probability `move_probability`, tries a random
    /// 4-neighbour and moves there unless it is wall or another obstacle. Both draws are made
    /// every step, so the stream's use does not depend on the positions.
    pub fn step(&mut self, map: &Map) {
        for i in 0..self.cells.len() {
            let moves = self.rng.random::<f32>() < self.move_probability;
            let d = DIRECTIONS[self.rng.random_range(0..DIRECTIONS.len())];
            let c = self.cells[i];
            let target = (c.0 + d.0, c.1 + d.1);
            if moves && !map.is_wall(target) && !self.occupies(target) {
                self.cells[i] = target;
            }
        }
    }
}
