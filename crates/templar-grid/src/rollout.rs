//! Local rollouts and the structure of the bag of goals, as the generic training pipeline
//! ([`templar::train::Domain`]) asks a domain for them; the grid's `impl Domain`
//! ([`crate::domain`]) wraps these.
//!
//! - A [`Start`] is a free cell and a time: the obstacles have walked `time` steps, so starts
//!   see obstacles in all the places they go.
//! - A [`Rollout`] observes, executes world actions and reports its displacement (in cells) and
//!   whether the step collided.
//! - [`judge`]: collision first, then the predicates ([`predicates_hold`]), then the budget.
//! - [`action_prior`]: `cos` of the angle between a move and the predicate (1, 0 or -1), wait 0;
//!   [`conjunction_actions`]: the moves along the conjunction's directions.

use rand::Rng;
use templar::context::{ContextError, ContextSet};
use templar::train::{self, Moved, Outcome, Rollout as _, Sampled};

use crate::agent::{ACTIONS, MOVES, Sim, predicates_hold};
use crate::map::{Cell, DIRECTIONS};
use crate::patch::DIM;
use crate::spec::AgentSpec;
use crate::state;
use crate::streams;
use crate::world::World;

/// Longest start time drawn: the obstacles walk at most this many steps before a rollout.
pub const MAX_START_TIME: usize = 64;

/// Where and when a local rollout starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Start {
    /// The agent's cell, free at `time`.
    pub cell: Cell,
    /// Obstacle steps before the rollout.
    pub time: usize,
}

/// About `count` starts in `world` (free cells not under an obstacle at their time), each with
/// the patch observed there, from the world's ROLLOUTS stream; bounded attempts, so fewer on a
/// cramped map.
pub fn sample_starts(world: &World, agent: &AgentSpec, count: usize) -> Vec<Sampled<Start>> {
    let free = world.map.free_cells();
    let mut rng = streams::world_stream(world.seed, streams::ROLLOUTS);
    let mut starts = Vec::with_capacity(count);
    if free.is_empty() {
        return starts;
    }
    for _ in 0..count * 2 {
        if starts.len() == count {
            break;
        }
        let start = Start {
            cell: free[rng.random_range(0..free.len())],
            time: rng.random_range(0..=MAX_START_TIME),
        };
        let mut rollout = Rollout::begin(world, agent, start, 0);
        if !rollout.sim.obstacles().occupies(start.cell) {
            let mut observation = vec![0.0; DIM];
            rollout.observe(&mut observation);
            starts.push(Sampled { start, observation });
        }
    }
    starts
}

/// One local rollout from a [`Start`].
#[derive(Debug, Clone)]
pub struct Rollout<'w> {
    sim: Sim<'w>,
    start: Cell,
}

impl<'w> Rollout<'w> {
    /// The agent at `start`, slip seeded by `noise_seed`.
    pub fn begin(world: &'w World, agent: &AgentSpec, start: Start, noise_seed: u64) -> Self {
        let mut sim = Sim::new(world, agent, start.cell, noise_seed);
        sim.advance_obstacles(start.time);
        Self {
            sim,
            start: start.cell,
        }
    }
}

impl train::Rollout for Rollout<'_> {
    type Displacement = Cell;

    /// The patch at the agent.
    fn observe(&mut self, out: &mut [f32]) {
        self.sim.observe(out);
    }

    /// Executes world action `action`: the displacement after it and whether it collided.
    fn step(&mut self, action: usize) -> Moved<Cell> {
        let collided = self.sim.step(action).collided();
        Moved {
            displacement: self.displacement(),
            collided,
        }
    }

    /// Cells moved from the start.
    fn displacement(&self) -> Cell {
        let c = self.sim.agent();
        (c.0 - self.start.0, c.1 - self.start.1)
    }

    /// The fine state of the current patch ([`crate::state`]: the nearest fine unit and the
    /// blocked neighbours; obstacles that move show as they are now).
    fn fine_state(
        &mut self,
        contexts: &ContextSet,
        landmark: usize,
        element: usize,
    ) -> Result<usize, ContextError> {
        let mut patch = [0.0; DIM];
        self.sim.observe(&mut patch);
        state::fine_state(contexts, landmark, element, &patch)
    }
}

/// The outcome after `steps` steps with `displacement`, `collided` on the last step.
pub fn judge(
    predicates: &[usize],
    displacement: Cell,
    collided: bool,
    steps: usize,
    budget: usize,
) -> Outcome {
    if collided {
        Outcome::Collision
    } else if predicates_hold(predicates, displacement) {
        Outcome::Success
    } else if steps >= budget {
        Outcome::Timeout
    } else {
        Outcome::Running
    }
}

/// The prior value of `action` for `predicate`: `cos` of the angle between the move and the
/// predicate's direction, 0 for wait.
pub fn action_prior(predicate: usize, action: usize) -> f32 {
    match (DIRECTIONS.get(action), DIRECTIONS.get(predicate)) {
        (Some(a), Some(p)) if action < MOVES => (a.0 * p.0 + a.1 * p.1) as f32,
        _ => 0.0,
    }
}

/// The actions a joint rollout of `set` may take: the moves along its predicates' directions.
pub fn conjunction_actions(set: &[usize]) -> Vec<bool> {
    (0..ACTIONS)
        .map(|a| a < MOVES && set.contains(&a))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::GridSpec;
    use crate::streams::{Population, world_seed};

    #[test]
    fn priors_head_along_the_predicate() {
        assert_eq!(action_prior(1, 1), 1.0);
        assert_eq!(action_prior(1, 0), 0.0);
        assert_eq!(action_prior(1, 3), -1.0);
        assert_eq!(action_prior(1, 4), 0.0);
        assert_eq!(
            conjunction_actions(&[0, 1]),
            vec![true, true, false, false, false]
        );
    }

    #[test]
    fn collision_outranks_success_and_success_outranks_the_budget() {
        assert_eq!(judge(&[0], (1, 0), true, 1, 5), Outcome::Collision);
        assert_eq!(judge(&[0], (1, 0), false, 5, 5), Outcome::Success);
        assert_eq!(judge(&[0], (0, 1), false, 5, 5), Outcome::Timeout);
        assert_eq!(judge(&[0, 1], (1, 0), false, 2, 5), Outcome::Running);
    }

    #[test]
    fn starts_are_free_at_their_time_and_reproducible() {
        let spec = GridSpec::default();
        let world = World::generate(&spec.map, world_seed(3, Population::Training, 0)).unwrap();
        let a = sample_starts(&world, &spec.agent, 50);
        let b = sample_starts(&world, &spec.agent, 50);
        assert_eq!(a.len(), 50);
        assert_eq!(a, b);
        for Sampled { start, observation } in &a {
            assert!(!world.map.is_wall(start.cell));
            // The centre of the patch is the agent's own cell: free at the start.
            assert_eq!(observation[crate::patch::index((0, 0))], 0.0);
        }
    }

    #[test]
    fn a_rollout_moves_one_cell_at_most_and_never_into_a_wall() {
        let spec = GridSpec::default();
        let world = World::generate(&spec.map, world_seed(3, Population::Training, 1)).unwrap();
        let start = Start {
            cell: world.start,
            time: 0,
        };
        let mut rollout = Rollout::begin(&world, &spec.agent, start, 9);
        let mut cells = std::collections::HashSet::new();
        for t in 0..40 {
            let before = rollout.displacement();
            let after = rollout.step(t / 5 % 4).displacement;
            let step = (after.0 - before.0).abs() + (after.1 - before.1).abs();
            assert!(step <= 1);
            let cell = (world.start.0 + after.0, world.start.1 + after.1);
            assert!(!world.map.is_wall(cell));
            cells.insert(cell);
        }
        assert!(cells.len() > 3, "the rollout barely moved: {cells:?}");
    }
}
