//! One seed in, same bytes out, whatever the thread count: worlds, obstacle trajectories,
//! observations and the learned contexts.

use templar::seed::on_threads;
use templar_grid::agent::Sim;
use templar_grid::explore::collect_observations;
use templar_grid::perception::{learn_contexts, match_truth};
use templar_grid::spec::GridSpec;
use templar_grid::streams::{Population, world_seed};
use templar_grid::world::World;

fn small_spec() -> GridSpec {
    let mut spec = GridSpec {
        seed: 4,
        ..GridSpec::default()
    };
    spec.explore.worlds = 6;
    spec.explore.steps = 200;
    spec.explore.truth_worlds = 3;
    spec.gng = spec.gng.max_nodes(60);
    spec
}

#[test]
fn the_same_seed_gives_the_same_world_and_another_seed_another() {
    let spec = GridSpec::default().map;
    let a = World::generate(&spec, 77).unwrap();
    let b = World::generate(&spec, 77).unwrap();
    let c = World::generate(&spec, 78).unwrap();
    assert_eq!(
        serde_json::to_vec(&a).unwrap(),
        serde_json::to_vec(&b).unwrap()
    );
    assert_ne!(a.map.to_bytes(), c.map.to_bytes());
}

#[test]
fn obstacles_move_the_same_whatever_the_agent_does() {
    let spec = GridSpec::default();
    let world = World::generate(&spec.map, world_seed(1, Population::Test, 0)).unwrap();
    let mut waiting = Sim::new(&world, &spec.agent, world.start, 5);
    let mut moving = Sim::new(&world, &spec.agent, world.start, 6);
    for t in 0..300 {
        waiting.step(4);
        moving.step(t % 4);
        assert_eq!(waiting.obstacles().cells(), moving.obstacles().cells());
    }
}

#[test]
fn observations_and_contexts_are_bit_identical_on_one_or_two_threads() {
    let spec = small_spec();
    let run = || {
        let observations = collect_observations(&spec, Population::Training, 6).unwrap();
        let perception = learn_contexts(&spec, &observations).unwrap();
        let held_out = collect_observations(&spec, Population::Test, 3).unwrap();
        let matched = match_truth(&perception, &held_out).unwrap();
        (observations, perception, matched)
    };
    let (o1, p1, m1) = on_threads(1, run).unwrap();
    let (o2, p2, m2) = on_threads(2, run).unwrap();
    let bytes = |o: &[f32]| o.iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<u8>>();
    assert_eq!(bytes(&o1), bytes(&o2));
    assert_eq!(o1.len(), 6 * 200 * 25);
    assert_eq!(
        serde_json::to_vec(&p1).unwrap(),
        serde_json::to_vec(&p2).unwrap()
    );
    assert_eq!(m1, m2);
}
