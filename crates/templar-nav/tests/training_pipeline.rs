//! Training on a tiny spec end to end: feasibility, learned vs baselines, the rotated-landmark
//! rule, determinism across thread counts.

use std::sync::OnceLock;

use templar::context::ContextSet;
use templar::library::CapabilityLibrary;
use templar::robustness::Robustness;
use templar::seed::on_threads;
use templar::train::{RolloutTask, instances, task_stream};
use templar_nav::experiment::ExperimentSpec;
use templar_nav::explore::collect_observations;
use templar_nav::perception::learn_contexts;
use templar_nav::ring::{PREDICATES, heading_vector, predicate_vector};
use templar_nav::training::{Navigation, StartPools, train_library};

fn tiny_spec() -> ExperimentSpec {
    let mut spec = ExperimentSpec::default().quick();
    spec.seed = 7;
    spec.explore.worlds = 5;
    spec.training.starts_per_world = 60;
    spec.training.model_based = spec.training.model_based.episodes(500);
    spec.training.robustness_worlds = 3;
    spec.training.robustness_rollouts = 40;
    spec.training.joint_rollouts = 30;
    spec
}

fn contexts(spec: &ExperimentSpec) -> ContextSet {
    let observations = collect_observations(spec, &()).unwrap();
    learn_contexts(spec, &observations).unwrap().contexts
}

/// One trained library shared by the tests of this file (training once keeps them fast).
fn trained() -> &'static (ExperimentSpec, CapabilityLibrary) {
    static LIBRARY: OnceLock<(ExperimentSpec, CapabilityLibrary)> = OnceLock::new();
    LIBRARY.get_or_init(|| {
        let spec = tiny_spec();
        let contexts = contexts(&spec);
        let trained = train_library(&spec, &contexts, &()).unwrap();
        (spec, trained.library)
    })
}

fn total(select: impl Fn(&templar::capability::Capability) -> Robustness) -> Robustness {
    let mut sum = Robustness::default();
    for c in trained().1.capabilities.capabilities() {
        sum.merge(&select(c));
    }
    sum
}

/// One-sided two-proportion z statistic of `a` > `b`.
fn z_greater(a: &Robustness, b: &Robustness) -> f64 {
    let (na, nb) = (a.trials as f64, b.trials as f64);
    let pooled = (a.successes + b.successes) as f64 / (na + nb);
    let se = (pooled * (1.0 - pooled) * (1.0 / na + 1.0 / nb)).sqrt();
    (a.success_rate() - b.success_rate()) / se
}

#[test]
fn learned_policies_beat_random_and_straight_line_on_average() {
    let learned = total(|c| c.evaluation.learned);
    let random = total(|c| c.evaluation.random);
    let straight = total(|c| c.evaluation.straight);
    eprintln!(
        "learned {:.3} random {:.3} straight {:.3} over {} trials",
        learned.success_rate(),
        random.success_rate(),
        straight.success_rate(),
        learned.trials
    );
    assert!(learned.trials >= 100);
    assert!(
        z_greater(&learned, &random) > 2.33,
        "{learned:?} vs {random:?}"
    );
    assert!(learned.success_rate() > straight.success_rate());
}

#[test]
fn the_library_is_consistent_and_has_feasible_and_infeasible_evidence() {
    let (spec, library) = trained();
    library.validate().unwrap();
    let n = library.capabilities.len() + library.capabilities.infeasible().len();
    assert_eq!(n, library.contexts.len() * PREDICATES);
    assert!(!library.capabilities.is_empty());
    for c in library.capabilities.capabilities() {
        assert!(c.robustness.trials <= spec.training.robustness_rollouts as u64);
        assert!(
            c.evaluation.learned.success_rate() >= f64::from(spec.training.feasibility_min_success)
        );
    }
    // Every capability is a vertex of the complex.
    assert_eq!(
        library.complex.f_vector()[0],
        library.capabilities.len(),
        "{:?}",
        library.complex.f_vector()
    );
    assert_eq!(library.provenance["seed"], spec.seed);
}

#[test]
fn training_is_bit_identical_whatever_the_thread_count() {
    let mut spec = tiny_spec();
    spec.explore.worlds = 2;
    spec.training.starts_per_world = 20;
    spec.training.model_based = spec.training.model_based.episodes(60);
    spec.training.robustness_worlds = 1;
    spec.training.robustness_rollouts = 10;
    spec.training.joint_rollouts = 10;
    let contexts = trained().1.contexts.clone();
    let run = |threads: usize| {
        on_threads(threads, || {
            train_library(&spec, &contexts, &()).unwrap().library
        })
        .unwrap()
    };
    let one = run(1);
    let two = run(2);
    assert_eq!(one.to_bytes().unwrap(), two.to_bytes().unwrap());
    assert!(!one.capabilities.is_empty() || !one.capabilities.infeasible().is_empty());
}

#[test]
fn a_rotated_start_executes_the_rotated_heading_and_serves_the_rotated_predicate() {
    let (spec, library) = trained();
    let contexts = &library.contexts;
    let group = contexts.group();
    // The element that rotates by 90 degrees maps world East (0) to canonical North (1) or
    // South (3); find one that maps East to North.
    let g = (0..group.len())
        .find(|&g| group.act_predicate(g, 0) == Some(1) && group.act_predicate(g, 1) == Some(2))
        .expect("a quarter turn");
    // The canonical North heading (4) executed under g points to world East.
    let heading = heading_vector(group.act_action(group.inverse(g).unwrap(), 4).unwrap());
    assert!((heading - predicate_vector(0)).length() < 1e-5, "{heading}");
    assert!((heading_vector(4) - predicate_vector(1)).length() < 1e-5);
    // World predicate East from a landmark seen under g is served by canonical North.
    for l in 0..contexts.len() {
        let served = library.capabilities.serving_in(l, g, 0, group);
        assert_eq!(served, library.capabilities.find(l, 1));
    }
    // And in a rollout: a start identified under a non-identity element judges the world
    // predicate g^-1.p~ and executes g^-1.a~.
    let domain = Navigation::new(spec).unwrap();
    let worlds = instances(&domain, templar_nav::streams::WorldKind::Training, 2).unwrap();
    let pools = StartPools::sample(&domain, contexts, worlds, 60, &()).unwrap();
    let (landmark, start) = (0..contexts.len())
        .flat_map(|l| pools.pool(l).iter().map(move |s| (l, *s)))
        .find(|(_, s)| !group.element(s.element).unwrap().is_identity())
        .expect("a start seen under a non-identity element");
    let only = StartPools {
        instances: pools.instances.clone(),
        pools: (0..contexts.len())
            .map(|l| if l == landmark { vec![start] } else { vec![] })
            .collect(),
    };
    let mut task = RolloutTask::new(
        &domain,
        contexts,
        &only,
        landmark,
        vec![1],
        task_stream(3, 0, 0),
    );
    let mut rng = templar::seed::stream(1, 0, 0);
    templar::policy::LocalTask::reset(&mut task, &mut rng).unwrap();
    let inverse = group.inverse(start.element).unwrap();
    assert_eq!(
        task.world_predicates(),
        &[group.act_predicate(inverse, 1).unwrap()]
    );
    assert_eq!(task.world_action(4), group.act_action(inverse, 4));
}
