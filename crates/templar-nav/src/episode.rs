//! The episode loop: obstacles and agent step together until the goal, the step cap, or nothing.
//!
//! A [`Controller`] sees a [`Percept`] each step and answers an [`Action`]. Privileged
//! controllers (`orca`, `replan`) also get the true obstacle states; the others never do.

use glam::Vec2;
use serde::{Deserialize, Serialize};

use crate::world::{Disc, World};

/// What every controller sees at one step.
#[derive(Debug, Clone, Copy)]
pub struct Percept<'a> {
    /// Time step, from 0.
    pub step: usize,
    /// The ring of normalised range readings in [0, 1]; ray `i` points at angle
    /// `2 pi i / n` counter-clockwise from East.
    pub ranges: &'a [f32],
    /// The agent's own position (localisation, as a navigation stack would have it).
    pub position: Vec2,
    /// The goal position.
    pub goal: Vec2,
    /// Unit vector along the first leg of the shortest path to the goal on the static map
    /// (walls only); zero when no static path exists.
    pub guidance: Vec2,
    /// Length of that static shortest path (infinite when none exists).
    pub static_distance: f32,
}

/// The true dynamic state, given only to controllers that declare themselves privileged.
#[derive(Debug, Clone, Copy)]
pub struct Privileged<'a> {
    /// The obstacles now.
    pub obstacles: &'a [Disc],
    /// Their velocities (displacement per step) over the last step.
    pub velocities: &'a [Vec2],
}

/// A command: a world-frame heading and a speed as a fraction of the full step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Action {
    /// Heading in radians, counter-clockwise from East.
    pub heading: f32,
    /// Fraction of the full step length, in [0, 1].
    pub speed: f32,
}

/// A navigation policy: observe, then act.
pub trait Controller {
    /// The agent's name in result files (`capability`, `dwa`, ...).
    fn name(&self) -> &str;
    /// Whether this controller is given the true obstacle states (labelled so in results).
    fn privileged(&self) -> bool {
        false
    }
    /// Called once before the episode with the static world (walls, start, goal); obstacles at
    /// t = 0 are in `world` too but only privileged controllers may read them.
    fn reset(&mut self, world: &World, seed: u64);
    /// Choose the next action.
    fn act(&mut self, percept: &Percept<'_>, privileged: Option<&Privileged<'_>>) -> Action;
}
