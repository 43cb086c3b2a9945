//! The navigation domain of the generic training pipeline ([`templar::train`]): worlds with
//! moving obstacles, starts and rollouts of the real dynamics ([`crate::rollout`]), the bag of
//! goals of [`crate::goals`], and the reward.
//!
//! [`train_library`] runs the core pipeline ([`templar::train::train_library`]) on a
//! [`Navigation`] domain built from the spec: start pools, model-based learning and
//! feasibility, robustness in fresh worlds with the transitions, joint evidence of adjacent
//! predicates for the complex.
//!
//! # Reward
//!
//! The core's shape ([`templar::train::Reward`], its default constants) with the progress
//! each step made along the world predicate's direction in units of `D`, so a successful
//! rollout collects about 1 in progress in total, whatever path it takes.

use glam::Vec2;
use rayon::prelude::*;
use templar::context::ContextSet;
use templar::symmetry::square;
use templar::train::{self, Domain, Outcome, Population, Progress, Sampled, TrainParams, Trained};

use crate::actions::{HEADINGS, heading_vector};
use crate::experiment::{ExperimentError, ExperimentSpec};
use crate::goals::Goals;
use crate::motion::{self, DANGER_STATES};
use crate::ring::{ACTIONS, PREDICATE_NAMES, PREDICATES, predicate_vector};
use crate::rollout::{self, MAX_TIME_OFFSET, NavRollout, NavStart};
use crate::sim::RecordedWorld;
use crate::spec::NavSpec;
use crate::streams;
use crate::world::{World, WorldError};

/// Anything that stops training.
pub type TrainingError = train::TrainingError<ExperimentError>;

/// Start pools of navigation worlds.
pub type StartPools = train::StartPools<RecordedWorld, NavStart>;

/// The navigation domain of an experiment spec.
#[derive(Debug, Clone)]
pub struct Navigation {
    spec: ExperimentSpec,
    nav: NavSpec,
    goals: Goals,
    danger_states: usize,
}

impl Navigation {
    /// The domain of `spec` (checked).
    pub fn new(spec: &ExperimentSpec) -> Result<Self, ExperimentError> {
        spec.validate()?;
        Ok(Self {
            spec: spec.clone(),
            nav: spec.nav(),
            goals: Goals::from_spec(spec),
            danger_states: DANGER_STATES,
        })
    }

    /// The domain whose fine state is the fine unit alone (the paper's perception, before
    /// motion entered it: the measurement baseline), without danger states.
    pub fn without_motion(mut self) -> Self {
        self.danger_states = 0;
        self
    }

    /// The domain whose danger states have `layout` (instead of [`motion::DEFAULT_LAYOUT`]):
    /// the measurement baselines of each part of the motion class.
    pub fn with_layout(mut self, layout: motion::DangerLayout) -> Self {
        self.danger_states = layout.states();
        self
    }

    /// `worlds` as instances: their obstacles' walk recorded over the start times, so that
    /// [`Domain::begin`] clones it (in parallel, in order).
    pub fn recorded(&self, worlds: Vec<World>) -> Vec<RecordedWorld> {
        worlds
            .into_par_iter()
            .map(|world| RecordedWorld::new(world, &self.nav, MAX_TIME_OFFSET))
            .collect()
    }
}

impl Domain for Navigation {
    type Instance = RecordedWorld;
    type Start = NavStart;
    type Displacement = Vec2;
    type Rollout<'a> = NavRollout;
    type Error = WorldError;
    const ACTIONS: usize = ACTIONS;
    const PREDICATE_NAMES: &'static [&'static str] = &PREDICATE_NAMES;

    fn params(&self) -> TrainParams {
        let spec = &self.spec;
        spec.training.params(spec.seed, spec.explore.worlds)
    }

    fn observation_dim(&self) -> usize {
        self.nav.sensors.rays
    }

    fn instance(&self, population: Population, index: usize) -> Result<RecordedWorld, WorldError> {
        let seed = streams::world_seed(self.spec.seed, population, index as u64);
        let world = World::generate(&self.nav, seed)?;
        Ok(RecordedWorld::new(world, &self.nav, MAX_TIME_OFFSET))
    }

    /// [`rollout::sample_starts`]: a share of them in the path of an obstacle.
    fn sample_starts(
        &self,
        world: &RecordedWorld,
        count: usize,
    ) -> Result<Vec<Sampled<NavStart>>, Self::Error> {
        Ok(rollout::sample_starts(&world.world, &self.nav, count))
    }

    /// The obstacles' state at the start time is cloned from the world's recorded walk.
    fn begin<'a>(
        &'a self,
        world: &'a RecordedWorld,
        start: &NavStart,
        noise_seed: u64,
    ) -> NavRollout {
        NavRollout::begin(world, &self.nav, start, noise_seed, self.danger_states)
    }

    /// The landmark's fine units, then the danger states ([`crate::motion`]).
    fn fine_states(&self, contexts: &ContextSet, landmark: usize) -> usize {
        contexts.fine_units(landmark) + self.danger_states
    }

    fn judge(
        &self,
        predicates: &[usize],
        displacement: Vec2,
        collided: bool,
        steps: usize,
    ) -> Outcome {
        self.goals.judge(predicates, displacement, collided, steps)
    }

    /// The mean progress along the predicates' directions, in units of `D`.
    fn progress(&self, predicates: &[usize], before: Vec2, after: Vec2) -> f32 {
        predicates
            .iter()
            .map(|&p| self.goals.progress(p, after) - self.goals.progress(p, before))
            .sum::<f32>()
            / predicates.len().max(1) as f32
    }

    /// `cos(heading - direction)`, wait 0.
    fn action_prior(&self, predicate: usize, action: usize) -> f32 {
        heading_vector(action).dot(predicate_vector(predicate))
    }

    /// The heading of the predicate's direction.
    fn straight_action(&self, predicate: usize) -> usize {
        (predicate * HEADINGS / PREDICATES) % HEADINGS
    }

    /// Each direction with its counter-clockwise neighbour (East-North, ..., South-East).
    fn predicate_pairs(&self) -> Vec<[usize; 2]> {
        square::neighbour_pairs(PREDICATES)
    }

    fn conjunction_actions(&self, set: &[usize]) -> Vec<bool> {
        crate::goals::conjunction_actions(set, self.goals.cone_cos).to_vec()
    }

    fn provenance(&self) -> serde_json::Value {
        serde_json::json!({
            "producer": "templar-nav::training",
            "spec": self.spec,
            "seed": self.spec.seed,
            "danger_states": self.danger_states,
        })
    }
}

/// Learns the library from the spec's training worlds (`explore.worlds` of
/// [`crate::streams::WorldKind::Training`]) and robustness worlds
/// (`training.robustness_worlds` of [`crate::streams::WorldKind::Robustness`]) for `contexts`
/// (the perception stage's [`ContextSet`]); [`train::train_in_instances`] trains in given
/// worlds, [`train::train_library`] for another domain (e.g. [`Navigation::without_motion`]).
pub fn train_library(
    spec: &ExperimentSpec,
    contexts: &ContextSet,
    progress: &dyn Progress,
) -> Result<Trained, TrainingError> {
    let domain = Navigation::new(spec).map_err(TrainingError::Spec)?;
    Ok(train::train_library(&domain, contexts, progress)?)
}
