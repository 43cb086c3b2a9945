//! The data of a scene, a leaf module: the world's walls, its obstacles at t = 0, the start and
//! the goal, and the disc shape of the agent and the obstacles. Generation is in
//! [`crate::world`], planning over a scene in [`crate::planning`]; both depend on this module,
//! it depends on nothing of the crate.

use glam::Vec2;
use serde::{Deserialize, Serialize};

/// A disc: the shape of the agent and of every dynamic obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Disc {
    /// Centre.
    pub center: Vec2,
    /// Radius.
    pub radius: f32,
}

/// One generated world: everything about it is fixed by its seed and the spec.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct World {
    /// The seed this world was generated from.
    pub seed: u64,
    /// The boundary: a simple polygon, counter-clockwise, 4 to 12 vertices, not closed
    /// (the last vertex connects back to the first).
    pub boundary: Vec<Vec2>,
    /// The dynamic obstacles at t = 0: the stationary snapshot that defines `L*`.
    pub obstacles: Vec<Disc>,
    /// Where the agent starts.
    pub start: Vec2,
    /// Where it must go.
    pub goal: Vec2,
}
