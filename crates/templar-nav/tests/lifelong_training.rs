//! Lifelong learning with a trainer: a new context's capabilities are learned in the training
//! worlds (policy learning, feasibility, robustness from rollouts), deterministically.

// Shared with agents_episodes, which uses the hand-built worlds this test does not.
#[allow(dead_code)]
mod agents_support;

use std::sync::Arc;

use templar::library::CapabilityLibrary;
use templar_nav::experiment::ExperimentSpec;
use templar_nav::lifelong::{
    LifelongLearner, LifelongParams, LifelongParamsError, LifelongTrainer,
};
use templar_nav::sim::Simulation;
use templar_nav::streams::{self, WorldKind};
use templar_nav::world::World;

fn params() -> LifelongParams {
    LifelongParams {
        consecutive: 2,
        min_samples: 20,
        training_worlds: 6,
        robustness_worlds: 3,
        starts_per_world: 150,
        learner_episodes: 150,
        rollouts: 20,
        ..LifelongParams::default()
    }
}

/// A real observation of training world 0 at its start (walls in sight), and the open-space
/// library made to find it unfamiliar.
fn setup(spec: &ExperimentSpec) -> (CapabilityLibrary, Vec<f32>) {
    let nav = spec.nav();
    let world =
        World::generate(&nav, streams::world_seed(spec.seed, WorldKind::Training, 0)).unwrap();
    let sim = Simulation::new(&nav, &world, world.start, 1);
    let mut o = vec![0.0; sim.rays()];
    sim.observe(&mut o);
    let mut library = agents_support::library(o.len(), false);
    let distance = library.contexts.identify(&o).unwrap().distance;
    library.contexts.set_tau(Some(0.5 * distance)).unwrap();
    (library, o)
}

fn feed(learner: &mut LifelongLearner, library: &mut CapabilityLibrary, o: &[f32]) -> usize {
    for k in 0..100 {
        let jittered: Vec<f32> = o
            .iter()
            .enumerate()
            .map(|(i, v)| (v - 0.01 * ((i + k) % 5) as f32).clamp(0.0, 1.0))
            .collect();
        let id = library.contexts.identify(&jittered).unwrap();
        assert!(!id.familiar, "{id:?}");
        if learner.wants_to_learn(&jittered, &id) {
            return learner.learn(library).unwrap();
        }
    }
    panic!("never ready to learn");
}

fn learn_once(spec: &ExperimentSpec) -> (CapabilityLibrary, Arc<LifelongTrainer>, LifelongLearner) {
    let (mut library, o) = setup(spec);
    let trainer = Arc::new(LifelongTrainer::new(spec, params()).unwrap());
    let mut learner = trainer.learner();
    let landmark = feed(&mut learner, &mut library, &o);
    assert_eq!(landmark, 1);
    (library, trainer, learner)
}

#[test]
fn a_new_context_gets_capabilities_trained_from_rollouts() {
    let spec = ExperimentSpec::default();
    let (library, trainer, learner) = learn_once(&spec);
    assert_eq!(library.contexts.len(), 2);
    library.validate().unwrap();
    let new: Vec<_> = library
        .capabilities
        .applicable(1)
        .iter()
        .map(|&c| library.capabilities.get(c).unwrap())
        .collect();
    let infeasible = library
        .capabilities
        .infeasible()
        .iter()
        .filter(|f| f.context == 1)
        .count();
    assert!(!new.is_empty());
    assert_eq!(new.len() + infeasible, 4);
    let rollouts = params().rollouts as u64;
    for c in &new {
        // Measured by the trainer's rollouts, not the open landmark's 95 / 100 prior.
        assert_eq!(c.robustness.trials, rollouts, "{c:?}");
        assert_eq!(c.evaluation.learned.trials, rollouts, "{c:?}");
        assert!(c.evaluation.learned.successes as f32 >= 0.3 * rollouts as f32);
        assert!(c.training.episodes > 0, "{:?}", c.training);
    }
    let report = learner.report();
    assert_eq!(report.new_contexts, 1);
    assert_eq!(report.capabilities_added, new.len());
    assert_eq!(report.failures, 0);
    assert_eq!(trainer.tally(), report);
}

#[test]
fn lifelong_training_is_deterministic_for_a_seed() {
    let spec = ExperimentSpec::default();
    let (a, _, _) = learn_once(&spec);
    let (b, _, _) = learn_once(&spec);
    assert_eq!(a.to_bytes().unwrap(), b.to_bytes().unwrap());
}

#[test]
fn no_context_is_learned_beyond_the_cap() {
    let spec = ExperimentSpec::default();
    let (mut library, o) = setup(&spec);
    let capped = LifelongParams {
        max_new_contexts: 0,
        ..params()
    };
    let mut learner = LifelongTrainer::new(&spec, capped)
        .map(Arc::new)
        .unwrap()
        .learner();
    let id = library.contexts.identify(&o).unwrap();
    for _ in 0..50 {
        assert!(!learner.wants_to_learn(&o, &id));
    }
    assert_eq!(learner.buffered(), 0);
    assert_eq!(library.contexts.len(), 1);
    assert!(learner.learn(&mut library).is_none());
}

#[test]
fn zero_budgets_are_rejected_by_field() {
    let spec = ExperimentSpec::default();
    let bad = |p: LifelongParams| LifelongTrainer::new(&spec, p).err();
    assert_eq!(
        bad(LifelongParams {
            training_worlds: 0,
            ..params()
        }),
        Some(LifelongParamsError::TrainingWorlds)
    );
    assert_eq!(
        bad(LifelongParams {
            robustness_worlds: 0,
            ..params()
        }),
        Some(LifelongParamsError::RobustnessWorlds)
    );
    assert_eq!(
        bad(LifelongParams {
            starts_per_world: 0,
            ..params()
        }),
        Some(LifelongParamsError::StartsPerWorld)
    );
    assert_eq!(
        bad(LifelongParams {
            learner_episodes: 0,
            ..params()
        }),
        Some(LifelongParamsError::LearnerEpisodes)
    );
    assert_eq!(
        bad(LifelongParams {
            rollouts: 0,
            ..params()
        }),
        Some(LifelongParamsError::Rollouts)
    );
}
