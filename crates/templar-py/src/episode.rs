//! One episode stepped from outside: the loop of `templar_nav::episode::run_episode_with` cut
//! open at the controller's call, so that a Python agent (or a learner) chooses each action.
//!
//! Each [`Episode::step`] does what one iteration of that loop does, in the same order: the
//! obstacles move one step, then the agent's noisy move is applied against their new positions.
//! [`Episode::observe`] scans as the loop scans at the top of the next iteration. The sensor,
//! obstacle walk, dynamics and planners are templar-nav's own; nothing is re-implemented here.

use std::sync::Arc;

use glam::Vec2;
use serde::{Deserialize, Serialize};
use templar_nav::actions::Action;
use templar_nav::dynamics::Dynamics;
use templar_nav::episode::{Percept, WorldPlan};
use templar_nav::obstacles::ObstacleSim;
use templar_nav::sensors::RangeSensor;
use templar_nav::spec::NavSpec;
use templar_nav::world::{Disc, World};

/// The reward of one step,
/// `progress * (d_before - d_after) - collision * [collided] + goal * [reached] - step`,
/// where `d` is the static shortest-path distance to the goal (walls only, the guidance of the
/// navigation stack; the straight-line distance where no static path exists).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Reward {
    /// Reward per metre of progress toward the goal (negative when moving away).
    pub progress: f32,
    /// Penalty of a step that counts as a collision (blocked, or struck by an obstacle).
    pub collision: f32,
    /// Bonus of the step that reaches the goal.
    pub goal: f32,
    /// Cost of every step (time).
    pub step: f32,
}

impl Default for Reward {
    fn default() -> Self {
        Self {
            progress: 1.0,
            collision: 1.0,
            goal: 10.0,
            step: 0.0,
        }
    }
}

impl Reward {
    /// The reward of a step that made `progress` toward the goal.
    pub fn of(&self, progress: f32, collided: bool, reached: bool) -> f32 {
        self.progress * progress - self.collision * f32::from(u8::from(collided))
            + self.goal * f32::from(u8::from(reached))
            - self.step
    }
}

/// A world with what every episode in it needs from the planners (`L*`, the guidance).
#[derive(Debug, Clone)]
pub struct PlannedWorld {
    /// The world.
    pub world: Arc<World>,
    /// Its plan, computed once.
    pub plan: Arc<WorldPlan>,
}

/// What one step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// The step's reward under the episode's [`Reward`].
    pub reward: f32,
    /// The goal was reached.
    pub terminated: bool,
    /// The step cap was reached without the goal.
    pub truncated: bool,
    /// The step counted as a collision.
    pub collided: bool,
}

/// One agent in one world, from the start to the goal or the step cap.
#[derive(Debug, Clone)]
pub struct Episode {
    world: PlannedWorld,
    goal_radius: f32,
    reward: Reward,
    sensor: RangeSensor,
    obstacles: ObstacleSim,
    dynamics: Dynamics,
    position: Vec2,
    guidance: Vec2,
    static_distance: f32,
    steps: usize,
    step_cap: usize,
    path_length: f32,
    collisions: u64,
    blocked_steps: u64,
    struck_steps: u64,
    trajectory: Vec<Vec2>,
}

impl Episode {
    /// Starts an episode in `world` at t = 0; `step_cap` replaces the spec's cap when given.
    pub fn new(
        spec: &NavSpec,
        world: PlannedWorld,
        reward: Reward,
        step_cap: Option<usize>,
    ) -> Self {
        let w = world.world.as_ref();
        let step_cap = step_cap.unwrap_or_else(|| world.plan.step_cap(spec, w));
        let mut episode = Self {
            goal_radius: spec.episode.goal_radius,
            reward,
            sensor: RangeSensor::new(w, spec),
            obstacles: ObstacleSim::new(w, spec),
            dynamics: Dynamics::new(w, spec),
            position: w.start,
            guidance: Vec2::ZERO,
            static_distance: f32::INFINITY,
            steps: 0,
            step_cap,
            path_length: 0.0,
            collisions: 0,
            blocked_steps: 0,
            struck_steps: 0,
            trajectory: vec![w.start],
            world,
        };
        episode.update_guidance();
        episode
    }

    fn update_guidance(&mut self) {
        (self.guidance, self.static_distance) = self
            .world
            .plan
            .guidance
            .at(self.position)
            .unwrap_or((Vec2::ZERO, f32::INFINITY));
    }

    /// The distance the progress reward is measured in.
    fn goal_distance(&self) -> f32 {
        if self.static_distance.is_finite() {
            self.static_distance
        } else {
            self.position.distance(self.world.world.goal)
        }
    }

    /// Scans the ring of ranges from the agent's position against the obstacles now.
    pub fn observe(&self, out: &mut [f32]) {
        self.sensor.scan(self.position, self.obstacles.discs(), out);
    }

    /// Whether the agent's centre is within the goal radius.
    pub fn reached(&self) -> bool {
        self.position.distance(self.world.world.goal) <= self.goal_radius
    }

    /// Whether the episode is over (goal or step cap).
    pub fn is_over(&self) -> bool {
        self.reached() || self.steps >= self.step_cap
    }

    /// One step under `action`: obstacles first, then the agent.
    pub fn step(&mut self, action: Action) -> Transition {
        let before = self.goal_distance();
        self.obstacles.step();
        let outcome = self.dynamics.step(
            self.position,
            action,
            &self.world.world.boundary,
            self.obstacles.discs(),
        );
        self.path_length += self.position.distance(outcome.position);
        self.position = outcome.position;
        self.collisions += u64::from(outcome.collision);
        self.blocked_steps += u64::from(outcome.blocked);
        self.struck_steps += u64::from(outcome.collision && !outcome.blocked);
        self.steps += 1;
        self.trajectory.push(self.position);
        self.update_guidance();
        let terminated = self.reached();
        let reward = self
            .reward
            .of(before - self.goal_distance(), outcome.collision, terminated);
        Transition {
            reward,
            terminated,
            truncated: !terminated && self.steps >= self.step_cap,
            collided: outcome.collision,
        }
    }

    /// What a controller of the episode loop sees now (`ranges` from [`Episode::observe`]).
    pub fn percept<'a>(&self, ranges: &'a [f32]) -> Percept<'a> {
        Percept {
            step: self.steps,
            ranges,
            position: self.position,
            goal: self.world.world.goal,
            guidance: self.guidance,
            static_distance: self.static_distance,
        }
    }

    /// The world and its plan.
    pub fn world(&self) -> &PlannedWorld {
        &self.world
    }

    /// The agent's position.
    pub fn position(&self) -> Vec2 {
        self.position
    }

    /// Unit direction of the static shortest path's first leg (zero when none).
    pub fn guidance(&self) -> Vec2 {
        self.guidance
    }

    /// Length of the static shortest path to the goal (infinite when none).
    pub fn static_distance(&self) -> f32 {
        self.static_distance
    }

    /// Steps taken.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The step cap.
    pub fn step_cap(&self) -> usize {
        self.step_cap
    }

    /// `L`: the distance travelled, summed as the episode loop sums it.
    pub fn path_length(&self) -> f32 {
        self.path_length
    }

    /// `L*`: the shortest path in the stationary snapshot, if start and goal are connected.
    pub fn optimal_length(&self) -> Option<f32> {
        self.world.plan.optimal.as_ref().map(|p| p.length)
    }

    /// Collision steps, blocked steps and struck steps (see `templar_nav::dynamics`).
    pub fn collisions(&self) -> (u64, u64, u64) {
        (self.collisions, self.blocked_steps, self.struck_steps)
    }

    /// The obstacles now.
    pub fn obstacles(&self) -> &[Disc] {
        self.obstacles.discs()
    }

    /// The obstacles' displacement over the last step.
    pub fn velocities(&self) -> &[Vec2] {
        self.obstacles.velocities()
    }

    /// The agent's position at every step, the start included.
    pub fn trajectory(&self) -> &[Vec2] {
        &self.trajectory
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use templar_nav::agents::registry;
    use templar_nav::episode::{EpisodeOptions, Privileged, controller_seed, run_episode_with};
    use templar_nav::experiment::ExperimentSpec;

    fn planned(spec: &NavSpec, seed: u64) -> PlannedWorld {
        let world = World::generate(spec, seed).unwrap();
        let plan = WorldPlan::new(spec, &world).unwrap();
        PlannedWorld {
            world: Arc::new(world),
            plan: Arc::new(plan),
        }
    }

    /// Drives `agent` through an [`Episode`] as a Python loop would.
    fn drive(spec: &ExperimentSpec, agent: &str, seed: u64) -> Episode {
        let nav = spec.nav();
        let mut controller = registry::build(agent, spec, None).unwrap();
        let world = planned(&nav, seed);
        controller.reset(&world.world, controller_seed(&world.world));
        let mut episode = Episode::new(&nav, world, Reward::default(), None);
        let mut ranges = vec![0.0; nav.sensors.rays];
        while !episode.is_over() {
            episode.observe(&mut ranges);
            let percept = episode.percept(&ranges);
            let action = if controller.privileged() {
                let state = Privileged {
                    obstacles: episode.obstacles(),
                    velocities: episode.velocities(),
                };
                controller.act(&percept, Some(&state))
            } else {
                controller.act(&percept, None)
            };
            episode.step(action);
        }
        episode
    }

    #[test]
    fn stepping_from_outside_equals_the_episode_loop() {
        let spec = ExperimentSpec::default();
        let nav = spec.nav();
        for (agent, seed) in [("dwa", 5), ("potential-field", 11), ("replan", 3)] {
            let episode = drive(&spec, agent, seed);
            let world = planned(&nav, seed);
            let mut controller = registry::build(agent, &spec, None).unwrap();
            let options = EpisodeOptions {
                record_trajectory: true,
                ..EpisodeOptions::default()
            };
            let record = run_episode_with(
                &world.plan,
                &nav,
                &world.world,
                controller.as_mut(),
                &options,
            );
            assert_eq!(episode.steps(), record.steps, "{agent}");
            assert_eq!(episode.path_length(), record.path_length, "{agent}");
            let (collisions, blocked, struck) = episode.collisions();
            assert_eq!(collisions, record.collisions, "{agent}");
            assert_eq!(blocked, record.blocked_steps, "{agent}");
            assert_eq!(struck, record.struck_steps, "{agent}");
            assert_eq!(episode.reached(), record.success, "{agent}");
            assert_eq!(Some(episode.trajectory()), record.trajectory.as_deref());
        }
    }

    #[test]
    fn progress_rewards_sum_to_the_distance_covered() {
        let spec = ExperimentSpec::default();
        let nav = spec.nav();
        let world = planned(&nav, 8);
        let reward = Reward {
            progress: 1.0,
            collision: 0.0,
            goal: 0.0,
            step: 0.0,
        };
        let mut episode = Episode::new(&nav, world, reward, Some(40));
        let start = episode.static_distance();
        let mut total = 0.0f64;
        let mut last = None;
        while !episode.is_over() {
            let heading = episode.guidance().to_angle();
            let t = episode.step(Action {
                heading,
                speed: 1.0,
            });
            total += f64::from(t.reward);
            last = Some(t);
        }
        let last = last.unwrap();
        assert!(last.truncated && !last.terminated);
        assert_eq!(episode.steps(), 40);
        let covered = f64::from(start - episode.static_distance());
        assert!((total - covered).abs() < 1e-3, "{total} vs {covered}");
        assert!(
            covered > 1.0,
            "following the guidance makes progress: {covered}"
        );
    }
}
