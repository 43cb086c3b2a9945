//! A step-by-step simulation of one agent in one world, for loops that are not whole episodes
//! (random exploration, local training rollouts).
//!
//! It composes the same pieces as [`crate::episode::run_episode_with`], in the same order:
//! [`Simulation::observe`] scans the obstacles as they are now, then [`Simulation::step`] moves
//! the obstacles one step and applies the agent's noisy move against their new positions.
//! Obstacle motion comes from the world's own stream, so it is the same whatever the agent does;
//! the dynamics noise comes from the seed given to [`Simulation::new`].
//!
//! ```
//! use templar_nav::actions::Action;
//! use templar_nav::sim::Simulation;
//! use templar_nav::spec::NavSpec;
//! use templar_nav::world::World;
//! let spec = NavSpec::default();
//! let world = World::generate(&spec, 3).unwrap();
//! let mut sim = Simulation::new(&spec, &world, world.start, world.seed);
//! let mut ranges = vec![0.0; sim.rays()];
//! sim.observe(&mut ranges);
//! assert!(ranges.iter().all(|r| (0.0..=1.0).contains(r)));
//! let outcome = sim.step(Action { heading: 0.0, speed: 1.0 });
//! assert!(outcome.moved.length() <= 2.0 * spec.agent.step_length);
//! ```

use std::sync::Arc;

use glam::Vec2;

use crate::actions::Action;
use crate::dynamics::{CollisionCause, Dynamics};
use crate::obstacles::{ObstacleSim, ObstacleWalk};
use crate::sensors::RangeSensor;
use crate::spec::NavSpec;
use crate::world::{Disc, World};

/// What one [`Simulation::step`] did to the agent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// The agent's displacement (zero when blocked).
    pub moved: Vec2,
    /// Whether the move was refused (wall or obstacle in the way).
    pub blocked: bool,
    /// Whether the step counts as a collision (blocked, or overlapping an obstacle after it).
    pub collided: bool,
    /// Why, when it is a collision.
    pub cause: Option<CollisionCause>,
}

/// One agent, its sensor, its hidden dynamics and the world's moving obstacles.
#[derive(Debug, Clone)]
pub struct Simulation {
    boundary: Vec<Vec2>,
    obstacles: ObstacleSim,
    dynamics: Dynamics,
    sensor: RangeSensor,
    position: Vec2,
}

impl Simulation {
    /// Starts the agent at `start` in `world` with obstacles at their t = 0 positions.
    ///
    /// `seed` seeds the dynamics noise (`streams::world_stream(seed, DYNAMICS)`): pass
    /// `world.seed` to reproduce the noise of [`crate::episode::run_episode`], or a per-rollout
    /// seed to make rollouts in the same world independent. `start` is not checked: a start
    /// inside a wall simply gets every move blocked.
    pub fn new(spec: &NavSpec, world: &World, start: Vec2, seed: u64) -> Self {
        let obstacles = ObstacleSim::new(world, spec);
        Self::assemble(
            spec,
            world,
            obstacles,
            RangeSensor::new(world, spec),
            start,
            seed,
        )
    }

    /// [`Simulation::new`] with `world`'s obstacles in the state `obstacles` (a later time of
    /// their walk) and `world`'s sensor built already.
    fn assemble(
        spec: &NavSpec,
        world: &World,
        obstacles: ObstacleSim,
        sensor: RangeSensor,
        start: Vec2,
        seed: u64,
    ) -> Self {
        // Dynamics only reads the seed of the world it is given.
        let noise_world = World {
            seed,
            boundary: Vec::new(),
            obstacles: Vec::new(),
            start,
            goal: start,
        };
        Self {
            boundary: world.boundary.clone(),
            obstacles,
            dynamics: Dynamics::new(&noise_world, spec),
            sensor,
            position: start,
        }
    }

    /// Number of range sensors (the length [`Simulation::observe`] fills).
    pub fn rays(&self) -> usize {
        self.sensor.rays()
    }

    /// Scans the ring of ranges from the current position against the obstacles now; `out`
    /// should have [`Simulation::rays`] entries (extra entries are left untouched).
    pub fn observe(&self, out: &mut [f32]) {
        self.sensor.scan(self.position, self.obstacles.discs(), out);
    }

    /// Scans the ring from the current position against the walls alone (the static map's
    /// scan, for motion perception: [`crate::motion`]).
    pub fn observe_walls(&self, out: &mut [f32]) {
        self.sensor.scan(self.position, &[], out);
    }

    /// [`Simulation::observe`] into `ranges` and [`Simulation::observe_walls`] into `walls`,
    /// from one pass over the walls (the same readings).
    pub fn observe_with_walls(&self, ranges: &mut [f32], walls: &mut [f32]) {
        self.sensor
            .scan_with_walls(self.position, self.obstacles.discs(), ranges, walls);
    }

    /// Moves the obstacles one step, then the agent by `action` with the hidden noise.
    pub fn step(&mut self, action: Action) -> StepOutcome {
        self.obstacles.step();
        let outcome = self.dynamics.step(
            self.position,
            action,
            &self.boundary,
            self.obstacles.discs(),
        );
        let moved = outcome.position - self.position;
        self.position = outcome.position;
        StepOutcome {
            moved,
            blocked: outcome.blocked,
            collided: outcome.collision,
            cause: outcome.cause,
        }
    }

    /// The agent's position.
    pub fn position(&self) -> Vec2 {
        self.position
    }

    /// Places the agent elsewhere (obstacles and noise streams go on unchanged).
    pub fn set_position(&mut self, position: Vec2) {
        self.position = position;
    }

    /// The obstacles now.
    pub fn obstacles(&self) -> &[Disc] {
        self.obstacles.discs()
    }

    /// The obstacles' displacements over the last step (their headings at t = 0).
    pub fn obstacle_velocities(&self) -> &[Vec2] {
        self.obstacles.velocities()
    }

    /// Lets the obstacles walk `n` steps without the agent (to start a rollout at a later time).
    pub fn advance_obstacles(&mut self, n: usize) {
        for _ in 0..n {
            self.obstacles.step();
        }
    }
}

/// A world with its obstacles' walk recorded over the first steps and its sensor built, for
/// many simulations that start at those obstacle times (training rollouts):
/// [`RecordedWorld::simulation`] clones both instead of walking the obstacles there from t = 0
/// and building the sensor again, with the same result. The walk and the sensor are shared, so
/// a clone (each ablation takes the main run's worlds) does not copy them.
#[derive(Debug, Clone)]
pub struct RecordedWorld {
    /// The world.
    pub world: World,
    walk: Arc<ObstacleWalk>,
    sensor: Arc<RangeSensor>,
}

impl RecordedWorld {
    /// `world` with its obstacles' walk over `steps` steps recorded (`spec` is the one every
    /// [`RecordedWorld::simulation`] is given).
    pub fn new(world: World, spec: &NavSpec, steps: usize) -> Self {
        let walk = Arc::new(ObstacleWalk::record(&world, spec, steps));
        let sensor = Arc::new(RangeSensor::new(&world, spec));
        Self {
            world,
            walk,
            sensor,
        }
    }

    /// `Simulation::new(spec, &self.world, start, seed)` after
    /// [`Simulation::advance_obstacles`]`(time)`.
    pub fn simulation(&self, spec: &NavSpec, start: Vec2, time: usize, seed: u64) -> Simulation {
        let (obstacles, sensor) = (self.walk.at(time), RangeSensor::clone(&self.sensor));
        Simulation::assemble(spec, &self.world, obstacles, sensor, start, seed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episode::{EpisodeOptions, StraightWalk, run_episode};

    #[test]
    fn replays_the_episode_loop_exactly() {
        let spec = NavSpec::default();
        let world = World::generate(&spec, 21).unwrap();
        let options = EpisodeOptions {
            record_trajectory: true,
            max_steps_override: Some(60),
            ..EpisodeOptions::default()
        };
        let record = run_episode(&spec, &world, &mut StraightWalk::east(), &options).unwrap();
        let trajectory = record.trajectory.unwrap();
        let mut sim = Simulation::new(&spec, &world, world.start, world.seed);
        let mut collisions = 0;
        for (k, expected) in trajectory.iter().enumerate().skip(1) {
            let out = sim.step(Action {
                heading: 0.0,
                speed: 1.0,
            });
            collisions += u64::from(out.collided);
            assert_eq!(sim.position(), *expected, "step {k}");
        }
        assert_eq!(collisions, record.collisions);
    }

    #[test]
    fn advancing_obstacles_matches_stepping_them() {
        let spec = NavSpec::default();
        let world = World::generate(&spec, 4).unwrap();
        let mut a = Simulation::new(&spec, &world, world.start, 1);
        let mut b = a.clone();
        a.advance_obstacles(25);
        for _ in 0..25 {
            b.step(Action {
                heading: 0.0,
                speed: 0.0,
            });
        }
        assert_eq!(a.obstacles(), b.obstacles());
        assert_ne!(a.obstacles(), world.obstacles.as_slice());
    }

    #[test]
    fn a_recorded_world_simulates_as_advancing_the_obstacles() {
        let spec = NavSpec::default();
        let world = World::generate(&spec, 8).unwrap();
        let recorded = RecordedWorld::new(world.clone(), &spec, 40);
        let east = Action {
            heading: 0.0,
            speed: 1.0,
        };
        for time in [0, 17, 39, 40, 55] {
            let mut a = Simulation::new(&spec, &world, world.start, 9);
            a.advance_obstacles(time);
            let mut b = recorded.simulation(&spec, world.start, time, 9);
            for step in 0..20 {
                assert_eq!(a.obstacles(), b.obstacles(), "time {time} step {step}");
                assert_eq!(a.step(east), b.step(east), "time {time} step {step}");
            }
        }
    }
}
