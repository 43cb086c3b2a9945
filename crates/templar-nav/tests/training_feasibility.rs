//! Feasibility on hand-built worlds: in open space every predicate is feasible, in an East-West
//! corridor narrower than one step sideways the predicates into the walls are not.

use glam::Vec2;
use templar::context::{ContextSet, RawLandmark};
use templar::train::train_in_instances;
use templar_nav::experiment::ExperimentSpec;
use templar_nav::ring::square_ring;
use templar_nav::sim::Simulation;
use templar_nav::training::Navigation;
use templar_nav::world::World;

fn rectangle(seed: u64, lo: Vec2, hi: Vec2) -> World {
    World {
        seed,
        boundary: vec![lo, Vec2::new(hi.x, lo.y), hi, Vec2::new(lo.x, hi.y)],
        obstacles: vec![],
        start: (lo + hi) / 2.0,
        goal: hi - Vec2::splat(0.5),
    }
}

fn scan(spec: &ExperimentSpec, world: &World, at: Vec2) -> Vec<f32> {
    let nav = spec.nav();
    let sim = Simulation::new(&nav, world, at, 0);
    let mut ranges = vec![0.0; nav.sensors.rays];
    sim.observe(&mut ranges);
    ranges
}

#[test]
fn open_space_is_feasible_everywhere_and_a_corridor_not_into_its_walls() {
    let mut spec = ExperimentSpec::default().quick();
    spec.seed = 11;
    spec.training.starts_per_world = 60;
    spec.training.model_based = spec.training.model_based.episodes(300);
    spec.training.robustness_rollouts = 30;
    spec.training.joint_rollouts = 20;
    let open = rectangle(1, Vec2::splat(-10.0), Vec2::splat(10.0));
    let corridor = rectangle(2, Vec2::new(-6.0, -0.35), Vec2::new(6.0, 0.35));
    let raw = |ranges: Vec<f32>| RawLandmark {
        prototype: ranges.clone(),
        fine: vec![ranges],
        units: vec![0],
        samples: 1,
    };
    let mut contexts = ContextSet::build(
        vec![
            raw(scan(&spec, &open, Vec2::ZERO)),
            raw(scan(&spec, &corridor, Vec2::ZERO)),
        ],
        square_ring(spec.sensors.rays).unwrap(),
        0.0,
    )
    .unwrap();
    contexts.set_tau(None).unwrap();
    assert_eq!(contexts.len(), 2);
    let domain = Navigation::new(&spec).unwrap();
    let worlds = domain.recorded(vec![open.clone(), corridor.clone()]);
    let trained = train_in_instances(&domain, &contexts, worlds.clone(), worlds, &()).unwrap();
    let set = &trained.library.capabilities;
    for p in 0..4 {
        assert!(set.find(0, p).is_some(), "open space, predicate {p}");
    }
    // The corridor's prototype is itself (identity), so canonical = world directions.
    assert!(set.find(1, 0).is_some() && set.find(1, 2).is_some());
    assert!(set.find(1, 1).is_none() && set.find(1, 3).is_none());
    assert_eq!(set.infeasible().len(), 2);
}
