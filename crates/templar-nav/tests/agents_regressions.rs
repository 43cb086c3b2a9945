//! Regression tests of the capability and complex agents, one per fixed failure mode, named
//! after what broke.

#[allow(dead_code)]
mod agents_support;

use std::sync::Arc;

use glam::Vec2;
use templar::policy::TabularPolicy;
use templar_nav::agents::capability::{CapabilityAgent, CapabilityParams};
use templar_nav::agents::complex::{ComplexAgent, ComplexParams};
use templar_nav::episode::Controller;
use templar_nav::episode::{EpisodeOptions, Percept, run_episode};
use templar_nav::experiment::ExperimentSpec;
use templar_nav::world::World;

/// Makes action `a` every capability's greedy action in every state.
fn prefer(library: &mut templar::library::CapabilityLibrary, a: usize) {
    for id in 0..library.capabilities.len() {
        if let Some(c) = library.capabilities.get_mut(id) {
            let (states, actions) = (c.policy.states(), c.policy.actions());
            let mut q = c.policy.table().to_vec();
            for s in 0..states {
                q[s * actions + a] = 10.0;
            }
            c.policy = TabularPolicy::from_table(states, actions, q).unwrap();
        }
    }
}

fn complex(spec: &ExperimentSpec) -> ComplexAgent {
    let library = Arc::new(agents_support::library(spec.sensors.rays, true));
    ComplexAgent::new(library, spec, ComplexParams::from_spec(spec)).unwrap()
}

#[test]
fn complex_agent_beside_a_wall_nearer_than_its_margins_did_not_wait_forever() {
    // The West wall is 0.17 m from the start, inside the radius plus side margin (0.18 m): every
    // move used to count as unsafe, so the agent waited until the step cap.
    let spec = ExperimentSpec::default();
    let world = agents_support::open_room(5.0, Vec2::new(0.17, 2.5), Vec2::new(4.5, 2.5));
    let mut agent = complex(&spec);
    let record = run_episode(&spec.nav(), &world, &mut agent, &EpisodeOptions::default()).unwrap();
    assert!(record.success, "{record:?}");
    assert!(record.steps < record.step_cap / 2, "{} steps", record.steps);
}

#[test]
fn complex_agent_did_not_turn_back_at_a_gap_narrower_than_its_clearance() {
    // A gap of 0.36 m for a disc of 0.30 m: no heading ahead has the 0.3 m clearance; the
    // agent used to take a strict-level heading backwards instead of a relaxed one ahead.
    let v = |x: f32, y: f32| Vec2::new(x, y);
    let world = World {
        seed: 5,
        boundary: vec![
            v(0.0, 0.0),
            v(4.0, 0.0),
            v(4.0, 1.82),
            v(4.6, 1.82),
            v(4.6, 0.0),
            v(8.6, 0.0),
            v(8.6, 4.0),
            v(4.6, 4.0),
            v(4.6, 2.18),
            v(4.0, 2.18),
            v(4.0, 4.0),
            v(0.0, 4.0),
        ],
        obstacles: Vec::new(),
        start: v(2.0, 2.0),
        goal: v(6.6, 2.0),
    };
    let spec = ExperimentSpec::default();
    let mut agent = complex(&spec);
    let record = run_episode(&spec.nav(), &world, &mut agent, &EpisodeOptions::default()).unwrap();
    assert!(record.success, "{record:?}");
}

#[test]
fn capability_agent_did_not_wait_forever_where_its_policy_waits() {
    // A library whose every capability's greedy action is to wait: in an empty room the scene
    // never changes, so the agent used to wait until the step cap.
    let spec = ExperimentSpec::default();
    let mut library = agents_support::library(spec.sensors.rays, false);
    prefer(&mut library, templar_nav::ring::WAIT);
    let world = agents_support::open_room(6.0, Vec2::new(1.0, 3.0), Vec2::new(5.0, 3.0));
    let mut agent =
        CapabilityAgent::new(Arc::new(library), &spec, CapabilityParams::default()).unwrap();
    let record = run_episode(&spec.nav(), &world, &mut agent, &EpisodeOptions::default()).unwrap();
    assert!(record.success, "{record:?}");
    // Once the wait is masked the capability's next-best actions drive it, not the watchdog.
    assert!(agent.counters().fallback_steps < record.steps as u64 / 2);
}

#[test]
fn capability_agent_never_moves_against_its_predicate() {
    // A library whose policies all prefer heading West (action 8) with the goal due East.
    let spec = ExperimentSpec::default();
    let mut library = agents_support::library(spec.sensors.rays, false);
    prefer(&mut library, 8);
    let mut agent =
        CapabilityAgent::new(Arc::new(library), &spec, CapabilityParams::default()).unwrap();
    let world = agents_support::open_room(6.0, Vec2::new(1.0, 3.0), Vec2::new(5.0, 3.0));
    agent.reset(&world, 1);
    let ranges = vec![1.0; spec.sensors.rays];
    let percept = Percept {
        step: 0,
        ranges: &ranges,
        position: world.start,
        goal: world.goal,
        guidance: Vec2::X,
        static_distance: 4.0,
    };
    let action = agent.act(&percept, None);
    assert!(action.speed > 0.0);
    assert!(Vec2::from_angle(action.heading).x >= -1e-3, "{action:?}");
}
