//! The navigation domain of the generic training pipeline ([`templar::train`]): worlds with
//! moving obstacles, starts at random free positions and obstacle times, rollouts of the real
//! dynamics, the bag of goals of [`crate::goals`], and the reward.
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

use std::f32::consts::FRAC_PI_4;

use glam::Vec2;
use rand::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use templar::context::{ContextError, ContextSet, Identification};
use templar::symmetry::square;
use templar::train::{self, Domain, Moved, Outcome, Population, Sampled, TrainError, TrainParams};
use thiserror::Error;

pub use templar::train::{LandmarkCapabilities, Progress, Stage, Trained, TrainingTimes};

use crate::actions::{HEADINGS, command, heading_vector};
use crate::experiment::{ExperimentError, ExperimentSpec};
use crate::geometry;
use crate::goals::Goals;
use crate::motion::{self, DANGER_STATES, MotionTracker};
use crate::ring::{ACTIONS, PREDICATE_NAMES, PREDICATES};
use crate::sim::{RecordedWorld, Simulation};
use crate::spec::NavSpec;
use crate::streams;
use crate::world::{FREE_MARGIN, World, WorldError};

/// Obstacle time offsets of starts are drawn from `0..MAX_TIME_OFFSET` steps.
pub const MAX_TIME_OFFSET: usize = 100;
/// Position draws per start before a start is given up (cramped worlds).
const MAX_POSITION_TRIES: usize = 50;
/// Share of starts placed in the path of an obstacle (see [`Navigation::sample_starts`]).
pub const APPROACH_SHARE: f64 = 0.5;

/// Anything that stops training.
#[derive(Debug, Error)]
pub enum TrainingError {
    /// The spec is out of range.
    #[error(transparent)]
    Spec(#[from] ExperimentError),
    /// The pipeline failed.
    #[error(transparent)]
    Train(#[from] TrainError),
}

/// Where and when a local rollout starts in a world.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NavStart {
    /// Agent position.
    pub position: Vec2,
    /// Obstacle time offset (steps of the obstacles' walk before the rollout starts).
    pub time: usize,
}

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

    /// The predicates' parameters.
    pub fn goals(&self) -> Goals {
        self.goals
    }

    /// World `index` of `population`.
    fn world(&self, population: Population, index: usize) -> Result<World, WorldError> {
        World::generate(
            &self.nav,
            streams::world_seed(self.spec.seed, population, index as u64),
        )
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

/// A local rollout in a world: the simulation, where it started, and its scan history.
pub struct NavRollout {
    sim: Simulation,
    origin: Vec2,
    ranges: Vec<f32>,
    walls: Vec<f32>,
    max_range: f32,
    motion: MotionTracker,
    danger_states: usize,
}

impl train::Rollout for NavRollout {
    type Displacement = Vec2;

    fn observe(&mut self, out: &mut [f32]) {
        self.sim.observe(out);
    }

    fn step(&mut self, action: usize) -> Moved<Vec2> {
        let outcome = self.sim.step(command(action));
        Moved {
            displacement: self.displacement(),
            collided: outcome.collided,
        }
    }

    fn displacement(&self) -> Vec2 {
        self.sim.position() - self.origin
    }

    /// The fine unit of the landmark nearest to the current scan, with the motion class of the
    /// scan history read through `element` ([`crate::motion`]).
    fn fine_state(
        &mut self,
        contexts: &ContextSet,
        landmark: usize,
        element: usize,
    ) -> Result<usize, ContextError> {
        self.sim
            .observe_with_walls(&mut self.ranges, &mut self.walls);
        self.motion.observe(
            &self.ranges,
            &self.walls,
            self.sim.position(),
            self.max_range,
        );
        let id = Identification {
            landmark,
            element,
            distance: 0.0,
            familiar: true,
        };
        motion::fine_state(
            contexts,
            &id,
            &self.ranges,
            self.motion.class(contexts.group(), element),
            contexts.fine_units(landmark) + self.danger_states,
        )
    }
}

impl Domain for Navigation {
    type Instance = RecordedWorld;
    type Start = NavStart;
    type Displacement = Vec2;
    type Rollout<'a> = NavRollout;
    type Error = WorldError;

    fn params(&self) -> TrainParams {
        let spec = &self.spec;
        spec.training.params(spec.seed, spec.explore.worlds)
    }

    fn actions(&self) -> usize {
        ACTIONS
    }

    fn predicates(&self) -> usize {
        PREDICATES
    }

    fn predicate_names(&self) -> Vec<String> {
        PREDICATE_NAMES.iter().map(|s| s.to_string()).collect()
    }

    fn observation_dim(&self) -> usize {
        self.nav.sensors.rays
    }

    fn instance(&self, population: Population, index: usize) -> Result<RecordedWorld, WorldError> {
        let world = self.world(population, index)?;
        Ok(RecordedWorld::new(world, &self.nav, MAX_TIME_OFFSET))
    }

    /// `count` random obstacle times (stream `ROLLOUTS` of the world), each with a random
    /// position free of walls and obstacles then (given up after a few draws in cramped
    /// worlds). A share [`APPROACH_SHARE`] of the positions is drawn in the path of a random
    /// obstacle (ahead of it along its last step, within [`motion::DANGER_RANGE`] and up to 45
    /// degrees off its heading), where uniform starts would rarely see one approach: dodging
    /// is learned, and delta rated, where it is needed (falling back to a uniform draw).
    fn sample_starts(
        &self,
        world: &RecordedWorld,
        count: usize,
    ) -> Result<Vec<Sampled<NavStart>>, Self::Error> {
        let world = &world.world;
        let mut rng = streams::world_stream(world.seed, streams::ROLLOUTS);
        let mut times: Vec<usize> = (0..count)
            .map(|_| rng.random_range(0..MAX_TIME_OFFSET))
            .collect();
        // Sorted so that one simulation walks the obstacles forward through all the times.
        times.sort_unstable();
        let (lo, hi) = bounds(&world.boundary);
        let radius = self.nav.agent.radius;
        let mut sim = Simulation::new(&self.nav, world, world.start, world.seed);
        let mut now = 0;
        let mut starts = Vec::with_capacity(count);
        for time in times {
            sim.advance_obstacles(time - now);
            now = time;
            let approach = !sim.obstacles().is_empty() && rng.random_bool(APPROACH_SHARE);
            for attempt in 0..MAX_POSITION_TRIES {
                let p = if approach && attempt < MAX_POSITION_TRIES / 2 {
                    let k = rng.random_range(0..sim.obstacles().len());
                    let disc = sim.obstacles()[k];
                    let heading = sim.obstacle_velocities()[k].normalize_or(Vec2::X);
                    let near = disc.radius + radius + FREE_MARGIN;
                    let distance = rng.random_range(near..near.max(motion::DANGER_RANGE) + 1e-3);
                    let off = rng.random_range(-FRAC_PI_4..=FRAC_PI_4);
                    disc.center + Vec2::from_angle(off).rotate(heading) * distance
                } else {
                    Vec2::new(rng.random_range(lo.x..=hi.x), rng.random_range(lo.y..=hi.y))
                };
                let free_of_walls =
                    geometry::disc_inside_polygon(p, radius, &world.boundary, FREE_MARGIN);
                let free_of_obstacles = sim
                    .obstacles()
                    .iter()
                    .all(|d| d.center.distance(p) > d.radius + radius + FREE_MARGIN);
                if !(free_of_walls && free_of_obstacles) {
                    continue;
                }
                sim.set_position(p);
                let mut observation = vec![0.0; sim.rays()];
                sim.observe(&mut observation);
                starts.push(Sampled {
                    start: NavStart { position: p, time },
                    observation,
                });
                break;
            }
        }
        Ok(starts)
    }

    /// The obstacles' state at the start time is cloned from the world's recorded walk.
    fn begin<'a>(
        &'a self,
        world: &'a RecordedWorld,
        start: &NavStart,
        noise_seed: u64,
    ) -> NavRollout {
        let sim = world.simulation(&self.nav, start.position, start.time, noise_seed);
        NavRollout {
            ranges: vec![0.0; sim.rays()],
            walls: vec![0.0; sim.rays()],
            sim,
            origin: start.position,
            max_range: self.nav.sensors.max_range,
            motion: MotionTracker::default(),
            danger_states: self.danger_states,
        }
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
        heading_vector(action).dot(crate::ring::predicate_vector(predicate))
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
        conjunction_actions(set, self.goals.cone_cos).to_vec()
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

fn bounds(polygon: &[Vec2]) -> (Vec2, Vec2) {
    polygon.iter().fold(
        (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    )
}

/// The canonical actions a joint rollout of the canonical predicates `set` may take: headings
/// within `cone_cos` of the conjunction's direction (the normalised sum of the predicates'
/// directions), as the complex agent restricts its simplex blends; every action if the set has
/// no direction.
pub fn conjunction_actions(set: &[usize], cone_cos: f32) -> [bool; ACTIONS] {
    let direction = set
        .iter()
        .map(|&p| crate::ring::predicate_vector(p))
        .sum::<Vec2>()
        .normalize_or_zero();
    let mut allowed = [true; ACTIONS];
    if direction == Vec2::ZERO {
        return allowed;
    }
    for (a, ok) in allowed.iter_mut().enumerate() {
        *ok = a < HEADINGS && heading_vector(a).dot(direction) >= cone_cos - 1e-4;
    }
    allowed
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
    Ok(train::train_library(
        &Navigation::new(spec)?,
        contexts,
        progress,
    )?)
}
