//! End-to-end runs of the local-planner baselines (`dwa`, `potential-field`, `orca`) through the
//! real episode loop: an empty convex room, and 30 generated test worlds.

use std::time::Instant;

use glam::Vec2;
use templar_nav::agents::dwa::{Dwa, DwaParams};
use templar_nav::agents::orca::{Orca, OrcaParams};
use templar_nav::agents::potential_field::{PotentialField, PotentialFieldParams};
use templar_nav::episode::{
    Action, Controller, EpisodeOptions, EpisodeRecord, Percept, Privileged, WorldPlan, run_episode,
    run_episode_with,
};
use templar_nav::spec::NavSpec;
use templar_nav::streams::{WorldKind, world_seed};
use templar_nav::world::World;

fn baseline(name: &str, spec: &NavSpec) -> Box<dyn Controller> {
    match name {
        "dwa" => Box::new(Dwa::new(spec, DwaParams::default()).unwrap()),
        "potential-field" => {
            Box::new(PotentialField::new(spec, PotentialFieldParams::default()).unwrap())
        }
        "orca" => Box::new(Orca::new(spec, OrcaParams::default()).unwrap()),
        _ => unreachable!("unknown baseline {name}"),
    }
}

/// Passes `None` as the privileged state whatever the episode loop offers, so a controller that
/// succeeds through it provably used nothing but the percept.
struct PerceptOnly(Box<dyn Controller>);

impl Controller for PerceptOnly {
    fn name(&self) -> &str {
        self.0.name()
    }
    fn reset(&mut self, world: &World, seed: u64) {
        self.0.reset(world, seed);
    }
    fn act(&mut self, percept: &Percept<'_>, _privileged: Option<&Privileged<'_>>) -> Action {
        self.0.act(percept, None)
    }
}

fn empty_room() -> World {
    World {
        seed: 11,
        boundary: vec![
            Vec2::new(-4.0, -4.0),
            Vec2::new(4.0, -4.0),
            Vec2::new(5.0, 3.0),
            Vec2::new(-4.0, 4.0),
        ],
        obstacles: Vec::new(),
        start: Vec2::new(-3.0, -3.0),
        goal: Vec2::new(3.5, 2.5),
    }
}

#[test]
fn every_baseline_reaches_the_goal_in_an_empty_convex_room() {
    let spec = NavSpec::default();
    let world = empty_room();
    for name in ["dwa", "potential-field", "orca"] {
        let mut controller = baseline(name, &spec);
        let record = run_episode(
            &spec,
            &world,
            controller.as_mut(),
            &EpisodeOptions::default(),
        )
        .unwrap();
        assert_eq!(record.agent, name);
        assert!(
            record.success,
            "{name} failed in the empty room: {record:?}"
        );
        assert!(record.steps <= record.step_cap);
        assert_eq!(record.collisions, 0, "{name} collided in the empty room");
        assert_eq!(record.privileged, name == "orca");
    }
}

#[test]
fn non_privileged_baselines_succeed_on_the_percept_alone() {
    let spec = NavSpec::default();
    let world = empty_room();
    for name in ["dwa", "potential-field"] {
        let inner = baseline(name, &spec);
        assert!(!inner.privileged(), "{name} must not be privileged");
        let mut controller = PerceptOnly(inner);
        let record =
            run_episode(&spec, &world, &mut controller, &EpisodeOptions::default()).unwrap();
        assert!(
            record.success,
            "{name} failed with privileged = None: {record:?}"
        );
        // A straight room: the travelled length is within a small factor of the optimum.
        assert!(record.path_error.unwrap() < 0.5, "{name}: {record:?}");
    }
}

#[test]
fn baselines_are_deterministic_for_a_world() {
    let spec = NavSpec::default();
    let world = World::generate(&spec, world_seed(5, WorldKind::Test, 3)).unwrap();
    let plan = WorldPlan::new(&spec, &world).unwrap();
    for name in ["dwa", "potential-field", "orca"] {
        let options = EpisodeOptions {
            record_trajectory: true,
            ..Default::default()
        };
        let a = run_episode_with(
            &plan,
            &spec,
            &world,
            baseline(name, &spec).as_mut(),
            &options,
        );
        let b = run_episode_with(
            &plan,
            &spec,
            &world,
            baseline(name, &spec).as_mut(),
            &options,
        );
        assert_eq!(a, b, "{name} is not deterministic");
    }
}

struct Summary {
    success_rate: f64,
    collision_free_rate: f64,
    median_path_error: Option<f32>,
    micros_per_step: f64,
}

fn run_on_test_worlds(name: &str) -> (Vec<(EpisodeRecord, f32)>, Summary) {
    let spec = NavSpec::default();
    let mut records = Vec::new();
    let mut elapsed = 0.0;
    let mut steps = 0usize;
    for i in 0..30 {
        let world = World::generate(&spec, world_seed(2012, WorldKind::Test, i)).unwrap();
        let plan = WorldPlan::new(&spec, &world).unwrap();
        let mut controller = baseline(name, &spec);
        let t = Instant::now();
        let record = run_episode_with(
            &plan,
            &spec,
            &world,
            controller.as_mut(),
            &EpisodeOptions::default(),
        );
        elapsed += t.elapsed().as_secs_f64();
        steps += record.steps;
        records.push((record, world.start.distance(world.goal)));
    }
    let n = records.len() as f64;
    let records_only: Vec<&EpisodeRecord> = records.iter().map(|(r, _)| r).collect();
    let mut errors: Vec<f32> = records_only.iter().filter_map(|r| r.path_error).collect();
    errors.sort_by(f32::total_cmp);
    let summary = Summary {
        success_rate: records_only.iter().filter(|r| r.success).count() as f64 / n,
        collision_free_rate: records_only.iter().filter(|r| r.collision_free).count() as f64 / n,
        median_path_error: errors.get(errors.len() / 2).copied(),
        // Whole episode loop (scan, obstacles, dynamics, act) per step: an upper bound on act().
        micros_per_step: elapsed * 1e6 / steps.max(1) as f64,
    };
    eprintln!(
        "{name}: success {:.1}%, collision-free {:.1}%, median path error {:?}, {:.1} us/step (episode loop)",
        100.0 * summary.success_rate,
        100.0 * summary.collision_free_rate,
        summary.median_path_error,
        summary.micros_per_step
    );
    (records, summary)
}

fn check_test_worlds(name: &str, success_floor: f64) {
    let spec = NavSpec::default();
    let (records, summary) = run_on_test_worlds(name);
    assert_eq!(records.len(), 30);
    for (r, straight_line) in &records {
        assert_eq!(r.agent, name);
        if r.success {
            // `L` may undercut `L*` (obstacles move out of the way), never the straight line
            // to the goal disc.
            let straight = straight_line - spec.episode.goal_radius;
            assert!(r.path_length >= straight - 1e-3, "{name}: too short: {r:?}");
        }
    }
    assert!(
        summary.success_rate >= success_floor,
        "{name}: success rate {} below {success_floor}",
        summary.success_rate
    );
}

#[test]
fn dwa_on_thirty_test_worlds() {
    check_test_worlds("dwa", 0.5);
}

#[test]
fn potential_field_on_thirty_test_worlds() {
    check_test_worlds("potential-field", 0.5);
}

#[test]
fn orca_on_thirty_test_worlds() {
    check_test_worlds("orca", 0.5);
}
