//! The navigation domain of the generic training pipeline ([`templar::train`]): worlds with
//! moving obstacles, starts and rollouts of the real dynamics ([`crate::rollout`]), the bag of
//! goals of [`crate::goals`], and the reward.
//!
//! [`train_library`] runs the core pipeline ([`templar::train::train_library`]) on a
//! [`Navigation`] domain built from the spec: start pools, model-based learning and
//! feasibility, robustness in fresh worlds with the transitions, joint evidence of adjacent
//! predicates for the complex; then, in the same worlds, the learned contact predicate
//! ([`learn_contact`]), stored with the library.
//!
//! # Reward
//!
//! The core's shape ([`templar::train::Reward`], its default constants) with the progress
//! each step made along the world predicate's direction in units of `D`, so a successful
//! rollout collects about 1 in progress in total, whatever path it takes.

use glam::Vec2;
use rayon::prelude::*;
use std::time::Instant;

use templar::context::ContextSet;
use templar::library::CapabilityLibrary;
use templar::symmetry::square;
use templar::train::{
    self, Domain, Outcome, Population, Progress, Sampled, TrainParams, TrainingTimes,
};

use crate::actions::{HEADINGS, heading_vector};
use crate::contact::{ContactModel, ContactParams, ContactPredictor};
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

/// The probability at most which the contact predicate rates a move safe: its assessment's
/// and the `complex+contact` agent's ([`crate::agents::complex::ComplexParams::contact`]).
pub const CONTACT_THRESHOLD: f32 = 0.1;

/// The learned contact predicate ([`crate::contact`]): its moving and waiting tables estimated
/// from rollouts in `training` (each world on its own [`streams::CONTACT`] stream), assessed on
/// `held_out` (training's robustness worlds: fresh, as capabilities' delta is rated).
pub fn learn_contact(
    nav: &NavSpec,
    training: &[RecordedWorld],
    held_out: &[RecordedWorld],
) -> ContactPredictor {
    let params = ContactParams::default();
    let moving = ContactModel::estimate(nav, training, params);
    let mut waiting = ContactModel::empty(params, nav.agent.step_length);
    waiting.wait = true;
    let waiting = waiting.estimated(nav, training);
    ContactPredictor {
        assessment: moving.assess(nav, held_out, CONTACT_THRESHOLD),
        wait_assessment: waiting.assess(nav, held_out, CONTACT_THRESHOLD),
        threshold: CONTACT_THRESHOLD,
        moving,
        waiting,
    }
}

/// A navigation library with the seconds of each stage.
#[derive(Debug, Clone)]
pub struct Trained {
    /// The library, the contact predictor attached.
    pub library: CapabilityLibrary,
    /// The core pipeline's stages.
    pub times: TrainingTimes,
    /// The contact predictor's estimate and assessment.
    pub contact_seconds: f64,
}

/// Learns the library from the spec's training worlds (`explore.worlds` of
/// [`crate::streams::WorldKind::Training`]) and robustness worlds
/// (`training.robustness_worlds` of [`crate::streams::WorldKind::Robustness`]) for `contexts`
/// (the perception stage's [`ContextSet`]), with the contact predicate learned in the same
/// worlds ([`learn_contact`]); [`train::train_in_instances`] trains in given worlds,
/// [`train::train_library`] for another domain (e.g. [`Navigation::without_motion`]).
pub fn train_library(
    spec: &ExperimentSpec,
    contexts: &ContextSet,
    progress: &dyn Progress,
) -> Result<Trained, TrainingError> {
    let domain = Navigation::new(spec).map_err(TrainingError::Spec)?;
    let params = domain.params();
    let clock = Instant::now();
    let training = train::instances(&domain, Population::Training, params.training_instances)?;
    let robustness =
        train::instances(&domain, Population::Robustness, params.robustness_instances)?;
    let generation = clock.elapsed().as_secs_f64();
    let clock = Instant::now();
    let contact = learn_contact(&domain.nav, &training, &robustness);
    let contact_seconds = clock.elapsed().as_secs_f64();
    let mut trained = train::train_in_instances(&domain, contexts, training, robustness, progress)?;
    trained.times.starts += generation;
    contact.attach(&mut trained.library);
    Ok(Trained {
        library: trained.library,
        times: trained.times,
        contact_seconds,
    })
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;

    #[test]
    fn the_contact_predicate_is_stored_with_the_library_and_read_back_whole() {
        let spec = ExperimentSpec::default().quick();
        let domain = Navigation::new(&spec).unwrap();
        let worlds = |population, count| train::instances(&domain, population, count).unwrap();
        let predictor = learn_contact(
            &domain.nav,
            &worlds(Population::Training, 4),
            &worlds(Population::Robustness, 2),
        );
        let a = predictor.assessment;
        assert!(a.samples > 200 && a.contacts > 0, "{a:?}");
        assert!(predictor.waiting.wait && !predictor.moving.wait);
        let mut library = crate::agents::complex::open_space_library(&spec);
        assert_eq!(ContactPredictor::from_library(&library).unwrap(), None);
        predictor.attach(&mut library);
        let bytes = library.to_bytes().unwrap();
        let loaded = CapabilityLibrary::from_bytes(&bytes, Path::new("lib.json")).unwrap();
        assert_eq!(loaded.to_bytes().unwrap(), bytes);
        assert_eq!(
            ContactPredictor::from_library(&loaded).unwrap(),
            Some(predictor)
        );
    }
}
