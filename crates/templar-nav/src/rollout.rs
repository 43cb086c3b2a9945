//! Local rollouts of the navigation domain, as the generic training pipeline
//! ([`templar::train::Domain`]) asks for them; [`crate::training::Navigation`] wraps these.
//!
//! - A [`NavStart`] is a position and an obstacle time; [`sample_starts`] draws them, a share in
//!   the path of an obstacle.
//! - A [`NavRollout`] runs the real dynamics from a start (the obstacles' state cloned from the
//!   world's recorded walk), reports its displacement and collisions, and computes its fine
//!   state from its scan history: the fine unit, or a danger state ([`crate::motion`]).

use std::f32::consts::FRAC_PI_4;

use glam::Vec2;
use rand::Rng;
use serde::{Deserialize, Serialize};
use templar::context::{ContextError, ContextSet, Identification};
use templar::train::{self, Moved, Sampled};

use crate::actions::command;
use crate::geometry;
use crate::motion::{self, MotionTracker};
use crate::sim::{RecordedWorld, Simulation};
use crate::spec::NavSpec;
use crate::streams;
use crate::world::{self, FREE_MARGIN, World};

/// Obstacle time offsets of starts are drawn from `0..MAX_TIME_OFFSET` steps.
pub const MAX_TIME_OFFSET: usize = 100;
/// Position draws per start before a start is given up (cramped worlds).
const MAX_POSITION_TRIES: usize = 50;
/// Share of starts placed in the path of an obstacle (see [`sample_starts`]).
pub const APPROACH_SHARE: f64 = 0.5;

/// Where and when a local rollout starts in a world.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NavStart {
    /// Agent position.
    pub position: Vec2,
    /// Obstacle time offset (steps of the obstacles' walk before the rollout starts).
    pub time: usize,
}

/// About `count` starts in `world`, each with the scan there: `count` random obstacle times
/// (stream `ROLLOUTS` of the world), each with a random position free of walls and obstacles
/// then (given up after a few draws in cramped worlds). A share [`APPROACH_SHARE`] of the positions is drawn in the path of a random
/// obstacle (ahead of it along its last step, within [`motion::DANGER_RANGE`] and up to 45
/// degrees off its heading), where uniform starts would rarely see one approach: dodging
/// is learned, and delta rated, where it is needed (falling back to a uniform draw).
pub fn sample_starts(world: &World, nav: &NavSpec, count: usize) -> Vec<Sampled<NavStart>> {
    let mut rng = streams::world_stream(world.seed, streams::ROLLOUTS);
    let mut times: Vec<usize> = (0..count)
        .map(|_| rng.random_range(0..MAX_TIME_OFFSET))
        .collect();
    // Sorted so that one simulation walks the obstacles forward through all the times.
    times.sort_unstable();
    let radius = nav.agent.radius;
    let mut sim = Simulation::new(nav, world, world.start, world.seed);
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
                world::random_point_in(&world.boundary, &mut rng)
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
    starts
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

impl NavRollout {
    /// A rollout from `start` in `world`, its noise seeded by `noise_seed`, with
    /// `danger_states` danger states after the landmark's fine units (0: none).
    pub fn begin(
        world: &RecordedWorld,
        nav: &NavSpec,
        start: &NavStart,
        noise_seed: u64,
        danger_states: usize,
    ) -> Self {
        let sim = world.simulation(nav, start.position, start.time, noise_seed);
        Self {
            ranges: vec![0.0; sim.rays()],
            walls: vec![0.0; sim.rays()],
            sim,
            origin: start.position,
            max_range: nav.sensors.max_range,
            motion: MotionTracker::default(),
            danger_states,
        }
    }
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
