//! The episode loop: obstacles and agent step together until the goal, the step cap, or nothing.
//!
//! A [`Controller`] sees a [`Percept`] each step and answers an [`Action`]. Privileged
//! controllers (`orca`, `replan`) also get the true obstacle states; the others never do.

use glam::Vec2;
use serde::{Deserialize, Serialize};

pub use crate::actions::Action;
use crate::dynamics::{self, CollisionCause, Dynamics};
use crate::obstacles::ObstacleSim;
use crate::planning::{self, Guidance, Path, PlanError};
use crate::sensors::RangeSensor;
use crate::spec::NavSpec;
use crate::streams;
use crate::trace::{Decision, Trace, TraceStep};
use crate::world::{Disc, World};

/// What every controller sees at one step.
#[derive(Debug, Clone, Copy)]
pub struct Percept<'a> {
    /// Time step, from 0.
    pub step: usize,
    /// The ring of normalised range readings in [0, 1]; ray `i` points at angle
    /// `2 pi i / n` counter-clockwise from East.
    pub ranges: &'a [f32],
    /// The agent's own position (localisation, as a navigation stack would have it).
    pub position: Vec2,
    /// The goal position.
    pub goal: Vec2,
    /// Unit vector along the first leg of the shortest path to the goal on the static map
    /// (walls only); zero when no static path exists.
    pub guidance: Vec2,
    /// Length of that static shortest path (infinite when none exists).
    pub static_distance: f32,
}

/// The true dynamic state, given only to controllers that declare themselves privileged.
#[derive(Debug, Clone, Copy)]
pub struct Privileged<'a> {
    /// The obstacles now.
    pub obstacles: &'a [Disc],
    /// Their velocities (displacement per step) over the last step.
    pub velocities: &'a [Vec2],
}

/// A navigation policy: observe, then act.
pub trait Controller {
    /// The agent's name in result files (`capability`, `dwa`, ...).
    fn name(&self) -> &str;
    /// Whether this controller is given the true obstacle states (labelled so in results).
    fn privileged(&self) -> bool {
        false
    }
    /// Called once before the episode with the static world (walls, start, goal); obstacles at
    /// t = 0 are in `world` too but only privileged controllers may read them.
    fn reset(&mut self, world: &World, seed: u64);
    /// Choose the next action.
    fn act(&mut self, percept: &Percept<'_>, privileged: Option<&Privileged<'_>>) -> Action;
    /// Per-episode counters the controller wants in the record (capability agents report how
    /// often the context was unfamiliar); the default reports nothing.
    fn stats(&self) -> ControllerStats {
        ControllerStats::default()
    }
    /// What the last `act` perceived and chose, for traces; asked only when
    /// [`EpisodeOptions::record_trace`] is on. The default (baselines) explains nothing.
    fn explain(&self) -> Option<Decision> {
        None
    }
}

/// Walks at full speed along one world heading, whatever it perceives: the blind straight walk
/// that tests measure dodging and shields against (an obstacle in its path strikes it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StraightWalk {
    /// The world heading (radians, 0 = East).
    pub heading: f32,
}

impl StraightWalk {
    /// Due East.
    pub fn east() -> Self {
        Self { heading: 0.0 }
    }
}

impl Controller for StraightWalk {
    fn name(&self) -> &str {
        "straight"
    }

    fn reset(&mut self, _: &World, _: u64) {}

    fn act(&mut self, _: &Percept<'_>, _: Option<&Privileged<'_>>) -> Action {
        Action {
            heading: self.heading,
            speed: 1.0,
        }
    }
}

/// Counters a controller reports about its episode, copied into the [`EpisodeRecord`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ControllerStats {
    /// Steps whose observation matched no context (`min d >= tau`).
    pub unfamiliar_steps: u64,
    /// Decisions taken (capability choices, replans...), as the controller counts them.
    pub decisions: u64,
    /// Whether a collision-free plan existed from the start state, for controllers that can
    /// tell (the `oracle*`; see its module doc for the exact definition); `None` otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub avoidable: Option<bool>,
}

/// What to record beyond the summary numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct EpisodeOptions {
    /// Keep the agent's position at every step (for figures).
    pub record_trajectory: bool,
    /// Keep every obstacle's centre at every step (for figures).
    pub record_obstacles: bool,
    /// Replace the spec's step cap.
    pub max_steps_override: Option<usize>,
    /// Keep a per-step [`Trace`] (scan, action, collision cause, the controller's explanation),
    /// for `templar view`.
    #[serde(default)]
    pub record_trace: bool,
}

/// The outcome of one episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// The world's seed.
    pub world_seed: u64,
    /// The controller's name.
    pub agent: String,
    /// Whether the agent's centre came within `goal_radius` of the goal before the cap.
    pub success: bool,
    /// Steps taken.
    pub steps: usize,
    /// The step cap of this episode.
    pub step_cap: usize,
    /// `L`: the distance actually travelled.
    pub path_length: f32,
    /// `L*`: the shortest path in the stationary snapshot; `None` if start and goal are not
    /// connected in it (never for generated worlds).
    pub optimal_length: Option<f32>,
    /// `(L - L*) / L*`, for successful episodes with a positive `L*`.
    pub path_error: Option<f32>,
    /// Steps that counted as a collision (see `dynamics` for the rule).
    pub collisions: u64,
    /// Whether `collisions == 0`.
    pub collision_free: bool,
    /// Steps whose move was blocked by a wall or an obstacle: the agent's own doing. Every one
    /// is also counted in `collisions`.
    pub blocked_steps: u64,
    /// Collision steps whose move was not blocked: the agent ended overlapping an obstacle that
    /// moved into it. `blocked_steps + struck_steps == collisions`.
    pub struck_steps: u64,
    /// The blocked steps where a wall was in the way.
    pub wall_steps: u64,
    /// The blocked steps where the agent's own move ran into an obstacle
    /// (`wall_steps + obstacle_steps == blocked_steps`).
    pub obstacle_steps: u64,
    /// The smallest gap between the agent's disc and any wall or obstacle, at t = 0 and after
    /// every step (negative while overlapping an obstacle).
    pub min_clearance: f32,
    /// Steps to reach the goal, for a success.
    pub time_to_goal: Option<usize>,
    /// Whether the controller was given the true obstacle states.
    pub privileged: bool,
    /// The controller's own counters.
    pub stats: ControllerStats,
    /// The agent's position at every step, start included, if recorded.
    pub trajectory: Option<Vec<Vec2>>,
    /// Each obstacle's centre at every step, t = 0 included, if recorded.
    pub obstacle_traces: Option<Vec<Vec<Vec2>>>,
    /// The per-step trace, if recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trace: Option<Trace>,
}

/// What every episode in one world needs from the planners, computed once and shared across
/// agents: `L*` in the stationary snapshot and the static-map guidance.
#[derive(Debug, Clone)]
pub struct WorldPlan {
    /// The optimal path in the stationary snapshot (`L*` is its length).
    pub optimal: Option<Path>,
    /// The walls-only global planner.
    pub guidance: Guidance,
}

impl WorldPlan {
    /// Plans `world` for the spec's agent radius.
    pub fn new(spec: &NavSpec, world: &World) -> Result<Self, PlanError> {
        Self::with_optimal(
            spec,
            world,
            planning::optimal_path(world, spec.agent.radius)?,
        )
    }

    /// The plan of `world` whose `L*` path is already known (`optimal`, as
    /// [`planning::optimal_path`] returns it: from [`World::generate_planned`]); plans the
    /// guidance only.
    pub fn with_optimal(
        spec: &NavSpec,
        world: &World,
        optimal: Option<Path>,
    ) -> Result<Self, PlanError> {
        Ok(Self {
            optimal,
            guidance: Guidance::new(world, spec.agent.radius)?,
        })
    }

    /// The step cap: `ceil(cap_factor * L* / step_length) + cap_extra`, with the static-map
    /// distance standing in for `L*` when the snapshot is disconnected.
    pub fn step_cap(&self, spec: &NavSpec, world: &World) -> usize {
        let reference = self
            .optimal
            .as_ref()
            .map(|p| p.length)
            .or_else(|| self.guidance.at(world.start).map(|(_, d)| d))
            .filter(|d| d.is_finite())
            .unwrap_or(0.0);
        let scaled = (spec.episode.cap_factor * reference / spec.agent.step_length).ceil();
        // Bounded so a corrupt length cannot make an episode endless.
        (scaled.clamp(0.0, 1e8) as usize) + spec.episode.cap_extra
    }
}

/// The seed a controller gets in `reset` for an episode in `world`.
pub fn controller_seed(world: &World) -> u64 {
    templar::seed::mix(world.seed, streams::CONTROLLER)
}

/// Plans `world` then runs one episode: see [`run_episode_with`].
pub fn run_episode(
    spec: &NavSpec,
    world: &World,
    controller: &mut dyn Controller,
    options: &EpisodeOptions,
) -> Result<EpisodeRecord, PlanError> {
    let plan = WorldPlan::new(spec, world)?;
    Ok(run_episode_with(&plan, spec, world, controller, options))
}

/// Runs one episode of `controller` in `world` with a precomputed plan.
///
/// Each step: scan (obstacles as they are now), build the percept (and the privileged state for
/// privileged controllers), act, step the obstacles, then apply the agent's noisy move against
/// the obstacles' new positions. It ends when the agent's centre is within `goal_radius` of the
/// goal (success) or at the step cap.
pub fn run_episode_with(
    plan: &WorldPlan,
    spec: &NavSpec,
    world: &World,
    controller: &mut dyn Controller,
    options: &EpisodeOptions,
) -> EpisodeRecord {
    let sensor = RangeSensor::new(world, spec);
    let mut obstacles = ObstacleSim::new(world, spec);
    let mut dynamics = Dynamics::new(world, spec);
    let step_cap = options
        .max_steps_override
        .unwrap_or_else(|| plan.step_cap(spec, world));
    controller.reset(world, controller_seed(world));
    let privileged = controller.privileged();
    let mut ranges = vec![0.0; sensor.rays()];
    let mut position = world.start;
    let mut trajectory = options.record_trajectory.then(|| vec![position]);
    let mut traces: Option<Vec<Vec<Vec2>>> = options
        .record_obstacles
        .then(|| obstacles.discs().iter().map(|d| vec![d.center]).collect());
    let reached = |p: Vec2| p.distance(world.goal) <= spec.episode.goal_radius;
    let (mut steps, mut path_length, mut collisions) = (0usize, 0.0f32, 0u64);
    let [
        mut blocked_steps,
        mut struck_steps,
        mut wall_steps,
        mut obstacle_steps,
    ] = [0u64; 4];
    let mut steps_trace: Option<Vec<TraceStep>> = options.record_trace.then(Vec::new);
    let radius = spec.agent.radius;
    let mut min_clearance =
        dynamics::clearance(position, radius, &world.boundary, obstacles.discs());
    while steps < step_cap && !reached(position) {
        sensor.scan(position, obstacles.discs(), &mut ranges);
        let (guidance, static_distance) = plan
            .guidance
            .at(position)
            .unwrap_or((Vec2::ZERO, f32::INFINITY));
        let percept = Percept {
            step: steps,
            ranges: &ranges,
            position,
            goal: world.goal,
            guidance,
            static_distance,
        };
        let action = if privileged {
            let state = Privileged {
                obstacles: obstacles.discs(),
                velocities: obstacles.velocities(),
            };
            controller.act(&percept, Some(&state))
        } else {
            controller.act(&percept, None)
        };
        let seen = steps_trace.as_ref().map(|_| {
            let centres: Vec<Vec2> = obstacles.discs().iter().map(|d| d.center).collect();
            (centres, controller.explain())
        });
        obstacles.step();
        let outcome = dynamics.step(position, action, &world.boundary, obstacles.discs());
        if let (Some(steps_trace), Some((centres, decision))) = (steps_trace.as_mut(), seen) {
            steps_trace.push(TraceStep {
                position,
                obstacles: centres,
                ranges: ranges.clone(),
                action,
                collision: outcome.cause.map(Into::into),
                decision,
            });
        }
        path_length += position.distance(outcome.position);
        position = outcome.position;
        collisions += u64::from(outcome.collision);
        blocked_steps += u64::from(outcome.blocked);
        match outcome.cause {
            Some(CollisionCause::Wall) => wall_steps += 1,
            Some(CollisionCause::Obstacle) => obstacle_steps += 1,
            Some(CollisionCause::Struck) => struck_steps += 1,
            None => {}
        }
        min_clearance = min_clearance.min(dynamics::clearance(
            position,
            radius,
            &world.boundary,
            obstacles.discs(),
        ));
        steps += 1;
        if let Some(t) = trajectory.as_mut() {
            t.push(position);
        }
        if let Some(traces) = traces.as_mut() {
            for (trace, disc) in traces.iter_mut().zip(obstacles.discs()) {
                trace.push(disc.center);
            }
        }
    }
    let success = reached(position);
    let optimal_length = plan.optimal.as_ref().map(|p| p.length);
    let path_error = optimal_length
        .filter(|&l| success && l > 0.0)
        .map(|l| (path_length - l) / l);
    EpisodeRecord {
        world_seed: world.seed,
        agent: controller.name().to_string(),
        success,
        steps,
        step_cap,
        path_length,
        optimal_length,
        path_error,
        collisions,
        collision_free: collisions == 0,
        blocked_steps,
        struck_steps,
        wall_steps,
        obstacle_steps,
        min_clearance,
        time_to_goal: success.then_some(steps),
        privileged,
        stats: controller.stats(),
        trajectory,
        obstacle_traces: traces,
        trace: steps_trace.map(|steps| Trace {
            steps,
            end: position,
            end_obstacles: obstacles.discs().iter().map(|d| d.center).collect(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Always the same command, whatever it sees.
    struct Fixed(Action);

    impl Controller for Fixed {
        fn name(&self) -> &str {
            "fixed"
        }
        fn reset(&mut self, _world: &World, _seed: u64) {}
        fn act(&mut self, _percept: &Percept<'_>, _privileged: Option<&Privileged<'_>>) -> Action {
            self.0
        }
    }

    fn room(obstacles: Vec<Disc>, start: Vec2) -> World {
        World::test_room(7, obstacles, start, Vec2::new(1.0, 1.0))
    }

    fn options(steps: usize) -> EpisodeOptions {
        EpisodeOptions {
            max_steps_override: Some(steps),
            ..EpisodeOptions::default()
        }
    }

    #[test]
    fn an_obstacle_running_into_a_waiting_agent_is_struck_not_blocked() {
        let mut spec = NavSpec::default();
        spec.world.obstacle_turn_sigma = 0.0;
        let agent = Vec2::new(5.0, 5.0);
        // The obstacle's heading comes from the world's stream, not its position: read it, then
        // place the disc 1 m behind the agent along it so it drives straight through the agent.
        let probe = room(
            vec![Disc {
                center: agent,
                radius: 0.3,
            }],
            agent,
        );
        let heading = ObstacleSim::new(&probe, &spec).velocities()[0].normalize();
        let world = room(
            vec![Disc {
                center: agent - heading,
                radius: 0.3,
            }],
            agent,
        );
        let mut wait = Fixed(Action {
            heading: 0.0,
            speed: 0.0,
        });
        let record = run_episode(&spec, &world, &mut wait, &options(40)).unwrap();
        // At 0.09 m per step the centre distance is |1 - 0.09 t|, below 0.3 + 0.15 for
        // t = 7..=16: ten struck steps.
        assert_eq!(record.struck_steps, 10);
        assert_eq!(record.blocked_steps, 0);
        assert_eq!(record.collisions, 10);
        // Centres pass within 0.09 m * k of each other: the deepest overlap is at t = 11
        // (|1 - 0.99| = 0.01), a gap of 0.01 - 0.45.
        assert!(
            (record.min_clearance + 0.44).abs() < 1e-3,
            "{}",
            record.min_clearance
        );
        assert!(!record.collision_free);
        assert_eq!(record.path_length, 0.0);
    }

    #[test]
    fn driving_into_a_wall_is_blocked_not_struck() {
        let mut spec = NavSpec::default();
        spec.agent.heading_noise = 0.0;
        spec.agent.step_noise = 0.0;
        let world = room(vec![], Vec2::new(9.0, 5.0));
        let mut east = Fixed(Action {
            heading: 0.0,
            speed: 1.0,
        });
        let record = run_episode(&spec, &world, &mut east, &options(20)).unwrap();
        // Five 0.15 m moves reach x = 9.75 (edge at 9.9); the sixth would cross x = 10, so the
        // remaining fifteen steps are all blocked.
        assert_eq!(record.blocked_steps, 15);
        assert_eq!(record.wall_steps, 15);
        assert_eq!(record.obstacle_steps, 0);
        assert_eq!(record.struck_steps, 0);
        // Stopped 0.1 m short of the wall (x = 9.75 + 0.15 radius = 9.9).
        assert!((record.min_clearance - 0.1).abs() < 1e-4);
        assert_eq!(record.time_to_goal, None);
        assert_eq!(record.collisions, 15);
        assert!((record.path_length - 0.75).abs() < 1e-4);
    }
}
