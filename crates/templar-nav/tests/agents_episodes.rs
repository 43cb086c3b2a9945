//! The capability and complex agents in episodes: diagonal vs staircase, the step cap on many
//! worlds, a narrow passage, determinism, and replanning on a hand-built place model.

mod agents_support;

use std::sync::Arc;

use glam::Vec2;
use templar_nav::agents::capability::{CapabilityAgent, CapabilityParams};
use templar_nav::agents::complex::{ComplexAgent, ComplexParams, PlaceModel};
use templar_nav::episode::{Controller, EpisodeOptions, EpisodeRecord, run_episode};
use templar_nav::experiment::ExperimentSpec;
use templar_nav::streams::{self, WorldKind};
use templar_nav::world::World;

fn agents(spec: &ExperimentSpec, simplices: bool) -> Vec<Box<dyn Controller + Send>> {
    let library = Arc::new(agents_support::library(spec.sensors.rays, simplices));
    vec![
        Box::new(CapabilityAgent::new(library.clone(), spec, CapabilityParams::default()).unwrap()),
        Box::new(
            CapabilityAgent::new(
                library.clone(),
                spec,
                CapabilityParams {
                    without_delta: true,
                    ..CapabilityParams::default()
                },
            )
            .unwrap(),
        ),
        Box::new(ComplexAgent::new(library, spec, ComplexParams::from_spec(spec)).unwrap()),
    ]
}

fn run(spec: &ExperimentSpec, world: &World, agent: &mut dyn Controller) -> EpisodeRecord {
    let options = EpisodeOptions {
        record_trajectory: true,
        ..EpisodeOptions::default()
    };
    run_episode(&spec.nav(), world, agent, &options).unwrap()
}

#[test]
fn complex_agent_follows_the_diagonal_and_the_capability_agent_staircases() {
    let spec = ExperimentSpec::default();
    let world = agents_support::open_room(10.0, Vec2::new(1.0, 1.0), Vec2::new(9.0, 9.0));
    let mut all = agents(&spec, true);
    let capability = run(&spec, &world, all[0].as_mut());
    let complex = run(&spec, &world, all[2].as_mut());
    assert_eq!(capability.agent, "capability");
    assert_eq!(complex.agent, "complex");
    assert!(capability.success && complex.success);
    let (c, x) = (capability.path_error.unwrap(), complex.path_error.unwrap());
    eprintln!("path error: capability {c:.3}, complex {x:.3}");
    assert!(x < 0.06, "complex path error {x}");
    assert!(c > x + 0.15, "capability {c} vs complex {x}");
    // The staircase: the myopic agent's heading is axis-aligned almost everywhere.
    let trajectory = capability.trajectory.unwrap();
    let diagonal = trajectory
        .windows(2)
        .filter(|w| {
            let d = (w[1] - w[0]).normalize_or_zero();
            d.x.abs() > 0.5 && d.y.abs() > 0.5
        })
        .count();
    let complex_diagonal = complex
        .trajectory
        .unwrap()
        .windows(2)
        .filter(|w| {
            let d = (w[1] - w[0]).normalize_or_zero();
            d.x.abs() > 0.5 && d.y.abs() > 0.5
        })
        .count();
    assert!(
        complex_diagonal > 3 * diagonal,
        "{complex_diagonal} vs {diagonal}"
    );
}

#[test]
fn without_simplices_the_complex_agent_staircases_too() {
    let spec = ExperimentSpec::default();
    let world = agents_support::open_room(10.0, Vec2::new(1.0, 1.0), Vec2::new(9.0, 9.0));
    let mut all = agents(&spec, false);
    let complex = run(&spec, &world, all[2].as_mut());
    assert!(complex.success);
    assert!(
        complex.path_error.unwrap() > 0.15,
        "{:?}",
        complex.path_error
    );
}

#[test]
fn every_agent_reaches_most_goals_on_fifty_worlds_and_a_narrow_passage() {
    let spec = ExperimentSpec::default();
    let nav = spec.nav();
    let mut worlds: Vec<World> = (0..50)
        .map(|i| World::generate(&nav, streams::world_seed(spec.seed, WorldKind::Test, i)).unwrap())
        .collect();
    worlds.push(agents_support::narrow_passage());
    let mut all = agents(&spec, true);
    let mut successes = vec![0usize; all.len()];
    for world in &worlds {
        for (k, agent) in all.iter_mut().enumerate() {
            let record =
                run_episode(&nav, world, agent.as_mut(), &EpisodeOptions::default()).unwrap();
            successes[k] += usize::from(record.success);
        }
    }
    eprintln!("successes of {}: {successes:?}", worlds.len());
    // Even the synthetic open-space library reaches most goals with the static guidance.
    assert!(
        successes.iter().all(|&s| s >= worlds.len() / 2),
        "{successes:?}"
    );
    let passage = agents_support::narrow_passage();
    let record = run(&spec, &passage, all[2].as_mut());
    assert!(
        record.success,
        "complex agent through the passage: {record:?}"
    );
    let crossed = record
        .trajectory
        .unwrap()
        .iter()
        .any(|p| p.x > 4.0 && p.x < 4.6);
    assert!(crossed);
}

#[test]
fn same_seed_gives_identical_records() {
    let spec = ExperimentSpec::default();
    let nav = spec.nav();
    let world = World::generate(&nav, streams::world_seed(11, WorldKind::Test, 3)).unwrap();
    for k in 0..3 {
        let first = run(&spec, &world, agents(&spec, true)[k].as_mut());
        let second = run(&spec, &world, agents(&spec, true)[k].as_mut());
        assert_eq!(first, second, "agent {k}");
    }
}

#[test]
fn planner_replans_after_an_injected_failure() {
    let spec = ExperimentSpec::default();
    let library = agents_support::library(spec.sensors.rays, true);
    let world = agents_support::open_room(3.0, Vec2::new(0.5, 0.5), Vec2::new(2.5, 2.5));
    let mut model = PlaceModel::build(&library, &spec, &world, &ComplexParams::default());
    let start = model.node_at(world.start).unwrap();
    // North-East (direction 1): the diagonal 1-simplex {East, North}.
    assert_eq!(model.planned_direction(start), Some(1));
    let before = model.cost_to_go(start);
    assert!(model.penalise(start, 0.0));
    let after = model.planned_direction(start).unwrap();
    assert!(after == 0 || after == 2, "replanned to {after}");
    assert!(model.cost_to_go(start) > before);
}

/// The place model as the agent plans on it: places, goal, and each node's plan.
fn plan_of(
    model: &PlaceModel,
) -> (
    Vec<templar_nav::agents::complex::Place>,
    Vec<(Option<usize>, u64)>,
) {
    let plan = (0..model.places().len())
        .map(|n| (model.planned_direction(n), model.cost_to_go(n).to_bits()))
        .collect();
    (model.places().to_vec(), plan)
}

#[test]
fn agents_reset_one_after_another_plan_as_a_fresh_build_does() {
    // A reset reuses the thread's last model only when every input of the build is the same:
    // other goals, walls, cell sizes and libraries between equal ones must each build their own.
    let spec = ExperimentSpec::default();
    let library = Arc::new(agents_support::library(spec.sensors.rays, true));
    let other_library = Arc::new(agents_support::library(spec.sensors.rays, false));
    let room = |side: f32, goal: Vec2| agents_support::open_room(side, Vec2::new(0.5, 0.5), goal);
    let coarse = ComplexParams {
        cell_steps: 3.0,
        ..ComplexParams::from_spec(&spec)
    };
    let cases = [
        (
            &library,
            room(3.0, Vec2::new(2.5, 2.5)),
            ComplexParams::from_spec(&spec),
        ),
        (
            &library,
            room(3.0, Vec2::new(2.5, 2.5)),
            ComplexParams::from_spec(&spec),
        ),
        (
            &library,
            room(3.0, Vec2::new(2.5, 0.5)),
            ComplexParams::from_spec(&spec),
        ),
        (
            &library,
            room(4.0, Vec2::new(2.5, 0.5)),
            ComplexParams::from_spec(&spec),
        ),
        (&library, room(4.0, Vec2::new(2.5, 0.5)), coarse),
        (&other_library, room(4.0, Vec2::new(2.5, 0.5)), coarse),
        (
            &library,
            room(3.0, Vec2::new(2.5, 2.5)),
            ComplexParams::from_spec(&spec),
        ),
    ];
    for (i, (library, world, params)) in cases.iter().enumerate() {
        let mut agent = ComplexAgent::new(Arc::clone(library), &spec, *params).unwrap();
        agent.reset(world, 0);
        let fresh = PlaceModel::build(library, &spec, world, params);
        assert_eq!(plan_of(agent.model().unwrap()), plan_of(&fresh), "case {i}");
    }
}
