//! The agent's hidden stochastic dynamics and its collisions.
//!
//! # The step
//!
//! A command (heading, speed) becomes an actual heading `heading + Normal(0, heading_noise)` and
//! an actual length `clamp(speed, 0, 1) * step_length * (1 + Normal(0, step_noise))`, clamped to
//! `>= 0`. Two normals are drawn every step, waiting included, so the noise stream stays aligned
//! whatever the controller does; a non-finite command is a wait. All noise comes from
//! `world_stream(world.seed, DYNAMICS)`.
//!
//! # The collision rule
//!
//! The step is applied against the obstacles *after* they moved this step:
//! 1. The move is **blocked** (the agent stays where it is) if the agent's disc swept along the
//!    move touches a wall or leaves the world, or if it touches an obstacle disc that it was not
//!    already overlapping (swept test, so fast moves do not tunnel through a disc);
//! 2. an obstacle the agent is already overlapping (it ran into the agent) only blocks a move that
//!    does not increase the distance between their centres, so the agent can always back away;
//! 3. the step **counts as a collision** if the move was blocked, or if the agent ends the step
//!    overlapping any obstacle. At most one collision is counted per step.
//!
//! Each collision step has one [`CollisionCause`], the first that applies: the move was blocked
//! by a **wall**, the agent's own move was blocked by an **obstacle**, or the move was allowed
//! and an obstacle that moved into the agent overlaps it at the end (**struck**). The rule
//! itself is [`resolve`], a pure function, so planners (the `oracle*`) predict exactly what the
//! episode will count.

use glam::Vec2;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::actions::Action;
use crate::geometry;
use crate::spec::{AgentSpec, NavSpec};
use crate::streams;
use crate::world::{Disc, World};

/// Why a step counted as a collision (see the module doc for the order).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CollisionCause {
    /// The move was blocked by a wall (or would have left the world).
    Wall,
    /// The agent's own move was blocked by an obstacle.
    Obstacle,
    /// The move was allowed, but an obstacle that walked into the agent overlaps it.
    Struck,
}

/// What happened in one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// Where the agent is after the step.
    pub position: Vec2,
    /// Whether the move was blocked by a wall or an obstacle.
    pub blocked: bool,
    /// Whether this step counts as a collision (blocked, or overlapping an obstacle at its end).
    pub collision: bool,
    /// Why, when it is a collision.
    pub cause: Option<CollisionCause>,
}

/// The collision rule of the module doc for the agent's disc of `radius` moving from
/// `position` to `target` among the walls of `boundary` and the `obstacles` after they moved.
pub fn resolve(
    position: Vec2,
    target: Vec2,
    radius: f32,
    boundary: &[Vec2],
    obstacles: &[Disc],
) -> StepOutcome {
    let walls_clear = target == position
        || geometry::swept_disc_clear_of_walls(position, target, radius, boundary);
    resolve_among(position, target, radius, walls_clear, obstacles)
}

/// [`resolve`] with the wall test already done: `walls_clear` says whether the swept disc stays
/// clear of the walls (a planner that knows it is far from every wall skips the test).
pub fn resolve_among(
    position: Vec2,
    target: Vec2,
    radius: f32,
    walls_clear: bool,
    obstacles: &[Disc],
) -> StepOutcome {
    let moving = target != position;
    let wall = moving && !walls_clear;
    let obstacle = moving
        && !wall
        && !obstacles.iter().all(|o| {
            let reach = o.radius + radius;
            let now = position.distance(o.center);
            if now < reach {
                target.distance(o.center) > now
            } else {
                geometry::distance_to_segment(o.center, position, target) >= reach
            }
        });
    let blocked = wall || obstacle;
    let position = if blocked { position } else { target };
    let overlapping = obstacles
        .iter()
        .any(|o| position.distance(o.center) < o.radius + radius);
    let cause = if wall {
        Some(CollisionCause::Wall)
    } else if obstacle {
        Some(CollisionCause::Obstacle)
    } else if overlapping {
        Some(CollisionCause::Struck)
    } else {
        None
    };
    StepOutcome {
        position,
        blocked,
        collision: cause.is_some(),
        cause,
    }
}

/// The gap between the agent's disc of `radius` at `position` and the nearest wall or obstacle
/// (negative while overlapping an obstacle): CrowdNav's minimum separation, walls included.
pub fn clearance(position: Vec2, radius: f32, boundary: &[Vec2], obstacles: &[Disc]) -> f32 {
    let wall = geometry::distance_to_boundary(position, boundary) - radius;
    obstacles
        .iter()
        .map(|o| position.distance(o.center) - o.radius - radius)
        .fold(wall, f32::min)
}

/// The agent's noisy motion in one world.
#[derive(Debug, Clone)]
pub struct Dynamics {
    agent: AgentSpec,
    rng: ChaCha8Rng,
}

impl Dynamics {
    /// The dynamics of an episode in `world`, from its own stream.
    pub fn new(world: &World, spec: &NavSpec) -> Self {
        Self {
            agent: spec.agent.clone(),
            rng: streams::world_stream(world.seed, streams::DYNAMICS),
        }
    }

    /// The actual displacement for a command (draws the noise).
    pub fn displacement(&mut self, action: Action) -> Vec2 {
        let heading_noise: f32 = StandardNormal.sample(&mut self.rng);
        let step_noise: f32 = StandardNormal.sample(&mut self.rng);
        if !(action.heading.is_finite() && action.speed.is_finite()) {
            return Vec2::ZERO;
        }
        let heading = action.heading + self.agent.heading_noise * heading_noise;
        let length = (action.speed.clamp(0.0, 1.0)
            * self.agent.step_length
            * (1.0 + self.agent.step_noise * step_noise))
            .max(0.0);
        Vec2::from_angle(heading) * length
    }

    /// One step from `position` under `action` among `boundary` and the `obstacles` (after they
    /// moved), with the rule in the module doc.
    pub fn step(
        &mut self,
        position: Vec2,
        action: Action,
        boundary: &[Vec2],
        obstacles: &[Disc],
    ) -> StepOutcome {
        let target = position + self.displacement(action);
        resolve(position, target, self.agent.radius, boundary, obstacles)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Vec<Vec2> {
        geometry::square_room(4.0)
    }

    fn noiseless() -> (NavSpec, World) {
        let mut spec = NavSpec::default();
        spec.agent.heading_noise = 0.0;
        spec.agent.step_noise = 0.0;
        let world = World {
            seed: 1,
            boundary: square(),
            obstacles: vec![],
            start: Vec2::ONE,
            goal: Vec2::ONE,
        };
        (spec, world)
    }

    #[test]
    fn noiseless_step_is_exact() {
        let (spec, world) = noiseless();
        let mut dynamics = Dynamics::new(&world, &spec);
        let out = dynamics.step(
            Vec2::new(2.0, 2.0),
            Action {
                heading: 0.0,
                speed: 1.0,
            },
            &world.boundary,
            &[],
        );
        assert!((out.position - Vec2::new(2.15, 2.0)).length() < 1e-6);
        assert!(!out.blocked && !out.collision);
    }

    #[test]
    fn wall_blocks_and_counts() {
        let (spec, world) = noiseless();
        let mut dynamics = Dynamics::new(&world, &spec);
        let at = Vec2::new(3.8, 2.0);
        let out = dynamics.step(
            at,
            Action {
                heading: 0.0,
                speed: 1.0,
            },
            &world.boundary,
            &[],
        );
        assert_eq!(
            out,
            StepOutcome {
                position: at,
                blocked: true,
                collision: true,
                cause: Some(CollisionCause::Wall),
            }
        );
    }

    #[test]
    fn obstacle_blocks_but_agent_may_back_away() {
        let (spec, world) = noiseless();
        let mut dynamics = Dynamics::new(&world, &spec);
        let at = Vec2::new(2.0, 2.0);
        let ahead = [Disc {
            center: Vec2::new(2.5, 2.0),
            radius: 0.25,
        }];
        let out = dynamics.step(
            at,
            Action {
                heading: 0.0,
                speed: 1.0,
            },
            &world.boundary,
            &ahead,
        );
        assert!(out.blocked && out.collision && out.position == at);
        assert_eq!(out.cause, Some(CollisionCause::Obstacle));
        // An obstacle that ran into the agent: backing away is allowed but still a collision
        // while they overlap.
        let onto = [Disc {
            center: Vec2::new(2.2, 2.0),
            radius: 0.25,
        }];
        let out = dynamics.step(
            at,
            Action {
                heading: std::f32::consts::PI,
                speed: 1.0,
            },
            &world.boundary,
            &onto,
        );
        assert!(!out.blocked && out.collision);
        assert_eq!(out.cause, Some(CollisionCause::Struck));
        assert!((out.position.x - 1.85).abs() < 1e-5);
        let out = dynamics.step(
            at,
            Action {
                heading: 0.0,
                speed: 1.0,
            },
            &world.boundary,
            &onto,
        );
        assert!(out.blocked);
    }

    #[test]
    fn clearance_is_the_nearest_gap_and_negative_inside_an_obstacle() {
        let walls = square();
        // 1 m from the West wall, 0.5 m from the disc's centre.
        let at = Vec2::new(1.0, 2.0);
        let near = [Disc {
            center: Vec2::new(1.5, 2.0),
            radius: 0.2,
        }];
        assert!((clearance(at, 0.15, &walls, &near) - 0.15).abs() < 1e-6);
        assert!((clearance(at, 0.15, &walls, &[]) - 0.85).abs() < 1e-6);
        let onto = [Disc {
            center: Vec2::new(1.2, 2.0),
            radius: 0.2,
        }];
        assert!((clearance(at, 0.15, &walls, &onto) + 0.15).abs() < 1e-6);
    }

    #[test]
    fn a_wall_is_the_cause_even_when_an_obstacle_is_also_in_the_way() {
        let walls = square();
        let at = Vec2::new(3.7, 2.0);
        let beside = [Disc {
            center: Vec2::new(3.8, 2.0),
            radius: 0.02,
        }];
        let out = resolve(at, Vec2::new(3.95, 2.0), 0.15, &walls, &beside);
        assert_eq!(out.cause, Some(CollisionCause::Wall));
        // The same move without the wall: the obstacle blocks it.
        let out = resolve(at, Vec2::new(3.82, 2.0), 0.15, &walls, &beside);
        assert_eq!(out.cause, Some(CollisionCause::Obstacle));
    }

    #[test]
    fn noise_has_the_specified_spread() {
        let spec = NavSpec::default();
        let (_, world) = noiseless();
        let mut dynamics = Dynamics::new(&world, &spec);
        let n = 20_000;
        let (mut sum, mut sum2, mut heading2) = (0.0f64, 0.0f64, 0.0f64);
        for _ in 0..n {
            let d = dynamics.displacement(Action {
                heading: 0.0,
                speed: 1.0,
            });
            let rel = (d.length() / spec.agent.step_length) as f64;
            sum += rel;
            sum2 += rel * rel;
            heading2 += (d.y.atan2(d.x) as f64).powi(2);
        }
        let mean = sum / n as f64;
        let sd = (sum2 / n as f64 - mean * mean).sqrt();
        assert!((mean - 1.0).abs() < 0.005, "{mean}");
        assert!((sd - 0.1).abs() < 0.005, "{sd}");
        assert!(((heading2 / n as f64).sqrt() - 0.1).abs() < 0.005);
    }
}
