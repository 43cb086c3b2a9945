//! Episodes: deterministic per seed, obstacles independent of the agent, L* a lower bound.

use glam::Vec2;
use templar_nav::episode::{
    Action, Controller, EpisodeOptions, Percept, Privileged, WorldPlan, run_episode,
    run_episode_with,
};
use templar_nav::geometry;
use templar_nav::obstacles::ObstacleSim;
use templar_nav::spec::NavSpec;
use templar_nav::world::World;

/// Follows the static-map guidance at full speed.
struct FollowGuidance;

impl Controller for FollowGuidance {
    fn name(&self) -> &str {
        "follow-guidance"
    }
    fn reset(&mut self, _world: &World, _seed: u64) {}
    fn act(&mut self, percept: &Percept<'_>, _privileged: Option<&Privileged<'_>>) -> Action {
        let g = percept.guidance;
        Action {
            heading: g.y.atan2(g.x),
            speed: if g == Vec2::ZERO { 0.0 } else { 1.0 },
        }
    }
}

/// Spins on the spot East, North, West, South, and must be handed the privileged state.
struct Spinner {
    step: usize,
    saw_privileged: bool,
}

impl Controller for Spinner {
    fn name(&self) -> &str {
        "spinner"
    }
    fn privileged(&self) -> bool {
        true
    }
    fn reset(&mut self, _world: &World, _seed: u64) {
        self.step = 0;
    }
    fn act(&mut self, _percept: &Percept<'_>, privileged: Option<&Privileged<'_>>) -> Action {
        self.saw_privileged |= privileged.is_some_and(|p| !p.obstacles.is_empty());
        self.step += 1;
        Action {
            heading: std::f32::consts::FRAC_PI_2 * (self.step % 4) as f32,
            speed: 0.5,
        }
    }
}

fn record_all(steps: Option<usize>) -> EpisodeOptions {
    EpisodeOptions {
        record_trajectory: true,
        record_obstacles: true,
        max_steps_override: steps,
        record_trace: false,
    }
}

#[test]
fn same_seed_gives_identical_record_bytes() {
    let spec = NavSpec::default();
    let world = World::generate(&spec, 21).unwrap();
    let a = run_episode(&spec, &world, &mut FollowGuidance, &record_all(None)).unwrap();
    let b = run_episode(&spec, &world, &mut FollowGuidance, &record_all(None)).unwrap();
    assert_eq!(
        serde_json::to_vec(&a).unwrap(),
        serde_json::to_vec(&b).unwrap()
    );
    assert!(a.steps > 0 && a.trajectory.as_ref().unwrap().len() == a.steps + 1);
}

#[test]
fn obstacle_trajectories_do_not_depend_on_the_controller() {
    let spec = NavSpec::default();
    let world = World::generate(&spec, 8).unwrap();
    let plan = WorldPlan::new(&spec, &world).unwrap();
    let options = record_all(Some(300));
    let a = run_episode_with(&plan, &spec, &world, &mut FollowGuidance, &options);
    let mut spinner = Spinner {
        step: 0,
        saw_privileged: false,
    };
    let b = run_episode_with(&plan, &spec, &world, &mut spinner, &options);
    assert!(spinner.saw_privileged && b.privileged && !a.privileged);
    let (ta, tb) = (a.obstacle_traces.unwrap(), b.obstacle_traces.unwrap());
    let shortest = a.steps.min(b.steps) + 1;
    assert!(shortest > 10);
    for (x, y) in ta.iter().zip(&tb) {
        assert_eq!(x[..shortest], y[..shortest]);
    }
    assert_ne!(a.trajectory, b.trajectory);
}

#[test]
fn obstacles_stay_inside_for_500_steps() {
    let spec = NavSpec::default();
    for seed in 0..10 {
        let world = World::generate(&spec, seed).unwrap();
        let mut sim = ObstacleSim::new(&world, &spec);
        let mut travelled = 0.0;
        for _ in 0..500 {
            let before = sim.discs()[0].center;
            sim.step();
            travelled += before.distance(sim.discs()[0].center);
            for d in sim.discs() {
                assert!(
                    geometry::disc_inside_polygon(d.center, d.radius, &world.boundary, 0.0),
                    "seed {seed}"
                );
            }
        }
        // They do move: most steps at the full obstacle speed.
        assert!(
            travelled > 0.5 * 500.0 * 0.6 * spec.agent.step_length,
            "seed {seed}: {travelled}"
        );
    }
}

#[test]
fn optimal_length_bounds_noiseless_episodes_without_obstacles() {
    let mut spec = NavSpec::default();
    spec.agent.heading_noise = 0.0;
    spec.agent.step_noise = 0.0;
    let mut successes = 0;
    for seed in 0..15 {
        let mut world = World::generate(&spec, seed).unwrap();
        world.obstacles.clear();
        let record = run_episode(&spec, &world, &mut FollowGuidance, &record_all(None)).unwrap();
        let optimal = record.optimal_length.unwrap();
        assert!(optimal >= world.start.distance(world.goal) - 1e-3);
        if record.success {
            successes += 1;
            // The agent may stop up to goal_radius short of the goal.
            assert!(
                record.path_length + spec.episode.goal_radius >= optimal - 1e-3,
                "seed {seed}"
            );
            assert_eq!(
                record.path_error,
                Some((record.path_length - optimal) / optimal)
            );
        }
    }
    assert!(successes >= 10, "{successes} / 15");
}

#[test]
fn step_cap_ends_a_stuck_episode() {
    let spec = NavSpec::default();
    let world = World::generate(&spec, 3).unwrap();
    let mut waiter = Spinner {
        step: 0,
        saw_privileged: false,
    };
    let plan = WorldPlan::new(&spec, &world).unwrap();
    let record = run_episode_with(
        &plan,
        &spec,
        &world,
        &mut waiter,
        &EpisodeOptions::default(),
    );
    assert!(!record.success);
    assert_eq!(record.steps, plan.step_cap(&spec, &world));
    let l = record.optimal_length.unwrap();
    let expected = (spec.episode.cap_factor * l / spec.agent.step_length).ceil() as usize
        + spec.episode.cap_extra;
    assert_eq!(record.step_cap, expected);
    assert_eq!(record.path_error, None);
    assert!(record.trajectory.is_none() && record.obstacle_traces.is_none());
}
