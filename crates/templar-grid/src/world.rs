//! A world: a map, its obstacles at t = 0, and a start and goal connected in the static
//! snapshot, all from the world's GEOMETRY stream.

use std::collections::HashSet;

use rand::Rng;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::map::{Cell, Map, MapError};
use crate::obstacles::Obstacles;
use crate::plan::Snapshot;
use crate::spec::MapSpec;
use crate::streams;

/// Start cells tried before a world gives up on finding a goal far enough away.
const START_ATTEMPTS: usize = 64;

/// Why a world could not be generated.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum WorldError {
    /// The map could not be generated.
    #[error(transparent)]
    Map(#[from] MapError),
    /// No start had a goal at least `min_distance` away in the snapshot.
    #[error("no start and goal at least {min_distance} cells apart after {attempts} starts")]
    StartGoal {
        /// `map.start_goal_min_distance`.
        min_distance: usize,
        /// Starts tried.
        attempts: usize,
    },
}

/// One world of the grid domain.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct World {
    /// The seed its streams derive from.
    pub seed: u64,
    /// The static walls.
    pub map: Map,
    /// The obstacles' cells at t = 0.
    pub obstacles: Vec<Cell>,
    /// The agent's start, free in the snapshot.
    pub start: Cell,
    /// The goal, connected to the start in the snapshot.
    pub goal: Cell,
    /// Probability per step that an obstacle tries a move.
    pub obstacle_move_probability: f32,
}

impl World {
    /// The world with seed `seed`; `spec` must be valid.
    pub fn generate(spec: &MapSpec, seed: u64) -> Result<Self, WorldError> {
        let mut rng = streams::world_stream(seed, streams::GEOMETRY);
        let map = Map::generate(spec, &mut rng)?;
        let mut free = map.free_cells();
        free.shuffle(&mut rng);
        // Keep at least two cells for start and goal.
        let count = rng
            .random_range(spec.obstacles_min..=spec.obstacles_max)
            .min(free.len().saturating_sub(2));
        let obstacles: Vec<Cell> = free.drain(..count).collect();
        let occupied: HashSet<Cell> = obstacles.iter().copied().collect();
        let snapshot = Snapshot {
            map: &map,
            occupied: &occupied,
        };
        for &start in free.iter().take(START_ATTEMPTS) {
            let far: Vec<Cell> = snapshot
                .distances_from(start)
                .into_iter()
                .filter(|&(_, d)| d >= spec.start_goal_min_distance.max(1))
                .map(|(c, _)| c)
                .collect();
            if !far.is_empty() {
                let goal = far[rng.random_range(0..far.len())];
                return Ok(Self {
                    seed,
                    map,
                    obstacles,
                    start,
                    goal,
                    obstacle_move_probability: spec.obstacle_move_probability,
                });
            }
        }
        Err(WorldError::StartGoal {
            min_distance: spec.start_goal_min_distance,
            attempts: START_ATTEMPTS.min(free.len()),
        })
    }

    /// The obstacles at t = 0, walking on the world's OBSTACLES stream.
    pub fn obstacles(&self) -> Obstacles {
        Obstacles::new(
            self.obstacles.clone(),
            self.obstacle_move_probability,
            self.seed,
        )
    }

    /// The cells the frozen obstacles occupy at t = 0.
    pub fn frozen_obstacles(&self) -> HashSet<Cell> {
        self.obstacles.iter().copied().collect()
    }

    /// The optimal reference `L*`: BFS distance from start to goal in the static snapshot.
    pub fn optimal_length(&self) -> Option<usize> {
        let occupied = self.frozen_obstacles();
        Snapshot {
            map: &self.map,
            occupied: &occupied,
        }
        .distance(self.start, self.goal)
    }
}
