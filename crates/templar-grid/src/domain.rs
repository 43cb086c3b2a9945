//! The grid as a domain of the generic training pipeline ([`templar::train`]): worlds of the
//! spec's seed, starts at free cells and obstacle times, rollouts of the agent with slip, the
//! bag of goals "move one cell East / North / West / South", and the reward.
//!
//! # Reward
//!
//! The core's shape ([`templar::train::Reward`], its default constants) without a progress
//! term: a predicate asks for one cell, so progress is all or nothing (the success bonus).

use templar::context::ContextSet;
use templar::symmetry::square;
use templar::train::{self, Domain, Outcome, Population, Progress, Sampled, TrainParams, Trained};

use crate::agent::{ACTIONS, PREDICATE_NAMES, PREDICATES};
use crate::map::Cell;
use crate::patch::DIM;
use crate::rollout::{self, Rollout, Start};
use crate::spec::{GridSpec, SpecError};
use crate::streams;
use crate::world::{World, WorldError};

/// Anything that stops the grid's training.
pub type TrainingError = train::TrainingError<SpecError>;

/// The grid domain of a spec.
#[derive(Debug, Clone)]
pub struct Grid {
    spec: GridSpec,
}

impl Grid {
    /// The domain of `spec` (checked).
    pub fn new(spec: &GridSpec) -> Result<Self, SpecError> {
        spec.validate()?;
        Ok(Self { spec: spec.clone() })
    }

    /// The spec.
    pub fn spec(&self) -> &GridSpec {
        &self.spec
    }
}

impl Domain for Grid {
    type Instance = World;
    type Start = Start;
    type Displacement = Cell;
    type Rollout<'a> = Rollout<'a>;
    type Error = WorldError;
    const ACTIONS: usize = ACTIONS;
    const PREDICATE_NAMES: &'static [&'static str] = &PREDICATE_NAMES;

    fn params(&self) -> TrainParams {
        let spec = &self.spec;
        spec.training.params(spec.seed, spec.explore.worlds)
    }

    fn observation_dim(&self) -> usize {
        DIM
    }

    fn instance(&self, population: Population, index: usize) -> Result<World, WorldError> {
        World::generate(
            &self.spec.map,
            streams::world_seed(self.spec.seed, population, index as u64),
        )
    }

    fn sample_starts(
        &self,
        world: &World,
        count: usize,
    ) -> Result<Vec<Sampled<Start>>, WorldError> {
        Ok(rollout::sample_starts(world, &self.spec.agent, count))
    }

    fn begin<'a>(&'a self, world: &'a World, start: &Start, noise_seed: u64) -> Rollout<'a> {
        Rollout::begin(world, &self.spec.agent, *start, noise_seed)
    }

    fn fine_states(&self, _: &ContextSet, _: usize) -> usize {
        crate::state::FINE_STATES
    }

    fn judge(
        &self,
        predicates: &[usize],
        displacement: Cell,
        collided: bool,
        steps: usize,
    ) -> Outcome {
        rollout::judge(
            predicates,
            displacement,
            collided,
            steps,
            self.spec.training.step_budget,
        )
    }

    fn action_prior(&self, predicate: usize, action: usize) -> f32 {
        rollout::action_prior(predicate, action)
    }

    /// Each direction with its counter-clockwise neighbour.
    fn predicate_pairs(&self) -> Vec<[usize; 2]> {
        square::neighbour_pairs(PREDICATES)
    }

    fn conjunction_actions(&self, set: &[usize]) -> Vec<bool> {
        rollout::conjunction_actions(set)
    }

    fn provenance(&self) -> serde_json::Value {
        serde_json::json!({
            "producer": "templar-grid::domain",
            "spec": self.spec,
            "seed": self.spec.seed,
        })
    }
}

/// Learns the library of `contexts` (the grid's perception) in the spec's `explore.worlds`
/// training worlds and `training.robustness_worlds` robustness worlds.
pub fn train_library(
    spec: &GridSpec,
    contexts: &ContextSet,
    progress: &dyn Progress,
) -> Result<Trained, TrainingError> {
    let domain = Grid::new(spec).map_err(TrainingError::Spec)?;
    Ok(train::train_library(&domain, contexts, progress)?)
}
