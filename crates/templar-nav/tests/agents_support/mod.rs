//! A small synthetic capability library and hand-built worlds for the agent tests.

use glam::Vec2;
use templar::capability::Capability;
use templar::context::{ContextSet, Landmark};
use templar::library::CapabilityLibrary;
use templar::policy::TabularPolicy;
use templar::robustness::Robustness;
use templar::symmetry::SymmetryGroup;
use templar_nav::ring::{ACTIONS, PREDICATE_NAMES, PREDICATES, heading_vector, predicate_vector};
use templar_nav::world::World;

/// One landmark (open space: every ray reads 1) with one fine state, the trivial group, and one
/// capability per predicate whose action values are the cosine between the heading and the
/// predicate's direction (what a perfect learner would converge to in open space). Every pair
/// of adjacent predicates is a 1-simplex when `with_simplices`.
pub fn library(rays: usize, with_simplices: bool) -> CapabilityLibrary {
    let group = SymmetryGroup::trivial(rays, ACTIONS, PREDICATES);
    let landmark = Landmark::unmerged(vec![1.0; rays], vec![vec![1.0; rays]], vec![0], 10);
    let contexts = ContextSet::from_parts(group, vec![landmark], 0.6, None, None).unwrap();
    let names = PREDICATE_NAMES.iter().map(|s| s.to_string()).collect();
    let mut library = CapabilityLibrary::new(serde_json::Value::Null, contexts, names);
    for p in 0..PREDICATES {
        let q = (0..ACTIONS)
            .map(|a| heading_vector(a).dot(predicate_vector(p)))
            .collect();
        let policy = TabularPolicy::from_table(1, ACTIONS, q).unwrap();
        library
            .capabilities
            .insert(Capability::new(0, p, policy, Robustness::new(95, 100)))
            .unwrap();
    }
    if with_simplices {
        for p in 0..PREDICATES {
            let pair = [p, (p + 1) % PREDICATES];
            library.complex.insert(&pair).unwrap();
            let mut sorted = pair;
            sorted.sort_unstable();
            library.joint.merge(&sorted, &Robustness::new(90, 100));
        }
    }
    library
}

/// An obstacle-free square room of side `side` with `start` and `goal`.
pub fn open_room(side: f32, start: Vec2, goal: Vec2) -> World {
    World {
        seed: 99,
        boundary: vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(side, 0.0),
            Vec2::new(side, side),
            Vec2::new(0.0, side),
        ],
        obstacles: Vec::new(),
        start,
        goal,
    }
}

/// Two 4 x 4 rooms joined by a 0.6 m wide, 0.6 m long passage; the goal is in the far room.
pub fn narrow_passage() -> World {
    let v = |x: f32, y: f32| Vec2::new(x, y);
    World {
        seed: 7,
        boundary: vec![
            v(0.0, 0.0),
            v(4.0, 0.0),
            v(4.0, 1.7),
            v(4.6, 1.7),
            v(4.6, 0.0),
            v(8.6, 0.0),
            v(8.6, 4.0),
            v(4.6, 4.0),
            v(4.6, 2.3),
            v(4.0, 2.3),
            v(4.0, 4.0),
            v(0.0, 4.0),
        ],
        obstacles: Vec::new(),
        start: v(1.0, 3.0),
        goal: v(7.6, 1.0),
    }
}
