//! A world instance: the boundary polygon, the obstacles at t = 0, the start and the goal.
//!
//! Generation (`World::generate`) lives here too; the obstacles' motion is in `obstacles`.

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
