//! The ORCA baseline (van den Berg et al. 2011, RVO2) through the `dodgy_2d` crate.
//!
//! **Privileged**: unlike the capability agent, DWA and the potential field, ORCA is given the
//! true positions and velocities of every dynamic obstacle each step (`Privileged`), and the
//! wall polygon at reset. Results must label it so.
//!
//! - Obstacles are ORCA neighbours with avoidance responsibility 0 (they do not react to the
//!   agent), so the agent takes the whole avoidance on itself; their radii are inflated by a
//!   safety margin because our dynamics add hidden heading and step noise.
//! - The walls are one `Obstacle::Closed` polygon: the boundary reversed to clockwise, which
//!   `dodgy_2d` treats as a loop that keeps agents *inside* (it handles non-convex vertices).
//! - The preferred velocity is the static-map guidance direction times the top speed
//!   (`step_length` per step), slowed linearly inside `slow_distance` of the goal.
//! - Time is in steps: `time_step` is 1, horizons are counted in steps.
//! - The obstacles' future is a random walk, not a constant velocity: each obstacle's radius also
//!   grows by `spread` standard deviations of the walk's lateral spread at the time horizon
//!   ([`walk_spread`]), so the velocity obstacle covers where the walk may turn to.
//!
//! `dodgy_2d` uses glam 0.29 while we use glam 0.33; vectors cross over by components.

use std::borrow::Cow;

use dodgy_2d::{Agent, AvoidanceOptions, Obstacle};
use glam::Vec2;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::dwa::{distance_to_goal, guidance_direction};
use crate::episode::{Action, Controller, Percept, Privileged};
use crate::spec::NavSpec;
use crate::world::{Disc, World};

/// The ORCA tunables, times in steps and margins in agent radii.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OrcaParams {
    /// How far ahead (steps) collisions with moving obstacles are avoided. Short, because the
    /// obstacles' random walk turns by 0.5 rad per step, so their velocity predicts little
    /// further (3 vs 5 vs 10 steps measured within noise of each other on 40 training worlds).
    pub time_horizon: f32,
    /// How far ahead (steps) collisions with the walls are avoided.
    pub obstacle_time_horizon: f32,
    /// Extra clearance added to every radius, in agent radii, against the hidden motion noise and
    /// the obstacles' turns (0.2 -> 0.5 raised collision-free episodes from 21 to 34 of 40
    /// training worlds, with no loss of success).
    pub safety_margin: f32,
    /// Distance to the goal (agent radii) inside which the preferred speed falls linearly.
    pub slow_distance: f32,
    /// Obstacles farther than this (sensor ranges) from the agent are ignored, as RVO2's
    /// neighbour distance does.
    pub neighbour_distance: f32,
    /// How much of the random walk's spread the velocity obstacle extrapolates: each obstacle's
    /// radius grows by `spread` standard deviations of its lateral position after
    /// `time_horizon` steps of the walk (see [`walk_spread`]); 0 = its current velocity only.
    /// At the default horizon this grows each obstacle (not the walls) by 0.084 m. 0.5 chosen
    /// by the training-world sweep in BENCHMARKS.md: collision-free 76.0% -> 86.5% on 200
    /// training worlds, success 99.0%, median error 2.5% -> 4.5%.
    pub spread: f32,
}

/// The standard deviation of a random walker's lateral displacement after `steps` steps at
/// `speed` per step when its heading turns by `Normal(0, sigma)` each step: to first order in
/// `sigma`, the heading after `j` steps has variance `j sigma^2` and the lateral position is
/// `speed` times the sum of the headings, of variance
/// `speed^2 sigma^2 k (k + 1) (2k + 1) / 6`. Capped at `speed * steps`, the farthest it gets.
pub fn walk_spread(speed: f32, sigma: f32, steps: f32) -> f32 {
    let k = steps.max(0.0);
    let sd = speed * sigma * (k * (k + 1.0) * (2.0 * k + 1.0) / 6.0).sqrt();
    sd.min(speed * k)
}

impl Default for OrcaParams {
    fn default() -> Self {
        Self {
            time_horizon: 3.0,
            obstacle_time_horizon: 3.0,
            safety_margin: 0.5,
            slow_distance: 2.0,
            neighbour_distance: 2.0,
            spread: 0.5,
        }
    }
}

/// An invalid ORCA parameter: one variant per field.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum OrcaParamsError {
    /// `time_horizon` must be in (0, 1000].
    #[error("orca.time_horizon must be in (0, 1000], got {0}")]
    TimeHorizon(f32),
    /// `obstacle_time_horizon` must be in (0, 1000].
    #[error("orca.obstacle_time_horizon must be in (0, 1000], got {0}")]
    ObstacleTimeHorizon(f32),
    /// `safety_margin` must be in [0, 10].
    #[error("orca.safety_margin must be in [0, 10], got {0}")]
    SafetyMargin(f32),
    /// `slow_distance` must be in [0, 100].
    #[error("orca.slow_distance must be in [0, 100], got {0}")]
    SlowDistance(f32),
    /// `neighbour_distance` must be in (0, 1000].
    #[error("orca.neighbour_distance must be in (0, 1000], got {0}")]
    NeighbourDistance(f32),
    /// `spread` must be in [0, 10].
    #[error("orca.spread must be in [0, 10], got {0}")]
    Spread(f32),
}

fn positive_up_to(x: f32, high: f32) -> bool {
    x > 0.0 && x <= high
}

impl OrcaParams {
    /// Checks every field; the first invalid one is reported.
    pub fn check(&self) -> Result<(), OrcaParamsError> {
        use OrcaParamsError as E;
        let p = self;
        if !positive_up_to(p.time_horizon, 1000.0) {
            return Err(E::TimeHorizon(p.time_horizon));
        }
        if !positive_up_to(p.obstacle_time_horizon, 1000.0) {
            return Err(E::ObstacleTimeHorizon(p.obstacle_time_horizon));
        }
        if !(p.safety_margin >= 0.0 && p.safety_margin <= 10.0) {
            return Err(E::SafetyMargin(p.safety_margin));
        }
        if !(p.slow_distance >= 0.0 && p.slow_distance <= 100.0) {
            return Err(E::SlowDistance(p.slow_distance));
        }
        if !positive_up_to(p.neighbour_distance, 1000.0) {
            return Err(E::NeighbourDistance(p.neighbour_distance));
        }
        if !(p.spread >= 0.0 && p.spread <= 10.0) {
            return Err(E::Spread(p.spread));
        }
        Ok(())
    }
}

fn to_dodgy(v: Vec2) -> dodgy_2d::Vec2 {
    dodgy_2d::Vec2::new(v.x, v.y)
}

/// The ORCA controller (`orca`), **privileged**: it reads the true obstacle states.
#[derive(Debug, Clone)]
pub struct Orca {
    params: OrcaParams,
    radius: f32,
    max_speed: f32,
    max_range: f32,
    /// What every obstacle's radius grows by for the walk's spread (metres).
    spread_radius: f32,
    velocity: Vec2,
    walls: Vec<Cow<'static, Obstacle>>,
    neighbours: Vec<Cow<'static, Agent>>,
}

impl Orca {
    /// An ORCA controller scaled to the agent and sensors of `spec`.
    pub fn new(spec: &NavSpec, params: OrcaParams) -> Result<Self, OrcaParamsError> {
        params.check()?;
        let obstacle_speed = spec.world.obstacle_speed_ratio * spec.agent.step_length;
        let spread_radius = params.spread
            * walk_spread(
                obstacle_speed,
                spec.world.obstacle_turn_sigma,
                params.time_horizon,
            );
        Ok(Self {
            params,
            spread_radius,
            radius: spec.agent.radius,
            max_speed: spec.agent.step_length,
            max_range: spec.sensors.max_range,
            velocity: Vec2::ZERO,
            walls: Vec::new(),
            neighbours: Vec::with_capacity(spec.world.obstacles_max),
        })
    }

    /// The parameters in use (written into result files).
    pub fn params(&self) -> &OrcaParams {
        &self.params
    }
}

impl Controller for Orca {
    fn name(&self) -> &str {
        "orca"
    }

    fn privileged(&self) -> bool {
        true
    }

    fn reset(&mut self, world: &World, _seed: u64) {
        self.velocity = Vec2::ZERO;
        self.walls.clear();
        if world.boundary.len() >= 3 {
            // Clockwise: dodgy_2d keeps agents inside a clockwise closed obstacle.
            let vertices = world.boundary.iter().rev().map(|&v| to_dodgy(v)).collect();
            self.walls.push(Cow::Owned(Obstacle::Closed { vertices }));
        }
    }

    fn act(&mut self, percept: &Percept<'_>, privileged: Option<&Privileged<'_>>) -> Action {
        let p = &self.params;
        let slow = p.slow_distance * self.radius;
        let remaining = distance_to_goal(percept);
        let speed = if slow > 0.0 {
            self.max_speed * (remaining / slow).min(1.0)
        } else {
            self.max_speed
        };
        let preferred = guidance_direction(percept) * speed;
        let (obstacles, velocities) = privileged.map_or((&[][..], &[][..]), |state| {
            (state.obstacles, state.velocities)
        });
        self.avoid(percept.position, preferred, obstacles, velocities)
    }
}

impl Orca {
    /// The velocity nearest `preferred` (metres per step) that avoids the discs `obstacles`
    /// (moving by `velocities` per step, zero where missing) and the walls, as an action: the
    /// privileged baseline passes the true obstacles, the shields their estimates from scans.
    pub fn avoid(
        &mut self,
        position: Vec2,
        preferred: Vec2,
        obstacles: &[Disc],
        velocities: &[Vec2],
    ) -> Action {
        let p = &self.params;
        let margin = p.safety_margin * self.radius;
        let reach = p.neighbour_distance * self.max_range;
        self.neighbours.clear();
        for (i, disc) in obstacles.iter().enumerate() {
            let gap = disc.center.distance(position) - disc.radius - self.radius;
            if !(gap.is_finite() && gap <= reach) {
                continue;
            }
            let velocity = velocities.get(i).copied().unwrap_or(Vec2::ZERO);
            self.neighbours.push(Cow::Owned(Agent {
                position: to_dodgy(disc.center),
                velocity: to_dodgy(velocity),
                radius: disc.radius + margin + self.spread_radius,
                avoidance_responsibility: 0.0,
            }));
        }

        let agent = Agent {
            position: to_dodgy(position),
            velocity: to_dodgy(self.velocity),
            radius: self.radius,
            avoidance_responsibility: 1.0,
        };
        let options = AvoidanceOptions {
            obstacle_margin: self.radius + margin,
            time_horizon: p.time_horizon,
            obstacle_time_horizon: p.obstacle_time_horizon,
        };
        let v = agent.compute_avoiding_velocity(
            &self.neighbours,
            &self.walls,
            to_dodgy(preferred),
            self.max_speed,
            1.0,
            &options,
        );
        let v = Vec2::new(v.x, v.y);
        let v = if v.is_finite() { v } else { Vec2::ZERO };
        self.velocity = v;
        let length = v.length();
        Action {
            heading: if length > 0.0 { v.y.atan2(v.x) } else { 0.0 },
            speed: (length / self.max_speed).clamp(0.0, 1.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::Disc;

    fn square_world() -> World {
        World {
            seed: 0,
            boundary: vec![
                Vec2::new(-5.0, -5.0),
                Vec2::new(5.0, -5.0),
                Vec2::new(5.0, 5.0),
                Vec2::new(-5.0, 5.0),
            ],
            obstacles: Vec::new(),
            start: Vec2::ZERO,
            goal: Vec2::new(4.0, 0.0),
        }
    }

    fn percept(ranges: &[f32]) -> Percept<'_> {
        Percept {
            step: 0,
            ranges,
            position: Vec2::ZERO,
            goal: Vec2::new(4.0, 0.0),
            guidance: Vec2::X,
            static_distance: 4.0,
        }
    }

    #[test]
    fn is_privileged_and_named() {
        let orca = Orca::new(&NavSpec::default(), OrcaParams::default()).unwrap();
        assert!(orca.privileged());
        assert_eq!(orca.name(), "orca");
        let bad = OrcaParams {
            time_horizon: 0.0,
            ..Default::default()
        };
        assert!(matches!(
            Orca::new(&NavSpec::default(), bad),
            Err(OrcaParamsError::TimeHorizon(_))
        ));
    }

    #[test]
    fn walk_spread_matches_a_simulated_walk() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        // 20000 walks of 3 steps at 0.09 per step turning by Normal(0, 0.1): the sample
        // standard deviation of the lateral position against the first-order formula.
        let (speed, sigma, steps) = (0.09f32, 0.1f32, 3);
        let turn = Normal::new(0.0f32, sigma).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let n = 20_000;
        let mut sum2 = 0.0f64;
        for _ in 0..n {
            let (mut heading, mut y) = (0.0f32, 0.0f32);
            for _ in 0..steps {
                heading += turn.sample(&mut rng);
                y += speed * heading.sin();
            }
            sum2 += f64::from(y * y);
        }
        let sample = (sum2 / f64::from(n)).sqrt() as f32;
        let formula = walk_spread(speed, sigma, steps as f32);
        assert!(
            (sample - formula).abs() < 0.03 * formula,
            "{sample} vs {formula}"
        );
        assert_eq!(walk_spread(speed, 5.0, 2.0), speed * 2.0);
    }

    #[test]
    fn follows_guidance_at_full_speed_when_free() {
        let mut orca = Orca::new(&NavSpec::default(), OrcaParams::default()).unwrap();
        orca.reset(&square_world(), 0);
        let ranges = vec![1.0; 32];
        let a = orca.act(&percept(&ranges), None);
        assert!(a.heading.abs() < 1e-4, "heading {}", a.heading);
        assert!((a.speed - 1.0).abs() < 1e-4, "speed {}", a.speed);
    }

    #[test]
    fn sidesteps_an_oncoming_obstacle() {
        let spec = NavSpec::default();
        let mut orca = Orca::new(&spec, OrcaParams::default()).unwrap();
        orca.reset(&square_world(), 0);
        let ranges = vec![1.0; 32];
        let discs = [Disc {
            center: Vec2::new(0.8, 0.0),
            radius: 0.3,
        }];
        let velocities = [Vec2::new(-0.09, 0.0)];
        let state = Privileged {
            obstacles: &discs,
            velocities: &velocities,
        };
        let a = orca.act(&percept(&ranges), Some(&state));
        let v = Vec2::from_angle(a.heading) * a.speed * spec.agent.step_length;
        // Full speed East would touch the disc within two steps; the answer must not, over the
        // time horizon, if the disc keeps its velocity.
        let touch = discs[0].radius + spec.agent.radius;
        assert!((discs[0].center + velocities[0] * 2.0 - Vec2::X * 0.3).length() < touch);
        for t in 1..=3 {
            let t = t as f32;
            let gap = (discs[0].center + velocities[0] * t - v * t).length();
            assert!(gap >= touch, "touches at step {t}: v = {v:?}");
        }
    }

    #[test]
    fn stays_inside_the_walls() {
        let spec = NavSpec::default();
        let mut orca = Orca::new(&spec, OrcaParams::default()).unwrap();
        let mut world = square_world();
        world.goal = Vec2::new(10.0, 0.0);
        orca.reset(&world, 0);
        let ranges = vec![1.0; 32];
        // Right against the East wall, guidance pointing through it.
        let percept = Percept {
            position: Vec2::new(5.0 - spec.agent.radius * 1.3, 0.0),
            goal: world.goal,
            static_distance: 5.0,
            ..percept(&ranges)
        };
        let a = orca.act(&percept, None);
        let step = Vec2::from_angle(a.heading) * a.speed * spec.agent.step_length;
        assert!(
            percept.position.x + step.x < 5.0 - spec.agent.radius,
            "step {step:?} into the wall"
        );
    }
}
