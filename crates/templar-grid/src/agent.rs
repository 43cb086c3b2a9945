//! The agent: four moves and wait, with slip, on the cells of a world with moving obstacles;
//! and the bag of goals, "move one cell East / North / West / South without a collision".
//!
//! **Slip** (hidden from the learner): a move goes perpendicular to the commanded direction
//! with probability `agent.slip_perpendicular` (either side, half each) and does not happen with
//! probability `agent.slip_stay`; otherwise it goes as commanded. Wait never moves.
//!
//! **A step**: the agent's move first, blocked (the agent stays, a collision) when its target
//! is wall or obstacle; then the obstacles walk, and one that steps onto the agent strikes it
//! (also a collision).

use std::borrow::Cow;

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::map::{Cell, DIRECTIONS};
use crate::obstacles::Obstacles;
use crate::patch;
use crate::spec::AgentSpec;
use crate::streams;
use crate::world::World;

/// Number of moves (East, North, West, South: action `k` moves along [`DIRECTIONS`]`[k]`).
pub const MOVES: usize = 4;
/// The action index of waiting; fixed by every symmetry.
pub const WAIT: usize = 4;
/// Number of actions: the moves and wait.
pub const ACTIONS: usize = MOVES + 1;
/// Number of predicates in the bag of goals.
pub const PREDICATES: usize = 4;
/// Predicate names by index (index x 90 degrees, as the moves).
pub const PREDICATE_NAMES: [&str; PREDICATES] = ["East", "North", "West", "South"];

/// The move slip turns commanded `action` into, from two uniform draws `u` (which outcome) and
/// `side` (which perpendicular); `None` for no move.
pub fn slip(spec: &AgentSpec, action: usize, u: f32, side: bool) -> Option<usize> {
    if action >= MOVES {
        return None;
    }
    if u < spec.slip_perpendicular {
        Some((action + if side { 1 } else { 3 }) % MOVES)
    } else if u < spec.slip_perpendicular + spec.slip_stay {
        None
    } else {
        Some(action)
    }
}

/// Whether the conjunction of `predicates` holds after a rollout displaced the agent by
/// `displacement` cells without a collision: at least one cell along every predicate's
/// direction (East and North together: one cell diagonally, in two moves).
pub fn predicates_hold(predicates: &[usize], displacement: Cell) -> bool {
    predicates.iter().all(|&p| {
        DIRECTIONS
            .get(p)
            .is_some_and(|d| d.0 * displacement.0 + d.1 * displacement.1 >= 1)
    })
}

/// What one step did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Step {
    /// The agent's own move hit a wall or an obstacle.
    pub blocked: bool,
    /// An obstacle stepped onto the agent.
    pub struck: bool,
}

impl Step {
    /// Whether the step collided.
    pub fn collided(&self) -> bool {
        self.blocked || self.struck
    }
}

/// The agent in a world as time runs: its cell, the obstacles, its slip stream.
#[derive(Debug, Clone)]
pub struct Sim<'w> {
    /// Borrowed in the library's loops; owned where the sim outlives its caller's frame (an
    /// environment stepped from Python).
    world: Cow<'w, World>,
    agent: Cell,
    obstacles: Obstacles,
    spec: AgentSpec,
    noise: ChaCha8Rng,
    steps: usize,
}

impl Sim<'static> {
    /// As [`Sim::new`], owning the world.
    pub fn owning(world: World, spec: &AgentSpec, start: Cell, noise_seed: u64) -> Self {
        Self::with(Cow::Owned(world), spec, start, noise_seed)
    }
}

impl<'w> Sim<'w> {
    /// The agent at `start` at t = 0, slipping on the stream of `noise_seed`.
    pub fn new(world: &'w World, spec: &AgentSpec, start: Cell, noise_seed: u64) -> Self {
        Self::with(Cow::Borrowed(world), spec, start, noise_seed)
    }

    fn with(world: Cow<'w, World>, spec: &AgentSpec, start: Cell, noise_seed: u64) -> Self {
        Self {
            obstacles: world.obstacles(),
            world,
            agent: start,
            spec: spec.clone(),
            noise: streams::world_stream(noise_seed, streams::DYNAMICS),
            steps: 0,
        }
    }

    /// The world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Lets the obstacles walk `steps` steps without the agent (a rollout starting at time
    /// `steps`: the obstacles are where they would be then, whatever ran before).
    pub fn advance_obstacles(&mut self, steps: usize) {
        for _ in 0..steps {
            self.obstacles.step(&self.world.map);
        }
    }

    /// The agent's cell.
    pub fn agent(&self) -> Cell {
        self.agent
    }

    /// The obstacles now.
    pub fn obstacles(&self) -> &Obstacles {
        &self.obstacles
    }

    /// Steps taken.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The 5x5 occupancy patch around the agent into `out` (see [`patch`]).
    pub fn observe(&self, out: &mut [f32]) {
        patch::observe(&self.world.map, &self.obstacles, self.agent, out);
    }

    /// Executes `action` (`0..ACTIONS`; beyond is wait). Both slip draws are made every step,
    /// so the stream's use does not depend on the actions.
    pub fn step(&mut self, action: usize) -> Step {
        let u = self.noise.random::<f32>();
        let side = self.noise.random::<bool>();
        let mut blocked = false;
        if let Some(m) = slip(&self.spec, action, u, side) {
            let d = DIRECTIONS[m];
            let target = (self.agent.0 + d.0, self.agent.1 + d.1);
            blocked = self.world.map.is_wall(target) || self.obstacles.occupies(target);
            if !blocked {
                self.agent = target;
            }
        }
        self.obstacles.step(&self.world.map);
        self.steps += 1;
        Step {
            blocked,
            struck: self.obstacles.occupies(self.agent),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> AgentSpec {
        AgentSpec {
            slip_perpendicular: 0.2,
            slip_stay: 0.1,
        }
    }

    #[test]
    fn slip_follows_its_documented_bands() {
        let s = spec();
        assert_eq!(slip(&s, 0, 0.1, true), Some(1)); // East slips North...
        assert_eq!(slip(&s, 0, 0.1, false), Some(3)); // ...or South
        assert_eq!(slip(&s, 1, 0.25, true), None); // no move
        assert_eq!(slip(&s, 2, 0.3, true), Some(2)); // as commanded
        assert_eq!(slip(&s, WAIT, 0.9, true), None);
    }

    #[test]
    fn a_predicate_needs_one_cell_along_its_direction() {
        assert!(predicates_hold(&[0], (1, 0)));
        assert!(!predicates_hold(&[0], (0, 1)));
        assert!(predicates_hold(&[3], (0, -1)));
        assert!(predicates_hold(&[0, 1], (1, 1)));
        assert!(!predicates_hold(&[0, 1], (1, 0)));
        assert!(!predicates_hold(&[7], (1, 0)));
    }
}
