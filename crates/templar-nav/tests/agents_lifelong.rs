//! Lifelong learning: observations that stay unfamiliar become a new context with capabilities.

// Shared with agents_episodes, which uses the hand-built worlds this test does not.
#[allow(dead_code)]
mod agents_support;

use templar_nav::lifelong::{LifelongLearner, LifelongParams};

/// A corridor running East-West: the rays pointing roughly North or South read short.
fn corridor(rays: usize, jitter: f32) -> Vec<f32> {
    (0..rays)
        .map(|i| {
            let angle = std::f32::consts::TAU * i as f32 / rays as f32;
            let across = angle.sin().abs();
            if across > 0.3 {
                (0.25 / across + jitter).min(1.0)
            } else {
                1.0
            }
        })
        .collect()
}

#[test]
fn persistently_unfamiliar_observations_add_a_context_with_capabilities() {
    let rays = 32;
    let mut library = agents_support::library(rays, true);
    library.contexts.set_tau(Some(0.5)).unwrap();
    let params = LifelongParams {
        consecutive: 3,
        min_samples: 20,
        ..LifelongParams::default()
    };
    let mut learner = LifelongLearner::new(params);
    let open = vec![1.0; rays];
    // A familiar observation in between resets the run: nothing is buffered from short runs.
    for _ in 0..10 {
        for _ in 0..2 {
            let o = corridor(rays, 0.0);
            let id = library.contexts.identify(&o).unwrap();
            assert!(!id.familiar);
            assert!(!learner.wants_to_learn(&o, &id));
        }
        let id = library.contexts.identify(&open).unwrap();
        assert!(!learner.wants_to_learn(&open, &id));
    }
    assert_eq!(learner.buffered(), 0);
    let mut ready = false;
    let mut fed = 0;
    while !ready {
        let o = corridor(rays, 0.002 * (fed % 7) as f32);
        let id = library.contexts.identify(&o).unwrap();
        ready = learner.wants_to_learn(&o, &id);
        fed += 1;
        assert!(fed < 100);
    }
    assert_eq!(fed, 2 + 20);
    let landmark = learner.learn(&mut library).unwrap();
    assert_eq!(landmark, 1);
    assert_eq!(library.contexts.len(), 2);
    let report = learner.report();
    assert_eq!(report.new_contexts, 1);
    assert_eq!(report.capabilities_added, 4);
    assert_eq!(library.capabilities.applicable(1).len(), 4);
    // The corridor is now its own, familiar context.
    let id = library.contexts.identify(&corridor(rays, 0.0)).unwrap();
    assert_eq!(id.landmark, 1);
    assert!(id.familiar, "{id:?}");
    assert_eq!(learner.buffered(), 0);
}
