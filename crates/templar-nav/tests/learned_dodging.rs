//! Learned dodging (issue 11), in hand-built East-West corridors with discs walking straight
//! lines (no turning noise) and bouncing off the walls:
//! - delta of a capability is estimated from rollouts among moving obstacles: the same policy
//!   rated where discs cross its path fails more often than in the same corridors without them,
//!   and the policy learned with motion in its state fails less there than the straight walk;
//! - a full episode: the learned capability agent, and the complex agent at its danger states
//!   (with the learned contact predicate too: `complex+contact`), get out of a head-on disc's
//!   way, where the straight walk collides.

use std::sync::{Arc, OnceLock};

use glam::Vec2;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use templar::context::{ContextSet, RawLandmark};
use templar::library::CapabilityLibrary;
use templar::policy::TabularPolicy;
use templar::robustness::Robustness;
use templar::train::{Domain, RolloutTask, StartPools, run_rollouts, train_in_instances};
use templar_nav::agents::capability::{CapabilityAgent, CapabilityParams};
use templar_nav::episode::{EpisodeOptions, StraightWalk, run_episode};
use templar_nav::experiment::ExperimentSpec;
use templar_nav::obstacles::ObstacleSim;
use templar_nav::ring::{ACTIONS, square_ring};
use templar_nav::sim::Simulation;
use templar_nav::training::Navigation;
use templar_nav::world::{Disc, World};

const LENGTH: f32 = 12.0;
const WIDTH: f32 = 2.0;
const DISC: f32 = 0.2;
/// Robustness rollouts of each rating below.
const TRIALS: u64 = 300;

fn spec() -> ExperimentSpec {
    let mut spec = ExperimentSpec::default().quick();
    spec.seed = 11;
    spec.world.obstacle_turn_sigma = 0.0;
    spec.training.starts_per_world = 80;
    spec.training.model_based = spec.training.model_based.episodes(3000);
    spec.training.robustness_rollouts = 100;
    spec.training.joint_rollouts = 10;
    spec
}

fn corridor(seed: u64, obstacles: Vec<Disc>, start: Vec2, goal: Vec2) -> World {
    World {
        seed,
        boundary: vec![
            Vec2::ZERO,
            Vec2::new(LENGTH, 0.0),
            Vec2::new(LENGTH, WIDTH),
            Vec2::new(0.0, WIDTH),
        ],
        obstacles,
        start,
        goal,
    }
}

/// Corridors with two discs each, on the axis, walking in their seeds' random headings.
fn moving_corridors(first_seed: u64, count: u64) -> Vec<World> {
    (first_seed..first_seed + count)
        .map(|seed| {
            let discs = [3.5, 8.5]
                .map(|x| Disc {
                    center: Vec2::new(x, WIDTH / 2.0),
                    radius: DISC,
                })
                .to_vec();
            let mid = Vec2::new(1.0, WIDTH / 2.0);
            corridor(seed, discs, mid, mid)
        })
        .collect()
}

fn without_discs(worlds: &[World]) -> Vec<World> {
    worlds
        .iter()
        .map(|w| World {
            obstacles: vec![],
            ..w.clone()
        })
        .collect()
}

/// One landmark: the corridor, with fine units on its axis and near either wall.
fn contexts(spec: &ExperimentSpec) -> ContextSet {
    let nav = spec.nav();
    let world = corridor(0, vec![], Vec2::ZERO, Vec2::ZERO);
    let scan = |y: f32| {
        let sim = Simulation::new(&nav, &world, Vec2::new(LENGTH / 2.0, y), 0);
        let mut ranges = vec![0.0; nav.sensors.rays];
        sim.observe(&mut ranges);
        ranges
    };
    let fine = vec![scan(WIDTH / 2.0), scan(0.35), scan(WIDTH - 0.35)];
    let mut contexts = ContextSet::build(
        vec![RawLandmark {
            prototype: fine[0].clone(),
            units: (0..fine.len()).collect(),
            fine,
            samples: 3,
        }],
        square_ring(nav.sensors.rays).unwrap(),
        0.0,
    )
    .unwrap();
    contexts.set_tau(None).unwrap();
    contexts
}

struct Fixture {
    spec: ExperimentSpec,
    contexts: ContextSet,
    library: Arc<CapabilityLibrary>,
}

fn trained() -> &'static Fixture {
    static FIXTURE: OnceLock<Fixture> = OnceLock::new();
    FIXTURE.get_or_init(|| {
        let spec = spec();
        let contexts = contexts(&spec);
        let domain = Navigation::new(&spec).unwrap();
        let trained = train_in_instances(
            &domain,
            &contexts,
            domain.recorded(moving_corridors(100, 8)),
            domain.recorded(moving_corridors(200, 8)),
            &(),
        )
        .unwrap();
        Fixture {
            spec,
            contexts,
            library: Arc::new(trained.library),
        }
    })
}

/// Success of `policy` for canonical predicate `predicate` of landmark 0 from the starts of
/// `worlds` (the robustness rollouts of the pipeline: same starts and noise for every policy).
fn rate(
    fixture: &Fixture,
    worlds: Vec<World>,
    predicate: usize,
    policy: &TabularPolicy,
) -> Robustness {
    let domain = Navigation::new(&fixture.spec).unwrap();
    let per = fixture.spec.training.starts_per_world;
    let worlds = domain.recorded(worlds);
    let pools = StartPools::sample(&domain, &fixture.contexts, worlds, per, &()).unwrap();
    let mut task = RolloutTask::new(
        &domain,
        &fixture.contexts,
        &pools,
        0,
        vec![predicate],
        ChaCha8Rng::seed_from_u64(7),
    );
    let budget = fixture.spec.training.step_budget as u64;
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    run_rollouts(&mut task, &[policy], TRIALS, budget, &mut rng).0
}

/// Full speed along the predicate in every state (the domain's action prior): the straight walk.
fn straight_policy(spec: &ExperimentSpec, states: usize, predicate: usize) -> TabularPolicy {
    let domain = Navigation::new(spec).unwrap();
    let row: Vec<f32> = (0..ACTIONS)
        .map(|a| domain.action_prior(predicate, a))
        .collect();
    TabularPolicy::from_table(states, ACTIONS, row.repeat(states)).unwrap()
}

#[test]
fn delta_of_a_dodging_capability_is_estimated_among_moving_obstacles() {
    let fixture = trained();
    // The canonical predicate along the corridor (the axis is East-West in the prototype).
    let capability = fixture
        .library
        .capabilities
        .capabilities()
        .iter()
        .find(|c| c.predicate == 0)
        .expect("a capability along the corridor");
    let moving = moving_corridors(300, 8);
    let learned_moving = rate(fixture, moving.clone(), 0, &capability.policy);
    let learned_static = rate(fixture, without_discs(&moving), 0, &capability.policy);
    let straight = straight_policy(&fixture.spec, capability.policy.states(), 0);
    let straight_moving = rate(fixture, moving, 0, &straight);
    let delta = |r: &Robustness| 1.0 - r.success_rate();
    assert!(learned_moving.trials >= 200 && learned_static.trials >= 200);
    // Discs crossing its path are what the capability can fail on.
    assert!(
        delta(&learned_moving) > delta(&learned_static) + 0.03,
        "moving {learned_moving:?} static {learned_static:?}"
    );
    // Learned with motion in its state, it fails less there than walking straight.
    assert!(
        delta(&learned_moving) + 0.05 < delta(&straight_moving),
        "learned {learned_moving:?} straight {straight_moving:?}"
    );
    // The library's own delta was rated among moving discs, not in empty corridors.
    assert!(capability.delta() > delta(&learned_static));
}

/// A corridor whose one disc walks West along the axis (its seed's heading within 3 degrees of
/// West: the heading is the obstacle stream's first draw), meeting the agent walking East.
fn head_on(spec: &ExperimentSpec) -> World {
    let nav = spec.nav();
    let (start, goal) = (
        Vec2::new(1.0, WIDTH / 2.0),
        Vec2::new(LENGTH - 1.0, WIDTH / 2.0),
    );
    let disc = Disc {
        center: Vec2::new(7.0, WIDTH / 2.0),
        radius: DISC,
    };
    (1000..5000)
        .map(|seed| corridor(seed, vec![disc], start, goal))
        .find(|w| {
            let v = ObstacleSim::new(w, &nav).velocities()[0];
            v.x < 0.0 && (v.y / v.x).atan().abs() < 3f32.to_radians()
        })
        .expect("a seed heading West")
}

#[test]
fn the_learned_capability_agent_gets_out_of_a_head_on_discs_way() {
    let fixture = trained();
    let nav = fixture.spec.nav();
    let world = head_on(&fixture.spec);
    let options = EpisodeOptions::default();
    let straight = run_episode(&nav, &world, &mut StraightWalk::east(), &options).unwrap();
    assert!(
        straight.collisions > 0,
        "the straight walk must meet the disc"
    );
    let mut agent = CapabilityAgent::new(
        fixture.library.clone(),
        &fixture.spec,
        CapabilityParams::default(),
    )
    .unwrap();
    let record = run_episode(&nav, &world, &mut agent, &options).unwrap();
    assert!(record.success, "{record:?}");
    assert_eq!(record.collisions, 0, "{record:?}");
    assert!(record.min_clearance >= 0.0);
}

#[test]
fn the_complex_agent_lets_the_learned_values_get_it_out_of_a_head_on_discs_way() {
    use templar_nav::agents::complex::{ComplexAgent, ComplexParams};

    let fixture = trained();
    let nav = fixture.spec.nav();
    let world = head_on(&fixture.spec);
    let options = EpisodeOptions::default();
    let run = |params: ComplexParams| {
        let mut agent = ComplexAgent::new(fixture.library.clone(), &fixture.spec, params).unwrap();
        run_episode(&nav, &world, &mut agent, &options).unwrap()
    };
    let defaults = ComplexParams::from_spec(&fixture.spec);
    assert!(defaults.learned_in_danger && defaults.danger_progress_weight.is_some());
    // Without the rule filters (clearance, waiting for obstacles) and without the
    // learned response at a danger, the agent walks into the disc.
    let learned_only = ComplexParams {
        clearance: None,
        wait_for_obstacles: false,
        ..defaults
    };
    let blind = run(ComplexParams {
        learned_in_danger: false,
        danger_progress_weight: None,
        ..learned_only
    });
    assert!(blind.collisions >= 3, "{blind:?}");
    // The learned values alone (no progress term) at the danger states get it out of the way
    // (with the default progress weight, 0.85, tuned on the generated worlds, and the rules off
    // it still meets the disc here: these corridor policies rate the sidestep only a little
    // above the head-on move)...
    let learned = run(ComplexParams {
        danger_progress_weight: Some(0.0),
        ..learned_only
    });
    assert!(learned.success, "{learned:?}");
    assert_eq!(learned.collisions, 0, "{learned:?}");
    // ... and the agent as it runs by default gets out of it.
    let record = run(defaults);
    assert!(record.success, "{record:?}");
    assert_eq!(record.collisions, 0, "{record:?}");
    assert!(record.min_clearance >= 0.0);
}

#[test]
fn complex_with_the_learned_contact_predicate_gets_out_of_a_head_on_discs_way() {
    use templar::train::{Population, instances};
    use templar_nav::agents::complex::{ComplexAgent, ComplexParams};
    use templar_nav::agents::registry::{self, RegistryError};
    use templar_nav::training::learn_contact;

    let fixture = trained();
    let nav = fixture.spec.nav();
    // The predicate as training learns it: in the spec's generated worlds, not these corridors.
    let domain = Navigation::new(&fixture.spec).unwrap();
    let worlds = |population, count| instances(&domain, population, count).unwrap();
    let predictor = learn_contact(
        &nav,
        &worlds(Population::Training, 12),
        &worlds(Population::Robustness, 4),
    );
    let err = registry::build("complex+contact", &fixture.spec, Some(&fixture.library))
        .err()
        .unwrap();
    assert!(matches!(err, RegistryError::NoContactPredictor { .. }));
    let mut library = (*fixture.library).clone();
    predictor.attach(&mut library);
    let library = Arc::new(library);
    let world = head_on(&fixture.spec);
    let mut agent = registry::build("complex+contact", &fixture.spec, Some(&library)).unwrap();
    let record = run_episode(&nav, &world, agent.as_mut(), &EpisodeOptions::default()).unwrap();
    assert!(record.success, "{record:?}");
    assert_eq!(record.collisions, 0, "{record:?}");
    assert!(record.min_clearance >= 0.0);
    // The predicate is what gets it out of the way: with the rule filters off and the learned
    // move weighing progress more (3 instead of 0.85; from 1.5 up it meets the disc), the agent
    // without the predicate collides, and with the predicate's rating it does not.
    let rules_off = |params: ComplexParams| ComplexParams {
        clearance: None,
        wait_for_obstacles: false,
        danger_progress_weight: Some(3.0),
        ..params
    };
    let run = |params: ComplexParams, contact: bool| {
        let mut agent = ComplexAgent::new(fixture.library.clone(), &fixture.spec, params).unwrap();
        if contact {
            agent = agent
                .with_contact_model(Arc::new(predictor.moving.clone()))
                .with_wait_contact_model(Arc::new(predictor.waiting.clone()));
        }
        run_episode(&nav, &world, &mut agent, &EpisodeOptions::default()).unwrap()
    };
    let without = run(rules_off(ComplexParams::from_spec(&fixture.spec)), false);
    assert!(without.collisions > 0, "{without:?}");
    let with = run(rules_off(ComplexParams::contact(&fixture.spec)), true);
    assert!(with.success, "{with:?}");
    assert_eq!(with.collisions, 0, "{with:?}");
}

#[test]
fn cornered_complex_with_the_contact_predicate_lets_the_learned_values_lead_out() {
    use templar_nav::agents::complex::{CORNERED_PROGRESS_WEIGHT, ComplexAgent, ComplexParams};
    use templar_nav::contact::{ContactModel, ContactParams};

    let fixture = trained();
    let nav = fixture.spec.nav();
    let world = head_on(&fixture.spec);
    // A predictor rating every move and waiting 0.5: nothing is ever safe, so at the danger
    // the learned values and the progress decide alone.
    let risky = |wait: bool| {
        let mut model = ContactModel::empty(ContactParams::default(), nav.agent.step_length);
        model.wait = wait;
        model.trials.fill(2);
        model.contacts.fill(1);
        Arc::new(model)
    };
    let run = |weight: f32| {
        // The rule filters off, as above: the learned move decides at the danger.
        let params = ComplexParams {
            clearance: None,
            wait_for_obstacles: false,
            danger_progress_weight: Some(weight),
            ..ComplexParams::contact(&fixture.spec)
        };
        let mut agent = ComplexAgent::new(fixture.library.clone(), &fixture.spec, params)
            .unwrap()
            .with_contact_model(risky(false))
            .with_wait_contact_model(risky(true));
        run_episode(&nav, &world, &mut agent, &EpisodeOptions::default()).unwrap()
    };
    let contact = ComplexParams::contact(&fixture.spec);
    assert_eq!(
        contact.danger_progress_weight,
        Some(CORNERED_PROGRESS_WEIGHT)
    );
    let cornered = run(CORNERED_PROGRESS_WEIGHT);
    assert!(cornered.success, "{cornered:?}");
    assert_eq!(cornered.collisions, 0, "{cornered:?}");
    // Weighing progress more (3, as the plain agent's learned move meets the disc from 1.5 up),
    // it meets the disc.
    let pulled = run(3.0);
    assert!(pulled.collisions > 0, "{pulled:?}");
}
