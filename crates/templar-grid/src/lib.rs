//! # templar-grid: a second domain with known contexts
//!
//! Grid worlds of rooms, corridors and doors (16x16 to 64x64 cells) with obstacles that
//! random-walk on the free cells; an agent that sees the world-aligned occupancy of its 5x5
//! neighbourhood and moves N/E/S/W or waits, with slip; the bag of goals "move one cell
//! East / North / West / South without a collision"; the square's group D4 acting on patches,
//! actions and predicates; BFS on the static snapshot as the optimal reference.
//!
//! Its local structure has known classes: every 3x3 neighbourhood is one of 51 orbits under
//! D4, which a person names as open, wall, corner, corridor, dead end... ([`truth`]). The core's
//! perception pipeline ([`templar::perception`]) runs on the patches ([`perception`]) and its
//! landmarks are scored against those classes ([`agreement`]): ground truth for perception.
//!
//! ```
//! use templar_grid::{spec::GridSpec, streams::{self, Population}, world::World};
//! let spec = GridSpec::default();
//! let seed = streams::world_seed(spec.seed, Population::Training, 0);
//! let world = World::generate(&spec.map, seed).unwrap();
//! assert!(world.optimal_length().unwrap() >= spec.map.start_goal_min_distance);
//! ```
#![warn(missing_docs)]

pub mod agent;
pub mod agreement;
pub mod complex;
pub mod domain;
pub mod evaluate;
pub mod explore;
pub mod map;
pub mod obstacles;
pub mod patch;
pub mod perception;
pub mod plan;
pub mod rollout;
pub mod spec;
pub mod state;
pub mod streams;
pub mod truth;
pub mod world;
