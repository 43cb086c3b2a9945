//! The dynamic obstacles: discs doing a random walk at `obstacle_speed_ratio` x the agent's
//! speed, bouncing off the walls.
//!
//! Every step each heading turns by `Normal(0, obstacle_turn_sigma)`, then the disc tries to move
//! one step along it. If that move would touch a wall, the heading is reflected about the
//! nearest wall's normal (a bounce) and the reflected move is tried; if that also fails the
//! heading is reversed and tried; if even that fails the disc waits this step. So a disc never
//! leaves the world. Obstacles pass through each other (no obstacle-obstacle collisions): the
//! paper does not specify them, and it keeps each disc's motion independent of the others'.
//!
//! All randomness is `world_stream(world.seed, OBSTACLES)` and nothing reads the agent, so every
//! controller run on a world meets the same obstacle trajectories.

use std::sync::Arc;

use glam::Vec2;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::geometry::{self, Clearance};
use crate::spec::NavSpec;
use crate::streams;
use crate::world::{Disc, World};

/// The obstacles of one world, moving.
#[derive(Clone)]
pub struct ObstacleSim {
    // Shared: an [`ObstacleWalk`] keeps a state per step.
    boundary: Arc<[Vec2]>,
    discs: Vec<Disc>,
    /// Per disc, its distance to the walls from a recent centre: most moves in the open need
    /// no test per wall (the answers are the wall test's).
    clearances: Vec<Clearance>,
    headings: Vec<f32>,
    velocities: Vec<Vec2>,
    speed: f32,
    turn: Option<Normal<f32>>,
    rng: ChaCha8Rng,
    /// The recorded walk this state lies on and its time there: a step within the recording
    /// copies the next recorded state instead of computing it (the same state, bit for bit).
    replay: Option<(Arc<[ObstacleSim]>, usize)>,
}

impl std::fmt::Debug for ObstacleSim {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ObstacleSim")
            .field("discs", &self.discs)
            .field("headings", &self.headings)
            .field("velocities", &self.velocities)
            .field("replay", &self.replay.as_ref().map(|(_, t)| t))
            .finish_non_exhaustive()
    }
}

impl ObstacleSim {
    /// The obstacles of `world` at t = 0, with uniformly random initial headings.
    pub fn new(world: &World, spec: &NavSpec) -> Self {
        let mut rng = streams::world_stream(world.seed, streams::OBSTACLES);
        let speed = spec.world.obstacle_speed_ratio * spec.agent.step_length;
        let headings: Vec<f32> = world
            .obstacles
            .iter()
            .map(|_| rng.random_range(0.0..std::f32::consts::TAU))
            .collect();
        // At t = 0 there is no last step; the intended velocity is the best answer.
        let velocities = headings
            .iter()
            .map(|&h| Vec2::from_angle(h) * speed)
            .collect();
        let sigma = spec.world.obstacle_turn_sigma;
        let turn = (sigma > 0.0)
            .then(|| Normal::new(0.0, sigma).ok())
            .flatten();
        let clearances = world
            .obstacles
            .iter()
            .map(|disc| Clearance::new(disc.center, &world.boundary))
            .collect();
        Self {
            boundary: world.boundary.as_slice().into(),
            discs: world.obstacles.clone(),
            clearances,
            headings,
            velocities,
            speed,
            turn,
            rng,
            replay: None,
        }
    }

    /// Advances every obstacle by one step.
    pub fn step(&mut self) {
        if let Some((states, t)) = self.replay.take()
            && let Some(next) = states.get(t + 1)
        {
            self.discs.clone_from(&next.discs);
            self.clearances.clone_from(&next.clearances);
            self.headings.clone_from(&next.headings);
            self.velocities.clone_from(&next.velocities);
            self.rng.clone_from(&next.rng);
            self.replay = Some((states, t + 1));
            return;
        }
        for i in 0..self.discs.len() {
            if let Some(turn) = &self.turn {
                self.headings[i] += turn.sample(&mut self.rng);
            }
            let disc = self.discs[i];
            let mut direction = Vec2::from_angle(self.headings[i]);
            let mut moved = None;
            let forward = disc.center + direction * self.speed;
            let mut clearance = self.clearances[i];
            if !clearance.certifies(disc.center, forward, disc.radius)
                && clearance.at != disc.center
                && clearance.may_pay_at(disc.center, disc.radius + 2.0 * self.speed)
            {
                clearance = Clearance::new(disc.center, &self.boundary);
                self.clearances[i] = clearance;
            }
            let fits = |to: Vec2| {
                clearance.certifies(disc.center, to, disc.radius)
                    || geometry::swept_disc_clear_of_walls(
                        disc.center,
                        to,
                        disc.radius,
                        &self.boundary,
                    )
            };
            if fits(forward) {
                moved = Some(forward);
            } else {
                let normal = self.inward_normal(disc.center);
                let reflected = direction - 2.0 * direction.dot(normal) * normal;
                let bounced = disc.center + reflected * self.speed;
                if reflected.is_finite() && fits(bounced) {
                    direction = reflected;
                    moved = Some(bounced);
                } else if fits(disc.center - direction * self.speed) {
                    direction = -direction;
                    moved = Some(disc.center + direction * self.speed);
                }
            }
            self.headings[i] = direction.y.atan2(direction.x);
            match moved {
                Some(to) => {
                    self.velocities[i] = to - disc.center;
                    self.discs[i].center = to;
                }
                None => self.velocities[i] = Vec2::ZERO,
            }
        }
    }

    /// Unit normal of the nearest wall, pointing from the wall toward `p`.
    fn inward_normal(&self, p: Vec2) -> Vec2 {
        let mut best = (f32::INFINITY, Vec2::ZERO);
        for (a, b) in geometry::edges(&self.boundary) {
            let q = geometry::closest_point_on_segment(p, a, b);
            let dist = p.distance(q);
            if dist < best.0 {
                let n = (p - q).normalize_or_zero();
                let n = if n == Vec2::ZERO {
                    (b - a).perp().normalize_or_zero()
                } else {
                    n
                };
                best = (dist, n);
            }
        }
        best.1
    }

    /// The obstacles now.
    pub fn discs(&self) -> &[Disc] {
        &self.discs
    }

    /// Each obstacle's displacement over the last step (its intended velocity before the first).
    pub fn velocities(&self) -> &[Vec2] {
        &self.velocities
    }
}

/// The walk of one world's obstacles recorded step by step: the state after `t` steps is a
/// clone instead of `t` steps from t = 0, and its steps within the recording are copies of the
/// next states (training rollouts start at random obstacle times, ~50 steps on average, and
/// run at most a few dozen). The walk depends on the world alone, so a copy is the same state,
/// bit for bit.
#[derive(Debug, Clone)]
pub struct ObstacleWalk {
    states: Arc<[ObstacleSim]>,
}

impl ObstacleWalk {
    /// The states of `world`'s obstacles after `0..steps` steps (at least t = 0).
    pub fn record(world: &World, spec: &NavSpec, steps: usize) -> Self {
        let mut sim = ObstacleSim::new(world, spec);
        let mut states = Vec::with_capacity(steps.max(1));
        states.push(sim.clone());
        for _ in 1..steps {
            sim.step();
            states.push(sim.clone());
        }
        Self {
            states: states.into(),
        }
    }

    /// The obstacles after `t` steps (walked on from the last recorded state beyond it).
    pub fn at(&self, t: usize) -> ObstacleSim {
        let last = self.states.len() - 1;
        let mut sim = self.states[t.min(last)].clone();
        if t < last {
            sim.replay = Some((Arc::clone(&self.states), t));
        }
        for _ in last..t {
            sim.step();
        }
        sim
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moves_at_the_obstacle_speed_or_waits() {
        let spec = NavSpec::default();
        let world = World::generate(&spec, 11).unwrap();
        let mut sim = ObstacleSim::new(&world, &spec);
        let speed = spec.world.obstacle_speed_ratio * spec.agent.step_length;
        for _ in 0..100 {
            let before: Vec<Vec2> = sim.discs().iter().map(|d| d.center).collect();
            sim.step();
            for (b, d) in before.iter().zip(sim.discs()) {
                let moved = b.distance(d.center);
                assert!(
                    moved < 1e-6 || (moved - speed).abs() < 1e-4,
                    "moved {moved}"
                );
            }
        }
    }

    /// [`ObstacleSim::step`] with the wall test on every move, as before the clearances.
    fn step_exactly(sim: &mut ObstacleSim) {
        for i in 0..sim.discs.len() {
            if let Some(turn) = &sim.turn {
                sim.headings[i] += turn.sample(&mut sim.rng);
            }
            let disc = sim.discs[i];
            let fits = |to: Vec2| {
                geometry::swept_disc_clear_of_walls(disc.center, to, disc.radius, &sim.boundary)
            };
            let mut direction = Vec2::from_angle(sim.headings[i]);
            let mut moved = None;
            let forward = disc.center + direction * sim.speed;
            if fits(forward) {
                moved = Some(forward);
            } else {
                let normal = sim.inward_normal(disc.center);
                let reflected = direction - 2.0 * direction.dot(normal) * normal;
                let bounced = disc.center + reflected * sim.speed;
                if reflected.is_finite() && fits(bounced) {
                    direction = reflected;
                    moved = Some(bounced);
                } else if fits(disc.center - direction * sim.speed) {
                    direction = -direction;
                    moved = Some(disc.center + direction * sim.speed);
                }
            }
            sim.headings[i] = direction.y.atan2(direction.x);
            match moved {
                Some(to) => {
                    sim.velocities[i] = to - disc.center;
                    sim.discs[i].center = to;
                }
                None => sim.velocities[i] = Vec2::ZERO,
            }
        }
    }

    /// The clearances change no move: 20 worlds x 300 steps against the wall test on every
    /// move, bit for bit, with bounces among them (so the walls were reached).
    #[test]
    fn the_clearances_give_the_walk_of_the_exact_wall_test() {
        let spec = NavSpec::default();
        let mut bounces = 0;
        for seed in 0..20 {
            let world = World::generate(&spec, seed).unwrap();
            let mut sim = ObstacleSim::new(&world, &spec);
            let mut exact = sim.clone();
            for t in 0..300 {
                let before = sim.headings.clone();
                sim.step();
                step_exactly(&mut exact);
                assert_eq!(sim.discs(), exact.discs(), "seed {seed}, t = {t}");
                assert_eq!(sim.velocities(), exact.velocities(), "seed {seed}, t = {t}");
                assert_eq!(sim.headings, exact.headings, "seed {seed}, t = {t}");
                bounces += before
                    .iter()
                    .zip(&sim.headings)
                    .filter(|(a, b)| (*a - *b).abs() > 1.0 && (*a - *b).abs() < 5.0)
                    .count();
            }
        }
        assert!(bounces > 100, "{bounces} bounces");
    }

    #[test]
    fn a_recorded_walk_is_the_walk_from_t0() {
        let spec = NavSpec::default();
        let world = World::generate(&spec, 5).unwrap();
        let walk = ObstacleWalk::record(&world, &spec, 30);
        let mut sim = ObstacleSim::new(&world, &spec);
        // 30.. walks on beyond the recording.
        for t in 0..45 {
            let mut at = walk.at(t);
            // Stepped on, within the recording (copies) and beyond it: the random stream is
            // where the walk left it too.
            let mut next = sim.clone();
            for k in 0..40 {
                assert_eq!(at.discs(), next.discs(), "t = {t} + {k}");
                assert_eq!(at.velocities(), next.velocities(), "t = {t} + {k}");
                assert_eq!(at.headings, next.headings, "t = {t} + {k}");
                next.step();
                at.step();
            }
            sim.step();
        }
        assert_ne!(sim.discs(), world.obstacles.as_slice());
    }

    #[test]
    fn bounces_off_a_wall_instead_of_crossing_it() {
        let spec = NavSpec::default();
        let world = World {
            seed: 0,
            boundary: vec![
                Vec2::new(0.0, 0.0),
                Vec2::new(1.0, 0.0),
                Vec2::new(1.0, 1.0),
                Vec2::new(0.0, 1.0),
            ],
            obstacles: vec![Disc {
                center: Vec2::new(0.5, 0.5),
                radius: 0.3,
            }],
            start: Vec2::new(0.5, 0.5),
            goal: Vec2::new(0.5, 0.5),
        };
        let mut sim = ObstacleSim::new(&world, &spec);
        for _ in 0..300 {
            sim.step();
            let d = sim.discs()[0];
            assert!(geometry::disc_inside_polygon(
                d.center,
                d.radius,
                &world.boundary,
                0.0
            ));
        }
    }
}
